"""The compiled kernel of lowering on a grid of locations (`sampling.py`).

`LowerOntoGrid` lowers the rotated object over each location of a regular grid onto a base's
height map and tests it for penetration, one location at a time: the height from the object's
distinct columns, then, only for the points lower than a neighbouring column's top, the base
points within the contact radius, stopping at the first one above. The definitions and the
floating-point expressions are those of `sampling._LowerOntoByColumns` and
`sampling._DiskBuckets.HighestAbove`. Compiled with numba (cached on disk after the first call).
Lengths in metres, points in W.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def _AnyAbove(
    qx: float,
    qy: float,
    qz: float,
    b_xyz: np.ndarray,
    b_starts: np.ndarray,
    b_origin: np.ndarray,
    radius: float,
    bnx: int,
    bny: int,
    tolerance: float,
) -> bool:
    """Whether a base point within `radius` horizontally of q lies above it by more than
    `tolerance` (base points bucketed in cells of side `radius`)."""
    ci = math.floor((qx - b_origin[0]) / radius)
    cj = math.floor((qy - b_origin[1]) / radius)
    r_sq = radius**2
    for i in range(ci - 1, ci + 2):
        if i < 0 or i >= bnx:
            continue
        for j in range(cj - 1, cj + 2):
            if j < 0 or j >= bny:
                continue
            key = i * bny + j
            for p in range(b_starts[key], b_starts[key + 1]):
                if b_xyz[p, 2] > qz + tolerance:
                    dx, dy = b_xyz[p, 0] - qx, b_xyz[p, 1] - qy
                    if dx**2 + dy**2 <= r_sq:
                        return True
    return False


@njit(cache=True, error_model="numpy")
def _ColumnPattern(p_rotated: np.ndarray, column_size: float, fraction: np.ndarray):
    """The object's distinct height-map columns at zero whole shift: their (i, j) (C, 2), the
    lowest point's z of each (C,), and their points grouped by column (`points` (n,), column
    c's at points[starts[c]:starts[c + 1]])."""
    n = len(p_rotated)
    ij = np.empty((n, 2), dtype=np.int64)
    for k in range(n):
        ij[k, 0] = math.floor(p_rotated[k, 0] / column_size + fraction[0])
        ij[k, 1] = math.floor(p_rotated[k, 1] / column_size + fraction[1])
    i0, j0 = ij[:, 0].min(), ij[:, 1].min()
    width = ij[:, 1].max() - j0 + 1
    cells = (ij[:, 0].max() - i0 + 1) * width
    count = np.zeros(cells + 1, dtype=np.int64)
    cell = np.empty(n, dtype=np.int64)
    for k in range(n):
        cell[k] = (ij[k, 0] - i0) * width + (ij[k, 1] - j0)
        count[cell[k] + 1] += 1
    occupied = 0
    for c in range(cells):
        occupied += count[c + 1] > 0
        count[c + 1] += count[c]
    # Points grouped by cell, in their order within each (a stable counting sort).
    fill = count[:-1].copy()
    grouped = np.empty(n, dtype=np.int64)
    for k in range(n):
        grouped[fill[cell[k]]] = k
        fill[cell[k]] += 1
    keys = np.empty((occupied, 2), dtype=np.int64)
    lowest = np.full(occupied, np.inf)
    starts = np.empty(occupied + 1, dtype=np.int64)
    c = 0
    for flat in range(cells):
        if count[flat + 1] == count[flat]:
            continue
        keys[c, 0], keys[c, 1] = flat // width + i0, flat % width + j0
        starts[c] = count[flat]
        for t in range(count[flat], count[flat + 1]):
            lowest[c] = min(lowest[c], p_rotated[grouped[t], 2])
        c += 1
    starts[occupied] = n
    return keys, lowest, starts, grouped


@njit(cache=True, error_model="numpy")
def LowerOntoGrid(
    p_rotated: np.ndarray,
    column_size: float,
    fraction: np.ndarray,
    whole: np.ndarray,
    shift_xy: np.ndarray,
    top: np.ndarray,
    top_3x3: np.ndarray,
    tolerance: float,
    b_xyz: np.ndarray,
    b_starts: np.ndarray,
    b_origin: np.ndarray,
    radius: float,
    bnx: int,
    bny: int,
    z_out: np.ndarray,
    penetrates: np.ndarray,
) -> None:
    """Lowers the rotated object (points p_rotated (n, 3)) shifted by each shift_xy (L, 2) onto
    the height map `top` (highest base z per column of side `column_size`, (nx, ny); `top_3x3`
    its 3 x 3 neighbourhood maximum): the shifts share the offset `fraction` (2,) within a
    column and lie `whole` (L, 2) columns apart. Writes z_out (L,), the height (NaN where
    nothing is below), and penetrates (L,), whether a base point (bucketed: b_xyz sorted by
    cell, b_starts, b_origin, cells of side `radius`) within `radius` of an object point lower
    than its column's neighbourhood top lies above it by more than `tolerance`."""
    keys, lowest, column_starts, column_points = _ColumnPattern(p_rotated, column_size, fraction)
    nx, ny = top.shape
    n_columns = len(keys)
    for l in range(len(whole)):
        z = -np.inf
        for c in range(n_columns):
            i = min(max(keys[c, 0] + whole[l, 0], 0), nx - 1)
            j = min(max(keys[c, 1] + whole[l, 1], 0), ny - 1)
            z = max(z, top[i, j] - lowest[c])
        penetrates[l] = False
        if not np.isfinite(z):
            z_out[l] = np.nan
            continue
        z_out[l] = z
        sx, sy = shift_xy[l, 0], shift_xy[l, 1]
        for c in range(n_columns):
            i = min(max(keys[c, 0] + whole[l, 0], 0), nx - 1)
            j = min(max(keys[c, 1] + whole[l, 1], 0), ny - 1)
            ceiling = top_3x3[i, j] - tolerance
            if not lowest[c] + z < ceiling:
                continue
            for t in range(column_starts[c], column_starts[c + 1]):
                k = column_points[t]
                if not p_rotated[k, 2] + z < ceiling:
                    continue
                qx, qy, qz = p_rotated[k, 0] + sx, p_rotated[k, 1] + sy, p_rotated[k, 2] + z
                if _AnyAbove(qx, qy, qz, b_xyz, b_starts, b_origin, radius, bnx, bny, tolerance):
                    penetrates[l] = True
                    break
            if penetrates[l]:
                break
