"""shapedb: an embedded database for 3D shape retrieval by shape distinction.

Open a database, fill it with meshes, build its distinction, then query::

    import shapedb

    s = shapedb.generate_procedural_set("/tmp/set", models_per_class=3)
    with shapedb.Database.open("/tmp/shapes.db", points=32) as db:
        db.import_collection(s.cla, s.folder)
        db.build()
        result = db.query("/tmp/set/db/0/m1/m1.off", top=5)
        for m in result:
            print(m.rank, m.id, m.name, m.class_, m.score)

Meshes go in as (V, F) pairs of array-likes (V a #V by 3 array of vertex positions, F a
#F by 3 array of vertex indices), as trimesh or Open3D meshes, or as file paths (OFF, OBJ,
PLY, STL); geometry comes back as (V, F) with V float64 and F int32 numpy arrays.

Every failure of the C++ library raises a subclass of :class:`shapedb.Error` carrying the
Status ``code`` ("NotFound", ...) and ``message``.
"""

import os as _os
from dataclasses import dataclass as _dataclass
from typing import List as _List

from . import _shapedb
from ._client import Client
from ._database import Database
from ._errors import (
    AlreadyExistsError,
    CancelledError,
    CorruptionError,
    Error,
    FailedPreconditionError,
    InternalError,
    InvalidArgumentError,
    IOError,
    NotFoundError,
    NotSupportedError,
    UnauthenticatedError,
)
from ._errors import BY_CODE as _BY_CODE
from ._mesh import as_arrays
from ._records import *  # noqa: F401,F403 - the record classes
from ._records import RECORDS as _RECORDS
from ._records import ClassNode, GlobalDescriptors, ImportInfo, ShapeDescription

#: The old names of two records.
MeshRecord = _RECORDS["MeshInfo"]
Match = _RECORDS["QueryMatch"]

_shapedb._set_error_classes(_BY_CODE)

# Tracebacks and reprs name the public module, not the private one a class is defined in.
for _cls in (Error, *_BY_CODE.values(), Database, *_RECORDS.values()):
    _cls.__module__ = __name__
del _cls

#: The package's version, "major.minor.patch" (that of the C++ library it is built with).
__version__ = _shapedb.version()

# IOError is left out of __all__ so that `from shapedb import *` does not shadow the builtin.
__all__ = [
    "__version__",
    "Database",
    "Client",
    "read_mesh",
    "write_mesh",
    "validate_mesh",
    "as_arrays",
    "describe",
    "describe_global",
    "generate_procedural_set",
    "generate_shape",
    "procedural_classes",
    "distinction_metrics",
    "ProceduralSet",
    "Error",
    "NotFoundError",
    "CorruptionError",
    "InvalidArgumentError",
    "AlreadyExistsError",
    "CancelledError",
    "FailedPreconditionError",
    "NotSupportedError",
    "UnauthenticatedError",
    "InternalError",
    "MeshRecord",
    "Match",
    *sorted(n for n in _RECORDS if not n.endswith("Options")),
]

_FORMATS = ("off", "obj", "ply-ascii", "ply-binary", "stl-ascii", "stl-binary")


def read_mesh(path, *, with_info=False, **options):
    """Reads an OFF, OBJ, PLY or STL file into a triangle mesh.

    Polygons are fan-triangulated and degenerate triangles dropped; any defect raises
    InvalidArgumentError naming the file and line (IOError, NotFoundError for an unreadable or
    missing file).

    Args:
        path: the file (str or os.PathLike).
        with_info: also return an ImportInfo of what the reader did (format, polygons,
            triangles, dropped_degenerate).
        **options: the fields of the C++ ReadMeshOptions: max_file_bytes, max_elements (limits
            that refuse hostile files before reading them), format ("off", "obj", "ply-ascii",
            ...: read as that instead of picking it from the extension, then the content),
            read_sibling_files.

    Returns:
        (V, F): a #V by 3 float64 array of vertex positions and a #F by 3 int32 array of
        vertex indices; (V, F, info) with with_info.
    """
    V, F, info = _shapedb.read_mesh(_os.fspath(path), options)
    return (V, F, ImportInfo._from(info)) if with_info else (V, F)


def write_mesh(path, vertices, faces=None, *, format=None):
    """Writes a mesh file; the extension (.off .obj .ply .stl) picks the format, PLY and STL
    binary, unless format names one of "off", "obj", "ply-ascii", "ply-binary",
    "stl-ascii", "stl-binary".

    Args:
        path: the file to write.
        vertices: #V by 3 array of vertex positions; or, with faces omitted, a whole mesh
            (a (V, F) pair, a trimesh or Open3D mesh).
        faces: #F by 3 array of vertex indices.
    """
    V, F = as_arrays(vertices, faces)
    _shapedb.write_mesh(_os.fspath(path), V, F, format or "")


def validate_mesh(vertices, faces=None):
    """Checks a mesh as an insert does (finite coordinates, indices in range, positive area).

    Returns:
        (V, F, dropped): the mesh without its degenerate triangles and how many were dropped.
        InvalidArgumentError if it is unusable.
    """
    V, F = as_arrays(vertices, faces)
    return _shapedb.validate_mesh(V, F)


def describe(vertices, faces=None, *, types=("sd", "hsd", "fsd"), **options):
    """Samples a mesh and computes its local descriptors at every scale (nothing is stored).

    Args:
        vertices: #V by 3 array of vertex positions; or, with faces omitted, a whole mesh
            (a (V, F) pair, a trimesh or Open3D mesh).
        faces: #F by 3 array of vertex indices.
        types: which of "sd", "hsd", "fsd" to compute.
        **options: the other fields of the C++ DescriptorOptions: points, scales, seed,
            sigma_voxels, frame.

    Returns:
        a ShapeDescription: positions (#P by 3 float64 sample points), normals (#P by 3
        float64 unit normals), radius (R), mean_distance (RAVG), center (3 float64), scales
        (#S float64), per type computed sd (#S by #P by 32 float32), hsd (#S by #P by 512),
        fsd (#S by #P by 4352), descriptor [k] being scale scales[k], and timing.
    """
    types = set(types)
    unknown = types - {"sd", "hsd", "fsd"}
    if unknown:
        raise InvalidArgumentError("unknown descriptor types %s" % sorted(unknown), code="InvalidArgument")
    V, F = as_arrays(vertices, faces)
    options = dict(options, sd="sd" in types, hsd="hsd" in types, fsd="fsd" in types)
    return ShapeDescription._from(_shapedb.describe(V, F, options))


def describe_global(vertices, faces=None, **options):
    """Global descriptors of a mesh, each of unit L2 norm (baselines of the dissertation).

    Args:
        **options: the fields of the C++ GlobalDescriptorOptions: seed, surface_samples,
            d2_pairs, sigma_voxels.

    Returns:
        a GlobalDescriptors: ghsd (512 float32), d2 (64 float32), shells (64 float32), seconds.
    """
    V, F = as_arrays(vertices, faces)
    return GlobalDescriptors._from(_shapedb.describe_global(V, F, options))


@_dataclass(frozen=True)
class ProceduralSet:
    """A procedural collection written by generate_procedural_set.

    Attributes:
        folder: the model folder (folder/db/<id/100>/m<id>/m<id>.off).
        cla: the classification file, folder/procedural.cla.
        classification: its classes (ClassNode: name, parent, model ids).
    """

    folder: str
    cla: str
    classification: _List[ClassNode]

    @property
    def model_count(self):
        """How many models the set has."""
        return sum(len(c.models) for c in self.classification)


def generate_procedural_set(dir, models_per_class=8, seed=42, classes=8, *, random_pose=True, first_id=1):
    """Writes a classified procedural collection in the benchmark's layout:
    dir/db/<id/100>/m<id>/m<id>.off and dir/procedural.cla (import it with
    Database.import_collection(s.cla, s.folder)).

    Args:
        dir: the folder to write (created if missing).
        models_per_class: models of every leaf class.
        seed: the same seed gives identical shapes on every platform.
        classes: leaf classes, 1 to 42 (the default 8: chair, airplane, ...).
        random_pose: apply a random rotation, scale and translation per model.
        first_id: the first model id.

    Returns:
        a ProceduralSet (folder, cla, classification).
    """
    folder = _os.fspath(dir)
    cla = _shapedb.generate_procedural_set(
        folder, int(models_per_class), int(seed), int(classes), bool(random_pose), int(first_id)
    )
    return ProceduralSet(folder, _os.path.join(folder, "procedural.cla"), [ClassNode._from(c) for c in cla["classes"]])


def generate_shape(cls, seed=0, random_pose=True):
    """One random procedural shape of a leaf class (see procedural_classes) as (V, F);
    NotFoundError for an unknown class."""
    return _shapedb.generate_shape(cls, int(seed), bool(random_pose))


def procedural_classes(count=8):
    """The first count procedural leaf classes in generation order (the base eight by
    default, e.g. "chair", "airplane"), up to procedural_classes.total."""
    return _shapedb.procedural_classes(int(count))


procedural_classes.total = _shapedb.procedural_class_count()


def distinction_metrics():
    """The metrics Database.build(metric=...) accepts: "dcg", "nn", "nn3", ..."""
    return _shapedb.distinction_metrics()
