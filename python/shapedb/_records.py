"""The values shapedb returns: read-only records made from the C++ library's own descriptions of
its structs (shapedb/fields.h, through ``_shapedb.descriptions()``), so that every field the
API has is an attribute here, with the same name, order and help.

Names: a record's attribute is its field's name, except that a name which is a Python keyword
takes a trailing underscore: a mesh's class is ``class_``. ``to_dict()`` gives the fields under
their own names ("class"), the JSON the command line and the server print.

Nesting: a record holds records (``MeshInfo.stats``, ``QueryResult.matches``), numbers come as
numpy arrays, a class that is none as None.
"""

import dataclasses
import keyword

import numpy as np

from . import _shapedb

_DESCRIPTIONS = _shapedb.descriptions()

#: The record classes, by the name of the C++ struct they mirror.
RECORDS = {}


class _Record:
    """A record: fields as attributes (see the class's __doc__), to_dict() for a plain dict."""

    # (attribute, field name, record class name or None, whether a list of records), in order.
    _shapedb_fields = ()

    def to_dict(self):
        """The record's fields under their own names ("class", not "class_"), nested records
        as dicts too."""

        def plain(v):
            if isinstance(v, _Record):
                return v.to_dict()
            if isinstance(v, list):
                return [plain(x) for x in v]
            return v

        return {name: plain(getattr(self, attr)) for attr, name, _, _ in self._shapedb_fields}

    @classmethod
    def _from(cls, d):
        """The record of the dict the compiled module returns (keyed by field names)."""
        if d is None:
            return None
        values = {}
        for attr, name, record, many in cls._shapedb_fields:
            v = d.get(name)
            if record is not None and v is not None:
                sub = RECORDS[record]
                v = [sub._from(x) for x in v] if many else sub._from(v)
            values[attr] = v
        return cls(**values)

    def __repr__(self):
        shown = []
        for attr, _, _, _ in self._shapedb_fields:
            v = getattr(self, attr)
            if isinstance(v, np.ndarray) and v.size > 8:
                v = "<array %s>" % (v.shape,)
            elif isinstance(v, list) and len(v) > 4:
                v = "<%d items>" % len(v)
            shown.append("%s=%r" % (attr, v))
        return "%s(%s)" % (type(self).__name__, ", ".join(shown))


def _python_name(name):
    return name + "_" if keyword.iskeyword(name) else name


def _make(struct, bases=(), doc=None):
    """The frozen record class of a described C++ struct."""
    fields = _DESCRIPTIONS[struct]
    spec = [(_python_name(f["name"]), object, dataclasses.field(default=None)) for f in fields]
    lines = [doc or ("The C++ struct shapedb::%s." % struct), "", "Attributes:"]
    for f in fields:
        lines.append("    %s: %s." % (_python_name(f["name"]), f["help"]))
    cls = dataclasses.make_dataclass(
        struct, spec, bases=bases + (_Record,), frozen=True, repr=False, eq=False, namespace={"__doc__": "\n".join(lines)}
    )
    cls._shapedb_fields = tuple((_python_name(f["name"]), f["name"], f["record"], f["list"]) for f in fields)
    cls.__module__ = "shapedb"
    RECORDS[struct] = cls
    return cls


class _Sequence:
    """A record that is also the sequence of its matches."""

    def __iter__(self):
        return iter(self.matches)

    def __len__(self):
        return len(self.matches)

    def __getitem__(self, i):
        return self.matches[i]


# Every described struct a call returns, in the order of the descriptions.
for _name in _DESCRIPTIONS:
    if _name.endswith("Options"):
        continue  # options go in as keyword arguments
    _make(_name, bases=(_Sequence,) if _name == "QueryResult" else ())
del _name
globals().update(RECORDS)

MeshInfo = RECORDS["MeshInfo"]
MeshStats = RECORDS["MeshStats"]
StorageItem = RECORDS["StorageItem"]
CheckReport = RECORDS["CheckReport"]
ClassInfo = RECORDS["ClassInfo"]
ClassNode = RECORDS["ClassNode"]
ClassificationReport = RECORDS["ClassificationReport"]
ImportFailure = RECORDS["ImportFailure"]
ImportReport = RECORDS["ImportReport"]
StoredDescriptors = RECORDS["StoredDescriptors"]
PcaBasisInfo = RECORDS["PcaBasisInfo"]
PcaInfo = RECORDS["PcaInfo"]
BuildReport = RECORDS["BuildReport"]
ScaleDistinction = RECORDS["ScaleDistinction"]
MeshDistinction = RECORDS["MeshDistinction"]
SurfaceDistinction = RECORDS["SurfaceDistinction"]
DistinctionInfo = RECORDS["DistinctionInfo"]
MatchedPair = RECORDS["MatchedPair"]
QueryMatch = RECORDS["QueryMatch"]
QueryResult = RECORDS["QueryResult"]
ClassVote = RECORDS["ClassVote"]
ClassifyResult = RECORDS["ClassifyResult"]
ImportInfo = RECORDS["ImportInfo"]
DescribeTiming = RECORDS["DescribeTiming"]
ShapeDescription = RECORDS["ShapeDescription"]
GlobalDescriptors = RECORDS["GlobalDescriptors"]

__all__ = sorted(n for n in RECORDS if not n.endswith("Options")) + ["RECORDS"]
