"""Candidate placements of an object on a base (an area, or another object when stacking).

A candidate is an object pose X_WO: one of the 24 configurations (the rotations of the cube group,
`CubeRotations()`, applied to the object's frame O) at a location sampled over the base, at the
height where the object, lowered from above, first touches the base cloud (Sec. V, VII-D and
footnote 8 of the paper).

Readings of the paper made here (the paper gives no more detail):

- The object cloud is given in its own frame O (points p_OP); the base cloud in the world W (p_WP).
  Configuration j places the object with R_WO = CubeRotations()[j]; index 0 is the identity.
- A location is the XY point under which the centroid of the rotated object goes. Locations: the
  plane is cut into `spacing_m` x `spacing_m` cells centred on a grid through the centre of the
  base's XY bounding box (so a base smaller than a cell gets its centre), and every cell holding
  base points gives one location: with `jitter=True` (the multi-object setting, "randomly
  sample l_i in about every 10 cm x 10 cm area") the XY of a base point drawn at random in that
  cell; with `jitter=False` (the denser grid of single-object experiments) the cell centre.
- Lowering: the base is rasterised into a height map of `column_size_m` columns (highest base
  point per column). Each object point falls in one column; the object rests where the first of
  its points meets the top of its column: z_offset = max_o (H[col(o)] - z_o). A location where no
  object point is over a base column has nothing to land on and is discarded.
- Penetration: the column test misses base points that are horizontally close to an object point
  but in a neighbouring column (sloped bottoms next to thin tines, rims). Every object point that
  is not clearly above the 3 x 3-column neighbourhood's top is checked exactly against the base
  points within `contact_radius_m` horizontally (k-d tree); a candidate with a base point above
  such an object point by more than `penetration_tolerance_m` penetrates the base and is
  discarded.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.ndimage import maximum_filter
from scipy.spatial import cKDTree

from drake_place.candidates.lowering_kernel import LowerOntoGrid
from drake_place.cloud import Cloud, CloudError

NUM_CONFIGURATIONS = 24


@lru_cache(maxsize=1)
def _cube_rotations() -> np.ndarray:
    rotations = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            R = np.zeros((3, 3))
            R[np.arange(3), perm] = signs
            if np.linalg.det(R) > 0:
                rotations.append(R)
    out = np.array(rotations)
    out.setflags(write=False)
    return out


def CubeRotations() -> np.ndarray:
    """Returns the 24 rotation matrices R (24, 3, 3) of the cube group (signed permutation
    matrices with determinant +1) in a fixed order; index 0 is the identity."""
    return _cube_rotations().copy()


def CheckedConfigurations(configurations: Sequence[int] | None) -> list[int]:
    """The configuration indices asked for (all 24 for None), checked to be in 0..23."""
    if configurations is None:
        configurations = range(NUM_CONFIGURATIONS)
    configurations = [int(j) for j in configurations]
    if any(not 0 <= j < NUM_CONFIGURATIONS for j in configurations):
        raise ValueError(f"configurations must be in 0..23, got {configurations}")
    return configurations


def DistinctConfigurations(
    object_cloud: Cloud,
    configurations: Sequence[int] | None = None,
    tolerance_m: float = 0.004,
    max_points: int = 600,
) -> list[int]:
    """The configurations (of `configurations`, default all 24) that give distinct shapes: a
    configuration whose rotated cloud, centred, coincides with that of an earlier one (the 95th
    percentile of the nearest-point distances, both ways, below `tolerance_m`) is a symmetric
    duplicate (a can turned about its axis, a plate face down when only its rim was seen): it
    has the same footprint and the same features, so one of them is enough. The comparison uses
    an evenly strided subset of at most `max_points` points."""
    configurations = CheckedConfigurations(configurations)
    object_cloud.require_valid("object cloud")
    xyz = object_cloud.xyz[:: max(1, len(object_cloud) // max_points)]
    xyz = xyz - xyz.mean(axis=0)
    rotations = _cube_rotations()
    kept: list[tuple[int, np.ndarray, cKDTree]] = []
    for j in configurations:
        p = xyz @ rotations[j].T
        tree = cKDTree(p)
        if not any(
            np.percentile(tree_k.query(p)[0], 95) < tolerance_m
            and np.percentile(tree.query(p_k)[0], 95) < tolerance_m
            for _, p_k, tree_k in kept
            if np.allclose(np.ptp(p_k, axis=0), np.ptp(p, axis=0), atol=tolerance_m)
        ):
            kept.append((j, p, tree))
    return [j for j, _, _ in kept]


def MakeTransform(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Returns the 4x4 homogeneous transform with rotation R (3x3) and translation p (3,)."""
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def TransformPoints(X_WO: np.ndarray, p_O: np.ndarray) -> np.ndarray:
    """p_W (n, m, 3): the points p_O (m, 3) at each of the poses X_WO (n, 4, 4), as one matrix
    product (a batched einsum is several times slower for many points); a transposed view."""
    n, m = len(X_WO), len(p_O)
    # M[j, (k, i)] = R_k[i, j], so (p_O M)[q, (k, i)] = (R_k p_q)[i].
    M = np.ascontiguousarray(X_WO[:, :3, :3].transpose(2, 0, 1)).reshape(3, 3 * n)
    p_W = (p_O @ M).reshape(m, n, 3)
    p_W += X_WO[None, :, :3, 3]
    return p_W.transpose(1, 0, 2)


def InvertTransform(X_AB: np.ndarray) -> np.ndarray:
    """Returns X_BA for a rigid 4x4 transform X_AB (or a stack (..., 4, 4) of them)."""
    X_AB = np.asarray(X_AB, dtype=np.float64)
    R_T = np.swapaxes(X_AB[..., :3, :3], -1, -2)
    X_BA = np.zeros_like(X_AB)
    X_BA[..., :3, :3] = R_T
    X_BA[..., :3, 3] = -np.einsum("...ij,...j->...i", R_T, X_AB[..., :3, 3])
    X_BA[..., 3, 3] = 1.0
    return X_BA


@dataclass(frozen=True)
class Candidate:
    """One candidate placement of object `object_index` on base `base_index`."""

    object_index: int
    base_index: int
    configuration: int  # 0..23, index into CubeRotations().
    X_WO: np.ndarray  # (4, 4) pose of the object frame O in the world W (metres).
    X_BO: np.ndarray  # (4, 4) pose of O in the base frame B.


@dataclass(frozen=True)
class CandidateSet:
    """Candidate placements of one object on one base, as arrays (one row per candidate)."""

    object_index: int
    base_index: int
    X_WB: np.ndarray  # (4, 4) pose of the base frame B in W.
    configuration: np.ndarray  # (n,) int, 0..23.
    X_WO: np.ndarray  # (n, 4, 4) object poses in W (metres).
    n_sampled: int = 0  # configurations x locations tried, before discarding.
    n_penetrating: int = 0  # discarded because they penetrate the base.
    X_BO: np.ndarray = field(init=False, repr=False)  # (n, 4, 4) object poses in B.

    def __post_init__(self) -> None:
        X_WB = np.asarray(self.X_WB, dtype=np.float64)
        X_WO = np.asarray(self.X_WO, dtype=np.float64).reshape(-1, 4, 4)
        configuration = np.asarray(self.configuration, dtype=np.int64).reshape(-1)
        if X_WB.shape != (4, 4):
            raise ValueError(f"X_WB must be 4x4, got {X_WB.shape}")
        if len(configuration) != len(X_WO):
            raise ValueError(f"{len(configuration)} configurations for {len(X_WO)} poses X_WO")
        object.__setattr__(self, "X_WB", X_WB)
        object.__setattr__(self, "X_WO", X_WO)
        object.__setattr__(self, "configuration", configuration)
        object.__setattr__(self, "X_BO", InvertTransform(X_WB)[None] @ X_WO)

    def __len__(self) -> int:
        return len(self.X_WO)

    def __getitem__(self, i: int) -> Candidate:
        return Candidate(
            object_index=self.object_index,
            base_index=self.base_index,
            configuration=int(self.configuration[i]),
            X_WO=self.X_WO[i],
            X_BO=self.X_BO[i],
        )

    def __iter__(self) -> Iterator[Candidate]:
        return (self[i] for i in range(len(self)))

    def select(self, mask_or_indices: np.ndarray) -> CandidateSet:
        """Returns the candidates of the given boolean mask or indices."""
        pick = np.asarray(mask_or_indices)
        return CandidateSet(
            object_index=self.object_index,
            base_index=self.base_index,
            X_WB=self.X_WB,
            configuration=self.configuration[pick],
            X_WO=self.X_WO[pick],
            n_sampled=self.n_sampled,
            n_penetrating=self.n_penetrating,
        )


def SampleLocations(base_cloud: Cloud, *, spacing_m: float, jitter: bool, seed: int) -> np.ndarray:
    """Returns (L, 2) XY locations in W over the base: one per `spacing_m` square cell (cells
    centred on a grid through the centre of the base's XY bounding box) that holds base points:
    a random base point's XY when `jitter`, else the cell centre. Deterministic for a seed."""
    base_cloud.require_valid("base cloud")
    if not spacing_m > 0:
        raise ValueError(f"spacing_m must be positive, got {spacing_m}")
    xy = base_cloud.xyz[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    # Cells centred on a grid through the centre of the base's XY bounding box.
    origin = 0.5 * (lo + hi) - spacing_m * (np.floor(0.5 * (hi - lo) / spacing_m + 0.5) + 0.5)
    cells = np.floor((xy - origin) / spacing_m).astype(np.int64)
    width = cells[:, 1].max() + 1
    cell_id = cells[:, 0] * width + cells[:, 1]
    unique_ids, inverse = np.unique(cell_id, return_inverse=True)
    if not jitter:
        ij = np.stack([unique_ids // width, unique_ids % width], axis=1)
        return origin + (ij + 0.5) * spacing_m
    rng = np.random.default_rng(seed)
    # A uniformly random member of every cell: the point with the smallest random key.
    keys = rng.random(len(xy))
    order = np.lexsort((keys, inverse))
    first = np.searchsorted(inverse[order], np.arange(len(unique_ids)))
    return xy[order[first]]


@dataclass(frozen=True)
class _HeightMap:
    origin: np.ndarray  # (2,) XY of the corner of column (0, 0), metres.
    column_size_m: float
    top: np.ndarray  # (nx, ny) highest base z per column; -inf where empty.
    top_3x3: np.ndarray  # (nx, ny) highest base z over the 3 x 3 neighbourhood.

    def FlatIndex(self, xy: np.ndarray) -> np.ndarray:
        """The flat column index of each point xy (..., 2), clamped to the map (points outside
        read its outermost ring, empty in both tables by construction)."""
        nx, ny = self.top.shape
        i = np.clip(
            ((xy[..., 0] - self.origin[0]) / self.column_size_m).astype(np.int64), 0, nx - 1
        )
        j = np.clip(
            ((xy[..., 1] - self.origin[1]) / self.column_size_m).astype(np.int64), 0, ny - 1
        )
        return i * ny + j

    def Lookup(self, xy: np.ndarray, table: np.ndarray) -> np.ndarray:
        """The table's value in the column of each point xy (..., 2); -inf outside the map."""
        return table.reshape(-1).take(self.FlatIndex(xy))


def _MakeHeightMap(base_xyz: np.ndarray, column_size_m: float) -> _HeightMap:
    # Two empty rings of columns around the base: the lookups clamp to them outside the map.
    origin = base_xyz[:, :2].min(axis=0) - 2 * column_size_m
    ij = np.floor((base_xyz[:, :2] - origin) / column_size_m).astype(np.int64)
    shape = tuple(ij.max(axis=0) + 3)
    top = np.full(shape, -np.inf)
    np.maximum.at(top, (ij[:, 0], ij[:, 1]), base_xyz[:, 2])
    top_3x3 = maximum_filter(top, size=3, mode="constant", cval=-np.inf)
    return _HeightMap(origin, column_size_m, top, top_3x3)


@dataclass(frozen=True)
class _DiskBuckets:
    """The base points bucketed in square XY cells of side `radius_m`, so that every base point
    within `radius_m` horizontally of a point lies in the 3 x 3 cells around it."""

    origin: np.ndarray  # (2,) XY of the corner of cell (0, 0).
    radius_m: float
    shape: tuple[int, int]
    xyz: np.ndarray  # (n, 3) base points sorted by cell.
    starts: np.ndarray  # (nx * ny + 1,) start of each cell in `xyz`.

    def HighestAbove(self, q: np.ndarray, owner: np.ndarray, n_owners: int, tolerance_m: float):
        """(n_owners,) bool: whether some base point within `radius_m` horizontally of a query
        point q (k, 3) lies above it by more than `tolerance_m`, per owner (k,) of the points."""
        hit = np.zeros(n_owners, dtype=bool)
        if not len(q):
            return hit
        nx, ny = self.shape
        cell = np.floor((q[:, :2] - self.origin) / self.radius_m).astype(np.int64)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                i, j = cell[:, 0] + di, cell[:, 1] + dj
                valid = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
                key = np.where(valid, i * ny + j, 0)
                begin = self.starts[key]
                length = np.where(valid, self.starts[key + 1] - begin, 0)
                total = int(length.sum())
                if not total:
                    continue
                query = np.repeat(np.arange(len(q)), length)
                position = np.repeat(begin - (np.cumsum(length) - length), length) + np.arange(
                    total
                )
                b, p = self.xyz[position], q[query]
                d2 = (b[:, 0] - p[:, 0]) ** 2 + (b[:, 1] - p[:, 1]) ** 2
                above = (d2 <= self.radius_m**2) & (b[:, 2] > p[:, 2] + tolerance_m)
                hit[owner[query[above]]] = True
        return hit


def _MakeDiskBuckets(base_xyz: np.ndarray, radius_m: float) -> _DiskBuckets:
    origin = base_xyz[:, :2].min(axis=0) - radius_m
    ij = np.floor((base_xyz[:, :2] - origin) / radius_m).astype(np.int64)
    shape = (int(ij[:, 0].max()) + 2, int(ij[:, 1].max()) + 2)
    key = ij[:, 0] * shape[1] + ij[:, 1]
    order = np.argsort(key, kind="stable")
    starts = np.searchsorted(key[order], np.arange(shape[0] * shape[1] + 1))
    return _DiskBuckets(origin, radius_m, shape, base_xyz[order], starts)


@dataclass(frozen=True)
class BaseSurface:
    """What lowering and the penetration test need of a base cloud (points in W), computed once
    per base and reused for every object placed on it: its height map of `column_size_m`
    columns and its points bucketed for the contact-radius test."""

    height_map: _HeightMap = field(repr=False)
    buckets: _DiskBuckets = field(repr=False)

    @staticmethod
    def Make(
        base_cloud: Cloud, column_size_m: float = 0.005, contact_radius_m: float | None = None
    ) -> BaseSurface:
        base_cloud.require_valid("base cloud")
        if not column_size_m > 0:
            raise ValueError(f"column_size_m must be positive, got {column_size_m}")
        contact_radius_m = column_size_m if contact_radius_m is None else contact_radius_m
        if not 0 < contact_radius_m <= column_size_m:
            raise ValueError(
                f"contact_radius_m must be in (0, column_size_m = {column_size_m}], "
                f"got {contact_radius_m}"
            )
        return BaseSurface(
            _MakeHeightMap(base_cloud.xyz, column_size_m),
            _MakeDiskBuckets(base_cloud.xyz, contact_radius_m),
        )


def _LowerOnto(
    p_rotated: np.ndarray, locations: np.ndarray, height_map: _HeightMap, tolerance_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Returns (L, 3) translations p_WO putting the centroid of the rotated object points
    p_rotated (n, 3) over each XY location (L, 2), lowered onto the height map (z is NaN where
    no object point is over a base column), and an (L, n) mask of the points that are lower
    than a neighbouring column's top by more than `tolerance_m` (the only ones a base point
    within one column can penetrate)."""
    shift_xy = locations - p_rotated[:, :2].mean(axis=0)
    index = height_map.FlatIndex(p_rotated[None, :, :2] + shift_xy[:, None, :])
    top = height_map.top.reshape(-1).take(index)
    with np.errstate(invalid="ignore"):
        z = np.max(top - p_rotated[None, :, 2], axis=1)
    z[~np.isfinite(z)] = np.nan
    with np.errstate(invalid="ignore"):
        low = p_rotated[None, :, 2] + z[:, None] < (
            height_map.top_3x3.reshape(-1).take(index) - tolerance_m
        )
    return np.column_stack([shift_xy, z]), low


def _LowerOntoGrid(
    p_rotated: np.ndarray,
    whole: np.ndarray,
    fraction: np.ndarray,
    shift_xy: np.ndarray,
    surface: BaseSurface,
    tolerance_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Lowering and the penetration test for shifts (L, 2) that share one offset `fraction`
    (2,) within a column, `whole` (L, 2) columns apart (a regular grid whose spacing is a whole
    number of columns): the object's points then fall into one pattern of columns, moved by
    whole columns, so lowering needs only each column's lowest point, and only the points of
    columns whose lowest point is low are tested (`lowering_kernel.LowerOntoGrid`). Returns the
    heights z (L,) (NaN: nothing below) and whether each candidate penetrates the base."""
    height_map, buckets = surface.height_map, surface.buckets
    z = np.empty(len(whole))
    penetrates = np.empty(len(whole), dtype=bool)
    LowerOntoGrid(
        np.ascontiguousarray(p_rotated),
        height_map.column_size_m,
        np.asarray(fraction, dtype=np.float64),
        np.ascontiguousarray(whole),
        np.ascontiguousarray(shift_xy),
        height_map.top,
        height_map.top_3x3,
        tolerance_m,
        buckets.xyz,
        buckets.starts,
        buckets.origin,
        buckets.radius_m,
        buckets.shape[0],
        buckets.shape[1],
        z,
        penetrates,
    )
    return z, penetrates


def _ColumnShifts(shift_xy: np.ndarray, height_map: _HeightMap):
    """(whole (L, 2), fraction (2,)) when every shift (L, 2) has the same offset within a column
    (to 1e-6 of a column): shift = origin + column_size * (whole + fraction); else None."""
    u = (shift_xy - height_map.origin) / height_map.column_size_m
    fraction = u[0] - np.floor(u[0])
    whole = np.round(u - fraction)
    if not len(u) or np.max(np.abs(u - fraction - whole)) > 1e-6:
        return None
    return whole.astype(np.int64), fraction


def _LowerAndTest(
    p_rotated: np.ndarray, locations: np.ndarray, surface: BaseSurface, tolerance_m: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """The rotated object (points p_rotated (n, 3)) centred over each XY location (L, 2) and
    lowered onto the base: the translations p_WO (L, 3), the indices of the locations where it
    lands without penetrating the base (no base point within the contact radius of a point
    lower than a neighbouring column's top above it by more than `tolerance_m`), and how many
    of the landing ones penetrate."""
    height_map = surface.height_map
    shift_xy = locations - p_rotated[:, :2].mean(axis=0)
    shifts = _ColumnShifts(shift_xy, height_map)
    if shifts is None:
        p_WO, low = _LowerOnto(p_rotated, locations, height_map, tolerance_m)
        candidate, point = np.nonzero(low & np.isfinite(p_WO[:, 2])[:, None])
        q = p_rotated[point] + p_WO[candidate]
        penetrates = surface.buckets.HighestAbove(q, candidate, len(p_WO), tolerance_m)
    else:
        z, penetrates = _LowerOntoGrid(p_rotated, *shifts, shift_xy, surface, tolerance_m)
        p_WO = np.column_stack([shift_xy, z])
    landed = np.isfinite(p_WO[:, 2])
    keep = np.flatnonzero(landed & ~penetrates)
    return p_WO, keep, int(np.count_nonzero(landed & penetrates))


def SamplePlacements(
    object_cloud: Cloud,
    base_cloud: Cloud,
    *,
    seed: int,
    X_WB: np.ndarray | None = None,
    spacing_m: float = 0.10,
    jitter: bool = True,
    configurations: Sequence[int] | None = None,
    column_size_m: float = 0.005,
    contact_radius_m: float | None = None,
    penetration_tolerance_m: float = 0.001,
    object_index: int = 0,
    base_index: int = 0,
    surface: BaseSurface | None = None,
) -> CandidateSet:
    """Samples candidate placements of `object_cloud` (points in its frame O) on `base_cloud`
    (points in W; its frame B is at X_WB, identity by default).

    For each configuration in `configurations` (default all 24) and each location of
    `SampleLocations(base_cloud, spacing_m, jitter, seed)`, the rotated object is centred over
    the location and lowered until it first touches the base's height map (columns of
    `column_size_m`); candidates with nothing below, or penetrating the base (a base point
    within `contact_radius_m`, default `column_size_m`, horizontally of an object point and more
    than `penetration_tolerance_m` above it), are discarded. `surface` (BaseSurface.Make of the
    same cloud and sizes) saves recomputing the base's height map when many objects go on one
    base. Deterministic for a given seed."""
    object_cloud.require_valid("object cloud")
    if surface is None:
        surface = BaseSurface.Make(base_cloud, column_size_m, contact_radius_m)
    configurations = CheckedConfigurations(configurations)
    X_WB = np.eye(4) if X_WB is None else np.asarray(X_WB, dtype=np.float64)
    locations = SampleLocations(base_cloud, spacing_m=spacing_m, jitter=jitter, seed=seed)
    rotations = _cube_rotations()
    poses, configs, n_penetrating = [], [], 0
    for j in configurations:
        p_rotated = object_cloud.xyz @ rotations[j].T
        # The compiled grid path takes every location at once; the array path goes in chunks.
        on_grid = _ColumnShifts(locations - p_rotated[:, :2].mean(axis=0), surface.height_map)
        chunk = len(locations) if on_grid is not None else max(1, 500_000 // len(object_cloud))
        for start in range(0, len(locations), chunk):
            p_WO, keep, penetrating = _LowerAndTest(
                p_rotated, locations[start : start + chunk], surface, penetration_tolerance_m
            )
            n_penetrating += penetrating
            X = np.tile(np.eye(4), (len(keep), 1, 1))
            X[:, :3, :3] = rotations[j]
            X[:, :3, 3] = p_WO[keep]
            poses.append(X)
            configs.append(np.full(len(keep), j))
    if not sum(len(c) for c in configs):
        raise CloudError("no candidate placement: the object never lands on the base cloud")
    return CandidateSet(
        object_index=object_index,
        base_index=base_index,
        X_WB=X_WB,
        configuration=np.concatenate(configs),
        X_WO=np.concatenate(poses),
        n_sampled=len(configurations) * len(locations),
        n_penetrating=n_penetrating,
    )


def LowerPoses(
    object_cloud: Cloud,
    X_WO: np.ndarray,
    base_cloud: Cloud,
    column_size_m: float = 0.005,
    max_shift_m: float | None = None,
) -> np.ndarray:
    """The poses X_WO (n, 4, 4) of the object (points in its frame O) moved straight up or down
    until the object first touches the base cloud's height map (columns of `column_size_m`), as
    SamplePlacements lowers its candidates; a pose with no base under the object, or one that
    would move more than `max_shift_m` (what holds it up was not seen), is kept."""
    object_cloud.require_valid("object cloud")
    surface = SettleSurface(base_cloud, column_size_m)
    max_shift_m = np.inf if max_shift_m is None else max_shift_m
    return SettlePoses(object_cloud.xyz, X_WO, surface, max_shift_m=max_shift_m)


class SettleSurface:
    """A base's height map for `SettlePoses`, made once per base (`column_size_m` columns)."""

    def __init__(self, base_cloud: Cloud, column_size_m: float = 0.003):
        base_cloud.require_valid("base cloud")
        self.height_map = _MakeHeightMap(base_cloud.xyz, column_size_m)


def SettlePoses(
    object_xyz_O: np.ndarray,
    X_WO: np.ndarray,
    surface: SettleSurface,
    max_shift_m: float = 0.02,
    chunk_points: int = 2_000_000,
) -> np.ndarray:
    """The poses X_WO (n, 4, 4) moved straight up or down until the object's points (m, 3, in O)
    first touch the base's height map (`LowerPoses` with the map made once); a pose with
    no base under it, or one that would move more than `max_shift_m`, is kept as it was."""
    X = np.array(X_WO, dtype=np.float64).reshape(-1, 4, 4)
    p_O = np.asarray(object_xyz_O, dtype=np.float64)
    step = max(1, chunk_points // max(len(p_O), 1))
    height_map = surface.height_map
    for first in range(0, len(X), step):
        part = X[first : first + step]
        p_W = TransformPoints(part, p_O)
        top = height_map.Lookup(p_W[..., :2], height_map.top)
        with np.errstate(invalid="ignore"):
            dz = np.max(top - p_W[..., 2], axis=1)
        move = np.isfinite(dz) & (np.abs(dz) <= max_shift_m)
        part[move, 2, 3] += dz[move]
    return X
