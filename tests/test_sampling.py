"""Candidate placements: the 24 configurations, locations over the base, lowering, discarding."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial import cKDTree

from drake_place.candidates.naive_sampling import NaivePlacements
from drake_place.candidates.sampling import (
    CubeRotations,
    InvertTransform,
    MakeTransform,
    SampleLocations,
    SamplePlacements,
)
from drake_place.cloud import Cloud, CloudError


def _box(size, n, seed=0):
    """Random points on the surface of an axis-aligned box centred at the origin."""
    rng = np.random.default_rng(seed)
    size = np.asarray(size)
    points = rng.uniform(-0.5, 0.5, (n, 3)) * size
    face = rng.integers(0, 3, n)
    points[np.arange(n), face] = np.sign(points[np.arange(n), face]) * size[face] / 2
    return Cloud(points)


def _plane(width, spacing, z=0.0):
    g = np.arange(-width / 2, width / 2 + 1e-9, spacing)
    x, y = np.meshgrid(g, g, indexing="ij")
    return Cloud(np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)]))


def test_cube_rotations_are_the_24_proper_rotations():
    R = CubeRotations()
    assert R.shape == (24, 3, 3)
    np.testing.assert_array_equal(R[0], np.eye(3))
    for r in R:
        np.testing.assert_allclose(r @ r.T, np.eye(3))
        assert np.linalg.det(r) == pytest.approx(1.0)
    assert len({r.tobytes() for r in R}) == 24
    keys = {np.round(r, 6).tobytes() for r in R}
    for a, b in itertools.product(R, R):  # A group: closed under composition.
        assert np.round(a @ b, 6).tobytes() in keys


def test_jittered_locations_give_one_per_10cm_cell_and_are_seeded():
    rng = np.random.default_rng(0)
    base = Cloud(np.column_stack([rng.uniform(-0.5, 0.5, (20000, 2)), np.zeros(20000)]))
    locations = SampleLocations(base, spacing_m=0.1, jitter=True, seed=1)
    # Cells are centred on a 10 cm grid through the base's centre: 11 x 11 over 1 m.
    cells = np.floor(locations / 0.1 + 0.5).astype(int)
    assert len(locations) == len({tuple(c) for c in cells}) == 121
    again = SampleLocations(base, spacing_m=0.1, jitter=True, seed=1)
    other = SampleLocations(base, spacing_m=0.1, jitter=True, seed=2)
    np.testing.assert_array_equal(locations, again)
    assert not np.array_equal(locations, other)


def test_dense_grid_is_regular():
    base = _plane(0.2, 0.005)
    locations = SampleLocations(base, spacing_m=0.02, jitter=False, seed=0)
    steps = np.diff(np.unique(locations[:, 0]))
    np.testing.assert_allclose(steps, 0.02)


def test_box_lowered_onto_a_plane_rests_on_it_in_every_configuration():
    box, plane = _box((0.10, 0.06, 0.04), 1500), _plane(0.5, 0.005, z=0.3)
    candidates = SamplePlacements(box, plane, seed=0, spacing_m=0.1)
    assert set(candidates.configuration) == set(range(24))
    assert candidates.n_penetrating == 0
    for candidate in candidates:
        placed = box.transformed(candidate.X_WO)
        assert placed.xyz[:, 2].min() == pytest.approx(0.3, abs=1e-9)
        np.testing.assert_array_equal(
            candidate.X_WO[:3, :3], CubeRotations()[candidate.configuration]
        )


def test_pen_lowered_over_a_holder_drops_inside_it():
    rng = np.random.default_rng(0)
    angle = rng.uniform(0, 2 * np.pi, 4000)
    wall = np.column_stack([0.04 * np.cos(angle), 0.04 * np.sin(angle), rng.uniform(0, 0.1, 4000)])
    r, a = 0.04 * np.sqrt(rng.uniform(0, 1, 2000)), rng.uniform(0, 2 * np.pi, 2000)
    bottom = np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros(2000)])
    holder = Cloud(np.concatenate([wall, bottom]))
    pen = _box((0.01, 0.01, 0.14), 800)
    candidates = SamplePlacements(pen, holder, seed=0, spacing_m=0.2, jitter=False)
    upright = [c for c in candidates if c.configuration == 0]
    assert upright
    placed = pen.transformed(upright[0].X_WO)
    assert placed.xyz[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # On the holder's bottom.


def test_kept_candidates_never_penetrate_and_penetrating_ones_are_counted():
    # A sparse object over a field of thin spikes: column lowering alone lets spikes pass
    # between the object's points; the exact check must catch those within the contact radius.
    rng = np.random.default_rng(2)
    obj = _box((0.08, 0.08, 0.03), 60, seed=3)
    plane = _plane(0.5, 0.01).xyz
    spikes = rng.uniform(-0.25, 0.25, (300, 2))
    spikes = np.concatenate(
        [np.column_stack([spikes, np.full(300, h)]) for h in np.linspace(0.002, 0.02, 10)]
    )
    base = Cloud(np.concatenate([plane, spikes]))
    candidates = SamplePlacements(
        obj, base, seed=0, spacing_m=0.05, column_size_m=0.005, penetration_tolerance_m=0.001
    )
    assert candidates.n_penetrating > 0
    assert len(candidates) + candidates.n_penetrating <= candidates.n_sampled
    tree = cKDTree(base.xyz[:, :2])
    for candidate in candidates:
        placed = obj.transformed(candidate.X_WO).xyz
        for p, near in zip(placed, tree.query_ball_point(placed[:, :2], 0.005), strict=True):
            assert not near or base.xyz[near, 2].max() <= p[2] + 0.001


def test_candidates_carry_their_pose_relative_to_the_base():
    box, plane = _box((0.05, 0.05, 0.05), 500), _plane(0.3, 0.01)
    X_WB = MakeTransform(np.eye(3), [0.1, -0.2, 0.0])
    candidates = SamplePlacements(box, plane, seed=0, X_WB=X_WB, configurations=[0, 5])
    assert set(candidates.configuration) == {0, 5}
    for candidate in candidates:
        np.testing.assert_allclose(candidate.X_BO, InvertTransform(X_WB) @ candidate.X_WO)
    subset = candidates.select(candidates.configuration == 5)
    assert len(subset) and set(subset.configuration) == {5}


def test_sampling_is_deterministic_for_a_seed():
    box, plane = _box((0.05, 0.04, 0.03), 300), _plane(0.4, 0.01)
    a = SamplePlacements(box, plane, seed=7)
    b = SamplePlacements(box, plane, seed=7)
    np.testing.assert_array_equal(a.X_WO, b.X_WO)


def test_bad_input_raises_clear_errors():
    box, plane = _box((0.05, 0.04, 0.03), 300), _plane(0.4, 0.01)
    with pytest.raises(CloudError, match="base cloud"):
        SamplePlacements(box, Cloud(np.empty((0, 3))), seed=0)
    with pytest.raises(CloudError, match="object cloud"):
        SamplePlacements(Cloud(np.full((3, 3), np.nan)), plane, seed=0)
    with pytest.raises(ValueError, match="configurations"):
        SamplePlacements(box, plane, seed=0, configurations=[24])
    with pytest.raises(ValueError, match="spacing_m"):
        SamplePlacements(box, plane, seed=0, spacing_m=0.0)


def _rack(seed=0):
    """A noisy tray with a row of thin tines: sloped and vertical surfaces next to each other."""
    rng = np.random.default_rng(seed)
    g = np.arange(-0.15, 0.15, 0.005)
    x, y = np.meshgrid(g, g)
    floor = np.column_stack([x.ravel(), y.ravel(), 0.002 * rng.standard_normal(x.size)])
    tines = [
        np.column_stack([np.full(20, tx), np.full(20, ty), np.linspace(0, 0.08, 20)])
        for tx in np.arange(-0.12, 0.13, 0.04)
        for ty in (-0.05, 0.05)
    ]
    return Cloud(np.concatenate([floor, *tines]))


@pytest.mark.parametrize("jitter", [False, True], ids=["grid", "jittered"])
def test_lowering_and_penetration_agree_with_the_one_at_a_time_definition(jitter):
    plate = _box((0.12, 0.12, 0.012), 600, seed=3)
    rack = _rack()
    candidates = SamplePlacements(plate, rack, seed=4, spacing_m=0.04, jitter=jitter)
    locations = SampleLocations(rack, spacing_m=0.04, jitter=jitter, seed=4)
    expected = {(j, *np.round(p, 6)) for j, p in NaivePlacements(plate, rack, locations)}
    got = {
        (int(j), *np.round(X[:3, 3], 6))
        for j, X in zip(candidates.configuration, candidates.X_WO, strict=True)
    }
    assert candidates.n_penetrating > 0  # The tines discard some.
    assert got == expected


def test_a_base_surface_reused_for_many_objects_gives_the_same_candidates():
    from drake_place.candidates.sampling import BaseSurface

    rack = _rack(1)
    surface = BaseSurface.Make(rack)
    for seed, size in enumerate([(0.1, 0.02, 0.1), (0.05, 0.05, 0.2)]):
        obj = _box(size, 500, seed=seed)
        a = SamplePlacements(obj, rack, seed=0, spacing_m=0.05, jitter=False)
        b = SamplePlacements(obj, rack, seed=0, spacing_m=0.05, jitter=False, surface=surface)
        np.testing.assert_array_equal(a.X_WO, b.X_WO)
        assert a.n_penetrating == b.n_penetrating


def test_distinct_configurations_keep_one_of_each_symmetric_set():
    from drake_place.candidates.sampling import DistinctConfigurations

    theta = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    z = np.linspace(-0.06, 0.06, 25)
    t, h = np.meshgrid(theta, z)
    can = Cloud(np.column_stack([0.03 * np.cos(t.ravel()), 0.03 * np.sin(t.ravel()), h.ravel()]))
    kept = DistinctConfigurations(can)
    # Standing (up = down for a can) and lying along x or along y.
    assert kept[0] == 0 and len(kept) == 3
    lumpy = Cloud(np.random.default_rng(0).uniform(-1, 1, (800, 3)) * [0.05, 0.03, 0.02])
    assert DistinctConfigurations(lumpy) == list(range(24))
    standing = [j for j, R in enumerate(CubeRotations()) if abs(R[2, 2]) == 1]
    assert DistinctConfigurations(can, configurations=standing[::-1]) == [standing[-1]]


def test_settling_on_a_noise_free_surface_undoes_the_noise_that_held_a_box_up():
    from drake_place.candidates.sampling import SettlePoses, SettleSurface
    from drake_place.perception.preprocessing import ProjectOntoLocalPlanes

    rng = np.random.default_rng(3)
    g = np.arange(-0.3, 0.3, 0.005)
    xy = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    noisy = np.column_stack([xy, 0.002 * rng.standard_normal(len(xy))])  # A table at z = 0.
    b = np.arange(-0.05, 0.05, 0.005)
    bottom = np.stack(np.meshgrid(b, b), axis=-1).reshape(-1, 2)
    box_O = np.column_stack([bottom, np.zeros(len(bottom))])  # Its bottom face at z = 0 in O.
    X = np.eye(4)[None].repeat(2, axis=0)
    X[:, 2, 3] = 0.012
    raw = SettlePoses(box_O, X, SettleSurface(Cloud(noisy)))
    smooth = SettlePoses(box_O, X, SettleSurface(Cloud(ProjectOntoLocalPlanes(noisy, 48))))
    # On the raw cloud the box rests on the noise's highest point; on the smooth one, near z = 0.
    assert 0.004 < raw[0, 2, 3] < 0.012
    assert abs(smooth[0, 2, 3]) < 0.0015
    np.testing.assert_allclose(smooth[0], smooth[1])
    # Farther than max_shift_m: kept as it was.
    far = SettlePoses(box_O, X, SettleSurface(Cloud(noisy)), max_shift_m=0.004)
    np.testing.assert_array_equal(far, X)
