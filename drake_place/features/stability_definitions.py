"""The parts of the stability features' definitions (`stability_features`' docstring) that the
fast path (`stability_features.StabilityFeatureComputer`) and the naive reference
(`naive_stability_features`) share: the input checks, the placement frame F, 2D hulls, the
object's geometry in F (column map, hull), the caging space and its zones, the histogram and
relative-height cells, the contact count and the ratio histogram. Distances in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from drake_place.cloud import Cloud, CloudError

if TYPE_CHECKING:
    from drake_place.features.stability_features import StabilityParams


def RequireObjectCloud(object_cloud: Cloud) -> Cloud:
    """Raises CloudError unless the object cloud has at least 4 finite, non-coplanar points."""
    object_cloud.require_valid("object cloud", min_points=4)
    centred = object_cloud.xyz - object_cloud.xyz.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    if singular[0] <= 0 or singular[2] <= 1e-9 * singular[0]:
        raise CloudError(
            "object cloud: degenerate, its points are coincident, collinear or coplanar"
        )
    return object_cloud


def RequirePoses(X_WO: np.ndarray) -> np.ndarray:
    """Returns X_WO as (n, 4, 4); raises ValueError unless every pose is a finite rigid
    transform."""
    X = np.asarray(X_WO, dtype=np.float64)
    if X.shape == (4, 4):
        X = X[None]
    if X.ndim != 3 or X.shape[1:] != (4, 4):
        raise ValueError(f"X_WO must be (4, 4) or (n, 4, 4), got {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("X_WO: poses must be finite")
    R = X[:, :3, :3]
    if not np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-6) or np.any(
        np.linalg.det(R) < 0
    ):
        raise ValueError("X_WO: rotations must be orthonormal with determinant +1")
    return X


def PlacementFrame(R_WO: np.ndarray) -> np.ndarray:
    """Returns R_FW (3x3): rows e2, e3, e1 of the placement frame F for an object at R_WO."""
    axis = int(np.argmin(np.abs(R_WO[2, :])))
    e2 = np.array([R_WO[0, axis], R_WO[1, axis], 0.0])
    e2 /= np.linalg.norm(e2)
    e1 = np.array([0.0, 0.0, 1.0])
    e3 = np.cross(e1, e2)
    return np.stack([e2, e3, e1])


def Hull2d(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Returns the vertices (h, 2) counter-clockwise and the area of the 2D convex hull of xy;
    collinear or coincident points give their extreme points and area 0."""
    if len(xy) >= 3:
        try:
            hull = ConvexHull(xy)
            return xy[hull.vertices], float(hull.volume)
        except QhullError:
            pass
    centred = xy - xy.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    t = centred @ vt[0]
    return xy[[int(np.argmin(t)), int(np.argmax(t))]], 0.0


def SignedDistanceToHull(point: np.ndarray, vertices: np.ndarray, area: float) -> float:
    """Signed distance of a 2D point to a convex polygon (counter-clockwise vertices):
    distance to the nearest edge when inside (area > 0), minus the distance to it outside."""
    nxt = np.roll(vertices, -1, axis=0)
    edge = nxt - vertices
    length = np.linalg.norm(edge, axis=1)
    to_point = point - vertices
    if area > 0:
        ok = length > 0
        inward = (edge[ok, 0] * to_point[ok, 1] - edge[ok, 1] * to_point[ok, 0]) / length[ok]
        if np.all(inward >= 0):
            return float(inward.min())
    t = np.clip(np.sum(to_point * edge, axis=1) / np.maximum(length**2, 1e-300), 0.0, 1.0)
    closest = vertices + t[:, None] * edge
    return -float(np.min(np.linalg.norm(point - closest, axis=1)))


@dataclass(frozen=True)
class ObjectGeometry:
    """What the features need of O' in one rotation, in F axes relative to its centroid."""

    p: np.ndarray  # (n, 3) object points relative to the centroid, F axes.
    lo: np.ndarray  # (3,) bounding box min.
    hi: np.ndarray  # (3,) bounding box max.
    column_counts: tuple[int, int]  # Columns of the column map along e2, e3.
    column_bottom: np.ndarray  # (nx, ny) lowest z per column; +inf where empty.
    hull_vertices: np.ndarray  # (h, 2) XY hull of O'.
    hull_area: float
    rho_max: float  # Farthest horizontal distance from the centroid.

    @property
    def extent(self) -> np.ndarray:
        return self.hi - self.lo

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)

    @property
    def height(self) -> float:
        return float(self.hi[2] - self.lo[2])


def ColumnIndex(
    geometry: ObjectGeometry, x: np.ndarray, y: np.ndarray, column_size_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Flat column index i * ny + j of the object's column map for points (x, y) (relative to
    the centroid, F axes), and a mask of the points inside the map."""
    nx, ny = geometry.column_counts
    u = (x - geometry.lo[0]) / column_size_m
    v = (y - geometry.lo[1]) / column_size_m
    eps = 1e-6  # Points on the map's boundary (to rounding) are inside it.
    inside = (u >= -eps) & (u <= nx + eps) & (v >= -eps) & (v <= ny + eps)
    i = np.clip(np.floor(u).astype(np.int64), 0, nx - 1)
    j = np.clip(np.floor(v).astype(np.int64), 0, ny - 1)
    return i * ny + j, inside


def MakeObjectGeometry(p_F: np.ndarray, column_size_m: float) -> ObjectGeometry:
    """Builds the ObjectGeometry of object points p_F (n, 3) in F axes (any origin)."""
    p = p_F - p_F.mean(axis=0)
    lo, hi = p.min(axis=0), p.max(axis=0)
    nx, ny = (max(1, math.ceil((hi[a] - lo[a]) / column_size_m - 1e-9)) for a in range(2))
    partial = ObjectGeometry(p, lo, hi, (nx, ny), np.empty((0, 0)), np.empty((0, 2)), 0.0, 0.0)
    column, _ = ColumnIndex(partial, p[:, 0], p[:, 1], column_size_m)
    bottom = np.full(nx * ny, np.inf)
    np.minimum.at(bottom, column, p[:, 2])
    bottom = bottom.reshape(nx, ny)
    vertices, area = Hull2d(p[:, :2])
    rho_max = float(np.max(np.hypot(p[:, 0], p[:, 1])))
    return replace(
        partial, column_bottom=bottom, hull_vertices=vertices, hull_area=area, rho_max=rho_max
    )


def CagingBox(geometry: ObjectGeometry, params: StabilityParams) -> tuple[np.ndarray, ...]:
    """The caging space (lo, hi) and its middle zone (lo, hi), each (3,), relative to the
    centroid in F axes."""
    centre = geometry.centre
    space = 0.5 * params.caging_scale * geometry.extent
    middle = 0.5 * params.caging_centre_scale * geometry.extent
    return centre - space, centre + space, centre - middle, centre + middle


def CagingInside(
    geometry: ObjectGeometry, q: tuple[np.ndarray, ...], params: StabilityParams
) -> np.ndarray:
    """Mask of the points q = (x, y, z) (relative to the centroid, F axes) inside the caging
    space (closed box)."""
    lo, hi, _, _ = CagingBox(geometry, params)
    inside = (q[0] >= lo[0]) & (q[0] <= hi[0])
    for a in (1, 2):
        inside &= (q[a] >= lo[a]) & (q[a] <= hi[a])
    return inside


def CagingZoneIndex(
    geometry: ObjectGeometry, q: tuple[np.ndarray, ...], params: StabilityParams
) -> list[np.ndarray]:
    """Zone index along e2, e3 and e1 of points q: 0 up to the middle zone's lower face, 1 up
    to its upper face, 2 beyond."""
    _, _, middle_lo, middle_hi = CagingBox(geometry, params)
    return [(q[a] > middle_lo[a]).astype(np.int64) + (q[a] > middle_hi[a]) for a in range(3)]


def CagingZones(
    geometry: ObjectGeometry, q: tuple[np.ndarray, ...], params: StabilityParams
) -> tuple[list[np.ndarray], np.ndarray]:
    """Zone index in {0, 1, 2} along e2, e3 and e1 of points q = (x, y, z) (relative to the
    centroid, F axes), and a mask of the points inside the caging space."""
    return CagingZoneIndex(geometry, q, params), CagingInside(geometry, q, params)


def HistogramBins(
    geometry: ObjectGeometry, q: tuple[np.ndarray, ...], n_rho: int, n_z: int
) -> tuple[np.ndarray, np.ndarray]:
    """Cell index rho * n_z + z of the histogram cylinder for points (relative to the
    centroid) q = (x, y, z), and a mask of the points inside it.

    In units of the object (s = rho / rho_max, t = (z - bottom) / h_O), O' fills exactly the
    inner n_rho - 2 rings (s <= 1) and the middle n_z - 2 slices (0 <= t <= 1). The bins are
    cut at s (1 - 2 eps) and t (1 - 2 eps) + eps with eps = 1e-9, so that the object's extreme
    points, and base points touching them to rounding (such as the one the object rests on),
    fall on the object's side of those boundaries."""
    eps = 1e-9
    shrink = 1 - 2 * eps
    x, y, z = q
    s = x * x
    s += y * y
    np.sqrt(s, out=s)
    s *= shrink * (n_rho - 2) / geometry.rho_max
    u = z - geometry.lo[2]
    u *= shrink * (n_z - 2) / geometry.height
    u += eps * (n_z - 2) + 1  # Slice 1 starts at the object's bottom.
    inside = (s < n_rho) & (u >= 0) & (u < n_z)
    ring = np.minimum(s, n_rho - 1).astype(np.int64)  # s >= 0: truncation is floor.
    level = np.clip(u, 0, n_z - 1).astype(np.int64)
    ring *= n_z
    ring += level
    return ring, inside


def HeightCells(
    distance_sq: np.ndarray, azimuth: np.ndarray, radius: np.ndarray, n_r: int, n_theta: int
) -> np.ndarray:
    """Cell index r * n_theta + theta of the relative-height cylinder for squared horizontal
    distances from its axis and azimuths (rad, measured from the highest point's direction);
    ring k holds k R / n_r <= distance < (k + 1) R / n_r (the rim in the last ring), sector 0
    is centred on azimuth 0."""
    ring = distance_sq * (n_r * n_r / (radius * radius))
    np.sqrt(ring, out=ring)
    ring = np.minimum(ring, n_r - 1).astype(np.int64)
    theta = azimuth * (n_theta / (2 * np.pi))
    theta += 0.5
    theta = np.floor(theta, out=theta).astype(np.int64) % n_theta
    ring *= n_theta
    ring += theta
    return ring


def ContactCount(n_under: int, fraction: float) -> int:
    """How many of `n_under` supporting points are "the top `fraction`" (at least one)."""
    return max(1, math.ceil(fraction * n_under - 1e-9))


def RatioHistogram(object_counts: np.ndarray, base_counts: np.ndarray, cap: float) -> np.ndarray:
    """min(object / base, cap) per cell: cap where only the object has points, 0 where none."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(base_counts > 0, object_counts / np.maximum(base_counts, 1), 0.0)
    ratio = np.where((base_counts == 0) & (object_counts > 0), cap, ratio)
    return np.minimum(ratio, cap)
