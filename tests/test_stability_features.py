"""Stability features: hand-checked values, invariances, agreement with the naive reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from drake_place.candidates.sampling import MakeTransform, SamplePlacements
from drake_place.cloud import Cloud, CloudError
from drake_place.features.naive_stability_features import NaiveStabilityFeatures
from drake_place.features.stability_features import (
    ComputeStabilityFeatures,
    StabilityFeatureComputer,
    StabilityParams,
    feature_names,
)


def _grid_box(size, spacing):
    """Points on a regular grid over the surface of a box centred at the origin."""
    axes = [np.linspace(-s / 2, s / 2, int(round(s / spacing)) + 1) for s in size]
    points = []
    for a in range(3):
        b, c = [k for k in range(3) if k != a]
        u, v = np.meshgrid(axes[b], axes[c], indexing="ij")
        for side in (-size[a] / 2, size[a] / 2):
            p = np.zeros((u.size, 3))
            p[:, a], p[:, b], p[:, c] = side, u.ravel(), v.ravel()
            points.append(p)
    return Cloud(np.unique(np.round(np.concatenate(points), 12), axis=0))


def _random_box(size, n, rng):
    size = np.asarray(size)
    points = rng.uniform(-0.5, 0.5, (n, 3)) * size
    face = rng.integers(0, 3, n)
    points[np.arange(n), face] = np.sign(points[np.arange(n), face]) * size[face] / 2
    return Cloud(points)


def _grid_plane(width, spacing, z=0.0):
    g = np.linspace(-width / 2, width / 2, int(round(width / spacing)) + 1)
    x, y = np.meshgrid(g, g, indexing="ij")
    return Cloud(np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)]))


def _rack_scene(seed=0):
    """A noisy 0.5 m plate with a grid of 8 cm tines, and a random-surface box object."""
    rng = np.random.default_rng(seed)
    plate = np.column_stack([rng.uniform(-0.25, 0.25, (8000, 2)), rng.normal(0, 0.001, 8000)])
    feet = np.stack(np.meshgrid(np.arange(-0.2, 0.21, 0.05), np.arange(-0.2, 0.21, 0.05)), -1)
    feet = feet.reshape(-1, 2)
    tines = np.concatenate(
        [np.column_stack([feet, np.full(len(feet), h)]) for h in np.linspace(0, 0.08, 25)]
    )
    tines += rng.normal(0, 0.0005, tines.shape)
    base = Cloud(np.concatenate([plate, tines]))
    return _random_box((0.08, 0.06, 0.05), 700, rng), base


def _field_tolerance(object_cloud, params):
    """Upper bound of the fast path's distance-field error: the field cell's diagonal."""
    extent = np.ptp(object_cloud.xyz, axis=0)
    widest = np.sort(extent)[-2:]  # The two largest extents bound any horizontal pair.
    step = np.sqrt(np.prod(params.caging_scale * widest) / params.distance_field_nodes)
    return float(np.sqrt(2) * step)


@pytest.fixture(scope="module")
def rack_candidates():
    obj, base = _rack_scene()
    candidates = SamplePlacements(obj, base, seed=0, spacing_m=0.1)
    return obj, base, candidates.X_WO[:: max(1, len(candidates) // 80)]


def test_feature_names_have_the_paper_dimensions():
    single, multi = feature_names("single"), feature_names("multi")
    assert len(single) == 145 and len(multi) == 178
    assert len(set(single)) == 145 and len(set(multi)) == 178
    assert sum(n.startswith("contact_") or n.startswith("object_") for n in single) == 12
    assert sum(n.startswith("caging_") for n in single) == 37
    assert sum(n.startswith("histogram_") for n in single) == 96
    assert sum(n.startswith("caging_") for n in multi) == 4
    assert sum(n.startswith("histogram_") for n in multi) == 162
    with pytest.raises(ValueError, match="kind"):
        feature_names("double")


@pytest.mark.parametrize("compute", [ComputeStabilityFeatures, NaiveStabilityFeatures])
def test_box_resting_on_a_plane(compute):
    box = _grid_box((0.10, 0.06, 0.04), 0.005)
    plane = _grid_plane(0.6, 0.005)
    X_WO = MakeTransform(np.eye(3), [0.0, 0.0, 0.02])
    f = dict(zip(feature_names(), compute(box, plane, X_WO)[0], strict=True))
    assert f["contact_falling_distance_m"] == pytest.approx(0.0, abs=1e-12)
    assert f["contact_variance_z_m2"] == pytest.approx(0.0, abs=1e-15)  # One height.
    assert f["contact_eigenvalue_3_m2"] == pytest.approx(0.0, abs=1e-15)
    assert f["contact_centroid_to_hull_edge_m"] == pytest.approx(0.03, abs=1e-9)
    assert f["contact_hull_area_ratio"] == pytest.approx(1.0, abs=1e-9)
    # Contacts cover the 10 x 6 cm footprint uniformly: variance (a^2 + b^2) / 12 on a grid.
    grid_x, grid_y = np.linspace(-0.05, 0.05, 21), np.linspace(-0.03, 0.03, 13)
    assert f["contact_variance_xy_m2"] == pytest.approx(grid_x.var() + grid_y.var(), rel=1e-9)
    bottom = np.mean(box.xyz[:, 2] == box.xyz[:, 2].min())
    assert f["object_fraction_below_area"] == 0.0
    assert f["object_fraction_above_area"] == pytest.approx(1 - bottom)
    heights = [v for k, v in f.items() if k.startswith("caging_relative_height")]
    assert heights == pytest.approx([0.0] * 16, abs=1e-12)
    columns = [v for k, v in f.items() if k.startswith("caging_column_height")]
    assert columns == pytest.approx([0.0] * 9, abs=1e-12)  # The plane is level with the bottom.


def _pen_in_holder(gap):
    angles = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles)])
    pen_r, wall_r = 0.01, 0.01 + gap
    z_pen = np.linspace(0, 0.15, 61)
    side = np.concatenate([np.column_stack([pen_r * ring, np.full(72, z)]) for z in z_pen])
    caps = np.concatenate(
        [np.column_stack([r * ring, np.full(72, z)]) for r in (0.005, 0.0) for z in (0, 0.15)]
    )
    pen = Cloud(np.concatenate([side, caps]) - [0, 0, 0.075])  # Frame O at the pen's middle.
    wall = np.concatenate(
        [np.column_stack([wall_r * ring, np.full(72, z)]) for z in np.linspace(0, 0.1, 41)]
    )
    bottom = np.concatenate(
        [np.column_stack([r * ring, np.zeros(72)]) for r in np.linspace(0, wall_r, 8)]
    )
    return pen, Cloud(np.concatenate([wall, bottom]))


@pytest.mark.parametrize("gap", [0.003, 0.004])
def test_pen_upright_in_a_cylindrical_holder_is_caged_at_the_wall_gap(gap):
    pen, holder = _pen_in_holder(gap)
    X_WO = MakeTransform(np.eye(3), [0, 0, 0.075])
    names = feature_names()
    sides = [
        f"caging_distance_level1_{s}_m" for s in ("minus_e2", "plus_e2", "minus_e3", "plus_e3")
    ]
    columns = [names.index(s) for s in sides]
    naive = NaiveStabilityFeatures(pen, holder, X_WO)[0, columns]
    fast = ComputeStabilityFeatures(pen, holder, X_WO)[0, columns]
    np.testing.assert_allclose(naive, gap, atol=1e-9)
    np.testing.assert_allclose(fast, gap, atol=_field_tolerance(pen, StabilityParams()))


@pytest.mark.parametrize("kind", ["single", "multi"])
def test_fast_path_agrees_with_the_naive_reference(rack_candidates, kind):
    obj, base, X_WO = rack_candidates
    params = StabilityParams.ForKind(kind)
    fast = ComputeStabilityFeatures(obj, base, X_WO, params=params)
    naive = NaiveStabilityFeatures(obj, base, X_WO, params=params)
    assert fast.shape == naive.shape == (len(X_WO), params.num_features)
    distance = np.array([n.startswith("caging_distance") for n in params.feature_names()])
    np.testing.assert_allclose(fast[:, ~distance], naive[:, ~distance], rtol=1e-9, atol=1e-12)
    if distance.any():
        tolerance = _field_tolerance(obj, params)
        np.testing.assert_allclose(fast[:, distance], naive[:, distance], atol=tolerance)


def _yaw(angle, p=(0.0, 0.0, 0.0)):
    c, s = np.cos(angle), np.sin(angle)
    return MakeTransform(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), p)


@pytest.mark.parametrize(
    "X_AW",
    [
        MakeTransform(np.eye(3), [3.7, -12.1, 0.8]),
        _yaw(0.7, (0.3, 0.1, -0.2)),
        _yaw(-2.9),
    ],
    ids=["translation", "yaw", "yaw_and_flip"],
)
@pytest.mark.parametrize("kind", ["single", "multi"])
def test_features_are_invariant_to_moving_object_and_base_together(rack_candidates, X_AW, kind):
    obj, base, X_WO = rack_candidates
    before = ComputeStabilityFeatures(obj, base, X_WO, kind=kind)
    after = ComputeStabilityFeatures(obj, base.transformed(X_AW), X_AW[None] @ X_WO, kind=kind)
    np.testing.assert_allclose(after, before, rtol=1e-6, atol=1e-9)


def test_a_computer_reused_across_calls_gives_the_same_features(rack_candidates):
    obj, base, X_WO = rack_candidates
    computer = StabilityFeatureComputer(obj, base, StabilityParams())
    np.testing.assert_array_equal(computer.Compute(X_WO), computer.Compute(X_WO))
    np.testing.assert_array_equal(computer.Compute(X_WO[3]), computer.Compute(X_WO)[3:4])


def test_an_object_over_nothing_has_finite_no_support_features():
    obj, base = _rack_scene()
    X_WO = MakeTransform(np.eye(3), [5.0, 5.0, 0.1])  # Far from the base.
    for compute in (ComputeStabilityFeatures, NaiveStabilityFeatures):
        f = dict(zip(feature_names(), compute(obj, base, X_WO)[0], strict=True))
        assert f["contact_falling_distance_m"] == StabilityParams().no_support_falling_distance_m
        assert all(np.isfinite(v) for v in f.values())


_settings = settings(max_examples=40, deadline=None)


@_settings
@given(
    seed=st.integers(0, 2**32 - 1),
    n_object=st.integers(4, 80),
    n_base=st.integers(1, 400),
    scale=st.floats(0.01, 0.5),
    kind=st.sampled_from(["single", "multi"]),
)
def test_random_clouds_give_finite_features_of_fixed_size_that_agree_with_the_reference(
    seed, n_object, n_base, scale, kind
):
    rng = np.random.default_rng(seed)
    obj = Cloud(rng.normal(size=(n_object, 3)) * scale * rng.uniform(0.1, 1, 3))
    base = Cloud(rng.uniform(-2 * scale, 2 * scale, (n_base, 3)) * [1, 1, rng.uniform(0, 1)])
    X_WO = MakeTransform(
        Rotation.random(random_state=seed % 2**31).as_matrix(), rng.normal(size=3) * scale
    )
    fast = ComputeStabilityFeatures(obj, base, X_WO, kind=kind)
    naive = NaiveStabilityFeatures(obj, base, X_WO, kind=kind)
    size = len(feature_names(kind))
    assert fast.shape == naive.shape == (1, size)
    assert np.all(np.isfinite(fast)) and np.all(np.isfinite(naive))
    params = StabilityParams.ForKind(kind)
    distance = np.array([n.startswith("caging_distance") for n in params.feature_names()])
    np.testing.assert_allclose(fast[:, ~distance], naive[:, ~distance], rtol=1e-9, atol=1e-12)
    tolerance = _field_tolerance(obj, params)
    np.testing.assert_allclose(fast[:, distance], naive[:, distance], atol=tolerance)


@_settings
@given(n=st.integers(0, 3), plane=st.booleans(), seed=st.integers(0, 1000))
def test_empty_tiny_or_flat_objects_are_rejected(n, plane, seed):
    rng = np.random.default_rng(seed)
    xyz = rng.normal(size=(n if not plane else 50, 3))
    if plane:
        xyz[:, 2] = 0.3 * xyz[:, 0] - 0.2 * xyz[:, 1]  # Coplanar.
    base = Cloud(rng.normal(size=(20, 3)))
    with pytest.raises(CloudError, match="object cloud"):
        ComputeStabilityFeatures(Cloud(xyz), base, np.eye(4))


def test_bad_base_and_poses_raise_clear_errors():
    obj, base = _rack_scene()
    with pytest.raises(CloudError, match="base cloud"):
        ComputeStabilityFeatures(obj, Cloud(np.empty((0, 3))), np.eye(4))
    nan_base = Cloud(np.array([[0.0, 0.0, np.nan], [0.0, 0.0, 0.0]]))
    with pytest.raises(CloudError, match="base cloud: 1 of 2 points"):
        ComputeStabilityFeatures(obj, nan_base, np.eye(4))
    with pytest.raises(ValueError, match="orthonormal"):
        ComputeStabilityFeatures(obj, base, np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="X_WO"):
        ComputeStabilityFeatures(obj, base, np.eye(3))
