"""The stability features computed directly, one candidate at a time, with k-d trees.

This is the reference for `stability_features.ComputeStabilityFeatures`: it follows the
definitions in that module's docstring as plainly as possible (exact convex hulls with qhull,
exact nearest-neighbour distances), at a few hundred candidates per second. Tests check that the
fast path agrees with it; the benchmark reports the fast path's speed against it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from drake_place.cloud import Cloud
from drake_place.features.stability_definitions import (
    CagingZones,
    ColumnIndex,
    ContactCount,
    HeightCells,
    HistogramBins,
    Hull2d,
    MakeObjectGeometry,
    ObjectGeometry,
    PlacementFrame,
    RatioHistogram,
    RequireObjectCloud,
    RequirePoses,
    SignedDistanceToHull,
)
from drake_place.features.stability_features import StabilityParams


def NaiveStabilityFeatures(
    object_cloud: Cloud,
    base_cloud: Cloud,
    X_WO: np.ndarray,
    *,
    kind: str = "single",
    params: StabilityParams | None = None,
) -> np.ndarray:
    """Stability features (n, D) of the object (points in its frame O) placed at each X_WO
    (4x4 or (n, 4, 4)) on the base cloud (points in W)."""
    params = StabilityParams.ForKind(kind) if params is None else params
    RequireObjectCloud(object_cloud)
    base_cloud.require_valid("base cloud")
    poses = RequirePoses(X_WO)
    base_tree = cKDTree(base_cloud.xyz[:, :2])
    rows = []
    for X in poses:
        R_WO, p_WO = X[:3, :3], X[:3, 3]
        R_FW = PlacementFrame(R_WO)
        p_W = object_cloud.xyz @ R_WO.T + p_WO
        c_W = p_W.mean(axis=0)
        geometry = MakeObjectGeometry((p_W - c_W) @ R_FW.T, params.column_size_m)
        radius = _NeighbourhoodRadius(geometry, params)
        near = np.sort(np.asarray(base_tree.query_ball_point(c_W[:2], radius), dtype=np.int64))
        q = (base_cloud.xyz[near] - c_W) @ R_FW.T
        rows.append(_CandidateFeatures(geometry, q, near, params))
    return np.array(rows).reshape(len(poses), params.num_features)


def _NeighbourhoodRadius(geometry: ObjectGeometry, params: StabilityParams) -> float:
    """A horizontal radius about the centroid holding every base point any feature uses."""
    space = 0.5 * params.caging_scale * geometry.extent[:2]
    caging = np.linalg.norm(np.abs(geometry.centre[:2]) + space)
    histogram = geometry.rho_max * params.hist_n_rho / (params.hist_n_rho - 2)
    nx, ny = geometry.column_counts
    corners = geometry.lo[:2] + np.array([[0, 0], [nx, 0], [0, ny], [nx, ny]]) * (
        params.column_size_m
    )
    farthest = float(np.max(np.linalg.norm(corners, axis=1)))
    cylinder = 2 * farthest + geometry.rho_max
    return float(max(caging, histogram, cylinder)) * (1 + 1e-9) + 1e-9


def _CandidateFeatures(
    geometry: ObjectGeometry, q: np.ndarray, index: np.ndarray, params: StabilityParams
) -> np.ndarray:
    """Features of one candidate from the nearby base points q (relative to the centroid of O',
    F axes) with their base indices (ascending)."""
    contacts, contact_index, contact_features = _Contacts(geometry, q, index, params)
    zone, in_space = CagingZones(geometry, q.T, params)
    zone = np.stack(zone, axis=1)
    if in_space.any():
        area_z = q[in_space, 2].max()
    elif len(contacts):
        area_z = contacts[:, 2].max()
    else:
        area_z = geometry.lo[2]
    z = geometry.p[:, 2]
    below = np.mean(z < area_z - params.level_tolerance_m)
    above = np.mean(z > area_z + params.level_tolerance_m)
    parts = [contact_features, [below, above]]
    if params.zone_features:
        parts += [_ColumnHeights(geometry, q, zone, in_space, params)]
        parts += [_CagingDistances(geometry, q, zone, in_space, params)]
    parts += [_RelativeHeights(geometry, q, index, contacts, contact_index, params)]
    parts += _Histograms(geometry, q, params)
    return np.concatenate([np.asarray(p, dtype=np.float64) for p in parts])


def _Contacts(
    geometry: ObjectGeometry, q: np.ndarray, index: np.ndarray, params: StabilityParams
) -> tuple[np.ndarray, np.ndarray, list[float]]:
    column, inside = ColumnIndex(geometry, q[:, 0], q[:, 1], params.column_size_m)
    bottom = np.where(inside, geometry.column_bottom.reshape(-1)[column], np.inf)
    gap = bottom - q[:, 2]
    under = np.isfinite(gap) & (gap >= -params.support_tolerance_m)
    if not under.any():
        no_support = [params.no_support_falling_distance_m] + [0.0] * 7
        return np.empty((0, 3)), np.empty(0, np.int64), no_support + [-geometry.rho_max, 0.0]
    gaps = np.sort(gap[under])
    k = ContactCount(len(gaps), params.contact_fraction)
    threshold = max(gaps[k - 1], gaps[0] + params.contact_tie_tolerance_m)
    chosen = under & (gap <= threshold)
    x = q[chosen]
    centred = x - x.mean(axis=0)
    variance_xy = float(np.mean(np.sum(centred[:, :2] ** 2, axis=1)))
    variance_z = float(np.mean(centred[:, 2] ** 2))
    eig = np.sort(np.linalg.eigvalsh(centred.T @ centred / len(x)))[::-1]
    eig = np.maximum(eig, 0.0)
    ratios = [eig[1] / eig[0], eig[2] / eig[0]] if eig[0] > 0 else [0.0, 0.0]
    vertices, area = Hull2d(x[:, :2])
    distance = SignedDistanceToHull(np.zeros(2), vertices, area)
    features = [gaps[0], variance_xy, variance_z, *eig, *ratios]
    features += [distance, area / geometry.hull_area]
    return x, index[chosen], features


def _ColumnHeights(
    geometry: ObjectGeometry,
    q: np.ndarray,
    zone: np.ndarray,
    in_space: np.ndarray,
    params: StabilityParams,
) -> list[float]:
    empty = -0.5 * (params.caging_scale - 1) * geometry.height
    heights = []
    for j in range(3):
        for k in range(3):
            pick = in_space & (zone[:, 0] == j) & (zone[:, 1] == k)
            heights.append(q[pick, 2].max() - geometry.lo[2] if pick.any() else empty)
    return heights


def _CagingDistances(
    geometry: ObjectGeometry,
    q: np.ndarray,
    zone: np.ndarray,
    in_space: np.ndarray,
    params: StabilityParams,
) -> list[float]:
    empty = params.caging_scale * float(np.hypot(*geometry.extent[:2]))
    walls = in_space & (np.abs(q[:, 2] - geometry.lo[2]) > params.contact_tie_tolerance_m)
    horizontal = np.full(len(q), np.inf)
    if walls.any():
        horizontal[walls] = cKDTree(geometry.p[:, :2]).query(q[walls, :2])[0]
    sides = ((0, 0), (0, 2), (1, 0), (1, 2))  # (axis, zone): -e2, +e2, -e3, +e3.
    distances = []
    for level in range(3):
        for axis, side in sides:
            pick = walls & (zone[:, 2] == level) & (zone[:, axis] == side)
            distances.append(horizontal[pick].min() if pick.any() else empty)
    return distances


def _RelativeHeights(
    geometry: ObjectGeometry,
    q: np.ndarray,
    index: np.ndarray,
    contacts: np.ndarray,
    contact_index: np.ndarray,
    params: StabilityParams,
) -> np.ndarray:
    if len(contacts):
        lowest = np.lexsort((contact_index, contacts[:, 2]))[0]
        axis_xy, axis_z = contacts[lowest, :2], contacts[lowest, 2]
    else:
        axis_xy, axis_z = np.zeros(2), geometry.lo[2]
    radius = float(np.sqrt(np.max(np.sum((geometry.p[:, :2] - axis_xy) ** 2, axis=1))))
    offset = q[:, :2] - axis_xy
    distance = np.hypot(offset[:, 0], offset[:, 1])
    half_height = 0.5 * params.caging_scale * geometry.height
    inside = np.sum(offset**2, axis=1) <= radius * radius
    low, high = geometry.centre[2] - half_height, geometry.centre[2] + half_height
    pick = inside & (q[:, 2] >= low) & (q[:, 2] <= high)
    n_cells = params.height_n_r * params.height_n_theta
    out = np.zeros(n_cells)
    if not pick.any():
        return out
    z = q[pick, 2]
    highest = np.lexsort((index[pick], -z))[0]
    reference = 0.0
    if distance[pick][highest] > 1e-12:
        reference = math.atan2(offset[pick][highest, 1], offset[pick][highest, 0])
    azimuth = np.arctan2(offset[pick, 1], offset[pick, 0]) - reference
    cells = HeightCells(
        distance[pick] ** 2, azimuth, radius, params.height_n_r, params.height_n_theta
    )
    for cell in np.unique(cells):
        out[cell] = (z[cells == cell].max() - axis_z) / geometry.height
    return out


def _Histograms(
    geometry: ObjectGeometry, q: np.ndarray, params: StabilityParams
) -> list[np.ndarray]:
    n_rho, n_z = params.hist_n_rho, params.hist_n_z
    counts = []
    for points in (geometry.p, q):
        cells, inside = HistogramBins(geometry, points.T, n_rho, n_z)
        counts.append(np.bincount(cells[inside], minlength=n_rho * n_z).astype(np.float64))
    if params.hist_ratio:
        counts.append(RatioHistogram(counts[0], counts[1], params.ratio_cap))
    return counts
