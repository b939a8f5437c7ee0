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


def MakeTransform(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Returns the 4x4 homogeneous transform with rotation R (3x3) and translation p (3,)."""
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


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

    def Lookup(self, xy: np.ndarray, table: np.ndarray) -> np.ndarray:
        """The table's value in the column of each point xy (..., 2); -inf outside the map
        (points outside read its outermost ring, empty in both tables by construction)."""
        nx, ny = table.shape
        i = np.clip(
            ((xy[..., 0] - self.origin[0]) / self.column_size_m).astype(np.int64), 0, nx - 1
        )
        j = np.clip(
            ((xy[..., 1] - self.origin[1]) / self.column_size_m).astype(np.int64), 0, ny - 1
        )
        return table.reshape(-1).take(i * ny + j)


def _MakeHeightMap(base_xyz: np.ndarray, column_size_m: float) -> _HeightMap:
    # Two empty rings of columns around the base: the lookups clamp to them outside the map.
    origin = base_xyz[:, :2].min(axis=0) - 2 * column_size_m
    ij = np.floor((base_xyz[:, :2] - origin) / column_size_m).astype(np.int64)
    shape = tuple(ij.max(axis=0) + 3)
    top = np.full(shape, -np.inf)
    np.maximum.at(top, (ij[:, 0], ij[:, 1]), base_xyz[:, 2])
    top_3x3 = maximum_filter(top, size=3, mode="constant", cval=-np.inf)
    return _HeightMap(origin, column_size_m, top, top_3x3)


def _Penetrates(
    p_WO: np.ndarray,
    base_xyz: np.ndarray,
    base_xy_tree: cKDTree,
    contact_radius_m: float,
    tolerance_m: float,
) -> bool:
    """True when a base point within `contact_radius_m` horizontally of an object point p_WO
    (k, 3) lies above it by more than `tolerance_m`."""
    for p, near in zip(
        p_WO, base_xy_tree.query_ball_point(p_WO[:, :2], contact_radius_m), strict=True
    ):
        if near and base_xyz[near, 2].max() > p[2] + tolerance_m:
            return True
    return False


def _LowerOnto(
    p_rotated: np.ndarray, locations: np.ndarray, height_map: _HeightMap, tolerance_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Returns (L, 3) translations p_WO putting the centroid of the rotated object points
    p_rotated (n, 3) over each XY location (L, 2), lowered onto the height map (z is NaN where
    no object point is over a base column), and an (L, n) mask of the points that are lower
    than a neighbouring column's top by more than `tolerance_m` (the only ones a base point
    within one column can penetrate)."""
    shift_xy = locations - p_rotated[:, :2].mean(axis=0)
    placed_xy = p_rotated[None, :, :2] + shift_xy[:, None, :]
    top = height_map.Lookup(placed_xy, height_map.top)
    with np.errstate(invalid="ignore"):
        z = np.max(top - p_rotated[None, :, 2], axis=1)
    z[~np.isfinite(z)] = np.nan
    with np.errstate(invalid="ignore"):
        low = p_rotated[None, :, 2] + z[:, None] < (
            height_map.Lookup(placed_xy, height_map.top_3x3) - tolerance_m
        )
    return np.column_stack([shift_xy, z]), low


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
) -> CandidateSet:
    """Samples candidate placements of `object_cloud` (points in its frame O) on `base_cloud`
    (points in W; its frame B is at X_WB, identity by default).

    For each configuration in `configurations` (default all 24) and each location of
    `SampleLocations(base_cloud, spacing_m, jitter, seed)`, the rotated object is centred over
    the location and lowered until it first touches the base's height map (columns of
    `column_size_m`); candidates with nothing below, or penetrating the base (a base point within
    `contact_radius_m`, default `column_size_m`, horizontally of an object point and more than
    `penetration_tolerance_m` above it), are discarded. Deterministic for a given seed."""
    object_cloud.require_valid("object cloud")
    base_cloud.require_valid("base cloud")
    if not column_size_m > 0:
        raise ValueError(f"column_size_m must be positive, got {column_size_m}")
    contact_radius_m = column_size_m if contact_radius_m is None else contact_radius_m
    if not 0 < contact_radius_m <= column_size_m:
        raise ValueError(
            f"contact_radius_m must be in (0, column_size_m = {column_size_m}], "
            f"got {contact_radius_m}"
        )
    configurations = CheckedConfigurations(configurations)
    X_WB = np.eye(4) if X_WB is None else np.asarray(X_WB, dtype=np.float64)

    locations = SampleLocations(base_cloud, spacing_m=spacing_m, jitter=jitter, seed=seed)
    base_xyz = base_cloud.xyz
    height_map = _MakeHeightMap(base_xyz, column_size_m)
    base_xy_tree = cKDTree(base_xyz[:, :2])
    rotations = _cube_rotations()
    poses, configs, n_penetrating = [], [], 0
    chunk = max(1, 500_000 // len(object_cloud))
    for j in configurations:
        p_rotated = object_cloud.xyz @ rotations[j].T
        for start in range(0, len(locations), chunk):
            p_WO, low = _LowerOnto(
                p_rotated, locations[start : start + chunk], height_map, penetration_tolerance_m
            )
            for p, low_points in zip(p_WO, low, strict=True):
                if not np.isfinite(p[2]):
                    continue  # Nothing under the object.
                if low_points.any() and _Penetrates(
                    p_rotated[low_points] + p,
                    base_xyz,
                    base_xy_tree,
                    contact_radius_m,
                    penetration_tolerance_m,
                ):
                    n_penetrating += 1
                    continue
                poses.append(MakeTransform(rotations[j], p))
                configs.append(j)
    if not poses:
        raise CloudError("no candidate placement: the object never lands on the base cloud")
    return CandidateSet(
        object_index=object_index,
        base_index=base_index,
        X_WB=X_WB,
        configuration=np.array(configs),
        X_WO=np.array(poses),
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
    base_cloud.require_valid("base cloud")
    X_WO = np.array(X_WO, dtype=np.float64).reshape(-1, 4, 4)
    height_map = _MakeHeightMap(base_cloud.xyz, column_size_m)
    for X in X_WO:
        p_WP = object_cloud.xyz @ X[:3, :3].T + X[:3, 3]
        top = height_map.Lookup(p_WP[:, :2], height_map.top)
        with np.errstate(invalid="ignore"):
            dz = np.max(top - p_WP[:, 2])
        if np.isfinite(dz) and (max_shift_m is None or abs(dz) <= max_shift_m):
            X[2, 3] += dz
    return X_WO
