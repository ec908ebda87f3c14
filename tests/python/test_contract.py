"""The one contract (issue 35) in Python: every record class has exactly the fields of its C++
struct's description, in order, and carries a value with every field set (the C++ library's
own sample, each field other than its default) unchanged; every option struct is read from
keyword arguments named by its fields (nested options flat) and gives back what it was given.
"""

import numpy as np
import pytest

import shapedb
from shapedb import _shapedb
from shapedb._records import RECORDS

DESCRIPTIONS = _shapedb.descriptions()
OPTIONS = [name for name in DESCRIPTIONS if name.endswith("Options")]


def same(a, b):
    """Equality of the plain values the module returns (numpy arrays by shape and values)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def test_every_record_class_has_its_structs_fields():
    for name, fields in DESCRIPTIONS.items():
        if name.endswith("Options"):
            continue
        cls = RECORDS[name]
        assert [f.name for f in cls.__dataclass_fields__.values()] == [f["python"] for f in fields], name
        for f in fields:
            assert f["help"] and f["python"] in cls.__doc__, (name, f["name"])


@pytest.mark.parametrize("name", sorted(n for n in DESCRIPTIONS if not n.endswith("Options")))
def test_every_record_carries_every_field(name):
    sample = _shapedb._contract_sample(name)
    assert set(sample) == {f["name"] for f in DESCRIPTIONS[name]}
    record = RECORDS[name]._from(sample)
    assert same(record.to_dict(), sample), name
    # A class is class_ in Python and "class" in the dict.
    for f in DESCRIPTIONS[name]:
        assert hasattr(record, f["python"])


def flat_keywords(struct, value):
    """An option struct's value as the keyword arguments that set it (nested options flat)."""
    out = {}
    for f in DESCRIPTIONS[struct]:
        v = value[f["name"]]
        if f["record"] is not None:
            out.update(flat_keywords(f["record"], v))
        else:
            out[f["python"]] = v.tolist() if isinstance(v, np.ndarray) else v
    return out


@pytest.mark.parametrize("name", sorted(OPTIONS))
def test_every_option_is_a_keyword_and_comes_back(name):
    sample = _shapedb._contract_sample(name)
    echoed = _shapedb._contract_echo(name, flat_keywords(name, sample))
    assert same(echoed, sample), name
    with pytest.raises(TypeError, match="no_such_option"):
        _shapedb._contract_echo(name, {"no_such_option": 1})


def test_bounds_are_the_structs_own():
    with pytest.raises(shapedb.InvalidArgumentError, match="top must be 1 to 10000"):
        _shapedb._contract_echo("QueryOptions", {"top": 0})
    with pytest.raises(TypeError, match="top must be an int"):
        _shapedb._contract_echo("QueryOptions", {"top": "ten"})
    with pytest.raises(shapedb.InvalidArgumentError, match="mode must be keep, maintained or exact"):
        _shapedb._contract_echo("BuildOptions", {"mode": "live"})
