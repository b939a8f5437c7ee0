"""The placement scorer: footprints, frames, candidates on areas and on objects, the scorer system
feeding the planner, and models from users' meshes."""

import numpy as np
import pytest
import trimesh

from drake_place.candidates.sampling import CubeRotations, SampleLocations
from drake_place.cloud import Cloud
from drake_place.features.semantic_features import FpfhVocabulary, SemanticFeatureExtractor
from drake_place.features.stability_features import feature_names
from drake_place.scoring.placement_scorer import (
    PlacementScorer,
    ScorePlacements,
    ScorerConfig,
    TopPlacements,
)
from drake_place.scoring.scene_candidates import (
    AreaCloud,
    ConfigurationFootprints,
    ObjectCloud,
    ObjectFromModelCloud,
    SupportsStacking,
)
from optimization.placement_planner_system import PlacementPlanner
from optimization.plan_checker import CheckPlan
from optimization.solve_placement import SolvePlacement


def _box_cloud(size, spacing=0.01, seed=0) -> Cloud:
    """Surface points of an axis-aligned box centred at the origin."""
    mesh = trimesh.creation.box(extents=size)
    n = int(mesh.area / spacing**2)
    points, faces = trimesh.sample.sample_surface_even(mesh, n, seed=seed)
    return Cloud(points, normals=mesh.face_normals[faces])


def _table_cloud(size=(0.6, 0.4), z=0.7, spacing=0.01) -> Cloud:
    x, y = np.meshgrid(
        np.arange(-size[0] / 2, size[0] / 2 + 1e-9, spacing),
        np.arange(-size[1] / 2, size[1] / 2 + 1e-9, spacing),
    )
    xyz = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])
    return Cloud(xyz, normals=np.tile([0.0, 0.0, 1.0], (len(xyz), 1)))


class FallingDistanceModel:
    """A test double of the learnt model: stability is minus the contact falling distance (the
    first stability feature), preference a constant per base height."""

    stability_feature_kind = "single"

    def __init__(self, vocabulary_clouds):
        self._vocabulary = FpfhVocabulary(4, random_state=0).fit(vocabulary_clouds)
        self._falling = feature_names("single").index("contact_falling_distance_m")

    def StabilityLogPotential(self, F):
        return -100.0 * F[:, self._falling]

    def SemanticLogPotential(self, F):
        return np.zeros(len(F))

    def SemanticExtractor(self):
        return SemanticFeatureExtractor(self._vocabulary, zernike_grid_size=16)


@pytest.fixture(scope="module")
def boxes_on_table():
    small = ObjectFromModelCloud("small_box", _box_cloud((0.08, 0.06, 0.04)))
    large = ObjectFromModelCloud("large_box", _box_cloud((0.2, 0.16, 0.03)))
    table = AreaCloud("table", _table_cloud())
    model = FallingDistanceModel([small.cloud_O, large.cloud_O])
    config = ScorerConfig(location_spacing_m=0.1, configurations=(0, 5, 10), seed=0)
    result = ScorePlacements([small, large], [table], model, config)
    return small, large, table, model, config, result


def test_footprint_holds_the_rotated_cloud_and_its_area_is_the_box_face():
    cloud = _box_cloud((0.2, 0.1, 0.05))
    footprints = ConfigurationFootprints(cloud)
    R = CubeRotations()
    for j, f in enumerate(footprints):
        p = cloud.xyz @ R[j].T
        p -= p.mean(axis=0)
        assert np.all(np.abs(p[:, :2]) <= np.array(f.half_extents_m) + 1e-9)
    areas = sorted({round(f.projected_area_m2, 3) for f in footprints})
    assert areas == pytest.approx([0.005, 0.01, 0.02], abs=1.5e-3)


def test_flat_plate_supports_stacking_but_not_on_its_edge():
    plate = _box_cloud((0.2, 0.2, 0.02)).xyz
    assert SupportsStacking(plate)
    assert not SupportsStacking(plate[:, [0, 2, 1]])  # Standing on its edge.


def test_object_frames_round_trip_to_the_model_frame():
    rng = np.random.default_rng(0)
    cloud_M = Cloud(rng.normal(size=(50, 3)) * 0.05 + [0.3, 0.0, 0.1])
    X_WM = np.eye(4)
    X_WM[:3, :3] = CubeRotations()[7]
    X_WM[:3, 3] = [1.0, 2.0, 3.0]
    obj = ObjectFromModelCloud("o", cloud_M, X_WM)
    np.testing.assert_allclose(obj.cloud_O.xyz.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(obj.X_WO @ obj.X_OM, X_WM, atol=1e-12)
    cloud_W = cloud_M.transformed(X_WM)
    perceived = ObjectCloud.FromWorldCloud("o", cloud_W, X_WM)
    np.testing.assert_allclose(perceived.X_WO @ perceived.X_OM, X_WM, atol=1e-12)
    # The cloud frame's points map back onto the world cloud.
    np.testing.assert_allclose(perceived.cloud_O.transformed(perceived.X_WO).xyz, cloud_W.xyz)


def test_direct_candidates_rest_on_the_table_at_their_locations(boxes_on_table):
    small, large, table, _, config, result = boxes_on_table
    ranked = result.ranked
    problem = ranked.problem
    assert len(problem.direct) > 0
    locations = np.array(problem.areas[0].locations_xy_m)
    objects = [small, large]
    for c in range(len(problem.direct)):
        obj = objects[problem.direct.object_index[c]]
        X = ranked.X_WO_direct[c]
        placed = obj.cloud_O.xyz @ X[:3, :3].T + X[:3, 3]
        assert placed[:, 2].min() == pytest.approx(0.7, abs=2e-3)  # Lowered onto the top.
        np.testing.assert_allclose(
            X[:2, 3], locations[problem.direct.location[c]], atol=0.5 * config.location_spacing_m
        )
        assert problem.direct.configuration[c] in config.configurations


def test_stacked_candidate_puts_the_small_box_on_the_large_one(boxes_on_table):
    small, large, _, _, _, result = boxes_on_table
    ranked = result.ranked
    stacked = ranked.problem.stacked
    assert len(stacked) > 0
    # Only the smaller footprint goes on the larger one (the program's stacking order).
    assert set(stacked.object_index.tolist()) == {0}
    assert set(stacked.base_object.tolist()) == {1}
    c = 0
    t = stacked.base_configuration[c]
    # X_BO is in the base object's frame B; in configuration t, B is rotated by R_t in W.
    X_CB = np.eye(4)
    X_CB[:3, :3] = CubeRotations()[t]
    X_CO = X_CB @ ranked.X_BO_stacked[c]
    base = large.cloud_O.xyz @ X_CB[:3, :3].T
    top = small.cloud_O.xyz @ X_CO[:3, :3].T + X_CO[:3, 3]
    assert top[:, 2].min() == pytest.approx(base[:, 2].max(), abs=2e-3)
    # Resolved through a direct placement of the base in configuration t, the pile stands.
    rows = np.flatnonzero(
        (ranked.problem.direct.object_index == 1) & (ranked.problem.direct.configuration == t)
    )
    X_WB = ranked.X_WO_direct[rows[0]]
    top_W = small.cloud_O.xyz @ (X_WB @ ranked.X_BO_stacked[c])[:3, :3].T
    top_W += (X_WB @ ranked.X_BO_stacked[c])[:3, 3]
    base_W = large.cloud_O.transformed(X_WB).xyz
    assert top_W[:, 2].min() == pytest.approx(base_W[:, 2].max(), abs=2e-3)
    centre = top_W[:, :2].mean(axis=0)
    assert np.all(centre >= base_W[:, :2].min(axis=0)) and np.all(
        centre <= base_W[:, :2].max(axis=0)
    )


def test_planner_system_returns_a_feasible_plan_with_poses(boxes_on_table):
    from pydrake.common.value import AbstractValue

    _, _, _, _, _, result = boxes_on_table
    planner = PlacementPlanner(solver="exact", top_k=None)
    context = planner.CreateDefaultContext()
    planner.GetInputPort("ranked_placements").FixValue(context, AbstractValue.Make(result.ranked))
    plan = planner.GetOutputPort("plan").Eval(context)
    assert {p.object for p in plan.placements} == {"small_box", "large_box"}
    assert CheckPlan(result.ranked.problem, plan) == []
    poses = result.ranked.PlannedPoses(plan)
    for p in plan.placements:
        assert p.X_WO is not None
        np.testing.assert_allclose(p.X_WO, result.ranked.ModelPose(p.object, poses[p.object]))
    # The same plan as the program called directly.
    direct = SolvePlacement(result.ranked.problem, solver="exact", top_k=None)
    assert direct.objective == pytest.approx(plan.objective)


def test_top_placements_are_sorted_and_give_unit_quaternions(boxes_on_table):
    _, _, _, _, _, result = boxes_on_table
    top = TopPlacements(result.ranked, "small_box", 4)
    assert [p["rank"] for p in top] == [1, 2, 3, 4]
    scores = [p["score"] for p in top]
    assert scores == sorted(scores, reverse=True)
    for p in top:
        assert np.linalg.norm(p["quaternion_wxyz"]) == pytest.approx(1.0)
        assert p["base"] == "table"


def test_scorer_system_ports_and_output(boxes_on_table):
    from pydrake.common.value import AbstractValue

    from drake_place.perception.perception_system import PerceivedScene
    from drake_place.perception.segmentation import AREA, OBJECT, Segment

    small, _, table, model, config, _ = boxes_on_table
    scorer = PlacementScorer(model, config)
    assert [scorer.get_input_port(i).get_name() for i in range(2)] == [
        "object_clouds",
        "area_clouds",
    ]
    context = scorer.CreateDefaultContext()
    scene = PerceivedScene(
        (
            Segment("small_box", OBJECT, small.cloud_O.transformed(small.X_WO)),
            Segment("table", AREA, table.cloud_W),
        )
    )
    scorer.GetInputPort("object_clouds").FixValue(context, AbstractValue.Make(scene))
    scorer.GetInputPort("area_clouds").FixValue(context, AbstractValue.Make(scene))
    ranked = scorer.GetOutputPort("ranked_placements").Eval(context)
    assert ranked.problem.object_names == ["small_box"]
    assert ranked.problem.area_names == ["table"]
    assert len(ranked.problem.direct) > 0


def _ranked_arrays(result):
    d = result.ranked.problem.direct
    return (
        d.object_index,
        d.configuration,
        d.area_index,
        d.location,
        d.stability,
        result.ranked.X_WO_direct,
    )


def test_two_worker_processes_score_exactly_as_one(boxes_on_table):
    small, large, table, model, config, serial = boxes_on_table
    counter = AreaCloud("counter", _table_cloud((0.3, 0.5), z=0.9))
    one = ScorePlacements([small, large], [table, counter], model, config)
    two = ScorePlacements([small, large], [table, counter], model, config, workers=2)
    for a, b in zip(_ranked_arrays(one), _ranked_arrays(two), strict=True):
        np.testing.assert_array_equal(a, b)
    assert one.num_scored == two.num_scored


def test_shared_object_and_base_caches_give_the_same_features(boxes_on_table):
    from drake_place.candidates.sampling import SamplePlacements
    from drake_place.features.stability_features import (
        ComputeStabilityFeatures,
        StabilityFeatureComputer,
        StabilityParams,
    )

    small, large, table, *_ = boxes_on_table
    counter = _table_cloud((0.3, 0.5), z=0.9)
    params = StabilityParams.ForKind("single")
    object_caches, base_caches = {0: {}, 1: {}}, {0: {}, 1: {}}
    for i, obj in enumerate([small, large]):
        for r, base in enumerate([table.cloud_W, counter]):
            X_WO = SamplePlacements(obj.cloud_O, base, seed=0, spacing_m=0.1).X_WO
            shared = StabilityFeatureComputer(
                obj.cloud_O, base, params, object_caches[i], base_caches[r]
            ).Compute(X_WO)
            np.testing.assert_allclose(
                shared, ComputeStabilityFeatures(obj.cloud_O, base, X_WO), rtol=1e-12, atol=1e-12
            )
    assert all(object_caches.values()) and all(base_caches.values())


def test_symmetric_configurations_are_scored_once_when_asked():
    theta = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    z = np.linspace(-0.05, 0.05, 11)
    t, h = np.meshgrid(theta, z)
    can = ObjectFromModelCloud(
        "can",
        Cloud(np.column_stack([0.03 * np.cos(t.ravel()), 0.03 * np.sin(t.ravel()), h.ravel()])),
    )
    table = AreaCloud("table", _table_cloud())
    model = FallingDistanceModel([can.cloud_O])
    every = ScorePlacements([can], [table], model, ScorerConfig(stacking=False, keep_per_pair=None))
    once = ScorePlacements(
        [can],
        [table],
        model,
        ScorerConfig(stacking=False, keep_per_pair=None, symmetry_tolerance_m=0.004),
    )
    assert len(np.unique(every.ranked.problem.direct.configuration)) == 24
    assert len(np.unique(once.ranked.problem.direct.configuration)) == 3
    assert once.ranked.problem.direct.stability.max() == pytest.approx(
        every.ranked.problem.direct.stability.max()
    )


def test_a_partial_view_is_never_lowered_through_its_base():
    """A box seen from above and one side (its top and front faces only, as a camera sees it
    standing on a shelf) is a hollow shell: lowered as it is, its open side sinks through the
    table wherever only the far rim is over the table. With its hidden underside filled in,
    no candidate puts the real box more than 2 mm into the table."""
    from drake_place.scoring.scene_candidates import SampleDirect

    size = np.array([0.10, 0.06, 0.14])
    full = _box_cloud(tuple(size), spacing=0.004)
    seen = (full.xyz[:, 2] > size[2] / 2 - 1e-6) | (full.xyz[:, 1] < -size[1] / 2 + 1e-6)
    X_WM = np.eye(4)
    X_WM[:3, 3] = [0.0, 0.6, 0.3]
    obj = ObjectCloud.FromWorldCloud("box", full.select(seen).transformed(X_WM), X_WM)
    table = AreaCloud("table", _table_cloud(z=0.4, spacing=0.005))
    corners = np.array([[sx, sy, sz, 2.0] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners_M = corners * np.r_[size / 2, 0.5]
    locations = SampleLocations(table.cloud_W, spacing_m=0.04, jitter=False, seed=0)
    sampled = SampleDirect(obj, table, locations, spacing_m=0.04, seed=0)
    X_WM_planned = sampled.candidates.X_WO @ obj.X_OM
    lowest = np.einsum("nij,kj->nki", X_WM_planned, corners_M)[..., 2].min(axis=1)
    assert len(lowest) > 100
    assert lowest.min() > 0.4 - 0.002
    # The shell alone (no hidden underside) does sink through: the test can fail.
    shell = ObjectCloud(obj.name, obj.cloud_O, obj.X_WO, obj.X_OM, hidden_O=None)
    sunk = SampleDirect(shell, table, locations, spacing_m=0.04, seed=0)
    X_sunk = sunk.candidates.X_WO @ obj.X_OM
    assert np.einsum("nij,kj->nki", X_sunk, corners_M)[..., 2].min() < 0.4 - 0.02


def test_no_candidate_hangs_its_centroid_over_the_edge_of_the_area():
    """A candy cane's hook can hold it on a desk's edge when it is lowered at a location whose
    cell centre lies beyond the edge; given the area's outline, no kept candidate has its
    centroid outside it (and without the outline some do: the test can fail)."""
    from drake_place.scoring.scene_candidates import AreaOutline, SampleDirect

    stick = _box_cloud((0.16, 0.01, 0.01), spacing=0.004)
    X_WM = np.eye(4)
    X_WM[:3, 3] = [0.0, 0.6, 0.3]
    obj = ObjectCloud.FromWorldCloud("stick", stick.transformed(X_WM), X_WM)
    table = AreaCloud("table", _table_cloud(size=(0.54, 0.34), z=0.4, spacing=0.005))
    xy = table.cloud_W.xyz[:, :2]
    outline = AreaOutline.Of(table.cloud_W)
    locations = SampleLocations(table.cloud_W, spacing_m=0.10, jitter=False, seed=0)
    # Locations whose cell centres lie beyond the table's edge (a grid through the box centre).
    beyond = (locations < xy.min(axis=0)) | (locations > xy.max(axis=0))
    assert beyond.any()
    kept = SampleDirect(obj, table, locations, spacing_m=0.10, seed=0, outline=outline)
    assert len(kept.candidates.X_WO) > 0
    assert outline.Contains(kept.candidates.X_WO[:, :2, 3]).all()
    unchecked = SampleDirect(obj, table, locations, spacing_m=0.10, seed=0)
    assert not outline.Contains(unchecked.candidates.X_WO[:, :2, 3]).all()


def test_an_area_outline_spans_the_gaps_between_rails():
    """Two rails 6 cm apart (a stemware holder's): a glass resting across both has its centroid
    over the gap, which is inside the outline; a point beyond the rails' ends is not."""
    from drake_place.scoring.scene_candidates import AreaOutline

    x = np.arange(0.0, 0.3, 0.005)
    rails = np.vstack(
        [np.column_stack([x, np.full_like(x, y), np.zeros_like(x)]) for y in (0.0, 0.06)]
    )
    outline = AreaOutline.Of(Cloud(rails))
    inside = outline.Contains(np.array([[0.15, 0.03], [0.01, 0.001], [0.31, 0.03], [0.15, 0.07]]))
    np.testing.assert_array_equal(inside, [True, True, False, False])
    line = AreaOutline.Of(Cloud(rails[: len(x)]))  # One rail: collinear, its bounding box.
    np.testing.assert_array_equal(line.Contains(np.array([[0.1, 0.0], [0.1, 0.02]])), [True, False])


def test_an_object_on_a_pile_is_preferred_as_on_the_area_of_its_base():
    from drake_place.scoring.pile_scoring import OnPileArea, PileAreas, PilePreference

    # Object 0 (a book) on areas 0 (a table, -0.1) and 1 (a closet rod, -5); object 1 (a
    # hanger) best on area 1; object 2 only on area 0; object 3 has no direct candidate.
    direct = {
        "object": np.array([0, 0, 1, 1, 2]),
        "area": np.array([0, 1, 0, 1, 0]),
        "stability": np.array([-1.0, -1.0, -2.0, -0.5, -1.0]),
        "preference": np.array([-0.1, -5.0, -3.0, -0.2, -0.3]),
    }
    assert PilePreference(direct, 0, 1) == -5.0  # The book on a hanger in the closet.
    assert PilePreference(direct, 0, 2) == -0.1  # The book on what stands on the table.
    assert PilePreference(direct, 2, 1) == -0.3  # No candidate on the rod: its worst.
    assert PilePreference(direct, 3, 0) == 0.0
    # Hung from the rod, the hanger carries no pile: a pile on it stands where it can, and
    # only its placements there may carry one.
    direct["carries_pile"] = np.array([True, True, True, False, True])
    assert PilePreference(direct, 0, 1) == -0.1
    assert PileAreas(direct) == {0: 0, 1: 0, 2: 0}
    np.testing.assert_array_equal(OnPileArea(direct), [True, False, True, False, True])
