"""The library's assets as a scene's cameras see them, and the semantic rows made from them."""

import numpy as np
import pytest

from drake_place.learning import semantic_data
from drake_place.learning.semantic_data import LoadSemanticData, PerceivedName
from drake_place.perception.asset_views import PerceiveAreaViews, PerceiveObjectViews
from drake_place.perception.perceive import (
    SURVEY_DISTANCE_FACTOR,
    SURVEY_MIN_DISTANCE_M,
    SURVEY_RANGE_M,
    SurveyCameraName,
    SurveyedArea,
    SurveyTiles,
)


def test_an_area_view_is_a_noisy_partial_view_inside_the_area(library):
    area = library.areas["pen_holder_cup_1"]
    first = list(PerceiveAreaViews([area], 2, seed=0))
    assert [(n, v) for n, v, _ in first] == [(area.name, 0), (area.name, 1)]
    lo, hi = np.asarray(area.bbox_min), np.asarray(area.bbox_max)
    for _, _, cloud in first:
        assert len(cloud) > 100
        assert np.all(cloud.xyz >= lo - 0.01) and np.all(cloud.xyz <= hi + 0.01)
    # Two views see other points; the same seed sees the same ones.
    assert not np.array_equal(first[0][2].xyz[:50], first[1][2].xyz[:50])
    again = list(PerceiveAreaViews([area], 1, seed=0))
    np.testing.assert_array_equal(again[0][2].xyz, first[0][2].xyz)


def test_an_object_view_does_not_depend_on_its_batch(library):
    mug, pen = library.objects["mug_1"], library.objects["pen_1"]
    alone = {n: c for n, _, c in PerceiveObjectViews([mug], 1, seed=0)}
    together = {n: c for n, _, c in PerceiveObjectViews([pen, mug], 1, seed=0)}
    assert set(together) == {"mug_1", "pen_1"}
    np.testing.assert_allclose(alone["mug_1"].xyz, together["mug_1"].xyz, atol=1e-9)
    # In the model frame: about the model's origin.
    assert np.linalg.norm(alone["mug_1"].xyz.mean(axis=0)) < 0.2


def test_perceived_views_add_rows_graded_as_their_exact_pair(small_semantic_dataset, monkeypatch):
    exact = LoadSemanticData(small_semantic_dataset)
    data = LoadSemanticData(small_semantic_dataset, perceived_views=1)
    n = len(exact.X)
    assert len(data.X) == 2 * n
    np.testing.assert_array_equal(data.view, [-1] * n + [0] * n)
    for part in ("grade", "object_id", "area_id"):
        np.testing.assert_array_equal(getattr(data, part)[n:], getattr(exact, part))
    # The perceived rows describe other clouds than the exact ones.
    assert np.all(np.abs(data.X[n:] - data.X[:n]).max(axis=1) > 1e-3)

    # Cached: a second load perceives nothing and gives the same features.
    def fail(*args, **kwargs):
        raise AssertionError("perceived again")

    monkeypatch.setattr(semantic_data, "ProcessPoolExecutor", fail)
    monkeypatch.setattr(semantic_data, "_PerceiveChunk", fail)
    again = LoadSemanticData(small_semantic_dataset, perceived_views=1)
    np.testing.assert_array_equal(again.X, data.X)
    _, clouds = semantic_data.LoadSemanticClouds(small_semantic_dataset, perceived_views=1)
    assert PerceivedName("mug_1", 0) in clouds.names


def test_a_view_out_of_range_is_refused(library):
    area = library.areas["pen_holder_cup_1"]
    with pytest.raises(ValueError, match="view 5: expected 0..4"):
        list(PerceiveAreaViews([area], 10, seed=0))


def test_a_large_floor_is_seen_whole_through_tiled_survey_kinects(library):
    """A 2.8 m floor seen from one Kinect far enough to frame it would lie beyond the depth
    range (3.5 m); its survey is tiled, and together the tiles see nearly all of it."""
    floor = library.areas["floor_ground_2"]
    lo, hi = np.asarray(floor.bbox_min), np.asarray(floor.bbox_max)
    tiles = SurveyTiles(lo, hi)
    assert len(tiles) > 1
    for centre, diagonal in tiles:
        assert np.all(centre >= lo) and np.all(centre <= hi)
        far = max(SURVEY_MIN_DISTANCE_M, SURVEY_DISTANCE_FACTOR * diagonal) + diagonal / 2
        assert far <= SURVEY_RANGE_M
    # A table fits one view.
    table = library.areas["flat_surface_table_1"]
    assert len(SurveyTiles(np.asarray(table.bbox_min), np.asarray(table.bbox_max))) == 1
    [(_, _, cloud)] = PerceiveAreaViews([floor], 1, seed=0)
    cell_m = 0.05
    cells = {tuple(c) for c in np.floor(cloud.xyz[:, :2] / cell_m).astype(int)}
    covered = len(cells) * cell_m**2 / np.prod(hi[:2] - lo[:2])
    assert covered > 0.9, f"{covered:.0%} of the floor seen"


def test_survey_camera_names_map_back_to_their_area():
    areas = ["floor", "floor_2", "table"]
    names = [SurveyCameraName("floor", 0), SurveyCameraName("floor", 3)]
    names += [SurveyCameraName("floor_2", 1), SurveyCameraName("table", 0)]
    assert [SurveyedArea(n, areas) for n in names] == ["floor", "floor", "floor_2", "table"]
    assert SurveyedArea("polar_kinect", areas) is None
