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

Modules: `base_overhangs` (the base's overhangs and tops), `object_seats` (the object's seats),
`voxel_solids` (solids on voxel grids), `layer_correlation` (the FFT correlation of layers) and
`hanging_search` (the components of valid shifts and the checks of each candidate).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import fft as scipy_fft

from drake_place.candidates.base_overhangs import _FindOverhangs, _OverhangTops
from drake_place.candidates.hanging_search import _BaseContext, _HangConfiguration, _TurnedBase
from drake_place.candidates.object_seats import _ObjectConfiguration, _ObjectSetUp, _SeatPoints
from drake_place.candidates.sampling import CheckedConfigurations, CubeRotations, MakeTransform
from drake_place.candidates.voxel_solids import _GridAround, _Spacing, _VoxelSolid
from drake_place.cloud import Cloud, CloudError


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
