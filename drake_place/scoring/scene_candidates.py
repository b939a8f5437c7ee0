"""Candidate placements of every object on every area and on every other object, as the placement
program needs them (Sec. VII-D of the paper): configurations j with their footprints, locations k
on a grid over each area, direct candidates t_ijrk and stacked candidates s_ijrtk, each with a pose.

Frames: an object's cloud is expressed in its frame O (origin at the cloud's centroid, axes those
of W when it was perceived; see `ObjectCloud`). Areas are clouds in W; an area's frame is W (its
locations are world XY points). Configuration j rotates O by `CubeRotations()[j]`.

Stacking: object r in configuration t is a base for object i when r's footprint in t is larger
(the program's stacking order) and its top is a support (`SupportsStacking`). Object i is sampled
on r's cloud rotated by R_t with O_r at the origin (the frame B of the pile's base); its poses
X_BO are then moved with r's planned pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from drake_place.candidates.hanging_placements import SampleHangingPlacements
from drake_place.candidates.sampling import (
    NUM_CONFIGURATIONS,
    CandidateSet,
    CubeRotations,
    SampleLocations,
    SamplePlacements,
)
from drake_place.cloud import Cloud, CloudError
from drake_place.perception.preprocessing import ProjectOntoLocalPlanes
from optimization.placement_problem import ObjectConfiguration


@dataclass(frozen=True)
class ObjectCloud:
    """An object to place: its cloud in its frame O, and where O and its model frame M are."""

    name: str
    cloud_O: Cloud  # Points p_OP (m), centred on their centroid.
    X_WO: np.ndarray = field(default_factory=lambda: np.eye(4))  # Where O is now (start pose).
    X_OM: np.ndarray = field(default_factory=lambda: np.eye(4))  # The model frame M in O.
    # Perceived objects: points p_OP (m) of the underside the cameras could not see (see
    # HiddenUnderside), used where the object must not pass through its base (lowering and
    # the penetration test) and by the stability features (`solid_O`: the model learnt them
    # on whole surfaces; a shell open below makes an upturned cup or bowl look as well seated
    # as an upright one). Not by the semantic features (learnt on clouds as the cameras see
    # them). None: the cloud is the whole surface.
    hidden_O: np.ndarray | None = None
    # Perceived objects: the visible points with the depth noise across the surface removed
    # (ProjectOntoLocalPlanes), with which the kept poses are settled onto their base (so that
    # the sensor noise's extremes do not hold the object up). None: the cloud as it is.
    settle_O: np.ndarray | None = None

    @staticmethod
    def FromWorldCloud(name: str, cloud_W: Cloud, X_WM: np.ndarray | None = None) -> ObjectCloud:
        """An object perceived in W: O is W translated to the cloud's centroid; `X_WM` (the
        model frame's current pose, when known) gives X_OM, else M = O. Its unseen underside
        is filled in (HiddenUnderside)."""
        cloud_W.require_valid(f"object '{name}' cloud", min_points=5)
        X_WO = np.eye(4)
        X_WO[:3, 3] = cloud_W.xyz.mean(axis=0)
        X_OW = np.eye(4)
        X_OW[:3, 3] = -X_WO[:3, 3]
        X_OM = np.eye(4) if X_WM is None else X_OW @ np.asarray(X_WM, dtype=np.float64)
        hidden_O = HiddenUnderside(cloud_W.xyz) - X_WO[:3, 3]
        smooth_W = ProjectOntoLocalPlanes(cloud_W.xyz, OBJECT_SETTLE_NEIGHBOURS)
        settle_O = np.vstack([smooth_W, HiddenUnderside(smooth_W)]) - X_WO[:3, 3]
        return ObjectCloud(name, cloud_W.transformed(X_OW), X_WO, X_OM, hidden_O, settle_O)

    @property
    def solid_O(self) -> Cloud:
        """The cloud with its hidden underside: what must not pass through a base, and what the
        stability features see."""
        if self.hidden_O is None or not len(self.hidden_O):
            return self.cloud_O
        return Cloud(np.vstack([self.cloud_O.xyz, self.hidden_O]))


# Neighbours of the local planes that take the depth noise off perceived clouds for settling.
OBJECT_SETTLE_NEIGHBOURS = 32
AREA_SETTLE_NEIGHBOURS = 48

# Spacing (m) of the points filling in an object's unseen underside.
HIDDEN_SPACING_M = 0.005


def HiddenUnderside(xyz_W: np.ndarray, spacing_m: float = HIDDEN_SPACING_M) -> np.ndarray:
    """Points (m, in W) of what cameras above an object cannot see, the object taken to be
    solid below its visible surface down to where it stood: a bottom face at the cloud's lowest
    point under every occupied column (`spacing_m` square, vertical), and the side walls from
    there up to the lowest visible point of each column on the footprint's boundary. Without
    them a partial view is a hollow shell, and lowering it onto a base can sink it through the
    base wherever the shell's open side is over the base."""
    xyz = np.asarray(xyz_W, dtype=np.float64)
    z0 = float(xyz[:, 2].min())
    cells = np.floor(xyz[:, :2] / spacing_m).astype(np.int64)
    cells, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    # Each column's lowest visible point: the walls and the bottom go straight down from it
    # (its xy lies on the object's surface, where a cell's centre may be half a cell inside).
    order = np.lexsort((xyz[:, 2], inverse))
    first = order[np.r_[0, np.flatnonzero(np.diff(inverse[order])) + 1]]
    lowest = xyz[first, 2]
    centres = xyz[first, :2]
    bottom = np.column_stack([centres, np.full(len(cells), z0)])
    occupied = {tuple(c) for c in cells}
    steps = ((1, 0), (-1, 0), (0, 1), (0, -1))
    edge = np.array(
        [any((c[0] + dx, c[1] + dy) not in occupied for dx, dy in steps) for c in cells]
    )
    walls = []
    for centre, top in zip(centres[edge], lowest[edge], strict=True):
        z = np.arange(z0 + spacing_m, top, spacing_m)
        walls.append(np.column_stack([np.tile(centre, (len(z), 1)), z]))
    return np.vstack([bottom, *walls]) if walls else bottom


@dataclass(frozen=True)
class AreaCloud:
    """A placing area: its cloud in W."""

    name: str
    cloud_W: Cloud
    is_area: bool = True  # False for the top of another object (semantic base height 0).
    # Finer samples of the same surface (with normals), for hanging placements; None: cloud_W.
    fine_cloud_W: Cloud | None = None
    # Perceived areas: the cloud without its depth noise across the surface, onto which the
    # kept poses are settled (see ObjectCloud.settle_O). None: cloud_W.
    settle_W: Cloud | None = None

    @staticmethod
    def Perceived(name: str, cloud_W: Cloud) -> AreaCloud:
        """An area seen by a depth camera: its noise taken off for settling the poses."""
        cloud_W.require_valid(f"area '{name}' cloud")
        smooth = ProjectOntoLocalPlanes(cloud_W.xyz, AREA_SETTLE_NEIGHBOURS)
        return AreaCloud(name, cloud_W, settle_W=Cloud(smooth))


def ConfigurationFootprints(cloud_O: Cloud, stack_height_ratio: float = 1.5):
    """The 24 configurations' footprints: for each j, an ObjectConfiguration whose rectangle
    (yaw 0, in W axes) is centred on the rotated cloud's centroid and holds all its XY points."""
    rotations = CubeRotations()
    configurations = []
    for j in range(NUM_CONFIGURATIONS):
        p = cloud_O.xyz @ rotations[j].T
        p = p - p.mean(axis=0)
        half = np.maximum(np.abs(p[:, :2]).max(axis=0), 1e-3)
        configurations.append(
            ObjectConfiguration(
                half_extents_m=(float(half[0]), float(half[1])),
                yaw_rad=0.0,
                supports_stacking=SupportsStacking(p, stack_height_ratio),
            )
        )
    return tuple(configurations)


def SupportsStacking(
    p_rotated: np.ndarray,
    height_ratio: float = 1.5,
    top_band_m: float = 0.01,
    top_fraction: float = 0.3,
) -> bool:
    """Whether something may rest on an object whose points are `p_rotated` (n, 3): it is not
    taller than `height_ratio` times its smaller horizontal size (not a book on its edge, nor a
    glass standing on its stem's side), and the points within `top_band_m` of its top cover at
    least `top_fraction` of its footprint's bounding box (a flat-ish top)."""
    size = p_rotated.max(axis=0) - p_rotated.min(axis=0)
    if size[2] > height_ratio * min(size[0], size[1]):
        return False
    top = p_rotated[p_rotated[:, 2] > p_rotated[:, 2].max() - top_band_m]
    if len(top) < 3:
        return False
    top_size = top[:, :2].max(axis=0) - top[:, :2].min(axis=0)
    return bool(top_size[0] * top_size[1] >= top_fraction * size[0] * size[1])


@dataclass(frozen=True)
class DirectCandidateSet:
    """Candidates of one object on one area, with the area location each one is centred on."""

    candidates: CandidateSet
    location: np.ndarray  # (n,) index into the area's locations.


def AreaLocations(area: AreaCloud, spacing_m: float, seed: int) -> np.ndarray:
    """(L, 2) the area's locations k: cell centres of a `spacing_m` grid over its points (W)."""
    return SampleLocations(area.cloud_W, spacing_m=spacing_m, jitter=False, seed=seed)


def SampleDirect(
    obj: ObjectCloud,
    area: AreaCloud,
    locations_xy: np.ndarray,
    *,
    spacing_m: float,
    seed: int,
    configurations=None,
    hanging: bool = False,
    surface=None,
    outline: AreaOutline | None = None,
) -> DirectCandidateSet | None:
    """Candidates of `obj` on `area` centred on the area's grid locations, with `hanging` also
    the hanging ones (drake_place.candidates.hanging_placements, when both clouds have normals),
    each at the location nearest its centroid; None if the object lands nowhere on it. `surface`
    (sampling.BaseSurface of the area's cloud) saves recomputing it for every object. With the
    area's `outline` (AreaOutline), lowered candidates whose centroid is outside it are
    dropped."""
    try:
        candidates = SamplePlacements(
            obj.solid_O,
            area.cloud_W,
            seed=seed,
            spacing_m=spacing_m,
            jitter=False,
            configurations=configurations,
            surface=surface,
        )
    except CloudError:
        candidates = None
    hung = None
    base = area.fine_cloud_W if area.fine_cloud_W is not None else area.cloud_W
    if hanging and obj.cloud_O.normals is not None and base.normals is not None:
        configuration, X_WO = SampleHangingPlacements(
            obj.cloud_O, base, configurations=configurations, seed=seed
        )
        if len(X_WO):
            hung = CandidateSet(
                object_index=0,
                base_index=0,
                X_WB=np.eye(4),
                configuration=configuration,
                X_WO=X_WO,
            )
    if candidates is None and hung is None:
        return None
    if hung is not None:
        candidates = hung if candidates is None else _Joined(candidates, hung)
    # The rotated cloud's centroid is over the location: O's origin is the centroid.
    distance, location = cKDTree(locations_xy).query(candidates.X_WO[:, :2, 3])
    keep = distance < 0.5 * spacing_m
    if outline is not None:
        # And within the area's outline: a location's cell centre can lie beyond the area's
        # edge, where an object lowered there hangs by a hook or a rim off the edge with its
        # centre of mass over nothing (a candy cane on a desk's edge).
        keep &= outline.Contains(candidates.X_WO[:, :2, 3])
    if hung is not None:  # Hanging ones lie where they fit, not on the grid: the nearest.
        keep[len(candidates) - len(hung.X_WO) :] = True
    if not keep.any():
        return None
    return DirectCandidateSet(candidates.select(np.flatnonzero(keep)), location[keep])


@dataclass(frozen=True)
class AreaOutline:
    """An area's outline seen from above: the convex hull of its cloud's XY points (W, m), gaps
    between a rack's rails or a holder's slots included."""

    equations: np.ndarray  # (m, 3): a x + b y + c <= 0 inside, (a, b) unit.

    @staticmethod
    def Of(cloud_W: Cloud, resolution_m: float = 0.01) -> AreaOutline:
        """The outline of `cloud_W` (its XY points rounded to `resolution_m` first, which
        moves the hull by at most that much and keeps it cheap for a floor's 500k points)."""
        xy = np.unique(np.round(cloud_W.xyz[:, :2] / resolution_m), axis=0) * resolution_m
        try:
            return AreaOutline(ConvexHull(xy).equations)
        except QhullError:  # Collinear or too few points: their bounding box.
            lo, hi = xy.min(axis=0), xy.max(axis=0)
            return AreaOutline(
                np.array([[-1, 0, lo[0]], [1, 0, -hi[0]], [0, -1, lo[1]], [0, 1, -hi[1]]], float)
            )

    def Contains(self, xy: np.ndarray, tolerance_m: float = 1e-9) -> np.ndarray:
        """(n,) whether each XY point (n, 2) lies within the outline."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.all(xy @ self.equations[:, :2].T + self.equations[:, 2] <= tolerance_m, axis=1)


def _Joined(a: CandidateSet, b: CandidateSet) -> CandidateSet:
    """The candidates of `a`, then those of `b` (same object and base)."""
    return CandidateSet(
        object_index=a.object_index,
        base_index=a.base_index,
        X_WB=a.X_WB,
        configuration=np.concatenate([a.configuration, b.configuration]),
        X_WO=np.concatenate([a.X_WO, b.X_WO]),
        n_sampled=a.n_sampled,
        n_penetrating=a.n_penetrating,
    )


def StackBaseCloud(base: ObjectCloud, configuration: int) -> Cloud:
    """The cloud of `base` in configuration t, in the pile frame B (O_base at the origin)."""
    X = np.eye(4)
    X[:3, :3] = CubeRotations()[configuration]
    return base.cloud_O.transformed(X)


def ObjectFromModelCloud(name: str, cloud_M: Cloud, X_WM: np.ndarray | None = None) -> ObjectCloud:
    """An object whose cloud is in its model frame M (sampled from its model, or a cloud file):
    O is M translated to the cloud's centroid."""
    cloud_M.require_valid(f"object '{name}' cloud", min_points=5)
    X_OM = np.eye(4)
    X_OM[:3, 3] = -cloud_M.xyz.mean(axis=0)
    X_WM = np.eye(4) if X_WM is None else np.asarray(X_WM, dtype=np.float64)
    X_MO = np.eye(4)
    X_MO[:3, 3] = -X_OM[:3, 3]
    return ObjectCloud(name, cloud_M.transformed(X_OM), X_WM @ X_MO, X_OM)
