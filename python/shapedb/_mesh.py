"""Turning what callers pass as a mesh into the arrays the compiled module takes."""

import os

import numpy as np

from ._errors import InvalidArgumentError

_INT32_MAX = np.iinfo(np.int32).max


def _vertices(v, what="vertices"):
    try:
        a = np.asarray(v)
    except Exception as e:  # e.g. ragged nested lists
        raise TypeError("%s: cannot be read as an array (%s)" % (what, e)) from None
    if a.dtype == object or not np.issubdtype(a.dtype, np.number):
        raise TypeError("%s must be a #V by 3 array of numbers, not an array of %s" % (what, a.dtype))
    if np.issubdtype(a.dtype, np.complexfloating):
        raise TypeError("%s must be real numbers, not %s" % (what, a.dtype))
    if a.ndim != 2 or a.shape[1] != 3:
        raise InvalidArgumentError(
            "%s must be a #V by 3 array of vertex positions, not of shape %s" % (what, a.shape),
            code="InvalidArgument",
        )
    return np.ascontiguousarray(a, dtype=np.float64)


def _faces(f, what="faces"):
    try:
        a = np.asarray(f)
    except Exception as e:
        raise TypeError("%s: cannot be read as an array (%s)" % (what, e)) from None
    if a.size == 0 and a.dtype == np.float64:
        a = a.astype(np.int32)  # an empty list reads as float64
    if a.dtype == object or not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating):
        raise TypeError("%s must be a #F by 3 array of integer vertex indices, not an array of %s" % (what, a.dtype))
    if a.ndim != 2 or a.shape[1] != 3:
        raise InvalidArgumentError(
            "%s must be a #F by 3 array of vertex indices, not of shape %s" % (what, a.shape),
            code="InvalidArgument",
        )
    if np.issubdtype(a.dtype, np.floating):
        if a.size and not np.all(np.isfinite(a) & (a == np.round(a))):
            raise TypeError("%s must be integer vertex indices; the %s array holds non-integers" % (what, a.dtype))
    if a.size:
        lo, hi = a.min(), a.max()
        if lo < 0 or hi > _INT32_MAX:
            raise InvalidArgumentError(
                "%s: vertex index %d is out of range" % (what, lo if lo < 0 else hi), code="InvalidArgument"
            )
    return np.ascontiguousarray(a, dtype=np.int32)


def as_arrays(mesh, faces=None):
    """(V, F): a #V by 3 float64 and a #F by 3 int32 C-contiguous array of a mesh.

    mesh is a (V, F) pair of array-likes; an object with ``.vertices`` and ``.faces``
    (trimesh.Trimesh) or ``.vertices`` and ``.triangles`` (open3d.geometry.TriangleMesh);
    or, when faces is given, the vertex array itself.
    """
    if faces is not None:
        return _vertices(mesh), _faces(faces)
    if hasattr(mesh, "vertices"):
        if hasattr(mesh, "faces"):
            return _vertices(mesh.vertices, "mesh.vertices"), _faces(mesh.faces, "mesh.faces")
        if hasattr(mesh, "triangles"):
            return _vertices(mesh.vertices, "mesh.vertices"), _faces(mesh.triangles, "mesh.triangles")
        raise TypeError("a mesh object needs .faces (trimesh) or .triangles (Open3D) beside .vertices")
    if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        return _vertices(mesh[0]), _faces(mesh[1])
    raise TypeError(
        "a mesh is a (vertices, faces) pair, or an object with .vertices and .faces (trimesh) or "
        ".triangles (Open3D); got %s" % type(mesh).__name__
    )


def is_path(x):
    """Whether x names a file (str or os.PathLike, not bytes)."""
    return isinstance(x, (str, os.PathLike))


def is_id(x):
    """Whether x is a stored mesh's id: an int (numpy integers too), not a bool."""
    if isinstance(x, (bool, np.bool_)):
        return False
    return isinstance(x, (int, np.integer))
