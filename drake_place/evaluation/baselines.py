"""The paper's heuristic baselines, as scores over candidates (higher is better).

Every baseline returns one score per candidate; candidates with equal scores are in random order,
and the metrics take the expectation over that order (see `metrics`), so a baseline that cannot
tell candidates apart is exactly chance and no baseline needs a seed.

Stability baselines (Table II, Sec. VI-C; Table V, Sec. VIII-B) score candidate placements
X_WO of an object whose cloud (or model surface) is `points_O` in its frame O:
- `ChanceScores`, `FlatSurfaceUprightScores`, `LowestPointScores` (Table II),
- `VerticalScores`, `HorizontalScores` (Table V),
- `StablePoseScores` with `TrimeshStablePoses`: trimesh's quasi-static stable poses of the
  object's convex hull on a plane, an extra, independent baseline for flat surfaces (N/A on other
  areas).

Semantic baselines (Table VI, Sec. VIII-C) score the placing areas of one object:
- `ChanceScores`, `TableScores`, `SizeScores`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.math import RollPitchYaw

DOWN_W = np.array([0.0, 0.0, -1.0])


def ChanceScores(n: int) -> np.ndarray:
    """Chance (Sec. VI-C, VIII-B, VIII-C): "the location and orientation is randomly sampled
    within the bounding box of the area and guaranteed to be collision-free" / "valid placements
    are randomly chosen from the samples" / "the best area is chosen by chance". Every candidate
    alike: a uniformly random ranking."""
    return np.zeros(int(n))


def UprightAxis_O(rest_rpy_deg: Sequence[float]) -> np.ndarray:
    """The object-frame axis that points up when the object rests on a table in its pre-defined
    upright pose (`rest_rpy_deg`, roll-pitch-yaw of O in W, degrees)."""
    R_WO = RollPitchYaw(np.deg2rad(np.asarray(rest_rpy_deg, dtype=float))).ToRotationMatrix()
    return R_WO.matrix().T @ np.array([0.0, 0.0, 1.0])


def FlatSurfaceUprightScores(
    R_WO: np.ndarray, upright_axis_O: np.ndarray, area_is_flat: bool
) -> np.ndarray:
    """Flat-surface-upright rule (Sec. VI-C): "objects would be placed with pre-defined upright
    orientation on the surface. When no flat surface can be found, a random placement would be
    picked." On a flat area, a candidate scores the cosine between its upright axis and the world
    vertical (1 when upright); on any other area, every candidate alike (random). Whether an area
    is flat is the caller's flat-surface detector (our library marks flat areas with a surface
    height; the paper notes this heuristic "uses more information than our method")."""
    R_WO = np.asarray(R_WO).reshape(-1, 3, 3)
    if not area_is_flat:
        return ChanceScores(len(R_WO))
    a_W = R_WO @ (np.asarray(upright_axis_O, dtype=float) / np.linalg.norm(upright_axis_O))
    return a_W[:, 2]


def _rotated_extents(R_WO: np.ndarray, points_O: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per candidate: the lowest z of the rotated points, and their x, y, z extents."""
    R_WO = np.asarray(R_WO).reshape(-1, 3, 3)
    points_O = np.asarray(points_O, dtype=float)
    keys = np.round(R_WO.reshape(len(R_WO), 9), 6)
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    lowest, extents = np.empty(len(unique)), np.empty((len(unique), 3))
    for u, key in enumerate(unique):
        p_W = points_O @ key.reshape(3, 3).T
        lowest[u] = p_W[:, 2].min()
        extents[u] = np.ptp(p_W, axis=0)
    inverse = np.asarray(inverse).ravel()
    return lowest[inverse], extents[inverse]


def LowestPointScores(X_WO: np.ndarray, points_O: np.ndarray) -> np.ndarray:
    """Finding the lowest placing point (Sec. VI-C): "for many placing areas, such as dish-racks
    or containers, a lower placing point often gives more stability. Therefore, this heuristic
    rule chooses the placing point with the lowest height." A candidate scores minus the height of
    the object's lowest point once placed."""
    X_WO = np.asarray(X_WO).reshape(-1, 4, 4)
    lowest, _ = _rotated_extents(X_WO[:, :3, :3], points_O)
    return -(X_WO[:, 2, 3] + lowest)


def IsVertical(R_WO: np.ndarray, points_O: np.ndarray) -> np.ndarray:
    """Whether each placed object is vertical, "the height is greater than the width": its
    vertical extent exceeds the width of its footprint, taken as the side of the square of the
    same area as its horizontal bounding box, sqrt(extent_x * extent_y) (so that a standing
    plate, a standing pen and an upright mug are vertical, and lying ones are not)."""
    _, extents = _rotated_extents(R_WO, points_O)
    return extents[:, 2] > np.sqrt(extents[:, 0] * extents[:, 1])


def VerticalScores(R_WO: np.ndarray, points_O: np.ndarray) -> np.ndarray:
    """Vertical placing (Sec. VIII-B): "placements are chosen randomly from samples where the
    object is vertical (the height is greater than the width)". 1 when vertical, else 0."""
    return IsVertical(R_WO, points_O).astype(float)


def HorizontalScores(R_WO: np.ndarray, points_O: np.ndarray) -> np.ndarray:
    """Horizontal placing (Sec. VIII-B): "placements are chosen where the object is horizontal
    (opposed to 'vertical')". 1 when not vertical, else 0."""
    return 1.0 - VerticalScores(R_WO, points_O)


def TrimeshStablePoses(
    points_O: np.ndarray, centre_of_mass_O: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """`trimesh.poses.compute_stable_poses` of the convex hull of the object's points: the
    quasi-static resting poses on a plane (4x4 transforms of the object) and their probabilities.
    `centre_of_mass_O` defaults to the hull's centroid."""
    import trimesh

    hull = trimesh.convex.convex_hull(np.asarray(points_O, dtype=float))
    com = None if centre_of_mass_O is None else np.asarray(centre_of_mass_O, dtype=float)
    transforms, probabilities = trimesh.poses.compute_stable_poses(hull, center_mass=com)
    return np.asarray(transforms), np.asarray(probabilities)


def StablePoseScores(
    R_WO: np.ndarray,
    transforms: np.ndarray,
    probabilities: np.ndarray,
    sigma_deg: float = 15.0,
) -> np.ndarray:
    """A candidate's closeness to trimesh's stable poses on a flat surface, weighted by their
    probability: max_k p_k exp(-theta_k^2 / (2 sigma^2)), where theta_k is the angle between the
    candidate's downward direction in the object frame, R_WO^T (0, 0, -1), and stable pose k's
    (rotations about the vertical do not change a resting pose)."""
    R_WO = np.asarray(R_WO).reshape(-1, 3, 3)
    d_O = np.einsum("nji,j->ni", R_WO, DOWN_W)
    d_k = np.array([np.asarray(T)[:3, :3].T @ DOWN_W for T in transforms]).reshape(-1, 3)
    if len(d_k) == 0:
        return ChanceScores(len(R_WO))
    theta = np.arccos(np.clip(d_O @ d_k.T, -1.0, 1.0))
    sigma = np.deg2rad(sigma_deg)
    return np.max(np.asarray(probabilities)[None, :] * np.exp(-(theta**2) / (2 * sigma**2)), axis=1)


def TableScores(area_kinds: Sequence[str], table_kind: str = "flat_surface") -> np.ndarray:
    """Table (Sec. VIII-C): the best area is chosen "if it is a table (many of objects in our
    dataset can be placed on table)". 1 for tables (our `flat_surface` kind), else 0."""
    return np.array([kind == table_kind for kind in area_kinds], dtype=float)


def CanCover(object_extents: Sequence[float], area_extents_xy: Sequence[float]) -> bool:
    """Whether an area's horizontal bounding box can hold the object's footprint in one of its
    axis-aligned orientations: the object's two smallest extents fit the area's two horizontal
    extents (both sorted)."""
    o = np.sort(np.asarray(object_extents, dtype=float))[:2]
    a = np.sort(np.asarray(area_extents_xy, dtype=float)[:2])
    return bool(np.all(o <= a))


def SizeScores(object_extents: Sequence[float], areas_extents_xy: np.ndarray) -> np.ndarray:
    """Size (Sec. VIII-C): the best area is chosen "by its size (whether the area can cover the
    object or not)". 1 for each area whose footprint can hold the object (`CanCover`), else 0."""
    return np.array([CanCover(object_extents, a) for a in np.asarray(areas_extents_xy)], float)
