"""Fixtures of the Python bindings' tests: a small procedural collection, imported once per
session (tests copy that database instead of importing again) and built once, with few
sample points and only the two coarse scales, whose grids are the smallest (as
tests/test_util.h's FastOptions), and PCA bases of the 4352-dimensional FSDs fitted on few
rows, so that describing and building stay fast.

Run with the build tree's package: PYTHONPATH=<build>/python /usr/bin/python3 -m pytest tests/python
"""

import os
import shutil
from types import SimpleNamespace

import numpy as np
import pytest

import shapedb

#: Database.open options that keep descriptor work small.
FAST = {"points": 16, "scales": [1.0, 2.0]}
#: Database.build options that keep the PCA fit small.
BUILD_FAST = {"max_fsd_fit_rows": 64}
MODELS_PER_CLASS = 3
CLASSES = 8


@pytest.fixture(scope="session")
def proc_set(tmp_path_factory):
    """24 procedural models of 8 classes in the benchmark layout, with procedural.cla."""
    return shapedb.generate_procedural_set(
        str(tmp_path_factory.mktemp("set")), models_per_class=MODELS_PER_CLASS, seed=7, classes=CLASSES
    )


@pytest.fixture(scope="session")
def template(tmp_path_factory, proc_set):
    """proc_set imported into a database (then closed), with the import's report and the
    (done, total) of every progress call: path, report, calls."""
    path = str(tmp_path_factory.mktemp("template") / "db")
    calls = []
    with shapedb.Database.open(path, **FAST) as db:
        report = db.import_collection(
            proc_set.cla, proc_set.folder, threads=2, progress=lambda done, total: calls.append((done, total))
        )
    return SimpleNamespace(path=path, report=report, calls=calls)


def copy_of(template, where):
    """A copy of the template database's directory at where (a closed database is just files)."""
    shutil.copytree(template.path, str(where))
    return str(where)


@pytest.fixture
def imported(tmp_path, template):
    """A writable copy of the template: proc_set imported, not built."""
    db = shapedb.Database.open(copy_of(template, tmp_path / "imported"))
    yield db
    db.close()


@pytest.fixture(scope="session")
def built(tmp_path_factory, template):
    """(path, report): a copy of the template, built (maintained by the first build), closed.
    Tests open it read_only."""
    path = copy_of(template, tmp_path_factory.mktemp("built") / "db")
    with shapedb.Database.open(path) as db:
        report = db.build(**BUILD_FAST)
    return path, report


@pytest.fixture
def reader(built):
    """The built database, open read_only."""
    db = shapedb.Database.open(built[0], read_only=True)
    yield db
    db.close()


@pytest.fixture
def empty_db(tmp_path):
    """A new empty writable database with the fast options."""
    db = shapedb.Database.open(str(tmp_path / "db"), **FAST)
    yield db
    db.close()


def model_file(proc_set, model_id):
    """The .off file of a model id of the procedural set."""
    i = int(model_id)
    return os.path.join(proc_set.folder, "db", str(i // 100), "m%d" % i, "m%d.off" % i)


def cube():
    """A unit cube: 8 vertices, 12 triangles."""
    V = np.array([[(i & 1) - 0.5, ((i >> 1) & 1) - 0.5, ((i >> 2) & 1) - 0.5] for i in range(8)])
    F = np.array(
        [[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
         [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]]
    )
    return V, F
