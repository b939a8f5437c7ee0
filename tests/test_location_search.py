"""The coarse-to-fine location search (drake_place.scoring.location_search)."""

import numpy as np
import pytest

from drake_place.scoring.location_search import CoarseToFine, GridIndices, LocationSearch

SPACING_M = 0.1


def _grid(nx: int, ny: int, configurations: int):
    """Locations of an nx x ny grid (cell centres, W) and a candidate per (configuration,
    location): their location and configuration indices."""
    x, y = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    xy = 0.35 + SPACING_M * np.column_stack([x.ravel(), y.ravel()])
    location = np.tile(np.arange(len(xy)), configurations)
    configuration = np.repeat(np.arange(configurations), len(xy))
    return xy, location, configuration


def _counting(values: np.ndarray):
    calls = []

    def score(rows):
        calls.append(np.asarray(rows).copy())
        return values[rows]

    return score, calls


def test_grid_indices_are_the_steps_from_the_lowest_location():
    xy, _, _ = _grid(4, 3, 1)
    ij = GridIndices(xy + 1e-9, SPACING_M)
    assert ij.min() == 0 and tuple(ij.max(axis=0)) == (3, 2)
    np.testing.assert_array_equal(ij[:, 0] * 3 + ij[:, 1], np.arange(12))


@pytest.mark.parametrize("peak", [(0, 0), (13, 7), (29, 29), (14, 22)])
def test_a_smooth_score_finds_its_best_candidate_scoring_a_fraction(peak):
    xy, location, configuration = _grid(30, 30, 8)
    ij = GridIndices(xy, SPACING_M)
    # Configuration 2 is best, then 7; the score falls off linearly from the peak's location.
    distance = np.linalg.norm(ij[location] - np.array(peak), axis=1)
    values = -distance + np.array([0.0, -5.0, 3.0, 0, 0, 0, 0, 2.0])[configuration]
    score, calls = _counting(values)
    search = LocationSearch(factor=3, refine_best=8, full_configurations=2)
    rows, s = CoarseToFine(ij, location, configuration, score, search)
    np.testing.assert_array_equal(rows, np.sort(rows))
    np.testing.assert_array_equal(s, values[rows])
    assert int(rows[np.argmax(s)]) == int(np.argmax(values))
    assert len(rows) < 0.4 * len(values)
    # The best two configurations are scored everywhere.
    np.testing.assert_array_equal(
        np.intersect1d(rows, np.flatnonzero(np.isin(configuration, [2, 7]))),
        np.flatnonzero(np.isin(configuration, [2, 7])),
    )
    # Nothing is scored twice.
    everything = np.concatenate(calls)
    assert len(everything) == len(np.unique(everything)) == len(rows)


def test_every_candidate_is_scored_on_small_areas_and_with_factor_one():
    xy, location, configuration = _grid(5, 5, 2)
    values = np.random.default_rng(0).normal(size=len(location))
    ij = GridIndices(xy, SPACING_M)
    for search in (LocationSearch(factor=3), LocationSearch(factor=1, min_locations=0)):
        rows, s = CoarseToFine(ij, location, configuration, lambda r: values[r], search)
        np.testing.assert_array_equal(rows, np.arange(len(values)))
        np.testing.assert_array_equal(s, values)
    xy, location, configuration = _grid(20, 20, 2)
    ij = GridIndices(xy, SPACING_M)
    values = np.random.default_rng(1).normal(size=len(location))
    rows, _ = CoarseToFine(
        ij, location, configuration, lambda r: values[r], LocationSearch(factor=1)
    )
    assert len(rows) == len(values)


def test_candidates_sharing_a_location_and_configuration_are_always_scored():
    xy, location, configuration = _grid(20, 20, 1)
    # Two off-grid (hanging) candidates at the location of a non-coarse cell, configuration 0.
    location = np.append(location, [2, 2])
    configuration = np.append(configuration, [0, 0])
    values = np.zeros(len(location))
    values[-1] = -100.0
    ij = GridIndices(xy, SPACING_M)
    search = LocationSearch(factor=3)
    rows, _ = CoarseToFine(ij, location, configuration, lambda r: values[r], search)
    assert {2, len(location) - 2, len(location) - 1} <= set(rows.tolist())


def test_the_default_scores_every_candidate_as_the_paper_does():
    xy, location, configuration = _grid(20, 20, 3)
    values = np.random.default_rng(2).normal(size=len(location))
    ij = GridIndices(xy, SPACING_M)
    rows, s = CoarseToFine(ij, location, configuration, lambda r: values[r], LocationSearch())
    np.testing.assert_array_equal(rows, np.arange(len(values)))


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="factor, refine_best"):
        LocationSearch(factor=0)


def test_it_is_set_from_a_pipeline_config_and_checked_there():
    from drake_place.errors import UserError
    from drake_place.pipeline.config import LoadPipelineConfig

    config = LoadPipelineConfig(config_text="{scorer: {location_search: {factor: 3}}}")
    assert config.scorer.location_search == LocationSearch(factor=3)
    with pytest.raises(UserError, match="--config-text: .*factor"):
        LoadPipelineConfig(config_text="{scorer: {location_search: {factor: 0}}}")
