"""shapedb.Client against a real `shapedb serve` (the build tree's program, $SHAPEDB_CLI) on
an ephemeral loopback port over a copy of the built database: the same records and errors as
Database gives for the same calls on the same database."""

import os
import re
import shutil
import signal
import subprocess
import time

import pytest

import shapedb
from conftest import model_file

TOKEN = "client-test-token-0123"


@pytest.fixture
def served(built, tmp_path):
    """(client with the token, client without, the path of the database it serves)."""
    cli = os.environ.get("SHAPEDB_CLI")
    if not cli or not os.path.exists(cli):
        pytest.skip("SHAPEDB_CLI does not name the shapedb program")
    path = str(tmp_path / "db")
    shutil.copytree(built[0], path)
    token = tmp_path / "token"
    token.write_text(TOKEN + "\n")
    server = subprocess.Popen(
        [cli, "--db", path, "serve", "--port", "0", "--token-file", str(token), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = server.stdout.readline()  # "serving ... on http://127.0.0.1:PORT/ ..."
        m = re.search(r"on (http://127\.0\.0\.1:\d+)/", line)
        assert m, "the server did not start: %r %r" % (line, server.stderr.read() if server.poll() else "")
        yield shapedb.Client(m.group(1), token=TOKEN), shapedb.Client(m.group(1)), path
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


def test_reads_give_the_records_of_database(served, reader, proc_set):
    client, _, _ = served
    assert client.status()["meshes"] == proc_set.model_count
    listed = client.list()
    assert [m.name for m in listed] == [m.name for m in reader.list()]
    assert all(isinstance(m, shapedb.MeshInfo) for m in listed)
    first = reader.list()[0]
    got = client.get(first.name)
    assert isinstance(got, shapedb.MeshInfo)
    assert (got.id, got.name, got.class_) == (first.id, first.name, first.class_)
    assert client.get(first.id).name == first.name
    assert {c.name for c in client.classes()} == {c.name for c in reader.classes()}

    # A query by id and by file: the matches Database gives, in order, with their costs.
    model = proc_set.classification[-1].models[0]
    stored = reader.find("m" + model)
    for mesh, local in ((stored, stored), ("m" + model, stored), (model_file(proc_set, model), None)):
        over_http = client.query(mesh, top=5)
        direct = reader.query(local if local is not None else model_file(proc_set, model), top=5)
        assert isinstance(over_http, shapedb.QueryResult)
        assert [(m.id, m.name, m.class_) for m in over_http] == [(m.id, m.name, m.class_) for m in direct]
        assert [m.cost for m in over_http] == pytest.approx([m.cost for m in direct])
    predicted = client.classify(stored)
    assert isinstance(predicted, shapedb.ClassifyResult)
    assert predicted.class_ == reader.classify(stored).class_

    # Errors: the classes Database raises.
    with pytest.raises(shapedb.NotFoundError):
        client.get(10**6)
    with pytest.raises(shapedb.NotFoundError):
        client.get("no-such-mesh")
    with pytest.raises(shapedb.InvalidArgumentError):
        client.query(stored, top=0)


def test_writes_need_the_token_and_change_the_database(served, proc_set):
    client, anonymous, path = served
    leaves = [c for c in proc_set.classification if c.models]
    model = leaves[0].models[0]
    with pytest.raises(shapedb.UnauthenticatedError):
        anonymous.insert(model_file(proc_set, model), name="copy")
    added = client.insert(model_file(proc_set, model), name="copy")
    assert isinstance(added, shapedb.MeshInfo) and added.name == "copy" and added.class_ is None
    with pytest.raises(shapedb.AlreadyExistsError):
        client.insert(model_file(proc_set, model), name="copy")
    cls = leaves[0].name
    assert client.set_class("copy", cls).class_ == cls
    with pytest.raises(shapedb.NotFoundError):
        client.set_class("copy", "no-such-class")
    assert client.set_class("copy", "fresh", create_class=True).class_ == "fresh"
    # An in-memory mesh uploads as OFF.
    V, F = shapedb.generate_shape(leaves[1].name, 3)
    arrays = client.insert((V, F), name="arrays", class_=leaves[1].name)
    assert (arrays.name, arrays.class_) == ("arrays", leaves[1].name)
    assert [m.name for m in client.list(class_=leaves[1].name)][-1] == "arrays"
    assert client.query("copy", top=1)[0].name == "m" + model
    client.remove("copy")
    client.remove("arrays")
    with pytest.raises(shapedb.NotFoundError):
        client.get("copy")
    assert client.status()["meshes"] == proc_set.model_count
    with pytest.raises(shapedb.UnauthenticatedError):
        anonymous.remove(1)


def test_an_unreachable_server_is_an_io_error():
    with pytest.raises(shapedb.IOError):
        shapedb.Client("http://127.0.0.1:9", timeout=5).status()
