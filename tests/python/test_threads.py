"""Long calls release the GIL: Python in another thread keeps running while they work, and
callbacks from C++ worker threads re-acquire it."""

import re
import threading
import time

import pytest

import shapedb
from conftest import BUILD_FAST, model_file


def blocked_fraction(call, min_gap=0.05):
    """Runs call() in another thread while this one loops in pure Python, and returns
    (call's result, the share of the time this loop stood still for more than min_gap).

    Python switches threads only between bytecodes, and never while a thread runs C code
    that holds the GIL: a call that held it throughout would stop the loop for its whole
    duration (a share near 1), one that releases it only for the moments its Python part and
    the operating system's scheduling take.
    """
    out = []
    t = threading.Thread(target=lambda: out.append(call()))
    start = last = time.perf_counter()
    blocked = 0.0
    t.start()
    while t.is_alive():
        now = time.perf_counter()
        if now - last > min_gap:
            blocked += now - last
        last = now
    t.join()
    total = time.perf_counter() - start
    assert out, "the call failed"
    return out[0], blocked / total, total


def test_the_measure_sees_a_held_gil():
    """A regular expression's backtracking runs in C holding the GIL: the measure must say so."""
    pattern = re.compile(r"(a+)+b")
    _, share, seconds = blocked_fraction(lambda: pattern.match("a" * 22))
    if seconds > 0.2:  # too quick on a fast machine to tell anything
        assert share > 0.5, (share, seconds)
    _, share, _ = blocked_fraction(lambda: time.sleep(0.5))
    assert share < 0.5


def test_build_releases_the_gil(imported):
    # With the GIL held for the whole call the counter would stand still: the interpreter
    # switches threads only between bytecodes of the thread that holds it.
    _, share, seconds = blocked_fraction(lambda: imported.build(mode="exact", **BUILD_FAST))
    assert share < 0.5, "this thread stood still %.0f%% of a %.2f s build" % (100 * share, seconds)


def test_query_releases_the_gil(reader, proc_set):
    path = model_file(proc_set, proc_set.classification[-1].models[0])

    def queries():
        for _ in range(3):
            reader.query(path, top=5, exhaustive=True)
        return True

    _, share, seconds = blocked_fraction(queries)
    assert share < 0.5, "this thread stood still %.0f%% of %.2f s of queries" % (100 * share, seconds)


def test_callbacks_from_other_threads_and_concurrent_readers(imported, proc_set):
    """A progress callback of a call made in a worker thread runs Python there under the GIL,
    while readers in this thread keep reading."""
    db = imported
    seen = []
    errors = []

    def writer():
        try:
            seen.append(db.import_collection(proc_set.cla, proc_set.folder,
                                             progress=lambda done, total: seen.append(threading.get_ident())))
            for seed in range(3):
                db.insert(*shapedb.generate_shape("mug", seed=100 + seed), name="extra%d" % seed)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    t = threading.Thread(target=writer)
    t.start()
    reads = 0
    while t.is_alive():
        assert len(db.list()) >= proc_set.model_count
        db.classes()
        reads += 1
    t.join()
    assert not errors, errors
    assert seen[0] == t.ident and seen[-1].skipped_existing == proc_set.model_count
    assert len(db.list()) == proc_set.model_count + 3 and reads > 0


def test_close_while_another_thread_queries(built, proc_set):
    """close() in one thread while a query runs in another: the query finishes, later calls
    raise FailedPreconditionError."""
    db = shapedb.Database.open(built[0], read_only=True)
    path = model_file(proc_set, proc_set.classification[-1].models[0])
    results = []
    started = threading.Event()

    def run():
        started.set()
        try:
            for _ in range(3):
                results.append(len(db.query(path, top=3)))
        except shapedb.FailedPreconditionError:
            results.append("closed")

    t = threading.Thread(target=run)
    t.start()
    started.wait()
    db.close()
    t.join()
    assert results and all(r == "closed" or r >= 1 for r in results)
    with pytest.raises(shapedb.FailedPreconditionError):
        db.query(path)
