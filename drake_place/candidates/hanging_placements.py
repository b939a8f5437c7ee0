"""Hanging placements: an object resting on a base with part of itself below what holds it.

`sampling.SamplePlacements` lowers the object from above until it first touches the base. For a
fixed orientation and XY, the heights z at which the object's solid does not intersect the
base's solid form a union of intervals; lowering the object from any collision-free height ends
at the bottom of its interval, where it rests on the base. Lowering from above finds only the
top (unbounded) interval's bottom. A *hanging* candidate is the bottom of a bounded free interval
(something of the base lies above part of the object) where the object rests on the base: some
object material is below a base surface it rests on, in the same column. A martini glass upside
down in a stemware holder (foot on two rails, stem in the gap between them, bowl below) or a mug
on a bar through its handle are reached by sliding the object in sideways, then lowering it.
Here the object must also hang rather than tip: it rests on a *seat* (a face turned down within
32 degrees of straight down) above its centre of mass, and its centre of mass is over the seat's
support (or, under a hook, close enough that a swing of at most 5 degrees puts it there).

Method (`SampleHangingPlacements`), on voxels of h = `resolution_m` a side:

1. Quick rejections, from the points alone (a few ms). The base's *overhangs* are its
   down-facing points (outward normal n_z < -0.3) more than 2h above the floor (the base's
   lowest point unless `floor_z` says otherwise), on a 2D map of 4h cells. An overhang region
   wider (twice its largest inscribed radius) than the object's largest dimension cannot be
   reached around (a table top, a shelf board) and is not used; without a usable overhang the
   result is empty. Per configuration the object needs seat points (n_z < -0.85) with object
   points more than 2h below them in their column (a shoulder over something lower), then
   seat points above its centroid whose bounding octagon (x, y, both diagonals) holds the
   centroid's XY; configurations without are skipped.
2. Solids from the oriented clouds, on voxel grids: points facing down (n_z < -0.3) make entry
   sheets, points facing up (n_z > 0.3) exit sheets, the others walls. Each sheet is closed
   (dilated then eroded by a cube of 5 voxels, or of 3 point spacings if wider) to fill the
   holes of a sparse sampling; each column is filled walking up from an entry to the next exit
   (set and reset: a sheet two voxels thick does no harm); a run that meets a second, separate
   entry before its exit (an exit missed at an edge) or never exits is dropped, and so are
   filled voxels with fewer than 3 solid ones around them in their layer (spikes). Walls mark
   their voxels (the object's), and a column whose wall points mostly put its centre in front
   of their tangent plane is cleared over their heights, so that walls do not move out by up
   to a column (a stem in a gap only 2 mm wider a side needs it). The object is voxelised once
   in its frame O: a configuration permutes and reverses the grid's axes, exactly. The base is
   voxelised over the window an object on a usable overhang can reach, its points below and
   above the window telling which columns start and end inside a solid.
3. Seats and tops: a seat voxel is the bottom voxel of an object run with object solid lower in
   its column, above the centroid (of the solid's voxels) by a voxel, where most of the
   down-facing points in the 3 x 3 x 3 voxels around are seat points (a vote: noisy normals
   do not make a cone's flank a seat, nor averaged ones the star of facets at its apex). It is
   an *arch* seat (a hook's or a handle's inside) when the object's underside is 2 to 10
   layers lower 6 to 8 voxels away on both sides along x or y. A top voxel is the top voxel of
   a base run with free space below it, above the floor (an overhang), and an up-facing sheet
   within a voxel. The height offsets tried put a seat layer right above a top layer; the
   layers used are, per connected patch of seat (top) voxels, those holding at least 5% of
   the patch's busiest layer (a hook's few seat voxels count beside a shelf's many).
4. For each configuration and height offset, over all integer XY shifts at once, by FFT
   cross-correlation of layers: supports (seat voxels on top voxels right below them or a voxel
   lower) and collisions (object solid on base solid, over all layers: the object's layer
   changes, correlated with the base's suffix sums of layers run by run, since both change
   from layer to layer in few places). A shift is valid with no collision, at least 2 support
   voxels and support at or beyond the centroid, less a tolerance (1.5 voxels, or a 5 degree
   swing's worth for arch seats), on both sides along x, y and the diagonals. The cheap tests
   go first (support, collisions in the 4 base layers under the seats). Valid shifts form
   connected components: one candidate each, at the shift of most clearance (distance to the
   component's border, capped at its upper quartile; ties to its middle), largest components
   first, at most `max_candidates_per_configuration` per configuration; a component touching a
   larger one at an offset at most 2 voxels away is the same placement. Configurations with
   the same object axis up differ by a turn about z: the object is set up once per axis and
   quarter turn, the base turned by half a turn for the others (exact on the grids), which
   halves the transforms.
5. Each candidate is checked: the centroid's XY within the tolerance of the convex hull of its
   support voxels; lowered onto the base's up-facing points under its seat points to a 1 mm
   clearance; no point of either cloud behind the tangent planes of all its (at least 3)
   neighbours in the other within 2 point spacings by more than 0.5 mm. A candidate failing is
   dropped for the component's next shift by clearance, up to three.

Limitations. The candidates are as good as the solids, and both clouds need outward normals. An
object seen only from above has no seats where it was not seen, and a base seen only from above
has no overhangs: no candidates rather than wrong ones. Where a side of the object is missing,
its solid is the sheets seen (thin shells), which the point checks still guard. Holes in a
sheet wider than the closing (a sampling sparse in places) can fill columns wrongly. Sloped
seats (a cone on two rail edges) do not count, so an upright martini glass never hangs by its
bowl; nothing hangs on the edge of a wide slab (a table top). A candidate is a collision-free
rest, not a path to it: a closed loop (a mug's handle, a hanger's triangle) can be put round a
bar fixed at both ends. The object stays above the floor: pass `floor_z=-np.inf` for a
wall-mounted base (hooks on a board). Placements are on the voxel grid in XY (a clearance to a
wall up to h / 2 short of the best) and at the cube rotations. The cost grows with the
configurations having seats (about 0.1 to 0.3 s each for a cup-sized object) and with the
window the object can reach: tens of seconds for a coat hanger on a closet's rod.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import fft as scipy_fft
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError, cKDTree

from drake_place.candidates.sampling import CheckedConfigurations, CubeRotations, MakeTransform
from drake_place.cloud import Cloud, CloudError

_WALL_NZ = 0.3  # |n_z| at most this: a wall point; below -this: entering a solid going up.
_SEAT_NZ = 0.85  # n_z below -this (within ~32 degrees of straight down): a seat point.
_SEAT_FRACTION = 0.5  # A seat voxel: more than this of the down-facing points around are seat ones.
_CLOSING_VOXELS = 2  # Sheets are closed with a cube of 2 * this + 1 voxels at least, ...
_CLOSING_SPACINGS = 1.5  # ... and of 2 * this point spacings, so that a sampling's holes close.
_MIN_FILL_NEIGHBOURS = 3  # A filled voxel with fewer solid ones around it in its layer: a spike.
_WALL_GAP_VOXELS = 8  # Wall points of a column further apart than this are separate walls.
_OVERHANG_CELL_VOXELS = 4  # Cells of the overhang map, in voxels.
_OVERHANG_MAX_POINTS = 50_000  # More down-facing base points than this are thinned out.
_MIN_SUPPORT_VOXELS = 2
_STRADDLE_VOXELS = 1.5  # The centroid may be this far (in voxels) outside its support.
_SWING_DEG = 5.0  # On an arch seat (a hook), as far as a swing by this angle brings it under.
_CLEARANCE_M = 0.001
_PENETRATION_TOLERANCE_M = 0.0005
_TRIES_PER_COMPONENT = 3
_CONTACT_LAYERS = 4  # Base layers under a seat tested first for collisions.
_LEVEL_FRACTION = 0.05  # Rest levels: seat / top layers holding this fraction of the most.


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


def _Spectra(stack: np.ndarray, fft_shape: tuple[int, int]) -> np.ndarray:
    """rfft2 of the zero-padded layers of a stack (..., nx, ny) to `fft_shape`, transforming
    the short axis before padding the other."""
    stack = np.asarray(stack, dtype=np.float32)
    half = scipy_fft.rfft(stack, n=fft_shape[1], axis=-1, workers=1)
    return scipy_fft.fft(half, n=fft_shape[0], axis=-2, workers=1)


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


class _BaseLayers:
    """The base's solid as FFT spectra of its layers' suffix sums Q_j = sum_{j' >= j} B_j'
    (B_j: layer j of the base grid; Q_j = 0 above the grid), from its runs of identical layers:
    one transform per run."""

    def __init__(self, solid: np.ndarray, fft_shape: tuple[int, int]):
        self.fft_shape = fft_shape
        nz = solid.shape[2]
        changed = np.any(solid[:, :, 1:] != solid[:, :, :-1], axis=(0, 1))
        start = np.concatenate([[0], 1 + np.nonzero(changed)[0]])
        end = np.append(start[1:], nz)
        run = np.repeat(np.arange(len(start)), end - start)
        footprints = np.moveaxis(solid[:, :, start], 2, 0).astype(np.float32)
        spectra = _Spectra(footprints, fft_shape)
        totals = spectra * (end - start).astype(np.float32)[:, None, None]
        self.spectra = spectra
        # after[p]: sum of F_q len_q over the runs q > p.
        self.after = np.cumsum(totals[::-1], axis=0)[::-1] - totals
        self.run, self.end, self.nz = run, end, nz

    def Turned(self, phase: np.ndarray) -> _BaseLayers:
        """The same for the solid reversed along x and y, whose transforms are the conjugates
        times `phase`."""
        out = copy.copy(self)
        out.spectra = phase * np.conj(self.spectra)
        out.after = phase * np.conj(self.after)
        return out

    def Layer(self, j: int) -> np.ndarray:
        """The spectrum of layer j (0 <= j < nz)."""
        return self.spectra[self.run[j]]

    def Collisions(self, changes: _LayerChanges, m: int, shapes) -> np.ndarray:
        """sum_k O_k * B_{k+m} over all XY shifts (see _Correlate), from the object's layer
        changes D_a = O_a - O_{a-1}: sum_a D_a * Q_{a+m}, with Q_j = F_p (end_p - j) + after_p
        in base run p, summed run by run from prefix sums of the object's spectra."""
        total = np.zeros(changes.first.shape[1:], dtype=np.complex64)
        layers = changes.layers
        below = np.searchsorted(layers, -m)  # Layers a + m < 0 see Q_0.
        if below > 0:
            total += changes.first[below] * (self.spectra[0] * np.float32(self.end[0]))
            total += changes.first[below] * self.after[0]
        starts = np.append(0, self.end[:-1])
        for p in range(len(self.end)):
            lo = max(int(np.searchsorted(layers, starts[p] - m)), below)
            hi = int(np.searchsorted(layers, self.end[p] - m))
            if lo >= hi:
                continue
            w1 = changes.first[hi] - changes.first[lo]
            w2 = changes.second[hi] - changes.second[lo]
            weight = np.float32(self.end[p] - m - changes.middle)
            total += self.spectra[p] * (weight * w1 - w2) + self.after[p] * w1
        return _Inverse(total, shapes, self.fft_shape)


@dataclass(frozen=True)
class _LayerChanges:
    """The object's layer changes D_a = O_a - O_{a-1} at the layers a where there are some,
    as prefix sums over them of conj(FFT D_a) (first) and of (a - middle) conj(FFT D_a)."""

    layers: np.ndarray  # (L,) sorted.
    first: np.ndarray  # (L + 1, ...) complex64; first[i] sums the layers before layers[i].
    second: np.ndarray
    middle: float

    @staticmethod
    def Of(solid: np.ndarray, fft_shape) -> _LayerChanges:
        change = np.diff(solid.astype(np.int8), axis=2, prepend=0, append=0)
        layers = np.nonzero(change.any(axis=(0, 1)))[0]
        spectra = np.conj(_Spectra(np.moveaxis(change[:, :, layers], 2, 0), fft_shape))
        middle = float(np.mean(layers))
        zero = np.zeros_like(spectra[:1])
        weighted = spectra * (layers - middle).astype(np.float32)[:, None, None]
        return _LayerChanges(
            layers,
            np.concatenate([zero, np.cumsum(spectra, axis=0)]),
            np.concatenate([zero, np.cumsum(weighted, axis=0)]),
            middle,
        )


def _Inverse(total: np.ndarray, shapes, fft_shape) -> np.ndarray:
    """The correlation sum_x a(x) b(x + s) from the product conj(A) B of the spectra, for the
    shifts s in [-(na - 1), nb - 1] per axis (shapes: ((na_x, na_y), (nb_x, nb_y))), indexed
    by s + na - 1."""
    c = scipy_fft.irfft2(total, s=fft_shape, workers=1)
    (na_x, na_y), (nb_x, nb_y) = shapes
    c = np.roll(c, (na_x - 1, na_y - 1), axis=(0, 1))
    return c[: na_x + nb_x - 1, : na_y + nb_y - 1]


def _Correlate(conj_a: np.ndarray, spectra_b: np.ndarray, shapes, fft_shape) -> np.ndarray:
    """sum_l sum_x a_l(x) b_l(x + s) over XY shifts s (see _Inverse), from the conjugated
    spectra of the a_l and the spectra of the b_l."""
    return _Inverse(np.einsum("lij,lij->ij", conj_a, spectra_b), shapes, fft_shape)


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


def _Spacing(xyz: np.ndarray) -> float:
    """The spacing (metres) of a cloud sampled about evenly: twice the median distance from a
    point to its nearest other point (for uniformly random samples a distance s apart on
    average, the median is about s / 2)."""
    sample = xyz[:: max(1, len(xyz) // 2000)]
    distance, _ = cKDTree(xyz).query(sample, k=2)
    return 2 * float(np.median(distance[:, 1]))


def SampleHangingPlacements(
    object_cloud: Cloud,
    base_cloud: Cloud,
    *,
    configurations: Sequence[int] | None = None,
    resolution_m: float = 0.0015,
    max_candidates_per_configuration: int = 4,
    seed: int = 0,
    floor_z: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Hanging candidates of `object_cloud` (points p_OP in its frame O, with outward normals)
    on `base_cloud` (points p_WP in W, with outward normals): (configuration (n,) int, X_WO
    (n, 4, 4)), R_WO = CubeRotations()[configuration], resting about 1 mm above what holds
    them; see the module docstring. `configurations` defaults to all 24; voxels are
    `resolution_m` (metres) a side; nothing of the object goes below `floor_z` (metres, in W;
    default the base's lowest point). Deterministic: the result does not depend on `seed`
    (ties are broken by position), which is kept for the samplers' common signature."""
    del seed
    object_cloud.require_valid("object cloud")
    base_cloud.require_valid("base cloud")
    if object_cloud.normals is None or base_cloud.normals is None:
        raise CloudError("hanging placements need clouds with outward normals")
    if not resolution_m > 0:
        raise ValueError(f"resolution_m must be positive, got {resolution_m}")
    if max_candidates_per_configuration < 1:
        raise ValueError(
            f"max_candidates_per_configuration must be at least 1, "
            f"got {max_candidates_per_configuration}"
        )
    configurations = CheckedConfigurations(configurations)
    empty = np.zeros(0, dtype=np.int64), np.zeros((0, 4, 4))
    h = float(resolution_m)
    p_O, n_O = object_cloud.xyz, object_cloud.normals
    p_W, n_W = base_cloud.xyz, base_cloud.normals
    floor = float(p_W[:, 2].min()) if floor_z is None else float(floor_z)
    reach = float(np.max(p_O.max(axis=0) - p_O.min(axis=0)))

    overhangs = _FindOverhangs(p_W, n_W, floor, h, reach)
    if overhangs is None:
        return empty
    rotations = CubeRotations()
    seated = [
        j
        for j in configurations
        if _SeatPoints(p_O @ rotations[j].T, n_O @ rotations[j].T, h).any()
    ]
    if not seated:
        return empty

    object_grid = _GridAround(p_O.min(axis=0), p_O.max(axis=0), h, 3)
    object_spacing = _Spacing(p_O)
    object_solid, _ = _VoxelSolid(p_O, n_O, object_grid, object_spacing, with_walls=True)
    if not object_solid.any():
        return empty
    ijk = np.argwhere(object_solid)
    centroid_O = object_grid.origin + (ijk.mean(axis=0) + 0.5) * h
    # Configurations with the same object axis up differ by a yaw. The object is set up once
    # per axis and quarter turn (the first such configuration), and the base turned by half
    # a turn for the others: every transform keeps the base grid's shape.
    set_ups: dict[bytes, _ObjectConfiguration | None] = {}
    first_up: dict[bytes, np.ndarray] = {}
    plan = []  # (configuration, its object set-up, yaw R_j R_set-up^T)
    for j in seated:
        R = rotations[j]
        up = R[2].tobytes()
        quarter = int(abs(np.round(R @ first_up.setdefault(up, R).T)[0, 0]) < 0.5)
        key = up + bytes([quarter])
        if key not in set_ups:
            set_ups[key] = _ObjectSetUp(j, R, p_O, n_O, object_solid, object_grid, centroid_O)
        o = set_ups[key]
        if o is not None:
            plan.append((j, o, np.round(R @ o.R.T)))
    if not plan:
        return empty

    window = (np.all(p_W >= overhangs.lo - 3 * h, axis=1)) & np.all(
        p_W <= overhangs.hi + 3 * h, axis=1
    )
    base_grid = _GridAround(overhangs.lo, overhangs.hi, h, 0)
    column = np.all(p_W[:, :2] >= overhangs.lo[:2] - 3 * h, axis=1) & np.all(
        p_W[:, :2] <= overhangs.hi[:2] + 3 * h, axis=1
    )
    base_spacing = _Spacing(p_W[window])
    base_solid, base_exit = _VoxelSolid(
        p_W[column], n_W[column], base_grid, base_spacing, with_walls=False
    )
    base_tops = _OverhangTops(base_solid, base_exit, base_grid, floor)
    if not base_tops.any():
        return empty

    # One transform size serves both turns of the base and every object set-up.
    reach_voxels = max(max(o.grid.shape[:2]) for _, o, _ in plan) - 1
    fft_shape = tuple(
        scipy_fft.next_fast_len(n + reach_voxels, real=True) for n in base_grid.shape[:2]
    )
    radius = max(2 * h, 2 * max(object_spacing, base_spacing))
    base = _BaseContext(
        base_solid, base_tops, base_grid, p_W[window], n_W[window], radius, floor, fft_shape
    )
    contexts = {np.eye(3).tobytes(): base}
    out_configs, out_poses = [], []
    for j, o, yaw in plan:
        key = yaw.tobytes()
        if key not in contexts:
            contexts[key] = _TurnedBase(yaw, base, base_solid, base_tops, base_grid)
        X_yaw = MakeTransform(yaw, np.zeros(3))
        poses = _HangConfiguration(o, p_O, n_O, contexts[key], max_candidates_per_configuration)
        out_poses += [X_yaw @ X for X in poses]
        out_configs += [j] * len(poses)
    if not out_poses:
        return empty
    return np.array(out_configs, dtype=np.int64), np.array(out_poses)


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
