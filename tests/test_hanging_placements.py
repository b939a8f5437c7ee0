"""Hanging placements: the martini glass upside down in the stemware holder's slots, a mug on a
bar by its handle; nothing for an upright glass, or for a plate or a bowl on a table."""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from drake_place.candidates.hanging_placements import SampleHangingPlacements
from drake_place.candidates.sampling import CubeRotations
from drake_place.cloud import Cloud, CloudError

MODELS = Path(__file__).resolve().parents[1] / "station" / "models"
UPSIDE_DOWN = [j for j, R in enumerate(CubeRotations()) if R[2, 2] < -0.5]
STEM_RADIUS_M = 0.004
FOOT_THICKNESS_M = 0.004


def _ModelSurface(name: str) -> Cloud:
    from drake_place.perception.model_points import SampleModelSurface

    return SampleModelSurface(f"package://drake_place/models/{name}.sdf", spacing_m=0.002)


def _Shapes(name: str) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """The unrotated collision boxes and cylinders of a model: name -> (kind, centre, size),
    size (3,) for a box, (radius, length) for a cylinder."""
    shapes = {}
    for collision in ET.parse(MODELS / f"{name}.sdf").getroot().iter("collision"):
        pose = np.array([float(v) for v in collision.find("pose").text.split()])
        box, cylinder = collision.find("geometry/box"), collision.find("geometry/cylinder")
        if np.any(np.abs(pose[3:]) > 1e-9) or (box is None and cylinder is None):
            continue
        if box is not None:
            size = np.array([float(v) for v in box.find("size").text.split()])
            shapes[collision.get("name").removesuffix("_collision")] = ("box", pose[:3], size)
        else:
            size = np.array([float(cylinder.find(t).text) for t in ("radius", "length")])
            name = collision.get("name").removesuffix("_collision")
            shapes[name] = ("cylinder", pose[:3], size)
    return shapes


def _InsideBoxes(p: np.ndarray, boxes, margin_m: float = 2e-4) -> np.ndarray:
    """Which points p (n, 3) are inside one of the boxes, deeper than `margin_m`."""
    inside = np.zeros(len(p), dtype=bool)
    for centre, size in boxes:
        inside |= np.all(np.abs(p - centre) < size / 2 - margin_m, axis=1)
    return inside


def _Place(cloud: Cloud, X: np.ndarray) -> np.ndarray:
    return cloud.xyz @ X[:3, :3].T + X[:3, 3]


# ---- A bar rack built here: a horizontal bar between two posts standing on the floor. ----

BAR_HEIGHT_M, BAR_RADIUS_M, BAR_HALF_LENGTH_M = 0.40, 0.005, 0.15


def _BoxPoints(lo, hi, rng, spacing_m=0.002):
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    points, normals = [], []
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        n = int(np.ceil((hi[a] - lo[a]) * (hi[b] - lo[b]) / spacing_m**2))
        for sign, value in ((-1.0, lo[axis]), (1.0, hi[axis])):
            p = lo + rng.random((n, 3)) * (hi - lo)
            p[:, axis] = value
            normal = np.zeros((n, 3))
            normal[:, axis] = sign
            points.append(p)
            normals.append(normal)
    return np.concatenate(points), np.concatenate(normals)


def _BarRack(spacing_m=0.002, seed=0) -> Cloud:
    rng = np.random.default_rng(seed)
    n = int(np.ceil(2 * np.pi * BAR_RADIUS_M * 2 * BAR_HALF_LENGTH_M / spacing_m**2))
    phi = rng.random(n) * 2 * np.pi
    bar_n = np.column_stack([np.cos(phi), np.zeros(n), np.sin(phi)])
    bar_p = bar_n * BAR_RADIUS_M + [0.0, 0.0, BAR_HEIGHT_M]
    bar_p[:, 1] = (2 * rng.random(n) - 1) * BAR_HALF_LENGTH_M
    parts = [(bar_p, bar_n)]
    for side in (-1, 1):
        y = sorted((side * BAR_HALF_LENGTH_M, side * (BAR_HALF_LENGTH_M + 0.02)))
        parts.append(_BoxPoints([-0.01, y[0], 0.0], [0.01, y[1], BAR_HEIGHT_M + 0.01], rng))
    p = np.concatenate([q for q, _ in parts])
    n = np.concatenate([m for _, m in parts])
    # The posts' faces where the bar goes in are inside the bar.
    hidden = (np.abs(np.abs(p[:, 1]) - BAR_HALF_LENGTH_M) < 1e-9) & (
        np.hypot(p[:, 0], p[:, 2] - BAR_HEIGHT_M) < BAR_RADIUS_M
    )
    return Cloud(xyz=p[~hidden], normals=n[~hidden])


def _BarDistance(p: np.ndarray) -> np.ndarray:
    """Distance (m) of points p (n, 3) from the bar's axis (the x = 0, z = BAR_HEIGHT_M line)."""
    return np.hypot(p[:, 0], p[:, 2] - BAR_HEIGHT_M)


# ---- Fixtures ----


@pytest.fixture(scope="module")
def glass() -> Cloud:
    return _ModelSurface("objects/martini_glass_1")


@pytest.fixture(scope="module")
def holder() -> Cloud:
    return _ModelSurface("areas/stemware_holder_rails_1")


@pytest.fixture(scope="module")
def holder_shapes():
    return _Shapes("areas/stemware_holder_rails_1")


@pytest.fixture(scope="module")
def rails(holder_shapes):
    """The holder's rails sorted by y: (name, y of the near edge, y of the far edge, top z)."""
    out = []
    for name, (_, centre, size) in holder_shapes.items():
        if name.startswith("rail"):
            out.append(
                (name, centre[1] - size[1] / 2, centre[1] + size[1] / 2, centre[2] + size[2] / 2)
            )
    return sorted(out, key=lambda r: r[1])


@pytest.fixture(scope="module")
def glass_hangs(glass, holder):
    start = time.perf_counter()
    configuration, X_WO = SampleHangingPlacements(glass, holder)
    return configuration, X_WO, time.perf_counter() - start


@pytest.fixture(scope="module")
def table() -> Cloud:
    return _ModelSurface("areas/flat_surface_table_1")


@pytest.fixture(scope="module")
def mug() -> Cloud:
    return _ModelSurface("objects/mug_1")


@pytest.fixture(scope="module")
def mug_hangs(mug):
    return SampleHangingPlacements(mug, _BarRack())


# ---- The martini glass in the stemware holder ----


def _Gap(y: float, rails) -> tuple[int, float] | None:
    """(index of the rail on the -y side, clearance (m) of the stem to the nearer rail) when the
    stem at y is between two adjacent rails, else None."""
    for i in range(len(rails) - 1):
        low, high = rails[i][2], rails[i + 1][1]
        if low < y < high:
            return i, min(y - STEM_RADIUS_M - low, high - y - STEM_RADIUS_M)
    return None


def test_the_glass_hangs_upside_down_with_its_stem_between_two_rails(glass_hangs, rails):
    configuration, X_WO, elapsed = glass_hangs
    assert len(configuration) > 0
    assert set(configuration.tolist()) <= set(UPSIDE_DOWN)
    rail_top = rails[0][3]
    x_lo = -0.337177103 / 2
    for j, X in zip(configuration, X_WO, strict=True):
        np.testing.assert_allclose(X[:3, :3], CubeRotations()[j], atol=1e-12)
        np.testing.assert_allclose(X[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)  # Stem down.
        x, y = X[:2, 3]  # The stem's axis.
        gap = _Gap(y, rails)
        assert gap is not None, (j, x, y)
        i, clearance = gap
        assert clearance > 0.0005, (j, y, clearance)  # Off both rails with room to spare.
        # The foot reaches over both rails, and the stem is in from the slot's open end.
        assert y - rails[i][2] < 0.0437 and rails[i + 1][1] - y < 0.0437
        assert x_lo + 0.01 < x < 0.16
        # The foot's face that rests (O's z = 4 mm, O at the other face) is on the rails.
        assert 0.0 <= X[2, 3] - FOOT_THICKNESS_M - rail_top <= 0.003, X[2, 3]
    assert elapsed < 6.0  # About 1 s on an idle core.


def test_every_slot_of_the_holder_is_found_in_every_upside_down_configuration(glass_hangs, rails):
    configuration, X_WO, _ = glass_hangs
    slots = [i for i in range(len(rails) - 1) if rails[i][0].endswith("_-1")]
    assert [rails[i][0][:5] for i in slots] == ["rail0", "rail1"]  # rails_1: 2 slots.
    for j in UPSIDE_DOWN:
        found = {_Gap(X[1, 3], rails)[0] for X in X_WO[configuration == j]}
        assert set(slots) <= found, (j, found)
    # The known good hang of test_motion (HangingInSlot, 5 cm into the -y slot) in the
    # holder's frame: same slot, same height within 1.5 mm, at the foot 2 mm above the rails.
    known = np.array([-0.337177 / 2 + 0.05, 0.45 - 0.51, 0.345966 + 0.004 + 0.002])
    same_slot = [X for X in X_WO if _Gap(X[1, 3], rails)[0] == _Gap(known[1], rails)[0]]
    assert same_slot and all(abs(X[2, 3] - known[2]) <= 0.0015 for X in same_slot)


def test_the_holder_turned_and_moved_holds_the_glass_the_same_way(glass, holder, rails):
    """The holder on the kitchen_corner table (test_motion), turned by 30 degrees: in the
    holder's frame the glass hangs as before, both slots found, off the rails."""
    yaw = np.deg2rad(30.0)
    X_WB = np.eye(4)
    X_WB[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    X_WB[:3, 3] = [0.57, 0.51, 0.741484]
    configuration, X_WO = SampleHangingPlacements(glass, holder.transformed(X_WB))
    assert len(configuration) > 0 and set(configuration.tolist()) <= set(UPSIDE_DOWN)
    slots = set()
    for X in np.linalg.inv(X_WB)[None] @ X_WO:
        np.testing.assert_allclose(X[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
        i, clearance = _Gap(X[1, 3], rails)
        assert clearance > 0.0005
        assert 0.0 <= X[2, 3] - FOOT_THICKNESS_M - rails[0][3] <= 0.003
        slots.add(i)
    assert {0, 2} <= slots  # rail0_-1 | rail0_1 and rail1_-1 | rail1_1.


def test_the_hanging_glass_does_not_penetrate_the_holder(glass, holder, holder_shapes, glass_hangs):
    configuration, X_WO, _ = glass_hangs
    holder_boxes = [(c, s) for kind, c, s in holder_shapes.values()]
    glass_cylinders = [
        (c, s)
        for name, (kind, c, s) in _Shapes("objects/martini_glass_1").items()
        if kind == "cylinder" and name.split("_")[0] in ("foot", "stem")
    ]
    holder_tree = cKDTree(holder.xyz)
    for X in X_WO:
        p_W = _Place(glass, X)
        assert not _InsideBoxes(p_W, holder_boxes).any()
        distance, _ = holder_tree.query(p_W, k=1, distance_upper_bound=0.01)
        assert distance.min() > 0.0005, distance.min()
        # No holder point inside the glass's foot or stem (in O, z up the stem).
        q_O = (holder.xyz - X[:3, 3]) @ X[:3, :3]
        for centre, (radius, length) in glass_cylinders:
            d = q_O - centre
            inside = (np.hypot(d[:, 0], d[:, 1]) < radius - 2e-4) & (
                np.abs(d[:, 2]) < length / 2 - 2e-4
            )
            assert not inside.any()


def test_a_hanging_glass_is_at_the_bottom_of_a_bounded_free_interval(
    glass, holder_shapes, glass_hangs
):
    """Lowered by 2 mm the glass runs into the rails (it rests on them); raised, its bowl runs
    into them from below (something of the holder is above part of it) before it is clear."""
    configuration, X_WO, _ = glass_hangs
    boxes = [(c, s) for kind, c, s in holder_shapes.values()]
    for X in X_WO:
        p_W = _Place(glass, X)
        assert not _InsideBoxes(p_W, boxes).any()
        assert _InsideBoxes(p_W - [0.0, 0.0, 0.002], boxes).any()
        # How far it rises before a point of it enters a box from below.
        rise = np.inf
        for centre, size in boxes:
            under = np.all(np.abs(p_W[:, :2] - centre[:2]) < size[:2] / 2 - 2e-4, axis=1)
            under &= p_W[:, 2] < centre[2] - size[2] / 2
            if under.any():
                rise = min(rise, float(np.min(centre[2] - size[2] / 2 - p_W[under, 2])))
        assert rise < 0.155, rise  # The glass's height: it is held under the rails.


def test_an_upright_or_lying_glass_never_hangs_in_the_holder(glass, holder):
    others = [j for j in range(24) if j not in UPSIDE_DOWN]
    configuration, X_WO = SampleHangingPlacements(glass, holder, configurations=others)
    assert len(configuration) == 0 and X_WO.shape == (0, 4, 4)


def test_hanging_placements_are_deterministic(glass, holder, glass_hangs):
    configuration, X_WO, _ = glass_hangs
    again, X_again = SampleHangingPlacements(glass, holder, seed=0)
    np.testing.assert_array_equal(configuration, again)
    np.testing.assert_array_equal(X_WO, X_again)


def test_only_the_asked_configurations_are_tried(glass, holder, glass_hangs):
    configuration, X_WO, _ = glass_hangs
    some, X_some = SampleHangingPlacements(
        glass, holder, configurations=[UPSIDE_DOWN[0]], max_candidates_per_configuration=2
    )
    assert len(some) == 2 and set(some.tolist()) == {UPSIDE_DOWN[0]}
    np.testing.assert_array_equal(X_some, X_WO[configuration == UPSIDE_DOWN[0]][:2])


# ---- A mug on a bar ----


def test_a_mug_hangs_on_a_bar_by_its_handle(mug, mug_hangs):
    configuration, X_WO = mug_hangs
    assert len(configuration) > 0
    for X in X_WO:
        # Lying on its side, the handle (O's +x) up, the handle's loop across the bar (O's y
        # along the bar).
        np.testing.assert_allclose(X[:3, 0], [0.0, 0.0, 1.0], atol=1e-12)
        np.testing.assert_allclose(np.abs(X[:3, 1]), [0.0, 1.0, 0.0], atol=1e-12)
        p_W = _Place(mug, X)
        # The handle's points (beyond the mug's wall, O's x > 45 mm) right over the bar.
        handle = (mug.xyz[:, 0] > 0.045) & (np.abs(p_W[:, 0]) < 0.004)
        above = handle & (p_W[:, 2] > BAR_HEIGHT_M + BAR_RADIUS_M)
        below = handle & (p_W[:, 2] < BAR_HEIGHT_M - BAR_RADIUS_M)
        assert above.any() and below.any()  # The bar goes through the handle.
        distance = _BarDistance(p_W)
        assert distance.min() > BAR_RADIUS_M + 0.0003  # Clear of the bar ...
        assert (distance[above] - BAR_RADIUS_M).min() < 0.003  # ... resting on it.
        # Its body below the bar, its centroid under it: it hangs without tipping.
        centroid = p_W.mean(axis=0)
        assert centroid[2] < BAR_HEIGHT_M - 0.03 and abs(centroid[0]) < 0.006
        assert p_W[:, 2].min() > 0.0
        assert abs(X[1, 3]) < BAR_HALF_LENGTH_M - 0.05  # Away from the posts.
        # Lowered by 2 mm it would be in the bar; raised, the handle's bar meets it.
        assert (_BarDistance(p_W - [0.0, 0.0, 0.002]) < BAR_RADIUS_M).any()
        assert (_BarDistance(p_W + [0.0, 0.0, 0.015]) < BAR_RADIUS_M).any()


# ---- Nothing hangs ----


@pytest.mark.parametrize("name", ["plate_1", "bowl_1"])
def test_a_plate_or_a_bowl_on_a_table_does_not_hang_and_is_rejected_fast(name, table):
    dish = _ModelSurface(f"objects/{name}")
    elapsed = []
    for _ in range(3):
        start = time.perf_counter()
        configuration, X_WO = SampleHangingPlacements(dish, table)
        elapsed.append(time.perf_counter() - start)
        assert len(configuration) == 0 and X_WO.shape == (0, 4, 4)
    # A table top overhangs its legs but is far wider than a dish can reach around: rejected
    # from its points before any voxel.
    assert min(elapsed) < 0.05, elapsed


def test_a_base_seen_only_from_above_gives_no_candidates(glass, holder):
    seen = holder.select(holder.normals[:, 2] > -0.3)  # No surface facing down.
    start = time.perf_counter()
    configuration, _ = SampleHangingPlacements(glass, seen)
    assert len(configuration) == 0 and time.perf_counter() - start < 0.05


def test_bad_inputs_are_refused(glass, holder):
    with pytest.raises(CloudError, match="normals"):
        SampleHangingPlacements(Cloud(glass.xyz), holder)
    with pytest.raises(ValueError, match="configurations"):
        SampleHangingPlacements(glass, holder, configurations=[24])
    with pytest.raises(ValueError, match="resolution_m"):
        SampleHangingPlacements(glass, holder, resolution_m=0.0)


def test_the_scorer_adds_hanging_candidates_when_asked(glass, holder):
    """ScorePlacements with ScorerConfig(hanging=True) scores the glass's hanging candidates
    in the holder beside the lowered ones (at the nearest location); without, none hangs."""
    from drake_place.learning import DefaultModelPath, LoadPlacementModel
    from drake_place.scoring.placement_scorer import ScorePlacements, ScorerConfig
    from drake_place.scoring.scene_candidates import AreaCloud, ObjectFromModelCloud

    model = LoadPlacementModel(DefaultModelPath())
    objects = [ObjectFromModelCloud("martini_glass_1", glass)]
    areas = [AreaCloud("stemware_holder", holder)]

    def hanging(flag: bool) -> np.ndarray:
        config = ScorerConfig(
            configurations=tuple(UPSIDE_DOWN), stacking=False, keep_per_pair=None, hanging=flag
        )
        ranked = ScorePlacements(objects, areas, model, config).ranked
        X_WM = np.array([ranked.ModelPose("martini_glass_1", X) for X in ranked.X_WO_direct])
        # Hanging: the bowl's rim (O's top, 0.156 m above the foot) below the rails' top.
        rails_top = holder.xyz[:, 2].max()  # The rails are its top.
        return X_WM[:, 2, 3] - 0.155 < rails_top - 0.05

    assert hanging(True).sum() >= 4
    assert not hanging(False).any()
