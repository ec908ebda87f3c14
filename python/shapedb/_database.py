"""shapedb.Database: a persistent, classified collection of meshes in one directory."""

import os

from . import _shapedb
from ._errors import FailedPreconditionError, InvalidArgumentError, NotFoundError
from ._mesh import as_arrays, is_id, is_path
from ._records import (
    BuildReport,
    CheckReport,
    ClassificationReport,
    ClassifyResult,
    ClassInfo,
    ClassNode,
    IconReport,
    ImportReport,
    MeshDistinction,
    MeshInfo,
    QueryResult,
    SimplifyResult,
    StoredDescriptors,
    SurfaceDistinction,
    ShapeDescription,
)

_MESH_ARG = """mesh: what to match, one of
                - a (V, F) pair: V a #V by 3 array of vertex positions (converted to float64),
                  F a #F by 3 array of vertex indices (converted to int32);
                - an object with .vertices and .faces (trimesh.Trimesh) or .vertices and
                  .triangles (open3d.geometry.TriangleMesh);
                - a str or os.PathLike: a mesh file (OFF, OBJ, PLY, STL) to read;
                - an int: a stored mesh's id, whose own features are used (it is left out of
                  its results). A stored mesh's name: pass db.find(name)."""


def _options_doc(struct, skip=()):
    """The keyword arguments of an option struct, from its C++ description."""
    lines = []
    for f in _shapedb.descriptions()[struct]:
        if f["record"] is not None:  # nested options are flat: their own fields follow
            lines.append(_options_doc(f["record"], skip))
        elif f["python"] not in skip:
            lines.append("            %s: %s." % (f["python"], f["help"]))
    return "\n".join(l for l in lines if l)


def _check_id(mesh_id, what="id"):
    if not is_id(mesh_id):
        hint = "; use find(name) for a mesh's name" if isinstance(mesh_id, str) else ""
        raise TypeError("%s must be a mesh id (int), not %s%s" % (what, type(mesh_id).__name__, hint))
    if not 0 <= mesh_id < 1 << 64:  # ids are unsigned 64-bit: no such mesh can exist
        raise NotFoundError("no mesh with id %d" % mesh_id, code="NotFound")
    return int(mesh_id)


def _scale(scale):
    """A scale argument as the module takes it: None (the front ends' default) or a float."""
    return None if scale is None else float(scale)


def _str_or_empty(x, what):
    if x is None:
        return ""
    if not isinstance(x, str):
        raise TypeError("%s must be a str or None, not %s" % (what, type(x).__name__))
    return x


def _query_options(options):
    o = dict(options)
    ids = o.get("within_ids")
    if ids is not None:
        if isinstance(ids, (str, bytes)) or not hasattr(ids, "__iter__"):
            raise TypeError("within_ids must be an iterable of mesh ids, not %s" % type(ids).__name__)
        for i in ids:
            if not is_id(i):
                raise TypeError("within_ids holds %r, not a mesh id (int)" % (i,))
        o["within_ids"] = [int(i) for i in ids]
    return o


class Database:
    """A shapedb database: meshes with their classes and descriptors, kept in one directory.

    Open one with :meth:`Database.open`; use it as a context manager to close it at the end::

        with shapedb.Database.open("shapes.db") as db:
            db.import_collection("set/procedural.cla", "set")
            db.build()
            for m in db.query("chair.off", top=5):
                print(m.name, m.class_, m.score)

    Every method raises a :class:`shapedb.Error` subclass for a failure of the C++ library
    (NotFoundError for an unknown id, InvalidArgumentError for a bad mesh or option, ...), and
    FailedPreconditionError once the database is closed. Long calls release the GIL, so
    other Python threads run meanwhile; one database may be used from several threads.
    """

    def __init__(self, handle):
        """Use Database.open; this wraps the compiled handle it returns."""
        if not isinstance(handle, _shapedb._Database):
            raise TypeError("use shapedb.Database.open(path) to open a database")
        self._h = handle
        self._path = handle.path

    # ---- opening and closing ---------------------------------------------------

    @classmethod
    def open(cls, path, **options):
        """Opens (or creates) the database in directory path.

        Args:
            path: the database directory (str or os.PathLike).
            **options: the fields of the C++ Options, flat (Options.read's and
                Options.descriptors' too), by name:
{options}

        The descriptor options (points, scales, ...) are those of a new database; an existing
        database keeps the configuration it was created with, and opening it with other
        values is InvalidArgumentError.

        Returns:
            the open Database.
        """
        return cls(_shapedb._Database.open(os.fspath(path), options))

    def close(self):
        """Closes the database (flushing RocksDB); later calls raise FailedPreconditionError.
        Closing twice is harmless. A call still running in another thread keeps the database
        open until it returns."""
        self._h.close()

    @property
    def closed(self):
        """Whether close() was called."""
        return self._h.closed

    @property
    def path(self):
        """The database directory."""
        return self._path

    @property
    def read_only(self):
        """Whether it was opened read_only."""
        return self._h.read_only

    def __enter__(self):
        if self._h.closed:
            raise FailedPreconditionError("the database %s is closed" % self._path, code="FailedPrecondition")
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False

    def __repr__(self):
        state = "closed" if self._h.closed else ("read-only" if self._h.read_only else "open")
        return "<shapedb.Database %r (%s)>" % (self._path, state)

    # ---- writes ----------------------------------------------------------------

    def insert(self, vertices, faces=None, **options):
        """Validates a mesh (dropping degenerate triangles), describes it and stores it.

        Args:
            vertices: #V by 3 array of vertex positions (float64 after conversion); or, with
                faces omitted, a whole mesh: a (V, F) pair or a trimesh / Open3D mesh.
            faces: #F by 3 array of 0-based vertex indices (int32 after conversion).
            **options: the fields of the C++ InsertOptions:
{insert}

        Returns:
            the new mesh's id (int).
        """
        V, F = as_arrays(vertices, faces)
        return self._h.insert(V, F, options)

    def insert_file(self, path, **options):
        """Reads a mesh file (OFF, OBJ, PLY, STL; the Assimp formats) and inserts it; the name
        defaults to the file's stem.

        Args:
            path: the file (str or os.PathLike).
            **options: as insert's.

        Returns:
            the new mesh's id.
        """
        return self._h.insert_file(os.fspath(path), options)

    def import_collection(self, cla, folder, progress=None, **options):
        """Inserts every model of a .cla classification from folder, with its class (the
        .cla's classes are created).

        Models are found in the benchmark layout folder/db/<id/100>/m<id>/m<id>.off, or as
        m<id>.off directly inside folder; each is wholly stored or not at all.

        Args:
            cla: the .cla file.
            folder: the model folder.
            progress: called as progress(done, total) after each committed group of meshes;
                returning False cancels (CancelledError, after committing whole meshes).
            **options: the fields of the C++ ImportOptions:
{import_}

        Returns:
            an ImportReport (inserted, skipped_existing, failures, bases_fitted_on: the
            meshes an import into an empty database fitted the PCA bases on, see
            fit_bases_from; 0 when the next build fits them).
        """
        self._check_progress(progress)
        return ImportReport._from(self._h.import_collection(os.fspath(cla), os.fspath(folder), progress, options))

    def import_folder(self, folder, progress=None, **options):
        """Inserts every mesh file under folder and its subfolders whose extension the reader
        knows (other files are passed over), in path order, unclassified or with its folder's
        class (classes_from_folders=True); each mesh is wholly stored or not at all.

        A mesh is named after its file's stem or, when another file under folder has the same
        stem, after its path relative to folder without the extension ("chairs/c1");
        whitespace in names becomes "_". With classes_from_folders=True each file's class is
        its folder's name and the folders above it are that class's ancestors (files directly
        in folder stay unclassified); the classes are created, and folders that clash with each
        other or with a stored class under another parent fail the import before anything is
        stored (InvalidArgumentError).

        Args:
            folder: the folder to walk.
            progress: as import_collection's.
            **options: as import_collection's, and classes_from_folders.

        Returns:
            an ImportReport (inserted, skipped_existing, failures: ImportFailure of source and
            error, bases_fitted_on: as import_collection's).
        """
        self._check_progress(progress)
        return ImportReport._from(self._h.import_folder(os.fspath(folder), progress, options))

    def import_classification(self, cla, **options):
        """Classifies stored meshes from a .cla file, merged into the stored classification
        (replace=True replaces it: meshes it does not name become unclassified). Model X names
        the stored mesh called X, else mX, else the mesh with id X. All or nothing: a model
        naming no stored mesh (NotFoundError), two models naming one mesh or, when merging, a
        class stored under another parent (InvalidArgumentError) change nothing.

        Args:
            cla: the .cla file.
            **options: replace, sync.

        Returns:
            a ClassificationReport (classified, unclassified, reclassified, created_classes).
        """
        return ClassificationReport._from(self._h.import_classification(os.fspath(cla), options))

    def remove(self, id, **options):  # noqa: A002 - the API's own word
        """Removes a mesh and everything stored for it; NotFoundError if absent. Options: sync."""
        self._h.remove(_check_id(id), options)

    def set_class(self, id, class_, **options):  # noqa: A002
        """Changes a mesh's leaf class (None or "" unclassifies it). An unknown class is
        NotFoundError unless create_class=True creates it at top level. NotFoundError if the
        mesh is absent. Options: create_class, sync."""
        self._h.set_class(_check_id(id), _str_or_empty(class_, "class_"), options)

    # ---- reads -----------------------------------------------------------------

    def get(self, id):  # noqa: A002
        """The stored record of a mesh (a MeshInfo: id, name, class_, counts, stats);
        NotFoundError if absent."""
        return MeshInfo._from(self._h.get(_check_id(id)))

    def get_geometry(self, id):  # noqa: A002
        """The stored geometry of a mesh as (V, F): a #V by 3 float64 array of vertex
        positions and a #F by 3 int32 array of vertex indices."""
        return self._h.get_geometry(_check_id(id))

    def find(self, name):
        """The id of the mesh called name; NotFoundError if none."""
        if not isinstance(name, str):
            raise TypeError("name must be a str, not %s" % type(name).__name__)
        return self._h.find(name)

    def list(self, **options):
        """The stored meshes' MeshInfo, in id order, from one snapshot.

        Args:
            **options: the fields of the C++ ListOptions:
{list_}
        """
        return [MeshInfo._from(d) for d in self._h.list(options)]

    def classes(self):
        """The stored classes (ClassInfo: name, parent, member_count), parents first."""
        return [ClassInfo._from(d) for d in self._h.classes()]

    def classification(self):
        """The stored classification as a list of ClassNode (name, parent, model ids), as a
        .cla file holds it."""
        return [ClassNode._from(d) for d in self._h.classification()["classes"]]

    def class_subtree(self, root):
        """The names of class root and of every class below it, root first (the classes
        that query(within_class=root) searches); NotFoundError for an unknown class."""
        return self._h.class_subtree(_str_or_empty(root, "root"))

    def info(self):
        """The database's state as a dict: path, read_only, descriptors (the configuration it
        was created with: points, scales, seed, sigma_voxels, frame), pca (generation,
        complete, bases) and distinction (generation, complete, metric, truncation,
        classified_meshes, unsupervised and pseudo_classes - built with fewer than two
        classified meshes, distinction is measured against pseudo-classes of global shape -,
        predicted_classes - unclassified meshes beside labels measured against the class the
        build predicted from the labeled meshes their lists retrieve -, descriptor,
        maintained, approximate_lists - the last build found its lists' meshes through an
        HNSW graph -, seconds)."""
        return self._h.info()

    def storage(self, id):  # noqa: A002
        """Bytes stored for a mesh, by kind of record ({"geometry": ..., "raw-hsd": ...})."""
        return self._h.storage(_check_id(id))

    def descriptors(self, id):  # noqa: A002
        """Everything stored about a mesh's descriptors, a StoredDescriptors of numpy arrays:
        positions and normals (#P by 3 float64), radius, mean_distance, scales (#S float64),
        hsd and sd (#S by #P by 512 and by 32 float32), compressed (per type sd, hsd, fsd:
        its #P by k arrays per scale, after a build), pca_generation, ghsd, d2, shells."""
        return StoredDescriptors._from(self._h.descriptors(_check_id(id)))

    def distinction(self, id):  # noqa: A002
        """A mesh's stored distinction (a MeshDistinction: per scale its scores, likelihood,
        predicted, selected features and RTDs, and distinction_class, the class it is measured
        against: its own, predicted at the build, or a pseudo-class; empty when unscored);
        NotFoundError until a build computed it."""
        return MeshDistinction._from(self._h.distinction(_check_id(id)))

    # ---- derived state ---------------------------------------------------------

    def build(self, progress=None, **options):
        """Rebuilds the derived state: PCA bases and compressed descriptors, then distinction,
        RTDs, likelihood models and selected features. Resumable; readers are not blocked.

        Args:
            progress: called as progress(done, total) over the meshes compressed, then those
                written; returning False cancels (CancelledError).
            **options: the fields of the C++ BuildOptions:
{build}

        Returns:
            a BuildReport.
        """
        self._check_progress(progress)
        return BuildReport._from(self._h.build(options, progress))

    def query(self, mesh, **options):
        """The stored meshes most like a mesh, by priority-driven search.

        The query is validated and described like an insert, not stored; the whole query sees
        one committed state of the database. FailedPreconditionError before the first build.

        Args:
            {mesh}
            **options: the fields of the C++ QueryOptions:
{query}

        Returns:
            a QueryResult: matches (QueryMatch: id, name, class_, rank, score, cost, matched,
            complete_scales, pairs), best first, with stale, targets, candidates, searched,
            seconds and describe_seconds; iterating it iterates its matches.
        """
        o = _query_options(options)
        kind, a, b = self._query_target(mesh)
        if kind == "id":
            return QueryResult._from(self._h.query_id(a, o))
        if kind == "file":
            return QueryResult._from(self._h.query_file(a, o))
        return QueryResult._from(self._h.query_mesh(a, b, o))

    def classify(self, mesh, **options):
        """Predicts the class of a mesh from the rank-weighted votes of its best matches (a
        stored mesh's own query leaves it out, so it does not vote for itself).

        Args:
            {mesh}
            **options: as query's.

        Returns:
            a ClassifyResult: class_, score (its share of the votes), classes (ClassVote of
            class_ and score, best first) and query (the QueryResult voted on).
            FailedPreconditionError when no classified mesh matched.
        """
        o = _query_options(options)
        kind, a, b = self._query_target(mesh)
        if kind == "id":
            return ClassifyResult._from(self._h.classify_id(a, o))
        if kind == "file":
            return ClassifyResult._from(self._h.classify_file(a, o))
        return ClassifyResult._from(self._h.classify_mesh(a, b, o))

    def describe(self, vertices, faces=None, **options):
        """The local descriptors of a mesh with the database's descriptor configuration
        (nothing is stored); see shapedb.describe for the result.

        Args:
            vertices: #V by 3 array of vertex positions, or with faces omitted a whole mesh
                (a (V, F) pair, a trimesh or Open3D mesh).
            faces: #F by 3 array of vertex indices.
            **options: points, scales, seed, sigma_voxels, frame, sd, hsd, fsd overriding
                the database's configuration.
        """
        V, F = as_arrays(vertices, faces)
        return ShapeDescription._from(self._h.describe(V, F, options))

    def surface_distinction(self, mesh, scale=None):
        """Distinction over the surface of a mesh at one of the database's scales.

        Args:
            mesh: a stored mesh's id (its stored distinction), or a mesh or file (its
                distinction predicted from the likelihood models).
            scale: one of the database's scales; None: 0.25, else the database's scale
                nearest it (the default of every front end, shapedb::DefaultDisplayScale).

        Returns:
            a SurfaceDistinction: scale, radius, points (#P by 3 float64), point_scores (#P
            float32), predicted (bool) and vertex_scores (#V float64: the point scores'
            Gaussian-weighted mean at each vertex).
        """
        if is_id(mesh):
            return SurfaceDistinction._from(self._h.surface_distinction(_check_id(mesh), _scale(scale)))
        if is_path(mesh):
            V, F = read_mesh_arrays(mesh)
        else:
            V, F = as_arrays(mesh)
        return SurfaceDistinction._from(self._h.predict_surface_distinction(V, F, _scale(scale)))

    def distance_matrix(self, ids, method="pds"):
        """Distances between every pair of the meshes ids under a matching method ("ghsd",
        "d2", "shells", "local-l2...", "pds..."; see DistanceMatrix in shapedb/eval.h), as a
        #ids by #ids float32 array whose row i is ids[i] as the query."""
        return self._h.distance_matrix([_check_id(i) for i in ids], method)

    # ---- files ---------------------------------------------------------------

    def export(self, id, path, format=None):  # noqa: A002
        """Writes a stored mesh's geometry to a file.

        Args:
            id: the mesh.
            path: the file; its extension (.off .obj .ply .stl) picks the format.
            format: or one of "off", "obj", "ply-ascii", "ply-binary", "stl-ascii",
                "stl-binary".
        """
        self._h.export(_check_id(id), os.fspath(path), format or "")

    def export_heatmap(self, id, path, scale=None):  # noqa: A002
        """Writes a binary PLY of a stored mesh with per-vertex colours of its distinction at
        scale (one of the database's scales; None: as surface_distinction's): red distinctive,
        blue not. NotFoundError until a build has computed distinction."""
        self._h.export_heatmap(_check_id(id), os.fspath(path), _scale(scale))

    # ---- applications (chapter 8) ------------------------------------------------

    def simplify(self, mesh, **options):
        """Simplifies a mesh by quadric edge collapse, sparing its distinctive regions (each
        vertex's quadric weighted by its distinction; the dissertation's section 8.1).

        Args:
            mesh: a stored mesh's id (its stored distinction), or a mesh file or in-memory mesh
                (its distinction predicted).
            **options: the fields of the C++ SimplifyOptions: faces or ratio (one is needed),
                weighting ("distinction" or "none"), scale (default 0.25, else the database's
                scale nearest it, as every front end).

        Returns:
            a SimplifyResult: mesh (a Mesh record: V #V by 3, F #F by 3), vertex_distinction
            (#V, empty without weighting) and report (a SimplifyReport).
        """
        kind, a, b = self._query_target(mesh)
        if kind == "id":
            return SimplifyResult._from(self._h.simplify_id(a, options))
        if kind == "file":
            a, b = read_mesh_arrays(a)
        return SimplifyResult._from(self._h.simplify_mesh(a, b, options))

    def icon(self, mesh, path, **options):
        """Writes a PNG icon of a mesh's most distinctive region (or with whole=True the whole
        mesh's thumbnail); the dissertation's section 8.2.

        Args:
            mesh: as simplify's.
            path: the PNG file to write.
            **options: the fields of the C++ IconOptions: size, heatmap, whole, scale (default
                as simplify's).

        Returns:
            an IconReport: region_center, region_radius, region_rank, view_direction,
            visible_fraction and predicted.
        """
        kind, a, b = self._query_target(mesh)
        if kind == "id":
            return IconReport._from(self._h.icon_id(a, os.fspath(path), options))
        if kind == "file":
            a, b = read_mesh_arrays(a)
        return IconReport._from(self._h.icon_mesh(a, b, os.fspath(path), options))

    # ---- maintenance ---------------------------------------------------------

    def check(self, deep=False):
        """Verifies every record and cross-reference of the store.

        Args:
            deep: also recompute distinction from scratch and compare it with the stored
                one (slow); approximate lists are loaded instead, and a sample of them
                compared with exact lists (the report's lists_sampled and list_recall).

        Returns:
            a CheckReport (meshes, classes, records, problems=[]).

        Raises:
            CorruptionError: with .problems (list of str) and .report (a dict) when anything
                is wrong.
        """
        try:
            return CheckReport._from(self._h.check(bool(deep)))
        except Exception as e:
            if isinstance(getattr(e, "report", None), dict):
                e.report = CheckReport._from(e.report)
            raise

    def backup(self, dir):  # noqa: A002
        """Writes a consistent copy of the database, as of one committed state, into the new
        directory dir (a RocksDB checkpoint: hard links on the same file system, copies
        otherwise) while readers go on; the copy opens as an ordinary database.
        AlreadyExistsError if dir exists; NotSupportedError on a read-only database."""
        self._h.backup(os.fspath(dir))

    def compact(self):
        """Compacts the store, reclaiming the space of removed and overwritten records
        (readers go on, writers wait); NotSupportedError on a read-only database."""
        self._h.compact()

    def refresh(self):
        """A read-only database catches up with its writer's commits; on the writer, nothing
        to do."""
        self._h.refresh()

    # ---- helpers -------------------------------------------------------------

    @staticmethod
    def _check_progress(progress):
        if progress is not None and not callable(progress):
            raise TypeError("progress must be callable as progress(done, total), not %s" % type(progress).__name__)

    @staticmethod
    def _query_target(mesh):
        if is_id(mesh):
            return "id", _check_id(mesh), None
        if is_path(mesh):
            return "file", os.fspath(mesh), None
        V, F = as_arrays(mesh)
        return "mesh", V, F


def read_mesh_arrays(path):
    V, F, _ = _shapedb.read_mesh(os.fspath(path), {})
    return V, F


_DOCS = {
    "mesh": _MESH_ARG,
    "options": _options_doc("Options"),
    "insert": _options_doc("InsertOptions"),
    "import_": _options_doc("ImportOptions"),
    "list_": _options_doc("ListOptions"),
    "build": _options_doc("BuildOptions"),
    "query": _options_doc("QueryOptions"),
}
for _name in ("open", "insert", "import_collection", "list", "build", "query", "classify"):
    _f = vars(Database)[_name]
    _f = getattr(_f, "__func__", _f)  # open is a classmethod
    _f.__doc__ = _f.__doc__.format(**_DOCS)
del _name, _f
