"""Where a base can hold a hanging object (steps 1 and 3 of `hanging_placements`' method): its
usable overhangs (down-facing points above the floor, in regions narrow enough to reach around)
and the window of the base an object hanging there can reach (`_FindOverhangs`); the top voxels
of its solid with free space below them, above the floor (`_OverhangTops`). Lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from drake_place.candidates.voxel_solids import _WALL_NZ, _Grid

_OVERHANG_CELL_VOXELS = 4  # Cells of the overhang map, in voxels.
_OVERHANG_MAX_POINTS = 50_000  # More down-facing base points than this are thinned out.


@dataclass(frozen=True)
class _Overhangs:
    """Where the base can be hung from, from its points: the window (metres, in W) of the base
    that an object hanging there can reach."""

    lo: np.ndarray  # (3,)
    hi: np.ndarray  # (3,)


def _FindOverhangs(
    base_xyz: np.ndarray, base_normals: np.ndarray, floor_z: float, h: float, reach_m: float
) -> _Overhangs | None:
    """The window of the base reachable from its usable overhangs (down-facing points more than
    2h above the floor, in regions no wider than `reach_m`), or None without any."""
    down = np.nonzero((base_normals[:, 2] < -_WALL_NZ) & (base_xyz[:, 2] > floor_z + 2 * h))[0]
    if len(down) == 0:
        return None
    # A large cloud is thinned, on cells as much larger as it is thinned.
    stride = max(1, -(-len(down) // _OVERHANG_MAX_POINTS))
    down = down[::stride]
    cell = _OVERHANG_CELL_VOXELS * h * stride**0.5
    x, y = base_xyz[down, 0], base_xyz[down, 1]
    lo_xy = np.array([x.min(), y.min()]) - 2 * cell
    i = ((x - lo_xy[0]) * (1 / cell)).astype(np.int32)
    j = ((y - lo_xy[1]) * (1 / cell)).astype(np.int32)
    shape = (int(i.max()) + 3, int(j.max()) + 3)
    mask = np.bincount(i * shape[1] + j, minlength=shape[0] * shape[1]).reshape(shape) > 0
    mask = ndimage.binary_closing(mask, structure=np.ones((3, 3), dtype=bool))
    labels, n = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    depth = ndimage.distance_transform_edt(mask)
    width = 2 * cell * np.asarray(ndimage.maximum(depth, labels, np.arange(1, n + 1)))
    usable = np.isin(labels, 1 + np.nonzero(width <= reach_m)[0])
    if not usable.any():
        return None
    cells = np.floor((base_xyz[:, :2] - lo_xy) / cell).astype(np.int64)
    inside = np.all((cells >= 0) & (cells < np.array(shape)), axis=1)
    over = np.zeros(len(base_xyz), dtype=bool)
    over[inside] = usable[cells[inside, 0], cells[inside, 1]]
    over_down = np.zeros(len(base_xyz), dtype=bool)
    over_down[down] = over[down]
    margin = reach_m + 2 * h
    base_lo, base_hi = base_xyz.min(axis=0) - 2 * h, base_xyz.max(axis=0) + 2 * h
    lo = np.append(base_xyz[over, :2].min(axis=0) - margin, base_xyz[over_down, 2].min() - margin)
    hi = np.append(base_xyz[over, :2].max(axis=0) + margin, base_xyz[over, 2].max() + margin)
    return _Overhangs(np.maximum(lo, base_lo), np.minimum(hi, base_hi))


def _OverhangTops(
    solid: np.ndarray, exit_sheet: np.ndarray, grid: _Grid, floor_z: float
) -> np.ndarray:
    """Top voxels of the base's solid runs that have free space right below them, above the
    floor (an overhang), are within a voxel of an up-facing surface (the exit sheet) and are
    not cut by the grid's top."""
    tops = np.zeros_like(solid)
    active = exit_sheet.any(axis=2)
    s, x = solid[active], exit_sheet[active]  # (columns, nz)
    top = s.copy()
    top[:, :-1] &= ~s[:, 1:]
    top[:, -1] = False  # The grid's top layer may cut a solid.
    near_exit = x.copy()
    near_exit[:, 1:] |= x[:, :-1]
    near_exit[:, :-1] |= x[:, 1:]
    bottom = s.copy()
    bottom[:, 1:] &= ~s[:, :-1]
    k = np.arange(s.shape[1], dtype=np.int16)
    start = np.maximum.accumulate(np.where(bottom, k, np.int16(-1)), axis=1)
    above_floor = (floor_z + grid.h - grid.origin[2]) / grid.h
    lowest = max(1, int(np.ceil(above_floor))) if np.isfinite(above_floor) else 1
    tops[active] = top & near_exit & (start >= lowest)
    return tops
