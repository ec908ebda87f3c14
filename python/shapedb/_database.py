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
    ImportReport,
    MeshRecord,
    QueryResult,
)

_MESH_ARG = """mesh: what to match, one of
                - a (V, F) pair: V a #V by 3 array of vertex positions (converted to float64),
                  F a #F by 3 array of vertex indices (converted to int32);
                - an object with .vertices and .faces (trimesh.Trimesh) or .vertices and
                  .triangles (open3d.geometry.TriangleMesh);
                - a str or os.PathLike: a mesh file (OFF, OBJ, PLY, STL) to read;
                - an int: a stored mesh's id, whose own features are used (it is left out of
                  its results). A stored mesh's name: pass db.find(name)."""

_QUERY_ARGS = """top: best matches to return (default 10).
            k: feature correspondences of a complete match, 1 to 16 (default 3).
            fast: match only the query's most distinctive features by predicted distinction.
            exhaustive: search every target to the end instead of the candidates an index
                proposes (same order, slower).
            within_class: only meshes of this class or of a class below it.
            within_ids: only these stored meshes (an iterable of ids).
            pairs: also return each match's feature correspondences (Match.pairs).
            **options: the other fields of the C++ QueryOptions, by name: scales (list of
                float), scale_weights (list of float, one per scale of the database), fast_features, use_rank, distinct, max_target_features, max_rank,
                alpha_rank, gamma_rank, distinction_weight, missing_cost, max_radius,
                max_normal, max_length, max_orientation, min_length, candidates,
                candidate_neighbors, candidate_probes. None keeps a default; an unknown name is a TypeError."""


def _check_id(mesh_id, what="id"):
    if not is_id(mesh_id):
        hint = "; use find(name) for a mesh's name" if isinstance(mesh_id, str) else ""
        raise TypeError("%s must be a mesh id (int), not %s%s" % (what, type(mesh_id).__name__, hint))
    if not 0 <= mesh_id < 1 << 64:  # ids are unsigned 64-bit: no such mesh can exist
        raise NotFoundError("no mesh with id %d" % mesh_id, code="NotFound")
    return int(mesh_id)


def _str_or_empty(x, what):
    if x is None:
        return ""
    if not isinstance(x, str):
        raise TypeError("%s must be a str or None, not %s" % (what, type(x).__name__))
    return x


def _query_options(top, k, fast, exhaustive, within_class, within_ids, pairs, options):
    o = dict(options)
    o.update(top=top, k=k, fast=fast, exhaustive=exhaustive, pairs=pairs)
    if within_class is not None:
        o["within_class"] = _str_or_empty(within_class, "within_class")
    if within_ids is not None:
        if isinstance(within_ids, (str, bytes)) or not hasattr(within_ids, "__iter__"):
            raise TypeError("within_ids must be an iterable of mesh ids, not %s" % type(within_ids).__name__)
        ids = []
        for i in within_ids:
            if not is_id(i):
                raise TypeError("within_ids holds %r, not a mesh id (int)" % (i,))
            if not 0 <= i < 1 << 64:
                raise InvalidArgumentError("within_ids holds %d, not a possible mesh id" % i, code="InvalidArgument")
            ids.append(int(i))
        o["within_ids"] = ids
    return o


class Database:
    """A shapedb database: meshes with their classes and descriptors, kept in one directory.

    Open one with :meth:`Database.open`; use it as a context manager to close it at the end::

        with shapedb.Database.open("shapes.db") as db:
            db.import_collection("set/procedural.cla", "set")
            db.build()
            for m in db.query("chair.off", top=5):
                print(m.name, m.cls, m.cost)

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
    def open(
        cls,
        path,
        read_only=False,
        create=True,
        lock_wait_seconds=0.0,
        *,
        error_if_exists=False,
        points=None,
        scales=None,
        seed=None,
        sigma_voxels=None,
        frame=None,
        max_file_bytes=None,
        max_elements=None,
    ):
        """Opens (or creates) the database in directory path.

        Args:
            path: the database directory (str or os.PathLike).
            read_only: open as a reader beside the database's one writer, which may be another
                process: nothing can be written (writes raise NotSupportedError), and reads
                see the state at open, then the newest at each refresh(). Needs an existing
                database.
            create: create the database if it does not exist (else NotFoundError).
            lock_wait_seconds: how long to wait for another process holding the database
                before FailedPreconditionError (default 0: fail at once).
            error_if_exists: raise AlreadyExistsError if a database is already there.
            points: sample points per mesh, 16 to 4096 (default 128). Used when the database is
                created, like scales, seed, sigma_voxels and frame; an existing database keeps
                the configuration it was created with.
            scales: region radii as multiples of the mesh radius, each in (0, 8] (default
                [0.25, 0.5, 1.0, 2.0]).
            seed: sampling seed (combined with a hash of the geometry; default 0).
            sigma_voxels: Gaussian width of the GEDT in voxels (default sqrt(8)).
            frame: axes of the spherical grids, "principal-axes" (default) or "grid".
            max_file_bytes, max_elements: limits on every mesh file read through the database.

        Returns:
            the open Database.
        """
        options = {
            "read_only": bool(read_only),
            "create": bool(create),
            "lock_wait_seconds": float(lock_wait_seconds),
            "error_if_exists": bool(error_if_exists),
            "points": points,
            "scales": None if scales is None else [float(s) for s in scales],
            "seed": seed,
            "sigma_voxels": sigma_voxels,
            "frame": frame,
            "max_file_bytes": max_file_bytes,
            "max_elements": max_elements,
        }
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

    def insert(self, vertices, faces=None, name=None, cls=None, *, source_path=None, sync=False):
        """Validates a mesh (dropping degenerate triangles), describes it and stores it.

        Args:
            vertices: #V by 3 array of vertex positions (float64 after conversion); or, with
                faces omitted, a whole mesh: a (V, F) pair or a trimesh / Open3D mesh.
            faces: #F by 3 array of 0-based vertex indices (int32 after conversion).
            name: unique name without whitespace (default "mesh<id>").
            cls: leaf class (None: unclassified); an unknown class is created at top level.
            source_path: recorded as the mesh's source.
            sync: wait until the write is on stable storage.

        Returns:
            the new mesh's id (int).
        """
        V, F = as_arrays(vertices, faces)
        return self._h.insert(
            V, F, _str_or_empty(name, "name"), _str_or_empty(cls, "cls"), _str_or_empty(source_path, "source_path"), sync
        )

    def insert_file(self, path, name=None, cls=None, *, sync=False):
        """Reads a mesh file (OFF, OBJ, PLY, STL) and inserts it.

        Args:
            path: the file (str or os.PathLike).
            name: unique name (default: the file name without its extension).
            cls: leaf class (None: unclassified).
            sync: wait until the write is on stable storage.

        Returns:
            the new mesh's id.
        """
        return self._h.insert_file(os.fspath(path), _str_or_empty(name, "name"), _str_or_empty(cls, "cls"), sync)

    def import_collection(self, cla, folder, threads=0, progress=None, *, skip_existing=True, sync=True):
        """Inserts every model of a .cla classification from folder, with its class.

        Models are found in the benchmark layout folder/db/<id/100>/m<id>/m<id>.off, or as
        m<id>.off directly inside folder; each is wholly stored or not at all.

        Args:
            cla: the .cla file.
            folder: the model folder.
            threads: parser threads (0: every core).
            progress: called as progress(done, total) after each committed group of meshes;
                returning False cancels (CancelledError, after committing whole meshes).
            skip_existing: skip models whose name is stored, so an interrupted import can be
                rerun.
            sync: sync the last write to stable storage.

        Returns:
            an ImportReport (inserted, skipped_existing, failures).
        """
        self._check_progress(progress)
        return ImportReport._from(
            self._h.import_collection(os.fspath(cla), os.fspath(folder), int(threads), progress, skip_existing, sync)
        )

    def import_folder(self, folder, threads=0, progress=None, *, skip_existing=True, sync=True):
        """Inserts, unclassified, every mesh file under folder and its subfolders whose
        extension the reader knows (.off .obj .ply .stl; other files are passed over), in path
        order; each mesh is wholly stored or not at all.

        A mesh is named after its file's stem or, when another file under folder has the same
        stem, after its path relative to folder without the extension ("chairs/c1");
        whitespace in names becomes "_".

        Args:
            folder: the folder to walk.
            threads: parser threads (0: every core).
            progress: called as progress(done, total) after each committed group of meshes;
                returning False cancels (CancelledError, after committing whole meshes).
            skip_existing: skip files whose name is already stored, so an interrupted import
                can be rerun.
            sync: sync the last write to stable storage.

        Returns:
            an ImportReport (inserted, skipped_existing, failures as (file path, error)).
        """
        self._check_progress(progress)
        return ImportReport._from(self._h.import_folder(os.fspath(folder), int(threads), progress, skip_existing, sync))

    def import_classification(self, cla, *, sync=False):
        """Replaces the stored classification with a .cla file's (model X names the stored mesh
        called X or mX; stored meshes it does not name become unclassified).

        Returns:
            a ClassificationReport (classified, unclassified, missing_models).
        """
        return ClassificationReport._from(self._h.import_classification(os.fspath(cla), sync))

    def remove(self, id, *, sync=False):  # noqa: A002 - the API's own word
        """Removes a mesh and everything stored for it; NotFoundError if absent."""
        self._h.remove(_check_id(id), sync)

    def set_class(self, id, cls, *, sync=False):  # noqa: A002
        """Changes a mesh's leaf class (None or "" unclassifies it); an unknown class is
        created at top level. NotFoundError if the mesh is absent."""
        self._h.set_class(_check_id(id), _str_or_empty(cls, "cls"), sync)

    # ---- reads -----------------------------------------------------------------

    def get(self, id):  # noqa: A002
        """The stored record of a mesh (a MeshRecord: id, name, cls, counts, statistics);
        NotFoundError if absent."""
        return MeshRecord._from(self._h.get(_check_id(id)))

    def get_geometry(self, id):  # noqa: A002
        """The stored geometry of a mesh as (V, F): a #V by 3 float64 array of vertex
        positions and a #F by 3 int32 array of vertex indices."""
        return self._h.get_geometry(_check_id(id))

    def find(self, name):
        """The id of the mesh called name; NotFoundError if none."""
        if not isinstance(name, str):
            raise TypeError("name must be a str, not %s" % type(name).__name__)
        return self._h.find(name)

    def list(self):
        """Every stored mesh's MeshRecord, in id order, from one snapshot."""
        return [MeshRecord._from(d) for d in self._h.list()]

    def classes(self):
        """The stored classes (ClassInfo: name, parent, member_count), parents first."""
        return [ClassInfo._from(d) for d in self._h.classes()]

    def classification(self):
        """The stored classification as a list of ClassNode (name, parent, model ids), as a
        .cla file holds it."""
        return [ClassNode._from(d) for d in self._h.classification()]

    def class_subtree(self, root):
        """The names of class root and of every class below it, root first (the classes
        that query(within_class=root) searches); NotFoundError for an unknown class."""
        return self._h.class_subtree(_str_or_empty(root, "root"))

    def info(self):
        """The database's state as a dict: path, read_only, descriptors (the configuration it
        was created with: points, scales, seed, sigma_voxels, frame), pca (generation,
        complete, bases) and distinction (generation, complete, metric, truncation,
        classified_meshes, descriptor, maintained, seconds)."""
        return self._h.info()

    def storage(self, id):  # noqa: A002
        """Bytes stored for a mesh, by kind of record ({"geometry": ..., "raw-hsd": ...})."""
        return self._h.storage(_check_id(id))

    def descriptors(self, id):  # noqa: A002
        """Everything stored about a mesh's descriptors, as a dict of numpy arrays: points and
        normals (#P by 3 float64), radius, mean_distance, scales (#S float64), sd and hsd
        (#S by #P by 32 and by 512 float32), compressed (per type a list of #P by k arrays
        per scale, after a build), pca_generation, ghsd, d2, shells (1-D float32)."""
        return self._h.descriptors(_check_id(id))

    def distinction(self, id):  # noqa: A002
        """A mesh's stored distinction, per scale: scores, likelihood, predicted, selected
        features, RTDs (dicts of numpy arrays); NotFoundError until a build computed it."""
        return self._h.distinction(_check_id(id))

    # ---- derived state ---------------------------------------------------------

    def build(
        self,
        mode="keep",
        descriptor="keep",
        progress=None,
        *,
        refit=False,
        metric="dcg",
        truncation=0,
        max_features=None,
        min_length=None,
        max_fit_rows=None,
        max_fsd_fit_rows=None,
    ):
        """Rebuilds the derived state: PCA bases and compressed descriptors, then distinction,
        RTDs, likelihood models and selected features. Resumable; readers are not blocked.

        Args:
            mode: "keep" (the database's mode; a first build makes it maintained),
                "maintained" (R-truncated distinction kept exact by every later write, so
                every insert is a query target at once) or "exact" (full lists; later
                writes make it stale until the next build).
            descriptor: "keep" (the database's own; a first build takes "fsd" when the
                database describes FSDs, else "hsd"), "hsd" or "fsd": what distinction and
                search use.
            progress: called as progress(done, total) over the meshes compressed, then those
                written; returning False cancels (CancelledError).
            refit: fit new PCA bases even when an interrupted build could be resumed.
            metric: distinction metric: dcg, nn, nn3, top10, tier1, tier2, e, dcg-x1 ... dcg-x16.
            truncation: R, score only the first R meshes of each list (0: the mode's own).
            max_features: selected features per mesh and scale (0: as the spacing allows;
                None: the library's default, 15).
            min_length: feature spacing as a multiple of the mesh's RAVG (None: 0.3).
            max_fit_rows, max_fsd_fit_rows: descriptors the PCA bases are fitted on.

        Returns:
            a BuildReport.
        """
        self._check_progress(progress)
        options = {
            "mode": mode,
            "descriptor": descriptor,
            "refit": refit,
            "metric": metric,
            "truncation": truncation,
            "max_features": max_features,
            "min_length": min_length,
            "max_fit_rows": max_fit_rows,
            "max_fsd_fit_rows": max_fsd_fit_rows,
        }
        return BuildReport._from(self._h.build(options, progress))

    def query(
        self,
        mesh,
        top=10,
        k=3,
        fast=False,
        exhaustive=False,
        within_class=None,
        within_ids=None,
        *,
        pairs=False,
        **options
    ):
        """The stored meshes most like a mesh, by priority-driven search.

        The query is validated and described like an insert, not stored; the whole query sees
        one committed state of the database. FailedPreconditionError before the first build.

        Args:
            {mesh}
            {query}

        Returns:
            a QueryResult: the list of Match (id, name, cls, cost, matched, complete_scales,
            pairs), best first, with the fields stale, targets, candidates, searched,
            seconds and describe_seconds.
        """
        o = _query_options(top, k, fast, exhaustive, within_class, within_ids, pairs, options)
        kind, a, b = self._query_target(mesh)
        if kind == "id":
            return QueryResult._from(self._h.query_id(a, o))
        if kind == "file":
            return QueryResult._from(self._h.query_file(a, o))
        return QueryResult._from(self._h.query_mesh(a, b, o))

    def classify(
        self,
        mesh,
        top=10,
        k=3,
        fast=False,
        exhaustive=False,
        within_class=None,
        within_ids=None,
        *,
        pairs=False,
        **options
    ):
        """Predicts the class of a mesh from the rank-weighted votes of its best matches.

        Args:
            {mesh}
            {query}

        Returns:
            a ClassifyResult: cls, score (its share of the votes), votes ((class, share)
            best first) and matches (the QueryResult voted on). FailedPreconditionError when
            no classified mesh matched.
        """
        o = _query_options(top, k, fast, exhaustive, within_class, within_ids, pairs, options)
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
        return self._h.describe(V, F, options)

    def surface_distinction(self, mesh, scale=1.0):
        """Distinction over the surface of a mesh at one of the database's scales.

        Args:
            mesh: a stored mesh's id (its stored distinction), or a mesh or file (its
                distinction predicted from the likelihood models).
            scale: one of the database's scales.

        Returns:
            a dict: scale, radius, points (#P by 3 float64), point_scores (#P float32),
            vertex_scores (#V float64: the point scores' Gaussian-weighted mean at each
            vertex) and predicted (bool).
        """
        if is_id(mesh):
            return self._h.surface_distinction(_check_id(mesh), float(scale))
        if is_path(mesh):
            V, F = read_mesh_arrays(mesh)
        else:
            V, F = as_arrays(mesh)
        return self._h.predict_surface_distinction(V, F, float(scale))

    def distance_matrix(self, ids, method="pds"):
        """Distances between every pair of the meshes ids under a matching method ("ghsd",
        "d2", "shells", "local-l2...", "pds..."; see Database::DistanceMatrix), as a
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

    def export_heatmap(self, id, path, scale=1.0):  # noqa: A002
        """Writes a binary PLY of a stored mesh with per-vertex colours of its distinction at
        scale (one of the database's scales): red distinctive, blue not. NotFoundError until
        a build has computed distinction."""
        self._h.export_heatmap(_check_id(id), os.fspath(path), float(scale))

    # ---- maintenance ---------------------------------------------------------

    def check(self, deep=False):
        """Verifies every record and cross-reference of the store.

        Args:
            deep: also recompute distinction from scratch and compare it with the stored
                one (slow).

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
    V, F, _ = _shapedb.read_mesh(os.fspath(path), 4 << 30, 1 << 28, "")
    return V, F


for _f in (Database.query, Database.classify):
    _f.__doc__ = _f.__doc__.format(mesh=_MESH_ARG, query=_QUERY_ARGS)
del _f
