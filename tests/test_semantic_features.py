"""Semantic features: the FPFH vocabulary estimator, the 801 features, their hand-checked parts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from drake_place.candidates.sampling import SamplePlacements
from drake_place.cloud import Cloud, CloudError
from drake_place.features.semantic_features import (
    ColourHistogram,
    CurvatureHistogram,
    FpfhVocabulary,
    OverallShape,
    RgbToHsv,
    SemanticFeatureExtractor,
    feature_names,
)


def _box(size, n, rng, colour=None):
    size = np.asarray(size)
    p = rng.uniform(-0.5, 0.5, (n, 3)) * size
    face = rng.integers(0, 3, n)
    p[np.arange(n), face] = np.sign(p[np.arange(n), face]) * size[face] / 2
    rgb = rng.integers(0, 256, (n, 3)) if colour is None else np.tile(colour, (n, 1))
    return Cloud(p, rgb=rgb)


def _area(n, rng, z=0.7):
    xyz = np.column_stack([rng.uniform(-0.3, 0.3, (n, 2)), rng.normal(z, 0.001, n)])
    return Cloud(xyz, rgb=np.tile([150, 120, 90], (n, 1)))


@pytest.fixture(scope="module")
def clouds():
    rng = np.random.default_rng(0)
    return {
        "mug": _box((0.08, 0.08, 0.1), 1500, rng),
        "book": _box((0.2, 0.15, 0.03), 1500, rng, colour=[200, 30, 30]),
        "table": _area(3000, rng),
    }


@pytest.fixture(scope="module")
def vocabulary(clouds):
    vocabulary = FpfhVocabulary(n_words=100, max_points_per_cloud=400, random_state=0)
    return vocabulary.fit(list(clouds.values()))


@pytest.fixture(scope="module")
def extractor(vocabulary):
    return SemanticFeatureExtractor(vocabulary)


def test_vocabulary_is_an_sklearn_estimator_fitted_with_a_seed(clouds, vocabulary):
    assert vocabulary.cluster_centers_.shape == (100, 33)
    params = vocabulary.get_params()
    assert params["n_words"] == 100 and params["random_state"] == 0
    again = clone(vocabulary).fit(list(clouds.values()))
    np.testing.assert_array_equal(again.cluster_centers_, vocabulary.cluster_centers_)
    words = vocabulary.transform([clouds["mug"], clouds["table"]])
    assert words.shape == (2, 100)
    np.testing.assert_allclose(words.sum(axis=1), 1.0)
    assert len(vocabulary.get_feature_names_out()) == 100


def test_vocabulary_errors_are_clear(clouds):
    with pytest.raises(NotFittedError):
        FpfhVocabulary().transform([clouds["mug"]])
    with pytest.raises(ValueError, match="at least one"):
        FpfhVocabulary().fit([])
    rng = np.random.default_rng(1)
    tiny = _box((0.05, 0.05, 0.05), 30, rng)
    with pytest.raises(ValueError, match="fewer than n_words"):
        FpfhVocabulary(n_words=100).fit([tiny])


def test_801_named_finite_features(clouds, extractor):
    names = feature_names()
    assert len(names) == 801 == len(set(names)) == len(extractor.feature_names())
    f = extractor.Compute(clouds["mug"], clouds["table"])
    assert f.shape == (801,) and np.all(np.isfinite(f))
    named = dict(zip(names, f, strict=True))
    assert named["base_height_above_ground_m"] == pytest.approx(0.7, abs=1e-3)
    assert named["zernike_n0_l0_product"] == pytest.approx(
        named["zernike_n0_l0_object"] * named["zernike_n0_l0_base"]
    )
    assert named["bow_word3_min"] == min(named["bow_word3_object"], named["bow_word3_base"])
    stacked = extractor.Compute(clouds["mug"], clouds["book"], base_is_area=False)
    assert stacked[-1] == 0.0


def test_features_do_not_depend_on_where_the_object_is_placed(clouds, extractor):
    mug, table = clouds["mug"], clouds["table"]
    candidates = SamplePlacements(mug, table, seed=0, spacing_m=0.2, configurations=[3])
    assert len(candidates) > 1
    reference = extractor.CloudFeatures(mug.transformed(candidates.X_WO[0]))
    for X_WO in candidates.X_WO[1:]:
        placed = mug.transformed(X_WO)  # Same configuration, another location.
        np.testing.assert_allclose(extractor.CloudFeatures(placed), reference, atol=1e-9)


def test_colour_histogram_of_a_pure_red_cloud():
    cloud = Cloud(np.random.default_rng(0).normal(size=(50, 3)), rgb=np.tile([255, 0, 0], (50, 1)))
    h = ColourHistogram(cloud)
    assert h.shape == (46,)
    assert h[0 * 6 + 5] == 1.0  # Hue 0, saturation 1.
    assert h[36 + 3] == 1.0  # Intensity 1/3.
    np.testing.assert_allclose(RgbToHsv(np.array([[0, 255, 0], [0, 0, 255]]))[:, 0], [1 / 3, 2 / 3])
    assert not ColourHistogram(Cloud(cloud.xyz)).any()  # No colours: zeros.


def test_grey_points_count_the_same_whatever_their_hue():
    """Two near-white clouds whose noise tints them bluish or reddish: one histogram."""
    xyz = np.random.default_rng(0).normal(size=(40, 3))
    bluish = ColourHistogram(Cloud(xyz, rgb=np.tile([170, 173, 180], (40, 1))))
    reddish = ColourHistogram(Cloud(xyz, rgb=np.tile([180, 172, 171], (40, 1))))
    np.testing.assert_allclose(bluish, reddish)
    np.testing.assert_allclose(bluish[0:36:6], 1 / 6)  # Spread over the hues' grey bins.
    assert bluish[:36].sum() == pytest.approx(1.0)


def test_curvature_of_a_plane_is_zero_and_shape_of_a_known_cloud():
    rng = np.random.default_rng(0)
    plane = np.column_stack([rng.uniform(-1, 1, (500, 2)), np.zeros(500)])
    h = CurvatureHistogram(plane)
    assert h[0] == 1.0 and h.sum() == pytest.approx(1.0)
    axes = np.array([[1, 0, 0], [-1, 0, 0], [0, 2, 0], [0, -2, 0], [0, 0, 3], [0, 0, -3.0]])
    np.testing.assert_allclose(OverallShape(axes), [3.0, 4 / 3, 1 / 3, 4 / 9, 1 / 4])


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(8, 300), scale=st.floats(0.01, 1.0))
def test_random_clouds_give_finite_features(extractor, seed, n, scale):
    rng = np.random.default_rng(seed)
    obj = Cloud(rng.normal(size=(n, 3)) * scale, rgb=rng.integers(0, 256, (n, 3)))
    base = Cloud(rng.uniform(-scale, scale, (n + 20, 3)))
    f = extractor.Compute(obj, base)
    assert f.shape == (801,) and np.all(np.isfinite(f))


def test_empty_nan_and_degenerate_clouds_are_rejected(clouds, extractor):
    with pytest.raises(CloudError, match="object cloud"):
        extractor.Compute(Cloud(np.empty((0, 3))), clouds["table"])
    with pytest.raises(CloudError, match="base cloud: degenerate"):
        extractor.Compute(clouds["mug"], Cloud(np.ones((20, 3))))
    with pytest.raises(CloudError, match="NaN"):
        extractor.Compute(clouds["mug"], Cloud(np.full((20, 3), np.nan)))
