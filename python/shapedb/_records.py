"""The values shapedb returns: plain, read-only records built from the compiled module's dicts.

Every record has ``to_dict()``; a class name is ``cls`` (``class`` is a keyword), None for
an unclassified mesh.
"""

import dataclasses
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

__all__ = [
    "MeshRecord",
    "ClassInfo",
    "ClassNode",
    "MatchedPair",
    "Match",
    "QueryResult",
    "ClassifyResult",
    "BuildReport",
    "ImportReport",
    "ClassificationReport",
    "CheckReport",
]


class _Record:
    def to_dict(self):
        """The record's fields as a dict (nested records as dicts too)."""
        return dataclasses.asdict(self)

    @classmethod
    def _from(cls, d):
        return cls(**{f.name: d[f.name] for f in dataclasses.fields(cls) if f.name in d})


@dataclass(frozen=True, repr=False)
class MeshRecord(_Record):
    """Everything stored about a mesh except its geometry (``Database.get``, ``Database.list``).

    Attributes:
        id: the mesh's id (ids increase with every insert and are never reused).
        name: unique within the database, e.g. "m1231".
        cls: its leaf class, or None when unclassified.
        source_path: the file it came from; "" for an in-memory mesh.
        source_format: "off", "ply-binary", ..., or "memory".
        vertex_count, triangle_count: sizes after validation.
        dropped_degenerate: degenerate triangles dropped on insert.
        area: total surface area.
        center: 3 float64, the area-weighted centre of mass of the surface.
        radius: R, the largest distance from center to the surface.
        axes: 3 by 3 float64 array whose columns are the principal axes, in order of
            decreasing variance.
        axis_variances: 3 float64, the variance along each axis.
        bbox_min, bbox_max: 3 float64 each, the axis-aligned bounding box.
        inserted_unix_ms: when it was inserted, in milliseconds since 1970.
    """

    id: int
    name: str
    cls: Optional[str]
    source_path: str = ""
    source_format: str = ""
    vertex_count: int = 0
    triangle_count: int = 0
    dropped_degenerate: int = 0
    area: float = 0.0
    center: np.ndarray = None
    radius: float = 0.0
    axes: np.ndarray = None
    axis_variances: np.ndarray = None
    bbox_min: np.ndarray = None
    bbox_max: np.ndarray = None
    inserted_unix_ms: int = 0

    @property
    def class_name(self):
        """The same as ``cls``."""
        return self.cls

    def __repr__(self):
        return "MeshRecord(id=%d, name=%r, cls=%r, vertices=%d, triangles=%d)" % (
            self.id,
            self.name,
            self.cls,
            self.vertex_count,
            self.triangle_count,
        )


@dataclass(frozen=True)
class ClassInfo(_Record):
    """A class of the stored classification (``Database.classes``).

    Attributes:
        name: the class name.
        parent: its parent class, None for a top-level class.
        member_count: meshes whose leaf class this is.
    """

    name: str
    parent: Optional[str]
    member_count: int


@dataclass(frozen=True)
class ClassNode(_Record):
    """A class of a .cla classification (``Database.classification``,
    ``generate_procedural_set``): its name, parent (None at top level) and model ids."""

    name: str
    parent: Optional[str]
    models: List[str]


@dataclass(frozen=True, repr=False)
class MatchedPair(_Record):
    """One feature correspondence of a match.

    Attributes:
        scale: the scale it was matched at.
        query_point, target_point: indices among the query's and the target's sample points.
        query_position, target_position: 3 float64 each, the points' positions.
        cost: the correspondence's own cost.
    """

    scale: float
    query_point: int
    target_point: int
    query_position: np.ndarray
    target_position: np.ndarray
    cost: float

    def __repr__(self):
        return "MatchedPair(scale=%g, query_point=%d, target_point=%d, cost=%.4g)" % (
            self.scale,
            self.query_point,
            self.target_point,
            self.cost,
        )


@dataclass(frozen=True)
class Match(_Record):
    """One result of a query.

    Attributes:
        id, name, cls: the matching stored mesh (cls None when unclassified).
        cost: the best match's cost at each scale searched, summed (lower is better).
        matched: feature correspondences of those matches, summed.
        complete_scales: scales at which a complete k-feature match was found.
        pairs: the correspondences (a list of :class:`MatchedPair`) when the query asked for
            them with ``pairs=True``, else None.
    """

    id: int
    name: str
    cls: Optional[str]
    cost: float
    matched: int
    complete_scales: int = 0
    pairs: Optional[List[MatchedPair]] = field(default=None, repr=False)

    @property
    def class_name(self):
        """The same as ``cls``."""
        return self.cls

    @classmethod
    def _from(cls, d):
        d = dict(d)
        if d.get("pairs") is not None:
            d["pairs"] = [MatchedPair._from(p) for p in d["pairs"]]
        return super()._from(d)


class QueryResult(list):
    """The matches of a query, best first (a list of :class:`Match`), with the query's figures:

    Attributes:
        stale: distinction is older than the last change (run ``build``).
        targets: meshes that could match (every one with distinction).
        candidates: of those, the ones the candidate stage proposed.
        searched: of those, the ones priority-driven search ran on.
        seconds: search time, query descriptors given.
        describe_seconds: time describing the query (0 for a stored mesh).
    """

    def __init__(self, matches=(), stale=False, targets=0, candidates=0, searched=0, seconds=0.0, describe_seconds=0.0):
        super().__init__(matches)
        self.stale = stale
        self.targets = targets
        self.candidates = candidates
        self.searched = searched
        self.seconds = seconds
        self.describe_seconds = describe_seconds

    @property
    def matches(self):
        """The matches as a plain list."""
        return list(self)

    @classmethod
    def _from(cls, d):
        return cls(
            [Match._from(m) for m in d["matches"]],
            stale=d["stale"],
            targets=d["targets"],
            candidates=d["candidates"],
            searched=d["searched"],
            seconds=d["seconds"],
            describe_seconds=d["describe_seconds"],
        )

    def to_dict(self):
        """The result as a dict: matches (dicts) and the figures."""
        return {
            "matches": [m.to_dict() for m in self],
            "stale": self.stale,
            "targets": self.targets,
            "candidates": self.candidates,
            "searched": self.searched,
            "seconds": self.seconds,
            "describe_seconds": self.describe_seconds,
        }

    def __repr__(self):
        return "QueryResult(%s, stale=%r, targets=%d, candidates=%d, searched=%d, seconds=%.3g)" % (
            list.__repr__(self),
            self.stale,
            self.targets,
            self.candidates,
            self.searched,
            self.seconds,
        )


@dataclass(frozen=True)
class ClassifyResult(_Record):
    """A predicted class (``Database.classify``).

    Attributes:
        cls: the predicted class, that of the best matches.
        score: its share of the rank-weighted votes (0 to 1).
        votes: (class, share) of the top classes, best first.
        matches: the query's :class:`QueryResult` the votes were counted on.
    """

    cls: str
    score: float
    votes: List[Tuple[str, float]]
    matches: QueryResult = field(repr=False)

    @property
    def class_name(self):
        """The same as ``cls``."""
        return self.cls

    @classmethod
    def _from(cls, d):
        return cls(d["cls"], d["score"], [tuple(v) for v in d["votes"]], QueryResult._from(d["query"]))

    def to_dict(self):
        return {"cls": self.cls, "score": self.score, "votes": list(self.votes), "matches": self.matches.to_dict()}


@dataclass(frozen=True)
class BuildReport(_Record):
    """What ``Database.build`` did: PCA generation and timings, distinction generation, mode."""

    pca_generation: int
    resumed: bool
    meshes_compressed: int
    fit_seconds: float
    compress_seconds: float
    distinction_generation: int
    classified_meshes: int
    maintained: bool
    truncation: int
    descriptor: str
    distinction_seconds: float
    model_seconds: float
    write_seconds: float


@dataclass(frozen=True)
class ImportReport(_Record):
    """What an import did.

    Attributes:
        inserted: meshes stored.
        skipped_existing: models whose name was already stored.
        failures: (model or file, error) for every one that could not be read; none of it is stored.
    """

    inserted: int
    skipped_existing: int
    failures: List[Tuple[str, str]]

    @classmethod
    def _from(cls, d):
        return cls(d["inserted"], d["skipped_existing"], [tuple(f) for f in d["failures"]])


@dataclass(frozen=True)
class ClassificationReport(_Record):
    """What ``Database.import_classification`` did."""

    classified: int
    unclassified: int
    missing_models: List[str]


@dataclass(frozen=True)
class CheckReport(_Record):
    """What ``Database.check`` verified.

    Attributes:
        meshes, classes: what the store holds.
        records: records decoded, over all column families.
        problems: empty when the store is consistent (a problem raises CorruptionError).
        deep: whether it was a deep check; deep_recomputed: whether distinction was
            recomputed (not while it is stale: nothing current to compare); deep_records:
            distinction, RTD, selection and R-list records compared with the recomputation.
    """

    meshes: int
    classes: int
    records: int
    problems: List[str]
    deep: bool = False
    deep_recomputed: bool = False
    deep_records: int = 0
