"""Build, query, classify, describe and export on the session's built database."""

import os

import numpy as np
import pytest

import shapedb
from conftest import BUILD_FAST, CLASSES, FAST, MODELS_PER_CLASS, cube, model_file
from test_mesh import FakeTrimesh


def leaf_of(proc_set, model):
    return next(c.name for c in proc_set.classification if model in c.models)


def test_build_report(built, proc_set):
    _, report = built
    assert isinstance(report, shapedb.BuildReport)
    assert report.pca_generation >= 1 and report.distinction_generation >= 1
    assert report.classified_meshes == proc_set.model_count and report.maintained


def test_query_by_mesh_path_and_id(reader, proc_set):
    model = proc_set.classification[-1].models[0]
    path = model_file(proc_set, model)
    stored = reader.find("m" + model)
    cls = leaf_of(proc_set, model)

    by_path = reader.query(path, top=5)
    assert isinstance(by_path, shapedb.QueryResult)
    assert 1 <= len(by_path) <= 5
    m = by_path[0]
    assert isinstance(m, shapedb.QueryMatch) and shapedb.Match is shapedb.QueryMatch
    assert (m.id, m.name, m.class_) == (stored, "m" + model, cls)  # the file is the stored mesh
    assert m.matched > 0 and m.pairs == []  # pairs only when asked for
    # Ranked by score (the cost plus the price of what is missing), with the rank given.
    assert [x.rank for x in by_path] == list(range(1, len(by_path) + 1))
    assert [x.score for x in by_path] == sorted(x.score for x in by_path)
    assert by_path.targets == proc_set.model_count and not by_path.stale
    assert by_path.searched <= by_path.candidates <= by_path.targets
    assert by_path.seconds >= 0 and by_path.describe_seconds > 0
    costs = [x.cost for x in by_path]
    assert by_path.matches == list(by_path) and by_path.to_dict()["matches"][0]["id"] == stored
    assert by_path.to_dict()["matches"][0]["class"] == cls

    V, F = shapedb.read_mesh(path)
    by_mesh = reader.query((V, F), top=5)
    assert [x.id for x in by_mesh] == [x.id for x in by_path]
    assert [x.cost for x in by_mesh] == pytest.approx(costs)
    by_object = reader.query(FakeTrimesh(V, F), top=5)
    assert [x.id for x in by_object] == [x.id for x in by_path]

    by_id = reader.query(stored, top=5, pairs=True, exhaustive=True)
    assert stored not in [x.id for x in by_id]  # a stored mesh is left out of its results
    assert by_id.describe_seconds == 0
    assert by_id[0].pairs and isinstance(by_id[0].pairs[0], shapedb.MatchedPair)
    assert by_id[0].pairs[0].query_position.shape == (3,)
    assert by_id[0].class_ == cls
    assert reader.query(np.int64(stored), top=2)[0].id == by_id[0].id

    fast = reader.query(path, top=3, fast=True, fast_features=4, scales=[1.0])
    assert 1 <= len(fast) <= 3
    # scale_weights: one per scale of the database; weights of 1 are none, 0 leaves a scale out.
    ones = reader.query(stored, top=5, scale_weights=[1.0] * len(FAST["scales"]))
    assert [(x.id, x.cost) for x in ones] == [(x.id, x.cost) for x in reader.query(stored, top=5)]
    only = [1.0 if s == 1.0 else 0.0 for s in FAST["scales"]]
    assert [x.id for x in reader.query(stored, top=5, scale_weights=only)] == [
        x.id for x in reader.query(stored, top=5, scales=[1.0])]
    with pytest.raises(shapedb.InvalidArgumentError, match="scale_weights"):
        reader.query(stored, scale_weights=[1.0])
    with pytest.raises(TypeError, match="no_such_option"):
        reader.query(path, no_such_option=1)
    with pytest.raises(shapedb.InvalidArgumentError):
        reader.query(path, top=0)


def test_query_errors(reader, tmp_path):
    with pytest.raises(shapedb.NotFoundError) as e:
        reader.query(10 ** 9)
    assert e.value.code == "NotFound"
    bad = tmp_path / "bad.off"
    bad.write_text("not a mesh")
    with pytest.raises(shapedb.InvalidArgumentError):
        reader.query(bad)
    with pytest.raises(shapedb.InvalidArgumentError, match="#F by 3"):
        reader.query((cube()[0], [0, 1, 2]))
    with pytest.raises(TypeError):
        reader.query(1.5)
    with pytest.raises(TypeError):
        reader.query(True)
    with pytest.raises(shapedb.NotFoundError):
        reader.get(2 ** 70)  # beyond any id
    with pytest.raises(shapedb.InvalidArgumentError):
        reader.query(cube(), within_ids=[-1])


def test_query_before_build_fails(empty_db):
    empty_db.insert(*cube(), name="cube", class_="box", create_class=True)
    with pytest.raises(shapedb.FailedPreconditionError) as e:
        empty_db.query(cube())
    assert e.value.code == "FailedPrecondition"


def test_classify(reader, proc_set):
    model = proc_set.classification[-1].models[1]
    path = model_file(proc_set, model)
    cls = leaf_of(proc_set, model)
    by_path = reader.classify(path, top=MODELS_PER_CLASS)
    assert isinstance(by_path, shapedb.ClassifyResult)
    assert by_path.class_ == cls and 0 < by_path.score <= 1
    assert by_path.classes[0].to_dict() == {"class": by_path.class_, "score": by_path.score}
    assert sum(v.score for v in by_path.classes) == pytest.approx(1.0)
    assert len(by_path.query.matches) >= 1
    by_mesh = reader.classify(shapedb.read_mesh(path), top=MODELS_PER_CLASS)
    assert by_mesh.class_ == by_path.class_
    by_id = reader.classify(reader.find("m" + model), top=MODELS_PER_CLASS)
    assert reader.find("m" + model) not in [m.id for m in by_id.query.matches]
    assert by_id.class_ in {c.name for c in proc_set.classification}


def test_describe_with_the_database_configuration(reader):
    V, F = shapedb.generate_shape("chair", seed=11)
    d = reader.describe(V, F)
    assert d.positions.shape == (FAST["points"], 3) and d.positions.dtype == np.float64
    np.testing.assert_array_equal(d.scales, FAST["scales"])
    n = len(FAST["scales"])
    assert d.hsd.shape == (n, FAST["points"], 512) and d.hsd.dtype == np.float32
    assert d.sd.shape == (n, FAST["points"], 32)
    assert d.fsd.shape == (n, FAST["points"], 4352)
    # The same configuration gives the same descriptors as the module-level function.
    d2 = shapedb.describe((V, F), points=FAST["points"], scales=FAST["scales"], types=["hsd"])
    np.testing.assert_array_equal(d.hsd, d2.hsd)
    stored = reader.descriptors(reader.list()[0].id)
    assert isinstance(stored, shapedb.StoredDescriptors)
    assert stored.positions.shape == (FAST["points"], 3) and stored.hsd.shape == (n, FAST["points"], 512)
    hsd = 1  # compressed is per type: sd, hsd, fsd
    assert stored.compressed[hsd][0].shape[0] == FAST["points"]


def test_export_and_heatmap(reader, tmp_path):
    first = reader.list()[0]
    out = tmp_path / "mesh.ply"
    reader.export(first.id, out)
    V, F = shapedb.read_mesh(out)
    V0, F0 = reader.get_geometry(first.id)
    np.testing.assert_array_equal(V, V0)
    np.testing.assert_array_equal(F, F0)
    reader.export(first.id, tmp_path / "mesh.txt", format="obj")
    assert shapedb.read_mesh(tmp_path / "mesh.txt", format="obj")[1].shape == F0.shape

    heat = tmp_path / "heat.ply"
    reader.export_heatmap(first.id, heat, scale=1.0)
    assert os.path.getsize(heat) > 100
    assert shapedb.read_mesh(heat)[0].shape == V0.shape
    with pytest.raises(shapedb.InvalidArgumentError, match="scales are 1, 2"):
        reader.export_heatmap(first.id, tmp_path / "h2.ply", scale=0.25)  # not a scale of the database
    with pytest.raises(shapedb.NotFoundError):
        reader.export(10 ** 9, tmp_path / "none.off")

    sd = reader.surface_distinction(first.id, scale=1.0)
    assert sd.vertex_scores.shape == (len(V0),) and sd.points.shape == (FAST["points"], 3)
    predicted = reader.surface_distinction((V0, F0), scale=1.0)
    assert predicted.predicted and predicted.vertex_scores.shape == (len(V0),)
    # Without a scale: the front ends' one default, 0.25 or the database's scale nearest it
    # (1 here), as the CLI's export --heatmap, icon and simplify and the server's routes use.
    assert reader.surface_distinction(first.id).scale == 1.0
    reader.export_heatmap(first.id, tmp_path / "h3.ply")
    assert shapedb.read_mesh(tmp_path / "h3.ply")[0].shape == V0.shape
    dist = reader.distinction(first.id)
    assert len(dist.scales) == len(FAST["scales"]) and isinstance(dist.scales[0], shapedb.ScaleDistinction)


def test_info_check_and_distance_matrix(reader, proc_set):
    info = reader.info()
    assert info["pca"]["complete"] and info["distinction"]["generation"] >= 1
    assert info["distinction"]["maintained"] and info["read_only"]
    rep = reader.check()
    assert rep.meshes == proc_set.model_count and rep.problems == []
    ids = [m.id for m in reader.list()[:4]]
    d = reader.distance_matrix(ids, "d2")
    assert d.shape == (4, 4) and d.dtype == np.float32
    assert np.allclose(np.diag(d), 0)


def test_build_modes_and_progress_cancel(imported):
    db = imported
    with pytest.raises(shapedb.CancelledError):
        db.build(mode="exact", progress=lambda done, total: False, **BUILD_FAST)
    with pytest.raises(shapedb.InvalidArgumentError):
        db.build(mode="sometimes")
    with pytest.raises(shapedb.InvalidArgumentError):
        db.build(descriptor="sd")
    with pytest.raises(TypeError):
        db.build(no_such_option=1)
    seen = []
    rep = db.build(mode="exact", progress=lambda done, total: seen.append(total), **BUILD_FAST)
    assert not rep.maintained and seen
    assert not db.info()["distinction"]["maintained"]
    # The descriptor is kept as the mode is (the first build took the default, FSD), or changed.
    assert rep.descriptor == "fsd" and db.info()["distinction"]["descriptor"] == "fsd"
    assert db.build(mode="exact", descriptor="hsd", **BUILD_FAST).descriptor == "hsd"
    assert db.build(mode="exact", **BUILD_FAST).descriptor == "hsd"
    # A write after an exact build makes its distinction stale.
    first, second = db.list()[:2]
    assert not db.query(second.id, top=2).stale
    db.set_class(first.id, None)
    assert db.query(second.id, top=2).stale


def test_query_filters(reader, proc_set):
    path = model_file(proc_set, proc_set.classification[-1].models[0])
    leaf = next(c for c in proc_set.classification if c.models and c.parent)
    parent = leaf.parent
    subtree = reader.class_subtree(parent)
    assert subtree[0] == parent and leaf.name in subtree

    only_leaf = reader.query(path, top=10, within_class=leaf.name)
    assert only_leaf and all(m.class_ == leaf.name for m in only_leaf)
    assert len(only_leaf) <= len(leaf.models)
    under_parent = reader.query(path, top=10, within_class=parent)
    assert under_parent and all(m.class_ in subtree for m in under_parent)

    ids = [reader.find("m" + m) for m in leaf.models[:2]]
    some = reader.query(path, top=10, within_ids=ids)
    assert some and {m.id for m in some} <= set(ids)
    both = reader.query(path, top=10, within_class=leaf.name, within_ids=ids[:1])
    assert [m.id for m in both] == ids[:1]
    with pytest.raises(shapedb.NotFoundError, match="1000000000"):  # an id not stored is a mistake
        reader.query(path, within_ids=[10 ** 9])
    by_id = reader.query(ids[0], within_ids=ids)
    assert [m.id for m in by_id] == ids[1:]  # the query itself stays out

    guess = reader.classify(path, within_class=leaf.name)
    assert guess.class_ == leaf.name and guess.score == 1.0
    with pytest.raises(shapedb.NotFoundError):
        reader.query(path, within_class="no-such-class")
    with pytest.raises(shapedb.NotFoundError):
        reader.class_subtree("no-such-class")
    with pytest.raises(TypeError):
        reader.query(path, within_ids=["m1"])
    with pytest.raises(TypeError):
        reader.query(path, within_class=3)


def test_deep_check(reader):
    rep = reader.check(deep=True)
    assert rep.deep and rep.deep_recomputed and rep.deep_records > 0 and rep.problems == []
    assert "dcg" in shapedb.distinction_metrics()


def test_an_unlabeled_folder_builds_and_is_searched(empty_db, proc_set):
    """Issue 36: a folder imported without labels builds unsupervised distinction (pseudo-
    classes of global shape) and answers queries by id and by file through the default path."""
    db = empty_db
    rep = db.import_folder(os.path.join(proc_set.folder, "db"))
    assert rep.inserted == MODELS_PER_CLASS * CLASSES
    built = db.build(**BUILD_FAST)
    assert built.unsupervised and built.pseudo_classes >= 2 and built.classified_meshes == 0
    info = db.info()["distinction"]
    assert info["unsupervised"] and info["pseudo_classes"] == built.pseudo_classes
    stored = db.list()
    by_id = db.query(stored[0].id, top=5)
    assert len(by_id.matches) == 5
    by_file = db.query(model_file(proc_set, stored[0].name.lstrip("m")), top=5)
    assert by_file.matches[0].id == stored[0].id  # its own stored copy first
    rep = db.check(deep=True)
    assert rep.deep_recomputed and rep.problems == []


def test_simplify_and_icon(reader, proc_set, tmp_path):
    """Chapter 8 through Python as through the CLI: stored and predicted distinction, one
    default scale, errors as the C++ library's."""
    first = reader.list()[0]
    V0, F0 = reader.get_geometry(first.id)
    result = reader.simplify(first.id, ratio=0.5)
    assert isinstance(result, shapedb.SimplifyResult) and isinstance(result.report, shapedb.SimplifyReport)
    V, F = result.mesh.V, result.mesh.F
    assert len(F) <= len(F0) // 2 and result.report.output_faces == len(F)
    assert len(result.vertex_distinction) == len(V) and not result.report.predicted
    plain = reader.simplify((V0, F0), faces=20, weighting="none")
    assert len(plain.mesh.F) <= 20 and len(plain.vertex_distinction) == 0
    predicted = reader.simplify(model_file(proc_set, proc_set.classification[-1].models[0]), ratio=0.5)
    assert predicted.report.predicted
    with pytest.raises(shapedb.InvalidArgumentError):
        reader.simplify(first.id)  # neither faces nor ratio
    with pytest.raises(shapedb.InvalidArgumentError, match="scales are 1, 2"):
        reader.simplify(first.id, ratio=0.5, scale=0.25)

    report = reader.icon(first.id, tmp_path / "icon.png", size=64)
    assert isinstance(report, shapedb.IconReport) and report.region_radius > 0
    assert (tmp_path / "icon.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert reader.icon((V0, F0), tmp_path / "arrays.png", whole=True, size=32).predicted in (True, False)
    with pytest.raises(shapedb.InvalidArgumentError):
        reader.icon(first.id, tmp_path / "bad.png", size=4)
