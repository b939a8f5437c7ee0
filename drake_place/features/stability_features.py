"""Stability features of candidate placements (Sec. V-A; Table IV and footnote 5 of the paper).

Single-object: 145 = 12 supporting-contact + 37 caging (9 column heights, 12 horizontal
distances, 16 relative-height cells) + 96 histogram features (32 object, 32 base, 32 ratios).
Multi-object: 178 = 12 supporting-contact + 4 relative-height cells (n_r = 1, n_theta = 4) + 162
histogram features (9 x 9 for the object and for the base, no ratios). `feature_names(kind)` lists
them in order. `ComputeStabilityFeatures` is the fast path: it precomputes per object rotation,
gathers the base points near each candidate from a bucketed copy of the base, and computes the
features of many candidates at once with segment reductions. `naive_stability_features` holds a
direct per-candidate k-d-tree implementation of the same definitions, used as the reference;
`stability_definitions` holds the parts both share (placement frame, hulls, caging zones,
histogram and height cells).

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
with it); the base is rotated into F's axes and sorted by XY bucket once per distinct F (4 for
the configurations). The compiled kernel (`stability_kernel.CandidateFeatures`) then walks, for
each candidate, the buckets under its footprint (contacts) and those under the union of the
caging box, the histogram disk and the relative-height disk about the lowest contact (the rest),
one pass each. The contact hull is exact (an Akl-Toussaint octagon filter, then Andrew's
monotone chain). The one inexact part: the caging distances come from a bilinear distance field
of the XY projection of O' on a grid of about `distance_field_nodes` nodes over the caging space
(error below the grid's cell diagonal, against the naive reference's exact k-d-tree distances).
Everything else agrees with the reference to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from drake_place.cloud import Cloud
from drake_place.features import stability_kernel
from drake_place.features.stability_definitions import (
    CagingBox,
    HistogramBins,
    MakeObjectGeometry,
    ObjectGeometry,
    PlacementFrame,
    RequireObjectCloud,
    RequirePoses,
)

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
    """The base points in the axes of one placement frame, sorted by XY bucket."""

    x: np.ndarray  # (n,) sorted by bucket.
    y: np.ndarray
    z: np.ndarray
    index: np.ndarray  # (n,) base index of each sorted point.
    origin: np.ndarray  # (2,)
    size: float
    shape: tuple[int, int]
    starts: np.ndarray  # (nx * ny + 1,) start of each bucket in the sorted arrays.


class StabilityFeatureComputer:
    """Computes the stability features of many candidate poses of one object on one base.

    Precomputes the object's geometry in its placement frame once per distinct R_FO, and a
    bucketed copy of the base once per distinct placement frame; batches of candidates that
    share a rotation are then computed by the compiled kernel (`stability_kernel`), which
    walks each candidate's nearby base buckets. Reuse one computer for many calls on the same
    object and base."""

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

    def Compute(self, X_WO: np.ndarray) -> np.ndarray:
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
            out[members] = self._Batch(rotation, buckets, centroids)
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

    # -- the candidates sharing a rotation ------------------------------------------------------

    def _Batch(
        self, rotation: _Rotation, buckets: _BaseBuckets, centroids: np.ndarray
    ) -> np.ndarray:
        params, geometry = self._params, rotation.geometry
        out = np.empty((len(centroids), params.num_features))
        fp = np.zeros(stability_kernel.NUM_FLOAT_PARAMS)
        fp[stability_kernel.F_CONTACT_FRACTION] = params.contact_fraction
        fp[stability_kernel.F_TIE_TOLERANCE] = params.contact_tie_tolerance_m
        fp[stability_kernel.F_SUPPORT_TOLERANCE] = params.support_tolerance_m
        fp[stability_kernel.F_LEVEL_TOLERANCE] = params.level_tolerance_m
        fp[stability_kernel.F_NO_SUPPORT_FALLING] = params.no_support_falling_distance_m
        fp[stability_kernel.F_CAGING_SCALE] = params.caging_scale
        fp[stability_kernel.F_RATIO_CAP] = params.ratio_cap
        fp[stability_kernel.F_COLUMN_SIZE] = params.column_size_m
        fp[stability_kernel.F_HULL_AREA] = geometry.hull_area
        fp[stability_kernel.F_RHO_MAX] = geometry.rho_max
        fp[stability_kernel.F_FIELD_STEP] = rotation.field_step
        fp[stability_kernel.F_HISTOGRAM_RADIUS] = rotation.histogram_radius
        fp[stability_kernel.F_GATHER_PAD] = 1e-9 * rotation.gather_half_width
        fp[stability_kernel.F_BUCKET_SIZE] = buckets.size
        ip = np.zeros(stability_kernel.NUM_INT_PARAMS, dtype=np.int64)
        ip[stability_kernel.I_ZONE_FEATURES] = params.zone_features
        ip[stability_kernel.I_HEIGHT_N_R] = params.height_n_r
        ip[stability_kernel.I_HEIGHT_N_THETA] = params.height_n_theta
        ip[stability_kernel.I_HIST_N_RHO] = params.hist_n_rho
        ip[stability_kernel.I_HIST_N_Z] = params.hist_n_z
        ip[stability_kernel.I_HIST_RATIO] = params.hist_ratio
        ip[stability_kernel.I_COLUMNS_X], ip[stability_kernel.I_COLUMNS_Y] = geometry.column_counts
        ip[stability_kernel.I_BUCKETS_X], ip[stability_kernel.I_BUCKETS_Y] = buckets.shape
        stability_kernel.CandidateFeatures(
            np.ascontiguousarray(centroids, dtype=np.float64),
            buckets.x,
            buckets.y,
            buckets.z,
            buckets.index,
            buckets.starts,
            buckets.origin,
            geometry.lo,
            geometry.hi,
            rotation.bottom_flat,
            np.ascontiguousarray(geometry.hull_vertices),
            rotation.z_sorted,
            rotation.object_histogram,
            rotation.field,
            rotation.field_origin,
            rotation.footprint,
            rotation.space,
            np.stack(CagingBox(geometry, params)),
            fp,
            ip,
            out,
        )
        return out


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
        index=order.astype(np.int64),
        origin=origin,
        size=size,
        shape=shape,
        starts=starts,
    )


def CompileKernel() -> None:
    """Compiles the feature kernel (`stability_kernel`) into numba's on-disk cache, so that the
    first real call does not pay for it (`make` runs this after installing)."""
    g = np.linspace(-0.05, 0.05, 6)
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    box = Cloud(np.column_stack([x, y, 0.5 * z]))
    plane = Cloud(np.column_stack([2 * x, 2 * y, np.zeros_like(x)]))
    X_WO = np.eye(4)
    X_WO[2, 3] = 0.025
    for kind in KINDS:
        ComputeStabilityFeatures(box, plane, X_WO, kind=kind)


if __name__ == "__main__":
    CompileKernel()
