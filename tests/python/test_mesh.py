"""Module-level functions: mesh files, conversions, the generator, describe, errors."""

import os
import pathlib

import numpy as np
import pytest

import shapedb
from conftest import cube


class FakeTrimesh:
    """What trimesh.Trimesh offers the bindings: .vertices and .faces (int64)."""

    def __init__(self, V, F):
        self.vertices = np.asarray(V, dtype=np.float64)
        self.faces = np.asarray(F, dtype=np.int64)


class FakeOpen3d:
    """What open3d.geometry.TriangleMesh offers: .vertices and .triangles, array-likes that
    numpy.asarray converts (Vector3dVector, Vector3iVector)."""

    class _Vec:
        def __init__(self, a):
            self._a = a

        def __array__(self, dtype=None):
            return self._a if dtype is None else self._a.astype(dtype)

    def __init__(self, V, F):
        self.vertices = self._Vec(np.asarray(V, dtype=np.float64))
        self.triangles = self._Vec(np.asarray(F, dtype=np.int32))


def test_version():
    assert isinstance(shapedb.__version__, str)
    assert shapedb.__version__.count(".") == 2
    assert shapedb.__version__ == shapedb._shapedb.__version__


def test_write_and_read_back_every_format(tmp_path):
    V, F = cube()
    for ext, fmt in [(".off", "off"), (".obj", "obj"), (".ply", "ply-binary"), (".stl", "stl-binary")]:
        path = tmp_path / ("cube" + ext)
        shapedb.write_mesh(path, V, F)
        V2, F2, info = shapedb.read_mesh(path, with_info=True)
        assert info.format == fmt
        assert V2.dtype == np.float64 and F2.dtype == np.int32
        assert F2.shape == (12, 3)
        assert info.triangles == 12
        if ext != ".stl":  # STL has no shared vertices
            np.testing.assert_array_equal(V2, V)
            np.testing.assert_array_equal(F2, F)
    # An explicit format, a PathLike, and a mesh object in one argument.
    shapedb.write_mesh(str(tmp_path / "ascii.ply"), FakeTrimesh(V, F), format="ply-ascii")
    assert shapedb.read_mesh(pathlib.Path(tmp_path / "ascii.ply"), with_info=True)[2].format == "ply-ascii"


def test_array_likes_are_converted():
    V, F = cube()
    for mesh in [
        (V.tolist(), F.tolist()),
        (V.astype(np.float32), F.astype(np.int64)),
        (np.asfortranarray(V), np.asfortranarray(F.astype(np.uint16))),
        (V, F.astype(np.float64)),  # integral floats are indices too
        FakeTrimesh(V, F),
        FakeOpen3d(V, F),
    ]:
        V2, F2 = shapedb.as_arrays(mesh)
        assert V2.dtype == np.float64 and V2.flags.c_contiguous and V2.shape == (8, 3)
        assert F2.dtype == np.int32 and F2.flags.c_contiguous and F2.shape == (12, 3)
        np.testing.assert_array_equal(F2, F)
    V2, F2, dropped = shapedb.validate_mesh(FakeOpen3d(V, F))
    assert dropped == 0 and F2.shape == (12, 3)


def test_bad_arrays_raise_clear_errors():
    V, F = cube()
    with pytest.raises(shapedb.InvalidArgumentError, match="#V by 3") as e:
        shapedb.as_arrays((V[:, :2], F))
    assert e.value.code == "InvalidArgument"
    assert isinstance(e.value, ValueError)
    with pytest.raises(shapedb.InvalidArgumentError, match="#F by 3"):
        shapedb.as_arrays((V, F.ravel()))
    with pytest.raises(TypeError, match="numbers"):
        shapedb.as_arrays((np.full((8, 3), "x"), F))
    with pytest.raises(TypeError, match="integer"):
        shapedb.as_arrays((V, F + 0.5))
    with pytest.raises(shapedb.InvalidArgumentError, match="out of range"):
        shapedb.as_arrays((V, F - 1))
    with pytest.raises(TypeError, match="mesh"):
        shapedb.as_arrays(42)
    # Indices beyond the vertices: the C++ validation's own message.
    with pytest.raises(shapedb.InvalidArgumentError) as e:
        shapedb.validate_mesh(V, F + 8)
    assert e.value.code == "InvalidArgument" and e.value.message


def test_read_errors(tmp_path):
    with pytest.raises(shapedb.Error) as e:
        shapedb.read_mesh(tmp_path / "missing.off")
    assert e.value.code in ("NotFound", "IOError")
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n")
    with pytest.raises(shapedb.InvalidArgumentError) as e:
        shapedb.read_mesh(bad)
    assert e.value.code == "InvalidArgument"
    assert "bad.off" in e.value.message and "bad.off" in str(e.value)


def test_generator(tmp_path):
    classes = shapedb.procedural_classes()
    assert len(classes) == 8 and "chair" in classes
    assert shapedb.procedural_classes.total >= 8
    V, F = shapedb.generate_shape("chair", seed=3)
    assert V.dtype == np.float64 and V.shape[1] == 3 and F.dtype == np.int32 and F.shape[1] == 3
    V2, _ = shapedb.generate_shape("chair", seed=3)
    np.testing.assert_array_equal(V, V2)
    with pytest.raises(shapedb.NotFoundError):
        shapedb.generate_shape("no-such-class")
    s = shapedb.generate_procedural_set(tmp_path / "set", models_per_class=2, seed=1, classes=3)
    assert os.path.isfile(s.cla) and s.model_count == 6
    assert sum(len(c.models) for c in s.classification) == 6
    first = [c for c in s.classification if c.models][0]
    m = first.models[0]
    assert os.path.isfile(os.path.join(s.folder, "db", str(int(m) // 100), "m" + m, "m%s.off" % m))


def test_describe_shapes_and_dtypes():
    V, F = shapedb.generate_shape("mug", seed=1)
    d = shapedb.describe(V, F, points=16, scales=[0.5, 1.0], types=("sd", "hsd"))
    assert isinstance(d, shapedb.ShapeDescription)
    assert d.positions.shape == (16, 3) and d.positions.dtype == np.float64
    assert d.normals.shape == (16, 3)
    np.testing.assert_allclose(np.linalg.norm(d.normals, axis=1), 1.0, rtol=1e-6)
    np.testing.assert_array_equal(d.scales, [0.5, 1.0])
    assert d.sd.shape == (2, 16, 32) and d.sd.dtype == np.float32
    assert d.hsd.shape == (2, 16, 512) and d.hsd.dtype == np.float32
    assert all(a.size == 0 for a in d.fsd)  # not computed: empty at every scale
    assert d.radius > 0 and d.mean_distance > 0 and d.timing.total >= 0
    with pytest.raises(shapedb.InvalidArgumentError):
        shapedb.describe(V, F, points=3)
    g = shapedb.describe_global((V, F), surface_samples=2048, d2_pairs=4096)
    assert g.ghsd.shape == (512,) and g.d2.shape == (64,) and g.shells.shape == (64,)
    np.testing.assert_allclose(np.linalg.norm(g.d2), 1.0, rtol=1e-4)


def test_exception_hierarchy():
    assert issubclass(shapedb.NotFoundError, KeyError)
    assert issubclass(shapedb.InvalidArgumentError, ValueError)
    assert issubclass(shapedb.IOError, OSError)
    for cls in (shapedb.NotFoundError, shapedb.CorruptionError, shapedb.InvalidArgumentError, shapedb.IOError,
                shapedb.AlreadyExistsError, shapedb.CancelledError, shapedb.FailedPreconditionError,
                shapedb.NotSupportedError, shapedb.InternalError):
        assert issubclass(cls, shapedb.Error)
        e = cls("the message")
        assert e.code == cls.status_code and e.message == "the message" and str(e) == "the message"
