"""Solids of oriented clouds on voxel grids (step 2 of `hanging_placements`' method).

A cloud's points facing down make entry sheets, those facing up exit sheets, the others walls;
the sheets are closed, each column is filled walking up from an entry to the next exit, spikes
are dropped and walls carved back to their tangent planes (`_VoxelSolid`). A solid on a grid
turns exactly by a cube rotation (`_RotateGrid`). Lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

_WALL_NZ = 0.3  # |n_z| at most this: a wall point; below -this: entering a solid going up.
_CLOSING_VOXELS = 2  # Sheets are closed with a cube of 2 * this + 1 voxels at least, ...
_CLOSING_SPACINGS = 1.5  # ... and of 2 * this point spacings, so that a sampling's holes close.
_MIN_FILL_NEIGHBOURS = 3  # A filled voxel with fewer solid ones around it in its layer: a spike.
_WALL_GAP_VOXELS = 8  # Wall points of a column further apart than this are separate walls.


@dataclass(frozen=True)
class _Grid:
    """Voxels of size h (metres): voxel (i, j, k) spans origin + h (i, j, k) .. + h (1, 1, 1)."""

    origin: np.ndarray  # (3,) metres.
    shape: tuple[int, int, int]
    h: float

    def Index(self, xyz: np.ndarray) -> np.ndarray:
        """The (n, 3) voxel indices of points xyz (n, 3) (outside the grid for some)."""
        return np.floor((xyz - self.origin) / self.h).astype(np.int64)

    def Contains(self, index: np.ndarray) -> np.ndarray:
        return np.all((index >= 0) & (index < np.array(self.shape)), axis=1)

    def Centre(self, axis: int) -> np.ndarray:
        """The centres (metres) of the voxels along `axis`."""
        return self.origin[axis] + (np.arange(self.shape[axis]) + 0.5) * self.h


def _GridAround(lo: np.ndarray, hi: np.ndarray, h: float, pad: int) -> _Grid:
    origin = np.asarray(lo, dtype=np.float64) - (pad + 0.5) * h
    shape = np.ceil((np.asarray(hi) - origin) / h).astype(np.int64) + pad + 1
    return _Grid(origin, tuple(int(n) for n in np.maximum(shape, 1)), h)


def _Close(sheet: np.ndarray, radius: int) -> np.ndarray:
    """Morphological closing of a boolean grid with a cube of 2 radius + 1 voxels, computed on
    the bounding box of each slab of its layers (layers more than 2 radius + 1 apart do not
    interact; the grid's outside counts as empty)."""
    layers = np.nonzero(sheet.any(axis=(0, 1)))[0]
    if len(layers) == 0:
        return sheet
    out = sheet.copy()
    size = 2 * radius + 1
    breaks = np.nonzero(np.diff(layers) > size)[0]
    for first, last in zip(
        np.append(layers[0], layers[breaks + 1]), np.append(layers[breaks], layers[-1]), strict=True
    ):
        slab = slice(max(int(first) - radius - 1, 0), int(last) + radius + 2)
        part = sheet[:, :, slab]
        rows, cols = np.nonzero(part.any(axis=(1, 2)))[0], np.nonzero(part.any(axis=(0, 2)))[0]
        box = (
            slice(max(int(rows[0]) - radius - 1, 0), int(rows[-1]) + radius + 2),
            slice(max(int(cols[0]) - radius - 1, 0), int(cols[-1]) + radius + 2),
            slab,
        )
        closed = ndimage.maximum_filter(sheet[box], size=size, mode="constant", cval=False)
        out[box] |= ndimage.minimum_filter(closed, size=size, mode="constant", cval=False)
    return out


def _Sheet(grid: _Grid, index: np.ndarray) -> np.ndarray:
    sheet = np.zeros(grid.shape, dtype=bool)
    sheet[index[:, 0], index[:, 1], index[:, 2]] = True
    return sheet


def _NextIndex(mask: np.ndarray, strict: bool, none: int) -> np.ndarray:
    """For each voxel, the index along the last axis of the next True voxel at or after it
    (after it when `strict`); `none` where there is none."""
    k = np.arange(mask.shape[-1], dtype=np.int16)
    nxt = np.minimum.accumulate(np.where(mask, k, np.int16(none))[..., ::-1], axis=-1)[..., ::-1]
    if strict:
        pad = np.full(mask.shape[:-1] + (1,), none, dtype=np.int16)
        nxt = np.concatenate([nxt[..., 1:], pad], axis=-1)
    return nxt


def _Fill(
    entry: np.ndarray, exit_: np.ndarray, inside_below: np.ndarray, inside_above: np.ndarray
) -> np.ndarray:
    """Voxels inside along each column (axis 2), walking up: an entry voxel sets the inside,
    the voxel above an exit voxel resets it. A column starts inside where `inside_below` (2D)
    says so, and a solid going on above the grid (`inside_above`) exits above its top. A run
    that meets a separate entry (not touching the one before) before its exit has missed its
    exit (a hole at an edge): it is left out. Entry and exit voxels are inside."""
    active = entry.any(axis=2) | exit_.any(axis=2)
    solid = entry | exit_
    e, x = entry[active], exit_[active]  # (columns, nz)
    below, above = inside_below[active][:, None], inside_above[active][:, None]
    nz = entry.shape[2]
    k = np.arange(nz, dtype=np.int16)
    last_entry = np.maximum.accumulate(np.where(e, k, np.int16(-1)), axis=1)
    last_exit = np.maximum.accumulate(np.where(x, k, np.int16(-1)), axis=1)
    last_exit_below = np.concatenate(
        [np.full((len(e), 1), -1, dtype=np.int16), last_exit[:, :-1]], axis=1
    )
    inside = (last_entry > last_exit_below) | ((last_entry < 0) & (last_exit_below < 0) & below)
    next_exit = _NextIndex(x, strict=False, none=nz + 1)
    next_exit = np.where((next_exit > nz) & above, np.int16(nz), next_exit)
    entry_start = e.copy()
    entry_start[:, 1:] &= ~e[:, :-1]
    next_entry = _NextIndex(entry_start, strict=True, none=nz + 2)
    solid[active] |= inside & (next_exit <= nz) & (next_exit < next_entry)
    return solid


def _BoundaryState(
    grid: _Grid, xyz: np.ndarray, normals: np.ndarray, below: bool, width: int
) -> np.ndarray:
    """Whether each column of the grid is inside the solid at the grid's bottom (`below`) or
    top, from the cloud's points beyond it, in cells of `width` x `width` columns (wide enough
    for a face to have points in each): inside when the nearest non-wall point beyond is an
    entry (below) or an exit (above)."""
    nx, ny, nz = grid.shape
    top_z = grid.origin[2] + nz * grid.h
    beyond = (xyz[:, 2] < grid.origin[2]) if below else (xyz[:, 2] >= top_z)
    beyond &= np.abs(normals[:, 2]) > _WALL_NZ
    cells = -(-nx // width), -(-ny // width)
    ij = np.floor((xyz[beyond, :2] - grid.origin[:2]) / (width * grid.h)).astype(np.int64)
    keep = np.all((ij >= 0) & (ij < np.array(cells)), axis=1)
    state = np.zeros(cells, dtype=bool)
    if keep.any():
        ij, z, n_z = ij[keep], xyz[beyond, 2][keep], normals[beyond, 2][keep]
        cell = ij[:, 0] * cells[1] + ij[:, 1]
        order = np.lexsort((-z if below else z, cell))
        first = order[np.nonzero(np.diff(cell[order], prepend=-1))[0]]
        state[ij[first, 0], ij[first, 1]] = (n_z[first] < 0) if below else (n_z[first] > 0)
    return np.repeat(np.repeat(state, width, axis=0), width, axis=1)[:nx, :ny]


def _CarveWalls(
    solid: np.ndarray, grid: _Grid, index: np.ndarray, xy: np.ndarray, normals_xy: np.ndarray
) -> None:
    """Clears, in place, the voxels of columns whose wall points (voxel `index`, XY `xy`,
    horizontal normal parts `normals_xy`) mostly have the column's centre in front of their
    tangent plane, over the height range of each cluster of them (layers at most
    _WALL_GAP_VOXELS apart)."""
    if len(index) == 0:
        return
    nx, ny, _ = grid.shape
    column = index[:, 0] * ny + index[:, 1]
    order = np.lexsort((index[:, 2], column))
    column, layer = column[order], index[order, 2]
    centre = grid.origin[:2] + (index[order, :2] + 0.5) * grid.h
    outside = np.einsum("ij,ij->i", centre - xy[order], normals_xy[order]) > 0
    new = np.ones(len(column), dtype=bool)
    new[1:] = (np.diff(column) != 0) | (np.diff(layer) > _WALL_GAP_VOXELS)
    cluster = np.cumsum(new) - 1
    votes = np.bincount(cluster, weights=np.where(outside, 1.0, -1.0))
    starts = np.nonzero(new)[0]
    ends = np.append(starts[1:], len(column)) - 1
    for c in np.nonzero(votes > 0)[0]:
        i, j = divmod(int(column[starts[c]]), ny)
        solid[i, j, layer[starts[c]] : layer[ends[c]] + 1] = False


def _Neighbours(solid: np.ndarray) -> np.ndarray:
    """The number of solid voxels among the 8 around each voxel in its layer."""
    padded = np.pad(solid, ((1, 1), (1, 1), (0, 0))).astype(np.uint8)
    nx, ny = solid.shape[:2]
    count = np.zeros(solid.shape, dtype=np.uint8)
    for di in range(3):
        for dj in range(3):
            if di != 1 or dj != 1:
                count += padded[di : di + nx, dj : dj + ny]
    return count


def _VoxelSolid(
    xyz: np.ndarray, normals: np.ndarray, grid: _Grid, spacing_m: float, with_walls: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The solid bounded by an oriented cloud (points xyz with outward normals, in the grid's
    frame; `spacing_m` between neighbouring points) as a boolean grid: closed entry / exit
    sheets filled along z, walls marked, then carved back to their tangent planes; and the
    closed exit (up-facing) sheet. Points below and above the grid tell where a solid crosses
    its bottom or top."""
    radius = max(_CLOSING_VOXELS, int(np.ceil(_CLOSING_SPACINGS * spacing_m / grid.h)))
    width = max(3, int(np.ceil(2 * spacing_m / grid.h)))
    inside_below = _BoundaryState(grid, xyz, normals, below=True, width=width)
    inside_above = _BoundaryState(grid, xyz, normals, below=False, width=width)
    index = grid.Index(xyz)
    keep = grid.Contains(index)
    index, xyz, normals = index[keep], xyz[keep], normals[keep]
    n_z = normals[:, 2]
    down, up = n_z < -_WALL_NZ, n_z > _WALL_NZ
    wall = ~(down | up)
    entry = _Close(_Sheet(grid, index[down]), radius)
    exit_ = _Close(_Sheet(grid, index[up]), radius)
    walls = _Close(_Sheet(grid, index[wall]), radius) if with_walls else False
    marked = entry | exit_ | walls
    solid = _Fill(entry, exit_, inside_below, inside_above)
    solid = (solid & (_Neighbours(solid) >= _MIN_FILL_NEIGHBOURS)) | marked
    horizontal = wall & (np.linalg.norm(normals[:, :2], axis=1) > 0.5)
    _CarveWalls(solid, grid, index[horizontal], xyz[horizontal, :2], normals[horizontal, :2])
    return solid, exit_


def _RotateGrid(solid: np.ndarray, grid: _Grid, R: np.ndarray) -> tuple[np.ndarray, _Grid]:
    """The voxels of `solid` (on `grid`, frame O) seen in the frame rotated by the cube rotation
    R (points R p_O): an exact permutation and reversal of axes, and the new grid."""
    perm = np.argmax(np.abs(R), axis=1)  # Output axis a comes from input axis perm[a].
    signs = R[np.arange(3), perm]
    out = np.transpose(solid, perm)
    flips = tuple(a for a in range(3) if signs[a] < 0)
    if flips:
        out = np.flip(out, axis=flips)
    corners = np.stack([grid.origin, grid.origin + np.array(grid.shape) * grid.h])
    origin = np.min(corners @ R.T, axis=0)
    return np.ascontiguousarray(out), _Grid(origin, out.shape, grid.h)


def _Spacing(xyz: np.ndarray) -> float:
    """The spacing (metres) of a cloud sampled about evenly: twice the median distance from a
    point to its nearest other point (for uniformly random samples a distance s apart on
    average, the median is about s / 2)."""
    sample = xyz[:: max(1, len(xyz) // 2000)]
    distance, _ = cKDTree(xyz).query(sample, k=2)
    return 2 * float(np.median(distance[:, 1]))
