"""Long calls release the GIL: Python in another thread keeps running while they work, and
callbacks from C++ worker threads re-acquire it."""

import threading
import time

import pytest

import shapedb
from conftest import FAST, model_file


class Counter(threading.Thread):
    """Increments a counter in pure Python until stopped: it advances only while it holds the
    GIL."""

    def __init__(self):
        super().__init__(daemon=True)
        self.count = 0
        self.stop = False
        self.started_counting = threading.Event()

    def run(self):
        self.started_counting.set()
        while not self.stop:
            self.count += 1


def count_during(call):
    """(result, increments of a Counter made while call() ran, seconds it took)."""
    c = Counter()
    c.start()
    c.started_counting.wait()
    time.sleep(0.01)
    before = c.count
    t = time.perf_counter()
    result = call()
    seconds = time.perf_counter() - t
    during = c.count - before
    c.stop = True
    c.join()
    return result, during, seconds


def test_build_and_query_release_the_gil(tmp_path, proc_set):
    with shapedb.Database.open(tmp_path / "db", **FAST) as db:
        db.import_collection(proc_set.cla, proc_set.folder)
        # With the GIL held for the whole call the counter would stand still: the interpreter
        # switches threads only between bytecodes of the thread that holds it.
        _, during, seconds = count_during(lambda: db.build(mode="exact"))
        assert during > 1000, "counter advanced %d times in a %.2f s build" % (during, seconds)

        path = model_file(proc_set, proc_set.classification[0].models[0])

        def queries():
            for _ in range(5):
                db.query(path, top=5, exhaustive=True)

        _, during, seconds = count_during(queries)
        assert during > 1000, "counter advanced %d times in %.2f s of queries" % (during, seconds)


def test_progress_from_worker_threads_and_concurrent_readers(tmp_path, proc_set):
    """Progress callbacks run Python under the GIL whatever thread calls them; readers in
    other threads query while the writer imports."""
    threads_seen = set()

    def progress(done, total):
        threads_seen.add(threading.get_ident())
        return True

    with shapedb.Database.open(tmp_path / "db", **FAST) as db:
        errors = []
        done = threading.Event()

        def reader():
            try:
                while not done.is_set():
                    db.list()
                    db.classes()
            except Exception as e:  # pragma: no cover - reported below
                errors.append(e)

        t = threading.Thread(target=reader)
        t.start()
        try:
            rep = db.import_collection(proc_set.cla, proc_set.folder, threads=2, progress=progress)
        finally:
            done.set()
            t.join()
        assert not errors, errors
        assert rep.inserted == proc_set.model_count and threads_seen


def test_close_while_another_thread_queries(built, proc_set):
    """close() in one thread while a query runs in another: the query finishes, later calls
    raise FailedPreconditionError."""
    db = shapedb.Database.open(built[0], read_only=True)
    path = model_file(proc_set, proc_set.classification[0].models[0])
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
