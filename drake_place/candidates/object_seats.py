"""What an object can hang by (steps 1 and 3 of `hanging_placements`' method): its seat points
(facing down, over something lower) and whether they straddle its centroid, then per
configuration its seat voxels, those under an arch (a hook's or a handle's inside), their rest
levels and spectra (`_ObjectSetUp`, `_ObjectConfiguration`). Lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from drake_place.candidates.layer_correlation import _LayerChanges, _Spectra
from drake_place.candidates.voxel_solids import _WALL_NZ, _Grid, _RotateGrid

_SEAT_NZ = 0.85  # n_z below -this (within ~32 degrees of straight down): a seat point.
_SEAT_FRACTION = 0.5  # A seat voxel: more than this of the down-facing points around are seat ones.
_STRADDLE_VOXELS = 1.5  # The centroid may be this far (in voxels) outside its support.
_SWING_DEG = 5.0  # On an arch seat (a hook), as far as a swing by this angle brings it under.
_LEVEL_FRACTION = 0.05  # Rest levels: seat / top layers holding this fraction of the most.


def _SeatPoints(p: np.ndarray, n: np.ndarray, h: float) -> np.ndarray:
    """Which points of the rotated object (points p, normals n) face down as a seat and have
    object points more than 2h below them in their 2h column (a shoulder)."""
    seat = n[:, 2] < -_SEAT_NZ
    if not seat.any():
        return seat
    cell = 2 * h
    ij = np.floor((p[:, :2] - p[:, :2].min(axis=0)) / cell).astype(np.int64)
    width = int(ij[:, 1].max()) + 1
    column = ij[:, 0] * width + ij[:, 1]
    lowest = np.full(int(column.max()) + 1, np.inf)
    np.minimum.at(lowest, column, p[:, 2])
    seat[seat] = lowest[column[seat]] < p[seat, 2] - 2 * h
    return seat


def _Straddles(xy: np.ndarray, centroid_xy: np.ndarray, h: float) -> bool:
    """Whether the bounding octagon of points xy (k, 2) (grown by _STRADDLE_VOXELS h) holds
    the centroid: some of them at or beyond it on both sides along x, y and both diagonals."""
    if len(xy) == 0:
        return False
    d = xy - centroid_xy
    tolerance = _STRADDLE_VOXELS * h
    for u in (d[:, 0], d[:, 1], (d[:, 0] + d[:, 1]) / 2**0.5, (d[:, 0] - d[:, 1]) / 2**0.5):
        if u.min() > tolerance or u.max() < -tolerance:
            return False
    return True


def _Levels(voxels: np.ndarray) -> np.ndarray:
    """The rest levels of a boolean grid of seat or top voxels: for each connected patch of
    them, the layers holding at least _LEVEL_FRACTION of its busiest layer's voxels (a hook's
    few seat voxels count beside a wide shelf's many)."""
    labels, n = ndimage.label(voxels, structure=np.ones((3, 3, 3), dtype=bool))
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    index = np.nonzero(labels)
    counts = np.zeros((n + 1, voxels.shape[2]), dtype=np.int64)
    np.add.at(counts, (labels[index], index[2]), 1)
    counts = counts[1:]
    keep = counts >= np.maximum(1, _LEVEL_FRACTION * counts.max(axis=1, keepdims=True))
    return np.nonzero(keep.any(axis=0))[0]


@dataclass
class _ObjectConfiguration:
    j: int
    R: np.ndarray
    solid: np.ndarray
    grid: _Grid
    centroid: np.ndarray  # (3,) in the rotated frame (points R p_O).
    seat: np.ndarray  # Boolean grid like `solid`.
    arch: np.ndarray  # The seat voxels under an arch (a hook's inside), a boolean grid.
    cache: dict = field(default_factory=dict)  # Transforms, computed when first needed.

    def Tolerance(self, k: np.ndarray, arch: np.ndarray) -> np.ndarray:
        """How far (m) the centroid's XY may be outside the support of seat voxels in layers
        k: 1.5 voxels, or for arch seats the offset a swing by _SWING_DEG takes up."""
        h = self.grid.h
        depth = self.grid.origin[2] + (np.asarray(k) + 0.5) * h - self.centroid[2]
        swing = np.where(arch, depth * np.tan(np.deg2rad(_SWING_DEG)), 0.0)
        return np.maximum(_STRADDLE_VOXELS * h, swing)

    def SeatSpectra(self, fft_shape) -> np.ndarray:
        if "seats" not in self.cache:
            layers = np.nonzero(self.seat.any(axis=(0, 1)))[0]
            self.cache["seats"] = _SeatSpectra(self, layers, fft_shape)
        return self.cache["seats"]

    def Layer(self, k: int, fft_shape) -> np.ndarray:
        """conj(FFT) of the solid's layer k."""
        key = ("layer", k)
        if key not in self.cache:
            self.cache[key] = np.conj(_Spectra(self.solid[:, :, k], fft_shape))
        return self.cache[key]

    def Changes(self, fft_shape) -> _LayerChanges:
        if "changes" not in self.cache:
            self.cache["changes"] = _LayerChanges.Of(self.solid, fft_shape)
        return self.cache["changes"]


def _SeatVoxels(
    solid: np.ndarray, grid: _Grid, p: np.ndarray, n: np.ndarray, centroid_z: float
) -> np.ndarray:
    """Bottom voxels of solid runs with solid lower in their column, above the centroid by at
    least a voxel, where most (_SEAT_FRACTION) of the down-facing points (p, n) in the 3 x 3 x 3
    voxels around are seat points (a vote, so that a few noisy normals do not make a seat)."""
    down = n[:, 2] < -_WALL_NZ
    index = grid.Index(p[down])
    keep = grid.Contains(index)
    flat = np.ravel_multi_index(index[keep].T, solid.shape)
    seat_like = (n[down][keep, 2] < -_SEAT_NZ).astype(np.float64)
    counts = [
        ndimage.uniform_filter(
            np.bincount(flat, weights=w, minlength=solid.size)
            .reshape(solid.shape)
            .astype(np.float32),
            size=3,
            mode="constant",
        )
        for w in (seat_like, None)
    ]
    below = np.zeros_like(solid)
    below[:, :, 1:] = solid[:, :, :-1]
    lowest = np.where(solid.any(axis=2), np.argmax(solid, axis=2), solid.shape[2])
    k = np.arange(solid.shape[2])
    seat = solid & ~below & (lowest[:, :, None] < k - 1)
    seat &= (grid.Centre(2) >= centroid_z + grid.h)[None, None, :]
    seat &= counts[0] > _SEAT_FRACTION * counts[1]
    return seat


def _ArchSeats(solid: np.ndarray, seat: np.ndarray) -> np.ndarray:
    """The seat voxels under an arch: the object's underside is 2 to 10 layers lower 6 or 8
    voxels away on both sides along x or y (a hook's or a handle's inside, not a flat foot,
    whose voxels are a layer off here and there). An object held there swings a little to
    bring its centre of mass under what holds it."""
    bottom = solid.copy()
    bottom[:, :, 1:] &= ~solid[:, :, :-1]
    count = np.cumsum(bottom, axis=2, dtype=np.int32)
    lower = np.zeros_like(count)  # Bottoms in layers k - 10 .. k - 2.
    lower[:, :, 2:] = count[:, :, :-2]
    lower[:, :, 11:] -= count[:, :, :-11]
    lower = lower > 0
    sides = {}  # Lower 6 or 8 voxels away towards -x, +x, -y, +y.
    for axis in (0, 1):
        for sign in (-1, 1):
            near = np.zeros_like(seat)
            for d in (6, 8):
                src = [slice(None)] * 3
                dst = [slice(None)] * 3
                src[axis] = slice(d, None) if sign > 0 else slice(None, -d)
                dst[axis] = slice(None, -d) if sign > 0 else slice(d, None)
                near[tuple(dst)] |= lower[tuple(src)]
            sides[axis, sign] = near
    arch = (sides[0, -1] & sides[0, 1]) | (sides[1, -1] & sides[1, 1])
    return seat & arch


def _ObjectSetUp(
    j: int,
    R: np.ndarray,
    p_O: np.ndarray,
    n_O: np.ndarray,
    solid_O: np.ndarray,
    grid_O: _Grid,
    centroid_O: np.ndarray,
) -> _ObjectConfiguration | None:
    """The object in configuration j (rotation R): its solid, centroid and seat voxels, or None
    when no seat point is above the centroid or the seat points cannot straddle it."""
    h = grid_O.h
    p, n = p_O @ R.T, n_O @ R.T
    centroid = R @ centroid_O
    seat_points = _SeatPoints(p, n, h) & (p[:, 2] > centroid[2] + h)
    if not _Straddles(p[seat_points, :2], centroid[:2], h):
        return None
    solid, grid = _RotateGrid(solid_O, grid_O, R)
    seat = _SeatVoxels(solid, grid, p, n, centroid[2])
    if not seat.any():
        return None
    return _ObjectConfiguration(j, R, solid, grid, centroid, seat, _ArchSeats(solid, seat))


def _SeatSpectra(o: _ObjectConfiguration, layers: np.ndarray, fft_shape) -> np.ndarray:
    """Conjugated spectra (9, len(layers), ...) of the seat voxels of the given layers: all, then
    those at or below / at or above the centroid (within their tolerance) along x, y and the two
    diagonals."""
    dx = o.grid.Centre(0)[None, :, None] - o.centroid[0]
    dy = o.grid.Centre(1)[None, None, :] - o.centroid[1]
    seat = np.moveaxis(o.seat[:, :, layers], 2, 0)  # (layers, nx, ny)
    arch = np.moveaxis(o.arch[:, :, layers], 2, 0)
    tolerance = np.where(
        arch, o.Tolerance(layers[:, None, None], True), o.Tolerance(layers[:, None, None], False)
    )
    masks = [seat]
    for ux, uy in ((1.0, 0.0), (0.0, 1.0), (0.5**0.5, 0.5**0.5), (0.5**0.5, -(0.5**0.5))):
        u = dx * ux + dy * uy
        masks += [seat & (u <= tolerance), seat & (u >= -tolerance)]
    return np.conj(_Spectra(np.stack(masks).astype(np.float32), fft_shape))
