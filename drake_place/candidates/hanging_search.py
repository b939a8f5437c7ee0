"""The search for hanging poses of one object configuration (steps 4 and 5 of
`hanging_placements`' method): the base seen from a frame turned by a yaw (`_Context`), the
connected components of valid XY shifts per height offset (`_Components`), and each candidate's
checks (support under the centroid, lowering to a clearance, no penetration of either cloud)
(`_HangConfiguration`). Lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError, cKDTree

from drake_place.candidates.layer_correlation import _BaseLayers, _Correlate, _Inverse, _Spectra
from drake_place.candidates.object_seats import _SEAT_NZ, _Levels, _ObjectConfiguration, _Straddles
from drake_place.candidates.sampling import MakeTransform
from drake_place.candidates.voxel_solids import _WALL_NZ, _Grid, _RotateGrid

_MIN_SUPPORT_VOXELS = 2
_CLEARANCE_M = 0.001
_PENETRATION_TOLERANCE_M = 0.0005
_TRIES_PER_COMPONENT = 3
_CONTACT_LAYERS = 4  # Base layers under a seat tested first for collisions.


def _BestShift(cells: np.ndarray) -> np.ndarray:
    """The cells (k, 2) of a connected component ordered by clearance: largest distance to
    its border first (capped at its upper quartile, so that a strip's local widening does not
    win over its middle), ties by distance to its mean cell, then position."""
    lo = cells.min(axis=0)
    mask = np.zeros(tuple(cells.max(axis=0) - lo + 3), dtype=bool)
    mask[cells[:, 0] - lo[0] + 1, cells[:, 1] - lo[1] + 1] = True
    clearance = ndimage.distance_transform_edt(mask)[
        cells[:, 0] - lo[0] + 1, cells[:, 1] - lo[1] + 1
    ]
    clearance = np.minimum(clearance, np.percentile(clearance, 75))
    middle = np.linalg.norm(cells - cells.mean(axis=0), axis=1)
    return cells[np.lexsort((cells[:, 1], cells[:, 0], middle, -clearance))]


class _Surface:
    """An oriented cloud (points, outward normals) with a k-d tree and a map of the cells of
    size `radius` near its points, for the point checks."""

    def __init__(self, xyz: np.ndarray, normals: np.ndarray, radius: float):
        self.xyz, self.normals, self.radius = xyz, normals, radius
        self.tree = cKDTree(xyz)
        self.lo = xyz.min(axis=0) - 2 * radius
        cells = np.floor((xyz - self.lo) / radius).astype(np.int64)
        occupied = np.zeros(tuple(cells.max(axis=0) + 3), dtype=bool)
        occupied[cells[:, 0], cells[:, 1], cells[:, 2]] = True
        self.near = ndimage.maximum_filter(occupied, size=3, mode="constant", cval=False)
        self.hi = self.lo + np.array(self.near.shape) * radius

    def Penetrated(self, q: np.ndarray) -> bool:
        """Whether a point of q is behind the tangent planes of all its (at least 3, at most
        12) neighbours here within `radius` by more than the penetration tolerance: inside the
        solid this surface bounds, wherever the surface runs nearby."""
        q = q[np.all((q >= self.lo) & (q < self.hi), axis=1)]
        cells = np.floor((q - self.lo) / self.radius).astype(np.int64)
        inside = np.all((cells >= 0) & (cells < np.array(self.near.shape)), axis=1)
        inside[inside] = self.near[cells[inside, 0], cells[inside, 1], cells[inside, 2]]
        q = q[inside]
        if len(q) == 0:
            return False
        distance, index = self.tree.query(q, k=12, distance_upper_bound=self.radius)
        found = np.isfinite(distance)
        rows = np.nonzero(found.sum(axis=1) >= 3)[0]
        if len(rows) == 0:
            return False
        idx = np.where(found[rows], index[rows], 0)
        signed = np.einsum("ikj,ikj->ik", q[rows, None, :] - self.xyz[idx], self.normals[idx])
        signed = np.where(found[rows], signed, -np.inf)
        return bool(np.any(signed.max(axis=1) < -_PENETRATION_TOLERANCE_M))


def _TurnedBase(
    yaw: np.ndarray,
    unturned: _Context,
    solid: np.ndarray,
    tops: np.ndarray,
    grid: _Grid,
) -> _Context:
    """The base (`unturned`, from its solid and overhang tops on `grid`) seen from a frame W'
    turned by `yaw`, half a turn about z (p_W = yaw p_W'): the grids turned, and the transforms
    of the turned layers from the others' (a real array reversed along both axes has the
    conjugate transform, times a phase)."""
    solid, turned = _RotateGrid(solid, grid, yaw.T)
    tops, _ = _RotateGrid(tops, grid, yaw.T)
    (nx, ny), (fx, fy) = solid.shape[:2], unturned.layers.fft_shape
    kx = np.arange(fx)[:, None] * ((nx - 1) / fx)
    ky = np.arange(fy // 2 + 1)[None, :] * ((ny - 1) / fy)
    phase = np.exp(-2j * np.pi * (kx + ky)).astype(np.complex64)
    return replace(
        unturned,
        yaw=yaw,
        base_grid=turned,
        layers=unturned.layers.Turned(phase),
        top_spectra=phase * np.conj(unturned.top_spectra),
        tops=tops,
    )


def _BaseContext(
    solid: np.ndarray,
    tops: np.ndarray,
    grid: _Grid,
    xyz: np.ndarray,
    normals: np.ndarray,
    radius: float,
    floor_z: float,
    fft_shape: tuple[int, int],
) -> _Context:
    """The base from its solid and overhang tops on `grid` and its points in the window (in W),
    with their transforms and the point checks' structures."""
    top_layers = np.nonzero(tops.any(axis=(0, 1)))[0]
    up = normals[:, 2] > _WALL_NZ
    return _Context(
        h=grid.h,
        yaw=np.eye(3),
        base_grid=grid,
        layers=_BaseLayers(solid, fft_shape),
        top_layers=top_layers,
        rest_top_layers=_Levels(tops),
        top_spectra=_Spectra(np.moveaxis(tops[:, :, top_layers], 2, 0), fft_shape),
        tops=tops,
        base_surface=_Surface(xyz, normals, radius),
        base_up_tree=cKDTree(xyz[up, :2]) if up.any() else None,
        base_up_xyz=xyz[up],
        floor_z=floor_z,
    )


@dataclass(frozen=True)
class _Context:
    """The base seen from a frame W' (p_W = yaw p_W'): its grids and their transforms there;
    its points (for the checks) stay in W."""

    h: float
    yaw: np.ndarray
    base_grid: _Grid
    layers: _BaseLayers
    top_layers: np.ndarray  # (t,) base layers holding overhang tops.
    rest_top_layers: np.ndarray  # The ones of them holding many (rest levels).
    top_spectra: np.ndarray  # (t, ...) their spectra.
    tops: np.ndarray  # The overhang tops, a boolean grid like the base's.
    base_surface: _Surface  # The base's points in the window, for the point checks.
    base_up_tree: cKDTree | None  # XY of the base's up-facing points.
    base_up_xyz: np.ndarray
    floor_z: float


def _Components(o: _ObjectConfiguration, context: _Context) -> list[tuple[int, int, np.ndarray]]:
    """(size, m, cells (k, 2) of XY shift indices) of each connected component of valid XY
    shifts of configuration o for each height offset m (object layer k on base layer k + m),
    largest first, without the ones overlapping a larger one of a neighbouring offset. Tests
    from the cheapest: support, collisions in the layers under the seats, the centroid inside
    the support, then all collisions."""
    ijk = np.argwhere(o.seat)
    if not _Straddles(o.grid.origin[:2] + (ijk[:, :2] + 0.5) * o.grid.h, o.centroid[:2], o.grid.h):
        return []
    layers = context.layers
    fft_shape = layers.fft_shape
    nox, noy, _ = o.grid.shape
    nbx, nby, _ = context.base_grid.shape
    shapes = ((nox, noy), (nbx, nby))
    seat_layers = np.nonzero(o.seat.any(axis=(0, 1)))[0]
    seat_spectra = o.SeatSpectra(fft_shape)
    rest_layers = _Levels(o.seat)
    lowest = int(np.nonzero(o.solid.any(axis=(0, 1)))[0][0])
    grid_z = context.base_grid.origin[2]
    offsets = np.unique((context.rest_top_layers[None, :] + 1 - rest_layers[:, None]).ravel())
    found = []
    for m in offsets:
        if grid_z + (lowest + m) * context.h < context.floor_z - context.h:
            continue  # Below the floor.
        # A seat voxel rests on a base top right below it, or a voxel lower (the sheets'
        # voxels are a layer off here and there).
        below = np.concatenate([seat_layers + m - 1, seat_layers + m - 2])
        pairs = np.nonzero(np.isin(below, context.top_layers))[0]
        if len(pairs) == 0:
            continue
        seat_index = pairs % len(seat_layers)
        tops = context.top_spectra[np.searchsorted(context.top_layers, below[pairs])]

        def Supported(d: int, seat_index=seat_index, tops=tops) -> np.ndarray:
            support = _Correlate(seat_spectra[d][seat_index], tops, shapes, fft_shape)
            return support >= (_MIN_SUPPORT_VOXELS if d == 0 else 1) - 0.5

        valid = Supported(0)
        if not valid.any():
            continue
        under = np.unique(below[pairs][:, None] - np.arange(_CONTACT_LAYERS))
        under = under[(under >= 0) & (under - m >= 0) & (under - m < o.solid.shape[2])]
        total = np.zeros_like(seat_spectra[0, 0])
        for j in under:
            total += o.Layer(int(j - m), fft_shape) * layers.Layer(int(j))
        valid &= _Inverse(total, shapes, fft_shape) < 0.5
        for d in range(1, 9):
            if not valid.any():
                break
            valid &= Supported(d)
        if not valid.any():
            continue
        valid &= layers.Collisions(o.Changes(fft_shape), int(m), shapes) < 0.5
        if not valid.any():
            continue
        labels, _ = ndimage.label(valid, structure=np.ones((3, 3), dtype=bool))
        cells = np.argwhere(labels)
        label = labels[cells[:, 0], cells[:, 1]]
        order = np.argsort(label, kind="stable")
        starts = np.searchsorted(label[order], np.arange(1, label.max() + 1))
        for group in np.split(order, starts[1:]):
            found.append((len(group), int(m), cells[group]))
    found.sort(key=lambda f: (-f[0], f[1]))
    kept, claimed = [], {}
    for size, m, cells in found:
        if any(
            claimed[m2][cells[:, 0], cells[:, 1]].any()
            for m2 in range(m - 2, m + 3)
            if m2 in claimed
        ):
            continue
        kept.append((size, m, cells))
        mask = claimed.setdefault(m, np.zeros(valid.shape, dtype=bool))
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                i = np.clip(cells[:, 0] + di, 0, valid.shape[0] - 1)
                j = np.clip(cells[:, 1] + dj, 0, valid.shape[1] - 1)
                mask[i, j] = True
    return kept


def _Support(
    o: _ObjectConfiguration, context: _Context, shift: np.ndarray
) -> tuple[np.ndarray, float]:
    """The XY (k, 2) (in the rotated object's frame) of the seat voxels resting on a base top
    (right below, or a voxel lower) with the object's voxels shifted by `shift` (3,), and how
    far the centroid may be outside them (m)."""
    seat = np.argwhere(o.seat)
    base = seat + shift
    rests = np.zeros(len(seat), dtype=bool)
    for drop in (1, 2):
        b = base - [0, 0, drop]
        inside = np.all((b >= 0) & (b < np.array(context.tops.shape)), axis=1)
        rests[inside] |= context.tops[b[inside, 0], b[inside, 1], b[inside, 2]]
    seat = seat[rests]
    tolerance = o.Tolerance(seat[:, 2], o.arch[seat[:, 0], seat[:, 1], seat[:, 2]])
    xy = o.grid.origin[:2] + (seat[:, :2] + 0.5) * o.grid.h
    return xy, float(tolerance.max()) if len(seat) else 0.0


def _HoldsCentroid(support_xy: np.ndarray, centroid_xy: np.ndarray, tolerance: float) -> bool:
    """Whether the centroid is within `tolerance` of the convex hull of the support points."""
    if len(support_xy) == 0:
        return False
    if len(support_xy) >= 3:
        try:
            equations = ConvexHull(support_xy).equations
            return bool(np.max(equations[:, :2] @ centroid_xy + equations[:, 2]) <= tolerance)
        except QhullError:
            pass  # All on a line: the segment between its ends.
    axis = support_xy[-1] - support_xy[0]
    if np.linalg.norm(axis) == 0:
        return bool(np.linalg.norm(support_xy[0] - centroid_xy) <= tolerance)
    t = (support_xy - support_xy[0]) @ axis / (axis @ axis)
    a, b = support_xy[np.argmin(t)], support_xy[np.argmax(t)]
    u = np.clip((centroid_xy - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return bool(np.linalg.norm(a + u * (b - a) - centroid_xy) <= tolerance)


def _Lowered(p_WP: np.ndarray, seat: np.ndarray, context: _Context) -> float:
    """The height change (metres) putting the seat points of the placed object points p_WP (in
    W) a
    clearance above the base's up-facing points within a voxel horizontally and below them
    (0 when there are none)."""
    if context.base_up_tree is None or not seat.any():
        return 0.0
    h = context.h
    p = p_WP[seat]
    distance, index = context.base_up_tree.query(p[:, :2], k=8, distance_upper_bound=h)
    found = np.isfinite(distance)
    if not found.any():
        return 0.0
    q_z = context.base_up_xyz[np.where(found, index, 0), 2]
    gap = p[:, 2:3] - q_z
    gap = np.where(found & (gap > -h) & (gap < 3 * h), gap, np.inf)
    smallest = float(gap.min())
    return 0.0 if not np.isfinite(smallest) else _CLEARANCE_M - smallest


def _HangConfiguration(
    o: _ObjectConfiguration, p_O: np.ndarray, n_O: np.ndarray, context: _Context, max_count: int
) -> list[np.ndarray]:
    """Up to `max_count` verified hanging poses X_WO of configuration o, best first."""
    h = context.h
    nox, noy, _ = o.grid.shape
    p_R, n_R = p_O @ o.R.T, n_O @ o.R.T
    seat = n_R[:, 2] < -_SEAT_NZ
    if "surface" not in o.cache:
        o.cache["surface"] = _Surface(p_R, n_R, context.base_surface.radius)
    surface = o.cache["surface"]
    poses = []
    for _, m, cells in _Components(o, context):
        if len(poses) >= max_count:
            break
        for cell in _BestShift(cells)[:_TRIES_PER_COMPONENT]:
            shift = np.array([cell[0] - (nox - 1), cell[1] - (noy - 1), m])
            support, tolerance = _Support(o, context, shift)
            if not _HoldsCentroid(support, o.centroid[:2], tolerance):
                continue
            p = context.base_grid.origin - o.grid.origin + shift * h  # In W'.
            p[2] += _Lowered((p_R + p) @ context.yaw.T, seat, context)
            if context.base_surface.Penetrated((p_R + p) @ context.yaw.T):
                continue
            if surface.Penetrated(context.base_surface.xyz @ context.yaw - p):
                continue
            poses.append(MakeTransform(o.R, p))
            break
    return poses
