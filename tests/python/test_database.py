"""Database writes and reads, opening modes, closing and the errors of each."""

import numpy as np
import pytest

import shapedb
from conftest import FAST, cube, model_file
from test_mesh import FakeOpen3d, FakeTrimesh


def test_insert_get_list_remove_set_class(empty_db):
    db = empty_db
    V, F = shapedb.generate_shape("chair", seed=1)
    a = db.insert(V, F, name="chair1", class_="chair", create_class=True)
    b = db.insert(FakeTrimesh(*shapedb.generate_shape("airplane", seed=2)), name="plane1", class_="airplane", create_class=True)
    c = db.insert(FakeOpen3d(*cube()))  # unnamed, unclassified
    assert isinstance(a, int) and a < b < c

    r = db.get(a)
    assert isinstance(r, shapedb.MeshInfo) and shapedb.MeshRecord is shapedb.MeshInfo
    assert (r.id, r.name, r.class_) == (a, "chair1", "chair")
    assert r.to_dict()["class"] == "chair"  # the field's own name, as the JSON has it
    assert r.vertex_count == len(V) and r.source_format == "memory"
    assert r.stats.center.shape == (3,) and r.stats.axes.shape == (3, 3) and r.stats.radius > 0 and r.stats.area > 0
    assert np.all(r.stats.bbox_min <= r.stats.bbox_max)
    rc = db.get(c)
    assert rc.class_ is None and rc.name == "mesh%d" % c and rc.triangle_count == 12
    assert "chair1" in repr(r) and r.to_dict()["name"] == "chair1"

    V2, F2 = db.get_geometry(a)
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)
    assert db.find("plane1") == b
    assert [m.id for m in db.list()] == [a, b, c]
    names = {x.name: x for x in db.classes()}
    assert names["chair"].member_count == 1 and names["airplane"].member_count == 1

    with pytest.raises(shapedb.NotFoundError, match="create_class"):
        db.set_class(c, "box")  # an unknown class is created only explicitly
    db.set_class(c, "box", create_class=True)
    assert db.get(c).class_ == "box"
    db.set_class(c, None)
    assert db.get(c).class_ is None

    db.remove(b)
    assert [m.id for m in db.list()] == [a, c]
    with pytest.raises(shapedb.NotFoundError) as e:
        db.get(b)
    assert e.value.code == "NotFound" and str(b) in e.value.message
    with pytest.raises(KeyError):  # NotFoundError is a KeyError too
        db.remove(b)
    with pytest.raises(shapedb.NotFoundError):
        db.find("plane1")
    with pytest.raises(shapedb.AlreadyExistsError) as e:
        db.insert(V, F, name="chair1")
    assert e.value.code == "AlreadyExists"
    with pytest.raises(TypeError, match="find"):
        db.get("chair1")
    assert db.check().meshes == 2


def test_insert_file_and_errors(empty_db, proc_set, tmp_path):
    db = empty_db
    path = model_file(proc_set, proc_set.classification[-1].models[0])
    i = db.insert_file(path, class_="thing", create_class=True)
    r = db.get(i)
    assert r.source_path == path and r.source_format == "off" and r.class_ == "thing"
    assert r.name == "m" + proc_set.classification[-1].models[0]

    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n")
    with pytest.raises(shapedb.InvalidArgumentError) as e:
        db.insert_file(bad)
    assert e.value.code == "InvalidArgument" and "bad.off" in e.value.message
    with pytest.raises(shapedb.Error) as e:
        db.insert_file(tmp_path / "missing.off")
    assert e.value.code in ("NotFound", "IOError")

    V, F = cube()
    with pytest.raises(shapedb.InvalidArgumentError, match="#V by 3"):
        db.insert(V[:, :2], F)
    with pytest.raises(shapedb.InvalidArgumentError):
        db.insert(V, F + 100)  # indices beyond the vertices: refused by the C++ validation
    with pytest.raises(shapedb.InvalidArgumentError):
        db.insert(V, F, name="has space")
    assert len(db.list()) == 1  # nothing of the failed inserts was stored


def test_import_collection_with_progress_and_cancel(tmp_path, proc_set, template, imported):
    rep = template.report  # the session's import, with threads=2 and a progress callback
    assert isinstance(rep, shapedb.ImportReport)
    assert rep.inserted == proc_set.model_count and rep.skipped_existing == 0 and rep.failures == []
    assert template.calls[0] == (0, proc_set.model_count) and template.calls[-1][0] == proc_set.model_count
    db = imported
    assert len(db.list()) == proc_set.model_count
    assert [c.name for c in db.classification()] == [c.name for c in proc_set.classification]
    again = db.import_collection(proc_set.cla, proc_set.folder)
    assert again.inserted == 0 and again.skipped_existing == proc_set.model_count

    with shapedb.Database.open(tmp_path / "b", **FAST) as db:
        # False cancels; so does any falsy value but None.
        for stop in (False, 0):
            with pytest.raises(shapedb.CancelledError) as e:
                db.import_collection(proc_set.cla, proc_set.folder, progress=lambda done, total: stop)
            assert e.value.code == "Cancelled" and "cancel" in e.value.message
        assert db.list() == []

        # An exception raised by the callback cancels too, and is what the call raises.
        class Stop(Exception):
            pass

        def boom(done, total):
            raise Stop("from the callback")

        with pytest.raises(Stop, match="from the callback"):
            db.import_collection(proc_set.cla, proc_set.folder, progress=boom)
        with pytest.raises(TypeError, match="callable"):
            db.import_collection(proc_set.cla, proc_set.folder, progress=3)
        assert db.list() == []
        db.check()

    # A missing model is a failure of the report, not an exception.
    missing = tmp_path / "missing.cla"
    missing.write_text("PSB 1\n1 1\n\nghosts 0 1\n999\n")
    with shapedb.Database.open(tmp_path / "c", **FAST) as db:
        r = db.import_collection(missing, proc_set.folder)
        assert r.inserted == 0 and r.failures and r.failures[0].source == "999"


def test_context_manager_and_closed_database(tmp_path):
    path = tmp_path / "db"
    with shapedb.Database.open(path, **FAST) as db:
        db.insert(*cube(), name="cube")
        assert not db.closed
    assert db.closed and "closed" in repr(db)
    with pytest.raises(shapedb.FailedPreconditionError, match="closed") as e:
        db.list()
    assert e.value.code == "FailedPrecondition"
    with pytest.raises(shapedb.FailedPreconditionError):
        db.insert(*cube())
    db.close()  # twice is fine
    # Closed means the lock is released: the directory opens again, with what was written.
    with shapedb.Database.open(path) as db2:
        assert [m.name for m in db2.list()] == ["cube"]
    # The writer's lock: a second writer fails at once.
    with shapedb.Database.open(path) as db3:
        with pytest.raises(shapedb.FailedPreconditionError):
            shapedb.Database.open(path)
        db3.insert(*shapedb.generate_shape("mug", seed=1), name="mug")


def test_open_modes(tmp_path):
    path = tmp_path / "db"
    with pytest.raises(shapedb.NotFoundError):
        shapedb.Database.open(path, create_if_missing=False)
    with pytest.raises(shapedb.NotFoundError):
        shapedb.Database.open(path, read_only=True)
    with shapedb.Database.open(path, points=24, scales=[1.0], seed=5, frame="grid") as db:
        cfg = db.info()["descriptors"]
        assert (cfg["points"], cfg["scales"], cfg["seed"], cfg["frame"]) == (24, [1.0], 5, "grid")
        db.insert(*cube(), name="cube")
    with pytest.raises(shapedb.AlreadyExistsError):
        shapedb.Database.open(path, error_if_exists=True)
    with pytest.raises(shapedb.InvalidArgumentError):
        shapedb.Database.open(tmp_path / "other", points=2)
    with pytest.raises(shapedb.InvalidArgumentError):
        shapedb.Database.open(tmp_path / "other2", frame="sideways")

    # read_only: reads work beside the writer, writes raise NotSupportedError.
    writer = shapedb.Database.open(path)
    try:
        with shapedb.Database.open(path, read_only=True) as ro:
            assert ro.read_only and [m.name for m in ro.list()] == ["cube"]
            with pytest.raises(shapedb.NotSupportedError) as e:
                ro.insert(*cube(), name="cube2")
            assert e.value.code == "NotSupported"
            with pytest.raises(shapedb.NotSupportedError):
                ro.remove(ro.find("cube"))
            with pytest.raises(shapedb.NotSupportedError):
                ro.set_class(ro.find("cube"), "box")
            writer.insert(*shapedb.generate_shape("mug", seed=2), name="mug")
            assert len(ro.list()) == 1
            ro.refresh()
            assert len(ro.list()) == 2
    finally:
        writer.close()


def test_check_and_info(empty_db):
    empty_db.insert(*cube(), name="cube")
    rep = empty_db.check()
    assert isinstance(rep, shapedb.CheckReport) and rep.meshes == 1 and rep.problems == []
    info = empty_db.info()
    assert info["pca"]["generation"] == 0 and info["distinction"]["generation"] == 0
    assert info["read_only"] is False
    assert sum(empty_db.storage(empty_db.find("cube")).values()) > 0


def test_import_folder(empty_db, tmp_path):
    folder = tmp_path / "plain"
    (folder / "sub").mkdir(parents=True)
    shapedb.write_mesh(folder / "chair.ply", *shapedb.generate_shape("chair", seed=1))
    shapedb.write_mesh(folder / "mug.obj", *shapedb.generate_shape("mug", seed=2))
    shapedb.write_mesh(folder / "sub" / "mug.off", *shapedb.generate_shape("mug", seed=3))
    (folder / "notes.txt").write_text("not a mesh")
    (folder / "sub" / "broken.off").write_text("OFF\n3 1 0\n0 0 0\n")
    calls = []
    db = empty_db
    rep = db.import_folder(folder, threads=1, progress=lambda done, total: calls.append((done, total)))
    assert isinstance(rep, shapedb.ImportReport)
    assert rep.inserted == 3 and len(rep.failures) == 1 and "broken" in rep.failures[0].source
    assert calls and calls[-1][0] == calls[-1][1]
    records = db.list()
    # Two files share the stem "mug": both are named by their relative paths.
    assert sorted(m.name for m in records) == ["chair", "mug", "sub/mug"]
    assert all(m.class_ is None for m in records)
    again = db.import_folder(folder)
    assert again.inserted == 0 and again.skipped_existing == 3
    with pytest.raises(shapedb.CancelledError):
        db.import_folder(folder, skip_existing=False, progress=lambda done, total: False)
    assert len(db.list()) == 3
    with pytest.raises(shapedb.Error):
        db.import_folder(tmp_path / "no-such-folder")


def test_classes_from_folders_and_import_classification(empty_db, tmp_path):
    db = empty_db
    folder = tmp_path / "real"
    (folder / "Bicycle").mkdir(parents=True)
    (folder / "Chess").mkdir()
    shapedb.write_mesh(folder / "Bicycle" / "b1.obj", *shapedb.generate_shape("car", seed=1))
    shapedb.write_mesh(folder / "Chess" / "c1.obj", *shapedb.generate_shape("mug", seed=2))
    rep = db.import_folder(folder, classes_from_folders=True)
    assert rep.inserted == 2
    assert {m.name: m.class_ for m in db.list()} == {"b1": "Bicycle", "c1": "Chess"}
    # A part of the labels merges; a model naming no mesh changes nothing.
    part = tmp_path / "part.cla"
    part.write_text("PSB 1\n2 1\nChess 0 0\nknight Chess 1\nc1\n")
    report = db.import_classification(part)
    assert isinstance(report, shapedb.ClassificationReport)
    assert report.reclassified == 1 and report.created_classes == ["knight"]
    assert db.get(db.find("b1")).class_ == "Bicycle" and db.get(db.find("c1")).class_ == "knight"
    bad = tmp_path / "bad.cla"
    bad.write_text("PSB 1\n1 2\nChess 0 2\nb1\nnosuch\n")
    with pytest.raises(shapedb.NotFoundError):
        db.import_classification(bad)
    assert db.get(db.find("b1")).class_ == "Bicycle"
    # Replacing: the meshes the file does not name become unclassified.
    report = db.import_classification(part, replace=True)
    assert report.classified == 1 and report.unclassified == 1
    assert db.get(db.find("b1")).class_ is None
    with pytest.raises(TypeError):
        db.import_classification(part, bogus=True)


def test_backup_and_compact(imported, tmp_path, proc_set):
    db = imported
    db.remove(db.list()[0].id)
    db.compact()
    target = tmp_path / "backup"
    db.backup(target)
    with pytest.raises(shapedb.AlreadyExistsError) as e:
        db.backup(target)
    assert e.value.code == "AlreadyExists"
    db.insert(*cube(), name="after-backup")
    with shapedb.Database.open(target, create_if_missing=False) as copy:
        assert len(copy.list()) == proc_set.model_count - 1  # as of the backup
        assert copy.check().meshes == proc_set.model_count - 1
    with shapedb.Database.open(db.path, read_only=True) as ro:
        with pytest.raises(shapedb.NotSupportedError):
            ro.backup(tmp_path / "backup2")
        with pytest.raises(shapedb.NotSupportedError):
            ro.compact()
