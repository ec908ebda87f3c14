"""A client of ``shapedb serve``: the calls of Database that the server's routes answer, over
HTTP, returning the same records and raising the same errors.

The server prints each record as its fields under their own names (the JSON of
``Record.to_dict()``), so the records here are made by the same ``_from`` as the compiled
module's dicts; numeric lists arrive as lists, not numpy arrays. An error answer
``{"error": {"code", "message"}}`` raises the Error subclass of its code, as the C++ Status of
the same code does through Database.

HTTP is the standard library's (urllib); the record classes come from the compiled module's
descriptions, as everywhere in this package.
"""

import json
import keyword
import os
import urllib.error
import urllib.parse
import urllib.request
import uuid

from ._errors import BY_CODE, Error
from ._mesh import as_arrays, is_id, is_path
from ._records import ClassifyResult, ClassificationReport, ClassInfo, MeshInfo, QueryResult

#: The upload formats the server takes (by the file name's extension).
_UPLOAD_EXTENSIONS = (".off", ".obj", ".ply", ".stl")


def _field(name):
    """A keyword argument's field name: Python's class_ is the field "class" (_records.py)."""
    return name[:-1] if name.endswith("_") and keyword.iskeyword(name[:-1]) else name


def _param(value):
    """A keyword argument as the server's parameters spell it (frontend/params.h)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return ",".join(_param(v) for v in value)
    return str(value)


def _off_text(mesh):
    """An in-memory mesh ((V, F) or an object with .vertices and .faces) as OFF text."""
    V, F = as_arrays(mesh)
    lines = ["OFF", "%d %d 0" % (len(V), len(F))]
    lines += ["%.17g %.17g %.17g" % tuple(v) for v in V]
    lines += ["3 %d %d %d" % tuple(f) for f in F]
    return ("\n".join(lines) + "\n").encode()


class Client:
    """A connection to a ``shapedb serve`` at url (e.g. "http://127.0.0.1:8080").

    Args:
        url: the server's address, with scheme and port.
        token: the bearer token writes present (the first line of the server's
            --token-file); None for reads only (a write then raises UnauthenticatedError).
        timeout: seconds one request may take.
    """

    def __init__(self, url, token=None, timeout=60.0):
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout

    def __repr__(self):
        return "shapedb.Client(%r)" % self.url

    # ---- reads ---------------------------------------------------------------

    def status(self):
        """The server's state (a dict): counts, descriptor configuration, PCA, distinction,
        read_only, writes and the upload limits."""
        return self._call("GET", "/api/status")

    def list(self, **options):
        """The stored meshes as MeshInfo records with id, name and class_ (what the server's
        listing carries), in id order. **options: ListOptions' fields (class_, after, limit)."""
        return [MeshInfo._from(d) for d in self._call("GET", "/api/meshes", options)]

    def get(self, id):  # noqa: A002 - Database's word
        """A stored mesh's MeshInfo, by id or name."""
        return MeshInfo._from(self._call("GET", "/api/meshes/" + self._ref(id)))

    def classes(self):
        """The stored classes (ClassInfo), parents first."""
        return [ClassInfo._from(d) for d in self._call("GET", "/api/classes")]

    def query(self, mesh, **options):
        """As Database.query: mesh is a stored mesh's id or name, a mesh file, or an in-memory
        mesh; **options are QueryOptions' fields. Returns a QueryResult."""
        answer = self._ask("/api/query", mesh, options)
        # An uploaded query is answered with its predicted class around it (the page shows it).
        return QueryResult._from(answer["query"] if "matches" not in answer else answer)

    def classify(self, mesh, **options):
        """As Database.classify; returns a ClassifyResult."""
        return ClassifyResult._from(self._ask("/api/classify", mesh, options))

    # ---- writes (the token) ----------------------------------------------------

    def insert(self, mesh, **options):
        """Inserts a mesh file or an in-memory mesh (**options: InsertOptions' fields as
        Database.insert takes them, e.g. name, class_, create_class); returns its MeshInfo."""
        filename, content = self._upload(mesh, options.get("name"))
        return MeshInfo._from(self._call("POST", "/api/meshes", options, files={"mesh": (filename, content)}))

    def remove(self, id):  # noqa: A002
        """Removes a stored mesh (by id or name)."""
        self._call("DELETE", "/api/meshes/" + self._ref(id))

    def set_class(self, id, class_, **options):  # noqa: A002
        """Sets a stored mesh's class ("" or None unclassifies; **options: SetClassOptions'
        fields, e.g. create_class); returns its MeshInfo."""
        fields = dict(options, **{"class": class_ or ""})
        return MeshInfo._from(self._call("PUT", "/api/meshes/%s/class" % self._ref(id), form=fields))

    def import_classification(self, cla, **options):
        """Applies a .cla file (a path) to the stored meshes, merged unless replace=True;
        returns the ClassificationReport."""
        with open(os.fspath(cla), "rb") as f:
            content = f.read()
        files = {"cla": (os.path.basename(os.fspath(cla)), content)}
        return ClassificationReport._from(self._call("POST", "/api/classification", options, files=files))

    # ---- the wire ------------------------------------------------------------------

    @staticmethod
    def _ref(mesh):
        if is_id(mesh):
            return str(int(mesh))
        if isinstance(mesh, str) and mesh:
            return urllib.parse.quote(mesh, safe="")
        raise TypeError("a stored mesh is an id (int) or a name (str), not %s" % type(mesh).__name__)

    @staticmethod
    def _upload(mesh, name=None):
        if is_path(mesh):
            path = os.fspath(mesh)
            ext = os.path.splitext(path)[1].lower()
            if ext not in _UPLOAD_EXTENSIONS:
                raise ValueError("the server takes .off, .obj, .ply or .stl files, not %r" % path)
            with open(path, "rb") as f:
                return os.path.basename(path), f.read()
        return (name or "mesh") + ".off", _off_text(mesh)

    def _ask(self, route, mesh, options):
        if is_id(mesh) or (isinstance(mesh, str) and not os.path.exists(mesh)):
            return self._call("GET", route, dict(options, id=mesh if is_id(mesh) else mesh))
        filename, content = self._upload(mesh)
        return self._call("POST", route, options, files={"mesh": (filename, content)})

    def _call(self, method, path, params=None, form=None, files=None):
        url = self.url + path
        if params:
            url += "?" + urllib.parse.urlencode({_field(k): _param(v) for k, v in params.items()})
        headers = {"Accept": "application/json"}
        body = None
        if files is not None:
            boundary = "shapedb-" + uuid.uuid4().hex
            parts = []
            for field, (filename, content) in files.items():
                parts.append(
                    (
                        "--%s\r\nContent-Disposition: form-data; name=\"%s\"; filename=\"%s\"\r\n"
                        "Content-Type: application/octet-stream\r\n\r\n" % (boundary, field, filename.replace('"', "_"))
                    ).encode()
                    + content
                    + b"\r\n"
                )
            body = b"".join(parts) + ("--%s--\r\n" % boundary).encode()
            headers["Content-Type"] = "multipart/form-data; boundary=" + boundary
        elif form is not None:
            body = urllib.parse.urlencode({_field(k): _param(v) for k, v in form.items()}).encode()
            headers["Content-Type"] = "application/x-www-form-urlencoded"
        if self.token is not None and method not in ("GET", "HEAD"):
            headers["Authorization"] = "Bearer " + self.token
        request = urllib.request.Request(url, data=body, method=method, headers=headers)
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as response:
                text = response.read()
        except urllib.error.HTTPError as e:
            raise self._error(e.code, e.read()) from None
        except urllib.error.URLError as e:
            raise BY_CODE["IOError"]("cannot reach %s: %s" % (self.url, e.reason), code="IOError") from None
        return json.loads(text) if text else None

    @staticmethod
    def _error(http_status, text):
        try:
            err = json.loads(text)["error"]
            code, message = err["code"], err["message"]
        except (ValueError, KeyError, TypeError):
            code, message = "Internal", "HTTP %d: %s" % (http_status, text[:200])
        cls = BY_CODE.get(code, Error)
        return cls(message, code=code)
