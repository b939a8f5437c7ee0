"""The placement problem as plain data: objects, placing areas and scored candidate placements.

This is what the scorer hands to the optimiser (Sec. VII-D of the paper), free of perception and
learning: nothing here knows about clouds, features or Drake systems.

- An object has configurations j (the paper's 24 sampled orientations). Configuration j has a
  footprint, the object's projection on the XY plane in that orientation, as an oriented rectangle
  (half extents along its own axes and a yaw about +Z), and a flag saying whether another object
  may be stacked on it in that orientation (not on a book standing on its edge, nor on a cup hung
  in a rack).
- A placing area has locations k, XY points in the area's frame (about one per 10 cm x 10 cm).
- A direct candidate puts object i in configuration j on area r at location k: the object's
  footprint is centred on the location, so its placed footprint is the configuration's rectangle
  translated there. Two direct candidates on the same area whose placed footprints overlap cannot
  both be chosen (the placed volumes are the footprints extruded over the area, so they intersect
  exactly when the footprints do).
- A stacked candidate puts object i in configuration j on object r in configuration t, at
  location k on r's top (an index the scorer chose; the optimiser only reports it back). It needs
  r placed in configuration t by a placement that can carry a pile: a candidate flagged
  `carries_pile` (resting on its area or base across its footprint, not hung from a closet's
  rod, balanced on a rail or lying on a round bottle).
- Every candidate carries two learnt log-potential differences, `stability` (log psi_s) and
  `preference` (log psi_p); its weight in the objective is their sum, so a placement scores well
  when it is stable AND preferred. Weights may be negative.

Stacking order (the paper's acyclicity assumption): object i in configuration j may be stacked on
object r in configuration t only if r's projected area is not smaller than i's. The paper's rule
alone admits cycles among objects of equal area (three identical plates each on the next), so ties
are broken by object index: `PlacementProblem.StackingKey(i, j)` is (projected area rounded to
`AREA_QUANTUM_M2`, i), and i-on-r needs StackingKey(r, t) > StackingKey(i, j). That key is a strict
total order on the objects of any plan (each object takes one configuration), so every pile is
acyclic.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

# Projected areas are compared after rounding to this quantum (m^2), so that equal footprints
# computed in different ways compare equal.
AREA_QUANTUM_M2 = 1e-9


@dataclass(frozen=True)
class ObjectConfiguration:
    """One sampled orientation of an object, as seen from above."""

    # Half sizes (m) of the footprint rectangle along its own x and y axes.
    half_extents_m: tuple[float, float] = (0.05, 0.05)
    # Rotation (rad) of the footprint rectangle about +Z, in the area frame.
    yaw_rad: float = 0.0
    # Whether another object may be stacked on this object in this configuration.
    supports_stacking: bool = True

    @property
    def projected_area_m2(self) -> float:
        """Area (m^2) of the footprint: the object's projected XY area in this configuration."""
        return 4.0 * float(self.half_extents_m[0]) * float(self.half_extents_m[1])


@dataclass(frozen=True)
class PlacementObject:
    """An object to place, with its sampled configurations."""

    # Unique name (e.g. the model instance name).
    name: str
    # Configurations j = 0, 1, ...; candidates refer to them by index.
    configurations: tuple[ObjectConfiguration, ...] = (ObjectConfiguration(),)


@dataclass(frozen=True)
class PlacingArea:
    """A placing area (table top, shelf, dish-rack) with its sampled locations."""

    # Unique name.
    name: str
    # Locations k = 0, 1, ...: XY points (m) in the area's frame.
    locations_xy_m: tuple[tuple[float, float], ...] = ((0.0, 0.0),)


@dataclass(frozen=True)
class DirectCandidate:
    """One candidate placement of an object directly on an area, named (see `FromRecords`)."""

    object: str
    configuration: int
    area: str
    location: int
    stability: float  # log psi_s difference
    preference: float = 0.0  # log psi_p difference
    carries_pile: bool = True  # see DirectCandidates.carries_pile


@dataclass(frozen=True)
class StackedCandidate:
    """One candidate placement of an object on top of another object, named."""

    object: str
    configuration: int
    base: str  # the object underneath
    base_configuration: int
    location: int  # location index on the base's top
    stability: float
    preference: float = 0.0
    carries_pile: bool = True  # see StackedCandidates.carries_pile


def _int_column(values) -> np.ndarray:
    return np.asarray(values, dtype=np.int64).reshape(-1)


def _flag_column(values, name: str, n: int) -> np.ndarray:
    if values is None:
        return np.ones(n, dtype=bool)
    column = np.asarray(values).reshape(-1)
    if column.dtype != bool and not np.all(np.isin(column, (0, 1))):
        raise ValueError(f"candidate field '{name}' must be boolean")
    return column.astype(bool)


def _float_column(values, name: str, n: int) -> np.ndarray:
    if values is None:
        return np.zeros(n)
    column = np.asarray(values, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(column)):
        bad = np.flatnonzero(~np.isfinite(column))[:5].tolist()
        raise ValueError(f"candidate field '{name}' has non-finite values at rows {bad}")
    return column


class _CandidateColumns:
    """What direct and stacked candidates share: columns of equal length (integer indices,
    then the float `stability` and `preference`), checked on construction; the weight; row
    subsets. Subclasses are frozen dataclasses that name their columns; boolean flags (None:
    all true) come last."""

    KIND = ""

    def __post_init__(self) -> None:
        names = [f.name for f in dataclasses.fields(self)]
        columns = {
            n: _int_column(getattr(self, n))
            for n in names
            if n not in _FLOAT_COLUMNS and n not in _FLAG_COLUMNS
        }
        n = len(columns["object_index"])
        for name in _FLOAT_COLUMNS:
            columns[name] = _float_column(getattr(self, name), name, n)
        for name in _FLAG_COLUMNS:
            if name in names:
                columns[name] = _flag_column(getattr(self, name), name, n)
        for name, column in columns.items():
            if len(column) != n:
                raise ValueError(
                    f"{self.KIND} candidates: field '{name}' has {len(column)} rows, "
                    f"object_index has {n}"
                )
            object.__setattr__(self, name, column)

    def __len__(self) -> int:
        return len(self.object_index)

    @property
    def weight(self) -> np.ndarray:
        """(n,) the objective weight w = stability + preference of each candidate."""
        return self.stability + self.preference

    def Subset(self, rows: np.ndarray):
        """Returns the candidates at `rows` (an index or boolean mask)."""
        return type(self)(**{f.name: getattr(self, f.name)[rows] for f in dataclasses.fields(self)})

    @classmethod
    def Empty(cls):
        """No candidates."""
        z = np.zeros(0, dtype=np.int64)
        names = [
            f.name
            for f in dataclasses.fields(cls)
            if f.name not in _FLOAT_COLUMNS and f.name not in _FLAG_COLUMNS
        ]
        return cls(**dict.fromkeys(names, z), stability=np.zeros(0))


_FLOAT_COLUMNS = ("stability", "preference")
_FLAG_COLUMNS = ("carries_pile",)


@dataclass(frozen=True, eq=False)
class DirectCandidates(_CandidateColumns):
    """Candidates directly on areas, as columns: row c is one candidate t_ijrk."""

    KIND = "direct"

    object_index: np.ndarray  # (n,) i, index into PlacementProblem.objects
    configuration: np.ndarray  # (n,) j, index into that object's configurations
    area_index: np.ndarray  # (n,) r, index into PlacementProblem.areas
    location: np.ndarray  # (n,) k, index into that area's locations
    stability: np.ndarray  # (n,) log psi_s difference
    preference: np.ndarray | None = None  # (n,) log psi_p difference; None means zeros
    # (n,) whether the object, placed so, can carry a pile: it rests on the area across its
    # footprint (not hung from a rod or balanced on a rail). None means all can.
    carries_pile: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class StackedCandidates(_CandidateColumns):
    """Candidates on top of other objects, as columns: row c is one candidate s_ijrtk."""

    KIND = "stacked"

    object_index: np.ndarray  # (n,) i, the object on top
    configuration: np.ndarray  # (n,) j
    base_object: np.ndarray  # (n,) r, the object underneath
    base_configuration: np.ndarray  # (n,) t, r's configuration this candidate needs
    location: np.ndarray  # (n,) k, location index on r's top
    stability: np.ndarray  # (n,) log psi_s difference
    preference: np.ndarray | None = None  # (n,) log psi_p difference; None means zeros
    # (n,) whether the object, placed so, can carry a pile in turn (see DirectCandidates).
    carries_pile: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class PlacementProblem:
    """Objects, areas and scored candidates: the input of the placement program."""

    objects: tuple[PlacementObject, ...] = ()
    areas: tuple[PlacingArea, ...] = ()
    direct: DirectCandidates = field(default_factory=DirectCandidates.Empty)
    stacked: StackedCandidates = field(default_factory=StackedCandidates.Empty)

    def __post_init__(self) -> None:
        object.__setattr__(self, "objects", tuple(self.objects))
        object.__setattr__(self, "areas", tuple(self.areas))
        _check_unique([o.name for o in self.objects], "object")
        _check_unique([a.name for a in self.areas], "area")
        self._CheckDirect()
        self._CheckStacked()

    # ---- lookups -------------------------------------------------------------------------
    @property
    def object_names(self) -> list[str]:
        return [o.name for o in self.objects]

    @property
    def area_names(self) -> list[str]:
        return [a.name for a in self.areas]

    def NumConfigurations(self) -> np.ndarray:
        """(n_objects,) how many configurations each object has."""
        return np.array([len(o.configurations) for o in self.objects], dtype=np.int64)

    def ConfigurationTable(self) -> dict[str, np.ndarray]:
        """Per (object, configuration) arrays, indexed by `ConfigurationOffsets()[i] + j`:
        half extents (m), yaw (rad), projected area (m^2), supports_stacking."""
        configs = [c for o in self.objects for c in o.configurations]
        half = np.array([c.half_extents_m for c in configs], dtype=np.float64).reshape(-1, 2)
        return {
            "half_extents_m": half,
            "yaw_rad": np.array([c.yaw_rad for c in configs], dtype=np.float64),
            "projected_area_m2": 4.0 * half[:, 0] * half[:, 1],
            "supports_stacking": np.array([c.supports_stacking for c in configs], dtype=bool),
        }

    def ConfigurationOffsets(self) -> np.ndarray:
        """(n_objects + 1,) start of each object's rows in `ConfigurationTable()`."""
        return np.concatenate([[0], np.cumsum(self.NumConfigurations())])

    def StackingKey(self, object_index: int, configuration: int) -> tuple[int, int]:
        """The strict stacking order: i-on-r is allowed only if key(r, t) > key(i, j)."""
        area = self.objects[object_index].configurations[configuration].projected_area_m2
        return (int(np.rint(area / AREA_QUANTUM_M2)), int(object_index))

    def PlacedFootprints(self, rows: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """Placed footprints of direct candidates `rows` (all if None): centre p_xy (n, 2) m in
        the area frame, half extents (n, 2) m and yaw (n,) rad."""
        direct = self.direct if rows is None else self.direct.Subset(rows)
        table = self.ConfigurationTable()
        row = self.ConfigurationOffsets()[direct.object_index] + direct.configuration
        offsets = np.concatenate([[0], np.cumsum([len(a.locations_xy_m) for a in self.areas])])
        locations = np.array(
            [p for a in self.areas for p in a.locations_xy_m], dtype=np.float64
        ).reshape(-1, 2)
        centres = locations[offsets[direct.area_index] + direct.location]
        return centres, table["half_extents_m"][row], table["yaw_rad"][row]

    # ---- construction from named records ---------------------------------------------------
    @staticmethod
    def FromRecords(
        objects: Sequence[PlacementObject],
        areas: Sequence[PlacingArea],
        direct: Sequence[DirectCandidate] = (),
        stacked: Sequence[StackedCandidate] = (),
    ) -> PlacementProblem:
        """Builds a problem from candidates that name their objects and areas."""
        object_index = {o.name: i for i, o in enumerate(objects)}
        area_index = {a.name: r for r, a in enumerate(areas)}
        unknown = sorted(
            {c.object for c in direct if c.object not in object_index}
            | {c.object for c in stacked if c.object not in object_index}
            | {c.base for c in stacked if c.base not in object_index}
        )
        if unknown:
            raise ValueError(f"candidates name unknown objects {unknown}")
        unknown_areas = sorted({c.area for c in direct if c.area not in area_index})
        if unknown_areas:
            raise ValueError(f"candidates name unknown areas {unknown_areas}")
        d = DirectCandidates(
            object_index=[object_index[c.object] for c in direct],
            configuration=[c.configuration for c in direct],
            area_index=[area_index[c.area] for c in direct],
            location=[c.location for c in direct],
            stability=[c.stability for c in direct],
            preference=[c.preference for c in direct],
            carries_pile=[c.carries_pile for c in direct],
        )
        s = StackedCandidates(
            object_index=[object_index[c.object] for c in stacked],
            configuration=[c.configuration for c in stacked],
            base_object=[object_index[c.base] for c in stacked],
            base_configuration=[c.base_configuration for c in stacked],
            location=[c.location for c in stacked],
            stability=[c.stability for c in stacked],
            preference=[c.preference for c in stacked],
            carries_pile=[c.carries_pile for c in stacked],
        )
        return PlacementProblem(objects=tuple(objects), areas=tuple(areas), direct=d, stacked=s)

    # ---- validation --------------------------------------------------------------------------
    def _CheckObjectConfig(self, kind: str, i: np.ndarray, j: np.ndarray, what: str) -> None:
        n_objects = len(self.objects)
        bad = np.flatnonzero((i < 0) | (i >= n_objects))
        if len(bad):
            raise ValueError(
                f"{kind} candidates {bad[:5].tolist()}: field '{what}' refers to objects "
                f"{sorted(set(i[bad].tolist()))[:5]}, but there are {n_objects} objects"
            )
        n_configs = self.NumConfigurations()
        bad = np.flatnonzero((j < 0) | (j >= n_configs[i]))
        if len(bad):
            names = sorted({self.objects[k].name for k in i[bad]})
            raise ValueError(
                f"{kind} candidates {bad[:5].tolist()} refer to configurations that objects "
                f"{names} do not have"
            )

    def _CheckDirect(self) -> None:
        d = self.direct
        if len(d) == 0:
            return
        self._CheckObjectConfig("direct", d.object_index, d.configuration, "object_index")
        n_areas = len(self.areas)
        bad = np.flatnonzero((d.area_index < 0) | (d.area_index >= n_areas))
        if len(bad):
            raise ValueError(
                f"direct candidates {bad[:5].tolist()}: field 'area_index' is out of range "
                f"(there are {n_areas} areas)"
            )
        n_locations = np.array([len(a.locations_xy_m) for a in self.areas], dtype=np.int64)
        bad = np.flatnonzero((d.location < 0) | (d.location >= n_locations[d.area_index]))
        if len(bad):
            names = sorted({self.areas[r].name for r in d.area_index[bad]})
            raise ValueError(
                f"direct candidates {bad[:5].tolist()}: field 'location' is out of range for "
                f"areas {names}"
            )

    def _CheckStacked(self) -> None:
        s = self.stacked
        if len(s) == 0:
            return
        self._CheckObjectConfig("stacked", s.object_index, s.configuration, "object_index")
        self._CheckObjectConfig("stacked", s.base_object, s.base_configuration, "base_object")
        bad = np.flatnonzero(s.object_index == s.base_object)
        if len(bad):
            names = sorted({self.objects[k].name for k in s.object_index[bad]})
            raise ValueError(
                f"stacked candidates {bad[:5].tolist()} stack objects {names} on themselves"
            )


def _check_unique(names: list[str], kind: str) -> None:
    seen: set[str] = set()
    duplicates = sorted({n for n in names if n in seen or seen.add(n)})
    if duplicates:
        raise ValueError(f"{kind} names must be unique; repeated: {duplicates}")
