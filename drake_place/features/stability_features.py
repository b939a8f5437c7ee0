"""Stability features of candidate placements (Sec. V-A; Table IV and footnote 5 of the paper).

Single-object: 145 = 12 supporting-contact + 37 caging (9 column heights, 12 horizontal
distances, 16 relative-height cells) + 96 histogram features (32 object, 32 base, 32 ratios).
Multi-object: 178 = 12 supporting-contact + 4 relative-height cells (n_r = 1, n_theta = 4) + 162
histogram features (9 x 9 for the object and for the base, no ratios). `feature_names(kind)` lists
them in order. `ComputeStabilityFeatures` is the fast path: it precomputes per object rotation,
gathers the base points near each candidate from a bucketed copy of the base, and computes the
features of many candidates at once with segment reductions. `naive_stability_features` holds a
direct per-candidate k-d-tree implementation of the same definitions, used as the reference.

Notation: O' is the object cloud placed at X_WO, B the base cloud, both in W. Distances in metres.

Readings of the paper made here:

- Placement frame F. e1 is the world vertical. The paper's e2, e3 are horizontal; here they are
  attached to the object so that every feature is exactly invariant to rotating object and base
  together about e1: e2 is the horizontal projection (normalised) of the axis of O with the
  smallest |z| component in W (ties: x before y before z), e3 = e1 x e2. For the 24 cube
  configurations with X_WB = I, e2 and e3 are world axes, as in the paper. "Axis-aligned bounding
  box" means aligned with (e2, e3, e1). Every feature is computed from positions relative to the
  centroid of O', so all are invariant to translating object and base together.
- Supporting contacts. The object's column map: its XY bounding box in F cut into square columns
  of `column_size_m`, anchored at the box's minimum corner (the last row/column also takes the
  points on the box's maximum edge); each occupied column stores the object's lowest z. A base
  point is under the object when its column is occupied, and its vertical distance is
  c = (object's lowest z in that column) - z; points more than `support_tolerance_m` above the
  object's bottom in their column (inside or over the object) are not supports. "The top 5 %" is
  read as the ceil(5 %) of the base points under the object with the smallest c, extended by
  every point within `contact_tie_tolerance_m` of the smallest c, so that a flat contact (many
  equal c) gives the whole contact patch rather than an arbitrary subset. Falling distance =
  min c. XY variance = mean squared horizontal distance to the contacts' mean; Z variance = the
  variance of their z. Eigenvalues of the contacts' (population) covariance, l1 >= l2 >= l3, and
  l2/l1, l3/l1 (0 when l1 = 0). The centroid-to-hull distance is signed: positive when the
  centroid of O' projects inside the 2D convex hull of the contacts (distance to its nearest
  edge), negative outside (minus the distance to the hull). Area ratio S(H_con)/S(H_obj), H_obj
  the 2D hull of O'. Fractions below/above the placing area: the area's height is the highest
  point of B in the caging space (below: the highest contact; below that: the object's bottom),
  and an object point is below (above) it when lower (higher) by more than
  `level_tolerance_m`. With no base point under the object: falling distance
  `no_support_falling_distance_m`, hull distance -rho_max, all other contact features 0.
- Caging. The space is the F-aligned bounding box of O' scaled by 1.6 about its centre; along
  each axis its middle third is the box scaled by 1.05, so each axis is cut at +-0.525 and
  +-0.8 times the box's extent from its centre (zone 1 middle, 0 below, 2 above; i indexes e1,
  j e2 and k e3; the space is closed, a point on a middle face belongs to the lower zone).
  Column heights: the highest point of B in each of the 9 top-view columns (j, k), relative to
  the object's bottom; an empty column gives the space's floor, -0.3 h_O. Horizontal
  distances (Eq. 1) are read as Euclidean distances in the (e2, e3) plane between the points of
  B in one level i and on one side (j = 0: -e2; j = 2: +e2; k = 0: -e3; k = 2: +e3; corner zones
  count for both of their sides) and the nearest point of O' (all of O', as in Eq. 1), so that a
  pen in a cylindrical holder gives the wall gap in all four directions. The centre zone's 1.05
  margin puts the surface the object stands on in the middle level, where it would read as a
  wall at distance ~0 for every placement; the supporting surface (base points within
  `contact_tie_tolerance_m` of the object's bottom height) is therefore left out of these
  distances (not out of the column heights). An empty side gives the space's horizontal
  diagonal (an upper bound of any distance inside it). The relative-height
  histogram: a vertical cylinder centred at the lowest contact point (lowest z, ties: smallest
  base index; no contact: the centroid at the object's bottom) with the radius of the farthest
  point of O' from its axis, spanning the caging space's height; its points of B are cut into
  n_r equal rings x n_theta azimuth sectors measured counter-clockwise about e1 from the
  direction of the cylinder's highest point of B (ties: smallest base index), sector 0 centred
  on that direction; each cell gives (max z - z of the lowest contact) / h_O, 0 when empty.
- Histograms. A cylinder centred on the centroid of O' horizontally and on the middle of the
  height of O' vertically, radius rho_max n_rho / (n_rho - 2) with rho_max the farthest horizontal
  distance of O' from its centroid, height h_O n_z / (n_z - 2), cut into n_rho equal rings x
  n_z equal slices, so that O' fills exactly the inner n_rho - 2 rings and middle n_z - 2
  slices (its extreme points, and base points touching them, are kept on the object's side of
  those boundaries): point counts of O', of B, and min(count O' / count B, 10) (10 when only
  O' has points, 0 when neither). Counts are raw point counts, as in the paper. The
  multi-object 9 x 9 grid is this histogram with n_rho = n_z = 9.

The fast path (`StabilityFeatureComputer`): everything of O' in F depends only on R_FO, so it is
computed once per distinct R_FO (the 24 configurations have 6, since a yaw of the object turns F
with it); the base is rotated into F's axes and bucketed in an XY grid once per distinct F (4 for
the configurations). A batch of candidates sharing a rotation gathers, in one flat array grouped
by candidate, the base points under the footprint (contacts) and then those in the union of the
caging box, the histogram disk and the relative-height disk about the lowest contact (each
bucket column clipped to the rows the shapes cross); every feature is then a few array passes
with segment reductions (bincount, ufunc.reduceat, ufunc.at). The contact hull is exact (an
Akl-Toussaint octagon filter, then removal of non-left turns in angular order). The one inexact
part: the caging distances come from a bilinear distance field of the XY projection of O' on a
grid of about `distance_field_nodes` nodes over the caging space (error below the grid's cell
diagonal, against the naive reference's exact k-d-tree distances). Everything else agrees with
the reference to rounding.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from drake_place.cloud import Cloud, CloudError

KINDS = ("single", "multi")


@dataclass(frozen=True)
class StabilityParams:
    """Parameters of the stability features; `ForKind` gives the paper's."""

    kind: str = "single"  # "single" (145 features) or "multi" (178).
    contact_fraction: float = 0.05  # Share of the base points under the object taken as contacts.
    contact_tie_tolerance_m: float = 0.002  # Points this close to the smallest gap are contacts.
    support_tolerance_m: float = 0.001  # How far above the object's bottom a support may be.
    column_size_m: float = 0.01  # Side of the object's column map cells.
    level_tolerance_m: float = 0.001  # Band around the area's height for the below/above split.
    no_support_falling_distance_m: float = 1.0  # Falling distance when nothing is under O'.
    caging_scale: float = 1.6  # The caging space: the bounding box scaled by this.
    caging_centre_scale: float = 1.05  # Its centre zone: the bounding box scaled by this.
    zone_features: bool = True  # The 9 column heights and 12 horizontal distances.
    height_n_r: int = 4  # Rings of the relative-height cylinder.
    height_n_theta: int = 4  # Sectors of the relative-height cylinder.
    hist_n_rho: int = 4  # Rings of the histogram cylinder.
    hist_n_z: int = 8  # Slices of the histogram cylinder.
    hist_ratio: bool = True  # Add the O'/B ratio histogram.
    ratio_cap: float = 10.0  # Cap of the O'/B ratio.
    distance_field_nodes: int = 4096  # Fast path: nodes of the XY distance field.

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if self.hist_n_rho < 3 or self.hist_n_z < 3:
            raise ValueError("hist_n_rho and hist_n_z must be at least 3 (n / (n - 2) margins)")
        if self.height_n_r < 1 or self.height_n_theta < 1:
            raise ValueError("height_n_r and height_n_theta must be at least 1")
        if not 0 < self.contact_fraction <= 1:
            raise ValueError(f"contact_fraction must be in (0, 1], got {self.contact_fraction}")
        if not self.caging_scale > self.caging_centre_scale > 0:
            raise ValueError("need caging_scale > caging_centre_scale > 0")
        if not self.column_size_m > 0:
            raise ValueError(f"column_size_m must be positive, got {self.column_size_m}")

    @staticmethod
    def ForKind(kind: str) -> StabilityParams:
        """The paper's parameters: "single" (145 features) or "multi" (178, footnote 5)."""
        if kind == "single":
            return StabilityParams(kind="single")
        if kind == "multi":
            return StabilityParams(
                kind="multi",
                zone_features=False,
                height_n_r=1,
                height_n_theta=4,
                hist_n_rho=9,
                hist_n_z=9,
                hist_ratio=False,
            )
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")

    def feature_names(self) -> list[str]:
        """Names of the features in order."""
        names = [
            "contact_falling_distance_m",
            "contact_variance_xy_m2",
            "contact_variance_z_m2",
            "contact_eigenvalue_1_m2",
            "contact_eigenvalue_2_m2",
            "contact_eigenvalue_3_m2",
            "contact_eigenvalue_ratio_2_1",
            "contact_eigenvalue_ratio_3_1",
            "contact_centroid_to_hull_edge_m",
            "contact_hull_area_ratio",
            "object_fraction_below_area",
            "object_fraction_above_area",
        ]
        if self.zone_features:
            names += [f"caging_column_height_j{j}_k{k}_m" for j in range(3) for k in range(3)]
            sides = ("minus_e2", "plus_e2", "minus_e3", "plus_e3")
            names += [f"caging_distance_level{i}_{s}_m" for i in range(3) for s in sides]
        names += [
            f"caging_relative_height_r{r}_theta{t}"
            for r in range(self.height_n_r)
            for t in range(self.height_n_theta)
        ]
        cells = [(r, z) for r in range(self.hist_n_rho) for z in range(self.hist_n_z)]
        names += [f"histogram_object_rho{r}_z{z}" for r, z in cells]
        names += [f"histogram_base_rho{r}_z{z}" for r, z in cells]
        if self.hist_ratio:
            names += [f"histogram_ratio_rho{r}_z{z}" for r, z in cells]
        return names

    @property
    def num_features(self) -> int:
        return len(self.feature_names())


def feature_names(kind: str = "single") -> list[str]:
    """Names of the stability features of `kind` ("single": 145, "multi": 178), in order."""
    return StabilityParams.ForKind(kind).feature_names()


# ---------------------------------------------------------------------------------------------
# Definitions shared by the fast path and the naive reference.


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


# ---------------------------------------------------------------------------------------------
# The fast path: many candidates of one object at once.
#
# Candidates sharing an object rotation share everything of O' in its placement frame F
# (`_Rotation`, computed once); they differ by a translation only. The base, rotated into F's
# axes, is bucketed in an XY grid (`_BaseBuckets`, once per distinct F) so that the base points
# near a whole batch of candidates come out as one flat array, grouped by candidate ("segment").
# Every feature is then a few array passes over those points with segment reductions
# (bincount, ufunc.reduceat, ufunc.at); nothing loops over candidates in Python.


def ComputeStabilityFeatures(
    object_cloud: Cloud,
    base_cloud: Cloud,
    X_WO: np.ndarray,
    *,
    kind: str = "single",
    params: StabilityParams | None = None,
) -> np.ndarray:
    """Stability features (n, D) of the object (points p_OP in its frame O) placed at each pose
    X_WO (4x4 or (n, 4, 4)) on the base cloud (points in W). `params` (default the paper's for
    `kind`) fixes the layout: D = 145 for "single", 178 for "multi". Bad clouds raise
    CloudError, bad poses ValueError."""
    params = StabilityParams.ForKind(kind) if params is None else params
    return StabilityFeatureComputer(object_cloud, base_cloud, params).Compute(X_WO)


@dataclass(frozen=True)
class _Rotation:
    """One object rotation: its placement frame and everything of O' that does not depend on
    where the candidate is (relative to the centroid of O', F axes)."""

    R_FW: np.ndarray  # The placement frame's axes (rows) in W.
    p_mean: np.ndarray  # (3,) centroid of R_FO p_OP; plus R_FW p_WO it is the centroid of O'.
    geometry: ObjectGeometry
    bottom_flat: np.ndarray  # Column map, flattened, with +inf appended for "outside".
    z_sorted: np.ndarray  # Sorted object z.
    object_histogram: np.ndarray  # (n_rho * n_z,) counts of O'.
    field_origin: np.ndarray  # (2,) XY of node (0, 0) of the distance field.
    field_step: float
    field: np.ndarray  # (nx, ny) horizontal distance to the nearest point of O'.
    footprint: np.ndarray  # (2, 2) XY box of the column map, padded.
    space: np.ndarray  # (2, 3) the caging space's box, padded.
    histogram_radius: float  # Padded.
    footprint_half_width: float  # Half-width of the XY square holding the footprint.
    gather_half_width: float  # Half-width of the XY square holding the space and histogram.


@dataclass(frozen=True)
class _BaseBuckets:
    """The base points in the axes of one placement frame, bucketed in an XY grid."""

    x: np.ndarray  # (n,) sorted by bucket.
    y: np.ndarray
    z: np.ndarray
    index: np.ndarray  # (n,) base index of each sorted point.
    by_index: np.ndarray  # (n, 3) the rotated points in base order.
    origin: np.ndarray  # (2,)
    size: float
    shape: tuple[int, int]
    starts: np.ndarray  # (nx * ny + 1,) start of each bucket in the sorted arrays.

    def Gather(self, centres: np.ndarray, half_widths: np.ndarray) -> tuple[np.ndarray, ...]:
        """Segment id (non-decreasing) and sorted position of every base point in the buckets
        overlapping each square (centres (m, 2), half-widths (m,)); a superset of the squares'
        points."""
        nx, ny = self.shape
        lo = np.floor((centres - half_widths[:, None] - self.origin) / self.size)
        hi = np.floor((centres + half_widths[:, None] - self.origin) / self.size)
        lo = np.clip(lo, 0, [nx - 1, ny - 1]).astype(np.int64)
        hi = np.clip(hi, 0, [nx - 1, ny - 1]).astype(np.int64)
        n_rows = hi[:, 0] - lo[:, 0] + 1
        row_seg = np.repeat(np.arange(len(centres)), n_rows)
        bx = lo[row_seg, 0] + np.arange(len(row_seg)) - np.repeat(_Starts(n_rows), n_rows)
        begin = self.starts[bx * ny + lo[row_seg, 1]]
        length = self.starts[bx * ny + hi[row_seg, 1] + 1] - begin
        seg = np.repeat(row_seg, length)
        position = np.repeat(begin - _Starts(length), length) + np.arange(int(length.sum()))
        return seg, position

    def GatherShapes(
        self,
        centres: np.ndarray,
        box: np.ndarray,
        disks: list[tuple[np.ndarray, np.ndarray]],
    ) -> tuple[np.ndarray, ...]:
        """Like `GatherRelative`, for the union of a box ((2, 2) XY min and max corners,
        relative to every centre) and disks (centre offsets (m, 2), radii (m,)) about each
        centre (m, 3): each bucket column only spans the rows the shapes cross there."""
        nx, ny = self.shape
        m = len(centres)
        x_lo = np.minimum.reduce([np.full(m, box[0, 0])] + [o[:, 0] - r for o, r in disks])
        x_hi = np.maximum.reduce([np.full(m, box[1, 0])] + [o[:, 0] + r for o, r in disks])
        first = np.floor((centres[:, 0] + x_lo - self.origin[0]) / self.size)
        last = np.floor((centres[:, 0] + x_hi - self.origin[0]) / self.size)
        first = np.clip(first, 0, nx - 1).astype(np.int64)
        last = np.clip(last, 0, nx - 1).astype(np.int64)
        n_rows = last - first + 1
        row_seg = np.repeat(np.arange(m), n_rows)
        bx = first[row_seg] + np.arange(len(row_seg)) - np.repeat(_Starts(n_rows), n_rows)
        xa = self.origin[0] + bx * self.size - centres[row_seg, 0]  # Column, relative.
        xb = xa + self.size
        y_lo, y_hi = np.full(len(bx), np.inf), np.full(len(bx), -np.inf)
        crosses = (xb >= box[0, 0]) & (xa <= box[1, 0])
        y_lo = np.where(crosses, box[0, 1], y_lo)
        y_hi = np.where(crosses, box[1, 1], y_hi)
        for offset, radius in disks:
            ox, oy, r = offset[row_seg, 0], offset[row_seg, 1], radius[row_seg]
            dx = np.maximum(0.0, np.maximum(xa - ox, ox - xb))
            half = np.sqrt(np.maximum(r * r - dx * dx, 0.0))
            crosses = dx <= r
            y_lo = np.where(crosses, np.minimum(y_lo, oy - half), y_lo)
            y_hi = np.where(crosses, np.maximum(y_hi, oy + half), y_hi)
        empty = y_lo > y_hi
        base_y = centres[row_seg, 1] - self.origin[1]
        lo = np.clip(np.floor((base_y + np.where(empty, 0, y_lo)) / self.size), 0, ny - 1)
        hi = np.clip(np.floor((base_y + np.where(empty, 0, y_hi)) / self.size), 0, ny - 1)
        lo, hi = lo.astype(np.int64), hi.astype(np.int64)
        begin = self.starts[bx * ny + lo]
        length = np.where(empty, 0, self.starts[bx * ny + hi + 1] - begin)
        seg = np.repeat(row_seg, length)
        position = np.repeat(begin - _Starts(length), length) + np.arange(int(length.sum()))
        return self._Relative(centres, seg, position)

    def _Relative(self, centres, seg, position) -> tuple[np.ndarray, ...]:
        counts = np.bincount(seg, minlength=len(centres))  # seg is sorted: repeat, not take.
        x, y, z = (
            np.subtract(coordinate.take(position), np.repeat(centres[:, a], counts))
            for a, coordinate in enumerate((self.x, self.y, self.z))
        )
        return seg, x, y, z, position

    def GatherRelative(
        self, centres: np.ndarray, half_widths: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """`Gather` about centres (m, 3) in XY, returning (segment, x, y, z, position) with the
        coordinates relative to each segment's centre."""
        seg, position = self.Gather(centres[:, :2], half_widths)
        return self._Relative(centres, seg, position)


def _Starts(counts: np.ndarray) -> np.ndarray:
    """Start of each segment in an array grouped by segment with these counts."""
    return np.cumsum(counts) - counts


def _Take(positions: np.ndarray, *arrays: np.ndarray) -> list[np.ndarray]:
    return [a.take(positions) for a in arrays]


class StabilityFeatureComputer:
    """Computes the stability features of many candidate poses of one object on one base.

    Precomputes the object's geometry in its placement frame once per distinct R_FO, and a
    bucketed copy of the base once per distinct placement frame; batches of candidates that
    share a rotation are then computed with array operations over all their nearby base points
    at once. Reuse one computer for many calls on the same object and base."""

    def __init__(
        self,
        object_cloud: Cloud,
        base_cloud: Cloud,
        params: StabilityParams,
        object_cache: dict | None = None,
        base_cache: dict | None = None,
    ):
        """`object_cache` and `base_cache` (dicts the caller keeps, one per object cloud and
        one per base cloud, with the same `params`) share the object's per-rotation geometry
        and the base's bucketed copies between computers, e.g. of one object on many areas."""
        self._object = RequireObjectCloud(object_cloud)
        self._base = base_cloud.require_valid("base cloud")
        self._params = params
        p = object_cloud.xyz - object_cloud.xyz.mean(axis=0)
        self._bucket_size = _BucketSize(float(np.max(np.linalg.norm(p, axis=1))))
        self._rotations: dict[bytes, _Rotation] = {} if object_cache is None else object_cache
        self._buckets: dict[bytes, _BaseBuckets] = {} if base_cache is None else base_cache

    @property
    def params(self) -> StabilityParams:
        return self._params

    def feature_names(self) -> list[str]:
        return self._params.feature_names()

    def Compute(self, X_WO: np.ndarray, batch_size: int = 96) -> np.ndarray:
        """Features (n, D) of the object at each pose X_WO (4x4 or (n, 4, 4))."""
        poses = RequirePoses(X_WO)
        out = np.empty((len(poses), self._params.num_features))
        if not len(poses):
            return out
        keys = np.round(poses[:, :3, :3], 9).reshape(len(poses), 9)
        _, group = np.unique(keys, axis=0, return_inverse=True)
        group = group.reshape(-1)
        for g in range(group.max() + 1):
            members = np.flatnonzero(group == g)
            rotation = self._Rotation(poses[members[0], :3, :3])
            buckets = self._Buckets(rotation.R_FW)
            centroids = rotation.p_mean + poses[members, :3, 3] @ rotation.R_FW.T
            for start in range(0, len(members), batch_size):
                batch = slice(start, start + batch_size)
                out[members[batch]] = self._Batch(rotation, buckets, centroids[batch])
        return out

    # -- precomputation ------------------------------------------------------------------------

    def _Rotation(self, R_WO: np.ndarray) -> _Rotation:
        # Everything of O' in F depends on R_FO only, and rotations that differ by a yaw share
        # it (the 24 configurations have 6), so cache by R_FO.
        R_FW = PlacementFrame(R_WO)
        R_FO = R_FW @ R_WO
        key = np.round(R_FO, 9).tobytes()
        if key not in self._rotations:
            self._rotations[key] = _MakeRotation(self._object, R_FO, self._params)
        return replace(self._rotations[key], R_FW=R_FW)

    def _Buckets(self, R_FW: np.ndarray) -> _BaseBuckets:
        key = np.round(R_FW, 9).tobytes() + np.float64(self._bucket_size).tobytes()
        if key not in self._buckets:
            self._buckets[key] = _MakeBuckets(self._base, R_FW, self._bucket_size)
        return self._buckets[key]

    # -- one batch of candidates sharing a rotation --------------------------------------------

    def _Batch(
        self, rotation: _Rotation, buckets: _BaseBuckets, centroids: np.ndarray
    ) -> np.ndarray:
        params, m = self._params, len(centroids)
        # Supporting contacts, from the base points under the object's footprint.
        seg, x, y, z, position = buckets.GatherRelative(
            centroids, np.full(m, rotation.footprint_half_width)
        )
        contacts = _BatchContacts(rotation, buckets, centroids, x, y, z, seg, position, params)
        # Everything else, from the union of the caging space, the histogram cylinder and the
        # relative-height cylinder about the lowest contact.
        axis = contacts.lowest
        vertices = rotation.geometry.hull_vertices
        radius = np.sqrt(
            np.max(
                (vertices[None, :, 0] - axis[:, None, 0]) ** 2
                + (vertices[None, :, 1] - axis[:, None, 1]) ** 2,
                axis=1,
            )
        )
        pad = 1e-9 * rotation.gather_half_width
        seg, x, y, z, position = buckets.GatherShapes(
            centroids,
            rotation.space[:, :2],
            [
                (np.zeros((m, 2)), np.full(m, rotation.histogram_radius + pad)),
                (axis[:, :2], radius * (1 + 1e-9) + pad),
            ],
        )
        parts = [contacts.features]
        parts += _BatchCaging(rotation, x, y, z, seg, m, contacts.highest_z, params)
        parts += [
            _BatchRelativeHeights(rotation, buckets, x, y, z, seg, position, axis, radius, params)
        ]
        parts += _BatchHistograms(rotation, x, y, z, seg, m, params)
        return np.concatenate(parts, axis=1)


def _BucketSize(radius_m: float) -> float:
    """Side (m) of the base's XY buckets for an object of bounding radius `radius_m`: about an
    eighth of it, rounded to a power of two millimetres so that objects of similar sizes share
    one bucketed copy of a base (the features do not depend on it, only the gathering's cost)."""
    return 1e-3 * 2.0 ** np.round(np.log2(max(0.125 * radius_m, 1e-4) / 1e-3))


def _MakeRotation(object_cloud: Cloud, R_FO: np.ndarray, params: StabilityParams) -> _Rotation:
    """The object part of a `_Rotation` (R_FW is left as the identity for the caller)."""
    R_FW = np.eye(3)
    p_F = object_cloud.xyz @ R_FO.T
    geometry = MakeObjectGeometry(p_F, params.column_size_m)
    p = geometry.p
    cells, inside = HistogramBins(geometry, p.T, params.hist_n_rho, params.hist_n_z)
    histogram = np.bincount(cells[inside], minlength=params.hist_n_rho * params.hist_n_z)
    # The distance field covers the caging space with one node of margin.
    centre, space = geometry.centre, 0.5 * params.caging_scale * geometry.extent
    step = float(np.sqrt(np.prod(2 * space[:2]) / params.distance_field_nodes))
    origin = centre[:2] - space[:2] - step
    counts = np.ceil((2 * space[:2] + 2 * step) / step).astype(np.int64) + 1
    axes = [origin[a] + step * np.arange(counts[a]) for a in range(2)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    field = cKDTree(p[:, :2]).query(nodes)[0].reshape(counts)
    pad = 1e-6 * float(np.max(geometry.extent))
    nx, ny = geometry.column_counts
    map_hi = geometry.lo[:2] + params.column_size_m * np.array([nx, ny])
    footprint = np.stack([geometry.lo[:2] - pad, map_hi + pad])
    histogram_radius = geometry.rho_max * params.hist_n_rho / (params.hist_n_rho - 2)
    half_width = max(float(np.max(np.abs(centre[:2]) + space[:2])), histogram_radius)
    return _Rotation(
        R_FW=R_FW,
        p_mean=p_F.mean(axis=0),
        geometry=geometry,
        bottom_flat=np.append(geometry.column_bottom.reshape(-1), np.inf),
        z_sorted=np.sort(p[:, 2]),
        object_histogram=histogram.astype(np.float64),
        field_origin=origin,
        field_step=step,
        field=field,
        footprint=footprint,
        space=np.stack([centre - space - pad, centre + space + pad]),
        histogram_radius=histogram_radius + pad,
        footprint_half_width=float(np.max(np.abs(footprint))) + pad,
        gather_half_width=half_width + 2 * pad,
    )


def _MakeBuckets(base_cloud: Cloud, R_FW: np.ndarray, size: float) -> _BaseBuckets:
    y = base_cloud.xyz @ R_FW.T
    origin = y[:, :2].min(axis=0)
    ij = np.floor((y[:, :2] - origin) / size).astype(np.int64)
    shape = (int(ij[:, 0].max()) + 1, int(ij[:, 1].max()) + 1)
    bucket = ij[:, 0] * shape[1] + ij[:, 1]
    order = np.argsort(bucket, kind="stable")
    starts = np.searchsorted(bucket[order], np.arange(shape[0] * shape[1] + 1))
    sorted_y = y[order]
    return _BaseBuckets(
        x=np.ascontiguousarray(sorted_y[:, 0]),
        y=np.ascontiguousarray(sorted_y[:, 1]),
        z=np.ascontiguousarray(sorted_y[:, 2]),
        index=order,
        by_index=y,
        origin=origin,
        size=size,
        shape=shape,
        starts=starts,
    )


@dataclass(frozen=True)
class _ContactBatch:
    features: np.ndarray  # (m, 10) the contact features.
    highest_z: np.ndarray  # (m,) highest contact, or the object's bottom without contacts.
    lowest: np.ndarray  # (m, 3) lowest contact point, or (0, 0, bottom) without contacts.


def _SegmentArgExtreme(
    values: np.ndarray,
    seg_rank: np.ndarray,
    starts: np.ndarray,
    tie_key: Callable[[np.ndarray], np.ndarray],
    largest: bool,
) -> np.ndarray:
    """Per segment (grouped rows, `starts` of the non-empty ones, `seg_rank` each row's rank
    among them) the row of the largest (smallest) value; ties go to the smallest
    `tie_key(rows)`."""
    reduce = np.maximum if largest else np.minimum
    best = reduce.reduceat(values, starts)
    rows = np.flatnonzero(values == best.take(seg_rank))  # The (few) rows attaining it.
    rows = rows[np.lexsort((tie_key(rows), seg_rank.take(rows)))]
    first = np.flatnonzero(np.diff(seg_rank.take(rows), prepend=-1))
    return rows[first]


def _BatchContacts(
    rotation: _Rotation,
    buckets: _BaseBuckets,
    centroids: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    seg: np.ndarray,
    position: np.ndarray,
    params: StabilityParams,
) -> _ContactBatch:
    geometry, m = rotation.geometry, len(centroids)
    (fx0, fy0), (fx1, fy1) = rotation.footprint
    pick = np.flatnonzero((x >= fx0) & (x <= fx1) & (y >= fy0) & (y <= fy1))
    x, y, z, seg, position = _Take(pick, x, y, z, seg, position)
    column, inside = ColumnIndex(geometry, x, y, params.column_size_m)
    gap = rotation.bottom_flat.take(np.where(inside, column, len(rotation.bottom_flat) - 1)) - z
    pick = np.flatnonzero((gap >= -params.support_tolerance_m) & (gap < np.inf))
    x, y, z, seg, position, gap = _Take(pick, x, y, z, seg, position, gap)

    # The top `contact_fraction` of the supports, widened to ties with the smallest gap.
    n_under = np.bincount(seg, minlength=m)
    has = n_under > 0
    starts = _Starts(n_under)
    smallest = np.full(m, np.inf)
    if len(gap):
        smallest[has] = np.minimum.reduceat(gap, starts[has])
    threshold = smallest + params.contact_tie_tolerance_m
    n_tied = np.bincount(seg, weights=gap <= np.repeat(threshold, n_under), minlength=m)
    k = np.maximum(1, np.ceil(params.contact_fraction * n_under - 1e-9)).astype(np.int64)
    for g in np.flatnonzero(has & (n_tied < k)):
        segment = gap[starts[g] : starts[g] + n_under[g]]
        threshold[g] = np.partition(segment, k[g] - 1)[k[g] - 1]
    pick = np.flatnonzero(gap <= np.repeat(threshold, n_under))
    x, y, z, seg, position = _Take(pick, x, y, z, seg, position)

    count = np.bincount(seg, minlength=m)
    safe = np.maximum(count, 1)
    d = [c - np.repeat(np.bincount(seg, c, minlength=m) / safe, count) for c in (x, y, z)]
    cov = np.empty((m, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            cov[:, a, b] = cov[:, b, a] = np.bincount(seg, d[a] * d[b], minlength=m) / safe
    eig = np.maximum(np.linalg.eigvalsh(cov)[:, ::-1], 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(eig[:, :1] > 0, eig[:, 1:] / eig[:, :1], 0.0)
    distance, area = _BatchHulls(x, y, count)
    features = np.column_stack(
        [
            np.where(has, smallest, params.no_support_falling_distance_m),
            cov[:, 0, 0] + cov[:, 1, 1],
            cov[:, 2, 2],
            eig,
            ratios,
            np.where(has, distance, -geometry.rho_max),
            area / geometry.hull_area,
        ]
    )
    lowest = np.tile([0.0, 0.0, geometry.lo[2]], (m, 1))
    highest_z = np.full(m, geometry.lo[2])
    if len(seg):
        rank = np.repeat(np.arange(int(has.sum())), count[has])
        starts = _Starts(count)[has]
        row = _SegmentArgExtreme(z, rank, starts, lambda r: buckets.index[position[r]], False)
        lowest[has] = buckets.by_index[buckets.index[position[row]]] - centroids[has]
        highest_z[has] = np.maximum.reduceat(z, starts)
    return _ContactBatch(features, highest_z, lowest)


def _BatchHulls(x: np.ndarray, y: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of the origin to, and area of, the convex hull of each segment's points
    ((x, y) grouped by segment, `count` per segment). Segments without points give 0, 0.

    Exact and vectorised over segments: points strictly inside the octagon of the 8 extreme
    points are dropped (Akl-Toussaint); the rest are ordered by angle about the octagon's
    vertex mean, and points making a non-left turn with their neighbours are removed until
    none is left, which leaves the hull counter-clockwise. Collinear segments keep their two
    extreme points (area 0)."""
    m = len(count)
    distance, area = np.zeros(m), np.zeros(m)
    has = np.flatnonzero(count > 0)
    if not len(has):
        return distance, area
    starts = _Starts(count)[has]
    rank = np.repeat(np.arange(len(has)), count[has])
    s, d = x + y, y - x
    projections = np.stack([x, s, y, d, -x, -s, -y, -d])  # (8, n) counter-clockwise.
    best = np.maximum.reduceat(projections, starts, axis=1)
    rows = np.where(projections == best.take(rank, axis=1), np.arange(len(x)), len(x))
    octagon = np.minimum.reduceat(rows, starts, axis=1)  # (8, h) first extreme rows.
    ox, oy = x.take(octagon), y.take(octagon)
    # Edge k of the octagon as a x + b y + c > 0 strictly inside; a degenerate edge excludes
    # nothing (a = b = 0, c = 1).
    ex, ey = np.roll(ox, -1, axis=0) - ox, np.roll(oy, -1, axis=0) - oy
    degenerate = (ex == 0) & (ey == 0)
    c = np.where(degenerate, 1.0, ey * ox - ex * oy)
    side = (-ey).T.take(rank, axis=0) * x[:, None] + ex.T.take(rank, axis=0) * y[:, None]
    side += c.T.take(rank, axis=0)
    strictly_inside = np.all(side > 1e-15, axis=1)
    strictly_inside[octagon.reshape(-1)] = False  # Its vertices stay (a lone point too).
    keep = np.flatnonzero(~strictly_inside)
    cx, cy = ox.mean(axis=0), oy.mean(axis=0)
    x, y, rank = x[keep], y[keep], rank[keep]
    dx, dy = x - cx.take(rank), y - cy.take(rank)
    angle = np.arctan2(dy, dx)
    order = np.lexsort((dx * dx + dy * dy, angle, rank))
    x, y, rank = x[order], y[order], rank[order]
    # Collinear segments: their two extreme points along the wider axis.
    wide_x = (ox.max(axis=0) - ox.min(axis=0)) >= (oy.max(axis=0) - oy.min(axis=0))
    end_x = np.where(wide_x, ox[[0, 4]], ox[[2, 6]])  # (2, h) the x- or y-extremes.
    end_y = np.where(wide_x, oy[[0, 4]], oy[[2, 6]])
    collinear = np.zeros(len(has), dtype=bool)
    while True:
        n_seg = np.bincount(rank, minlength=len(has))
        first = _Starts(n_seg).take(rank)
        last = first + n_seg.take(rank) - 1
        row = np.arange(len(x))
        prev = np.where(row == first, last, row - 1)
        nxt = np.where(row == last, first, row + 1)
        turn = (x - x.take(prev)) * (y.take(nxt) - y) - (y - y.take(prev)) * (x.take(nxt) - x)
        reflex = turn <= 0
        if not reflex.any():
            break
        left = n_seg - np.bincount(rank[reflex], minlength=len(has))
        collinear |= left < 3
        drop = reflex | collinear.take(rank)
        keep = np.flatnonzero(~drop)
        x, y, rank = x[keep], y[keep], rank[keep]
    # The hull polygons (counter-clockwise), then the collinear segments as two-point polygons.
    n_seg = np.bincount(rank, minlength=len(has))
    first = _Starts(n_seg).take(rank)
    nxt = np.where(np.arange(len(x)) == first + n_seg.take(rank) - 1, first, np.arange(len(x)) + 1)
    two = np.flatnonzero(collinear)
    vx = np.concatenate([x, end_x[0, two], end_x[1, two]])
    vy = np.concatenate([y, end_y[0, two], end_y[1, two]])
    wx = np.concatenate([x.take(nxt), end_x[1, two], end_x[0, two]])
    wy = np.concatenate([y.take(nxt), end_y[1, two], end_y[0, two]])
    owner = np.concatenate([rank, two, two])
    ex, ey = wx - vx, wy - vy
    polygon_area = 0.5 * np.bincount(owner, vx * wy - vy * wx, minlength=len(has))
    length_sq = ex * ex + ey * ey
    with np.errstate(divide="ignore", invalid="ignore"):
        inward = np.where(length_sq > 0, (vx * ey - vy * ex) / np.sqrt(length_sq), np.inf)
    nearest_inward = np.full(len(has), np.inf)
    np.minimum.at(nearest_inward, owner, inward)
    t = np.clip(-(vx * ex + vy * ey) / np.maximum(length_sq, 1e-300), 0.0, 1.0)
    outside = np.full(len(has), np.inf)
    np.minimum.at(outside, owner, np.sqrt((vx + t * ex) ** 2 + (vy + t * ey) ** 2))
    inside = ~collinear & (polygon_area > 0) & (nearest_inward >= 0)
    distance[has] = np.where(inside, nearest_inward, -outside)
    area[has] = np.where(collinear, 0.0, np.maximum(polygon_area, 0.0))
    return distance, area


def _BatchCaging(
    rotation: _Rotation,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    seg: np.ndarray,
    m: int,
    highest_contact_z: np.ndarray,
    params: StabilityParams,
) -> list[np.ndarray]:
    """The fractions below/above the area and, with zone features, the column heights and
    horizontal distances."""
    geometry = rotation.geometry
    pick = np.flatnonzero(CagingInside(geometry, (x, y, z), params))
    x, y, z, seg = _Take(pick, x, y, z, seg)
    zx, zy, zz = CagingZoneIndex(geometry, (x, y, z), params)
    area_z = np.full(m, -np.inf)
    np.maximum.at(area_z, seg, z)
    area_z = np.where(np.isfinite(area_z), area_z, highest_contact_z)
    n = len(rotation.z_sorted)
    below = np.searchsorted(rotation.z_sorted, area_z - params.level_tolerance_m) / n
    above = n - np.searchsorted(rotation.z_sorted, area_z + params.level_tolerance_m, "right")
    parts = [below[:, None], (above / n)[:, None]]
    if not params.zone_features:
        return parts
    heights = np.full(m * 9, -np.inf)
    np.maximum.at(heights, seg * 9 + zx * 3 + zy, z)
    empty_height = -0.5 * (params.caging_scale - 1) * geometry.height
    heights = np.where(np.isfinite(heights), heights - geometry.lo[2], empty_height)
    walls = np.abs(z - geometry.lo[2]) > params.contact_tie_tolerance_m
    pick = np.flatnonzero(walls & ((zx != 1) | (zy != 1)))
    x, y, seg, zx, zy, zz = _Take(pick, x, y, seg, zx, zy, zz)
    horizontal = _Bilinear(rotation, x, y)
    distances = np.full(m * 12, np.inf)
    key = seg * 12 + zz * 4
    for direction, (zone, side) in enumerate(((zx, 0), (zx, 2), (zy, 0), (zy, 2))):
        pick = np.flatnonzero(zone == side)
        np.minimum.at(distances, key.take(pick) + direction, horizontal.take(pick))
    empty_distance = params.caging_scale * float(np.hypot(*geometry.extent[:2]))
    distances = np.where(np.isfinite(distances), distances, empty_distance)
    return parts + [heights.reshape(m, 9), distances.reshape(m, 12)]


def _Bilinear(rotation: _Rotation, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The distance field at (x, y), bilinearly interpolated."""
    f = rotation.field
    nx, ny = f.shape
    u = (x - rotation.field_origin[0]) / rotation.field_step
    v = (y - rotation.field_origin[1]) / rotation.field_step
    i = np.clip(np.floor(u).astype(np.int64), 0, nx - 2)
    j = np.clip(np.floor(v).astype(np.int64), 0, ny - 2)
    fu, fv = u - i, v - j
    flat, k = f.reshape(-1), i * ny + j
    bottom = flat.take(k) * (1 - fu) + flat.take(k + ny) * fu
    top = flat.take(k + 1) * (1 - fu) + flat.take(k + ny + 1) * fu
    return bottom * (1 - fv) + top * fv


def _BatchRelativeHeights(
    rotation: _Rotation,
    buckets: _BaseBuckets,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    seg: np.ndarray,
    position: np.ndarray,
    axis: np.ndarray,
    radius: np.ndarray,
    params: StabilityParams,
) -> np.ndarray:
    """The relative-height cylinders of `radius` (m,) about each candidate's lowest contact
    `axis` (m, 3), from base points (x, y, z) relative to the centroids."""
    geometry, m = rotation.geometry, len(axis)
    n_r, n_theta = params.height_n_r, params.height_n_theta
    half_height = 0.5 * params.caging_scale * geometry.height
    count = np.bincount(seg, minlength=m)  # seg is sorted: expand with repeat, not take.
    ox = x - np.repeat(axis[:, 0], count)
    oy = y - np.repeat(axis[:, 1], count)
    distance_sq = ox * ox
    distance_sq += oy * oy
    inside = distance_sq <= np.repeat(radius * radius, count)
    inside &= z >= geometry.centre[2] - half_height
    inside &= z <= geometry.centre[2] + half_height
    pick = np.flatnonzero(inside)
    seg, ox, oy, z, distance_sq = _Take(pick, seg, ox, oy, z, distance_sq)
    out = np.zeros((m, n_r * n_theta))
    if not len(seg):
        return out
    count = np.bincount(seg, minlength=m)
    has = count > 0
    rank = np.repeat(np.arange(int(has.sum())), count[has])
    highest = _SegmentArgExtreme(
        z, rank, _Starts(count)[has], lambda r: buckets.index[position[pick[r]]], largest=True
    )
    reference = np.zeros(m)
    far = np.sqrt(distance_sq[highest]) > 1e-12
    reference[np.flatnonzero(has)[far]] = np.arctan2(oy[highest[far]], ox[highest[far]])
    azimuth = np.arctan2(oy, ox)
    azimuth -= np.repeat(reference, count)
    cells = HeightCells(distance_sq, azimuth, np.repeat(radius, count), n_r, n_theta)
    top = np.full(m * n_r * n_theta, -np.inf)
    np.maximum.at(top, seg * (n_r * n_theta) + cells, z)
    top = top.reshape(m, n_r * n_theta)
    return np.where(np.isfinite(top), (top - axis[:, 2:3]) / geometry.height, 0.0)


def _BatchHistograms(
    rotation: _Rotation,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    seg: np.ndarray,
    m: int,
    params: StabilityParams,
) -> list[np.ndarray]:
    n_cells = params.hist_n_rho * params.hist_n_z
    cells, inside = HistogramBins(rotation.geometry, (x, y, z), params.hist_n_rho, params.hist_n_z)
    key = seg * n_cells + cells
    base = np.bincount(key, weights=inside, minlength=m * n_cells).reshape(m, n_cells)
    obj = np.broadcast_to(rotation.object_histogram, (m, n_cells))
    parts = [obj, base]
    if params.hist_ratio:
        parts.append(RatioHistogram(obj, base, params.ratio_cap))
    return parts
