"""Placement models: SVMs against scikit-learn, model files, semantic features, `train`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.model_selection import cross_val_score
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from drake_place.learning import IndependentSvms, JointSvm, MakeStabilityModel
from drake_place.learning.model_file import ModelFileError, WriteModelFile
from drake_place.learning.placement_model import (
    FORMAT,
    SATURATION_MARGIN,
    VERSION,
    DefaultModelPath,
    LoadPlacementModel,
    PlacementModel,
    SoftSaturate,
)
from drake_place.learning.semantic import SemanticSvm


def _Data(seed: int, n: int = 300, d: int = 6, quadratic: bool = False):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d)) * rng.uniform(0.1, 5.0, size=d) + rng.normal(size=d)
    z = (X - X.mean(axis=0)) / X.std(axis=0)
    score = z[:, 0] ** 2 + z[:, 1] ** 2 - 1.5 if quadratic else z[:, 0] - 0.5 * z[:, 1]
    return X, score + 0.3 * rng.normal(size=n) > 0


# ---- SVMs against scikit-learn. ----


@pytest.mark.parametrize("kernel", ["linear", "poly"])
def test_joint_svm_stored_forms_match_sklearn_svc_to_1e9(kernel):
    X, y = _Data(0, quadratic=kernel == "poly")
    X_test, _ = _Data(1, quadratic=kernel == "poly")
    model = JointSvm(kernel=kernel, C=2.0).fit(X, y)
    scaler = StandardScaler().fit(X)
    svc = SVC(kernel=kernel, C=2.0, degree=2, gamma=1 / X.shape[1], coef0=1.0)
    svc.fit(scaler.transform(X), y)
    expected = svc.decision_function(scaler.transform(X_test))
    np.testing.assert_allclose(model.decision_function(X_test), expected, rtol=0, atol=1e-9)
    assert model.score(X, y) > 0.85


def test_independent_svms_use_their_task_and_vote_for_unseen_tasks():
    X, y = _Data(2, n=400)
    tasks = np.repeat(["plate/rack", "mug/table"], 200)
    model = IndependentSvms(kernel="linear", C=1.0).fit(X, y, tasks=tasks)
    scaler = StandardScaler().fit(X)
    Z = scaler.transform(X)
    own = [SVC(kernel="linear", C=1.0).fit(Z[tasks == t], y[tasks == t]) for t in model.tasks_]
    decisions = [svc.decision_function(Z) for svc in own]
    # A row of a known task: its own SVM.
    np.testing.assert_allclose(
        model.decision_function(X[:5], tasks=np.full(5, model.tasks_[1])),
        decisions[1][:5],
        atol=1e-9,
    )
    # Unseen tasks and tasks=None: the mean of the decisions, each over its training std.
    vote = np.mean([f / f.std() for f in decisions], axis=0)
    np.testing.assert_allclose(model.decision_function(X), vote, atol=1e-9)
    np.testing.assert_allclose(
        model.decision_function(X, tasks=np.full(len(X), "cup/sink")), vote, atol=1e-9
    )


def test_estimators_follow_sklearn_conventions():
    X, y = _Data(3)
    model = MakeStabilityModel("joint", "poly", C=0.5, random_state=0)
    assert model.get_params()["C"] == 0.5 and model.get_params()["kernel"] == "poly"
    assert not hasattr(model, "vote_")  # __init__ stores hyper-parameters only.
    assert model.fit(X, y) is model
    copy = clone(model).set_params(C=3.0)
    assert copy.C == 3.0 and not hasattr(copy, "vote_")
    assert cross_val_score(JointSvm(), X, y, cv=3).mean() > 0.8
    assert set(model.predict(X)) <= {True, False}
    # Labels in {-1, 1} and {0, 1} mean the same as bools.
    a = JointSvm().fit(X, np.where(y, 1, -1)).decision_function(X)
    b = JointSvm().fit(X, y.astype(int)).decision_function(X)
    np.testing.assert_array_equal(a, b)


def test_make_stability_model_rejects_unknown_names():
    with pytest.raises(ValueError, match="model 'svm'"):
        MakeStabilityModel("svm", "linear")
    with pytest.raises(ValueError, match="kernel 'rbf'"):
        MakeStabilityModel("joint", "rbf")
    assert isinstance(MakeStabilityModel("independent", "poly"), IndependentSvms)
    with pytest.raises(ValueError, match="all of one class"):
        JointSvm().fit(np.zeros((4, 2)) + np.arange(4)[:, None], np.ones(4))


# ---- PlacementModel and its file. ----


def _PlacementModel(seed: int = 0) -> PlacementModel:
    from drake_place.cloud import Cloud
    from drake_place.features.semantic_features import FpfhVocabulary
    from drake_place.learning.semantic_data import SemanticParams

    X, y = _Data(seed, d=5, quadratic=True)
    tasks = np.arange(len(X)) % 3
    stability = MakeStabilityModel("independent", "poly", C=1.0).fit(X, y, tasks=tasks)
    Xs, ys = _Data(seed + 1, n=60, d=7)
    semantic = SemanticSvm(kernel="linear").fit(Xs, ys)
    rng = np.random.default_rng(seed)
    cloud = Cloud(rng.uniform(-0.05, 0.05, size=(400, 3)))
    vocabulary = FpfhVocabulary(n_words=8, random_state=seed).fit([cloud])
    return PlacementModel(
        stability=stability,
        stability_feature_names=[f"f{i}" for i in range(5)],
        semantic=semantic,
        vocabulary=vocabulary,
        semantic_params=SemanticParams(n_words=8),
        semantic_feature_names=[f"s{i}" for i in range(7)],
        metadata={"note": "test"},
    )


def test_placement_model_round_trips_through_one_reproducible_file(tmp_path):
    model = _PlacementModel()
    a = model.Save(tmp_path / "a.npz")
    b = _PlacementModel().Save(tmp_path / "b.npz")
    assert a.read_bytes() == b.read_bytes()  # Same training -> same bytes.
    loaded = LoadPlacementModel(a)
    X, _ = _Data(9, d=5)
    Xs, _ = _Data(10, n=len(X), d=7)
    for got, want in zip(loaded.Score(X, Xs), model.Score(X, Xs), strict=True):
        np.testing.assert_array_equal(got, want)
    tasks = np.arange(len(X)) % 4  # Task 3 is unseen: it votes.
    np.testing.assert_array_equal(
        loaded.stability.decision_function(X, tasks), model.stability.decision_function(X, tasks)
    )
    np.testing.assert_array_equal(
        loaded.vocabulary.cluster_centers_, model.vocabulary.cluster_centers_
    )
    assert loaded.metadata == {"note": "test"} and loaded.stability.get_params()["kernel"] == "poly"
    # No pickle inside: every entry loads with allow_pickle=False.
    with np.load(a, allow_pickle=False) as data:
        assert all(data[name].dtype != object for name in data.files)


def test_score_adds_the_two_log_potentials():
    model = _PlacementModel()
    X, _ = _Data(11, n=20, d=5)
    semantic_row = np.linspace(-1, 1, 7)
    stability, semantic, total = model.Score(X, semantic_row)
    np.testing.assert_array_equal(stability, model.stability.decision_function(X))
    assert np.all(semantic == model.semantic.decision_function(semantic_row[None])[0])
    np.testing.assert_array_equal(total, stability + semantic)
    _, zero, total = model.Score(X, None)
    assert np.all(zero == 0) and np.array_equal(total, stability)
    with pytest.raises(ValueError, match="semantic rows"):
        model.Score(X, np.zeros((3, 7)))


def test_soft_saturation_is_continuous_increasing_and_bounded():
    values = np.array([-1e6, -30.0, -2.0, -1.0, 0.0, 1.0, 1.0 + 1e-9, 3.0, 1e6])
    out = SoftSaturate(values, -1.0, 1.0)
    assert np.all(np.diff(out) > 0)  # No ties, even far beyond the bounds.
    np.testing.assert_array_equal(out[3:6], [-1.0, 0.0, 1.0])
    assert abs(out[6] - (1.0 + 1e-9)) < 1e-15  # Slope 1 at the bound.
    assert out[0] > -1.2 and out[-1] < 1.2  # Within the margin, 0.1 of the range of 2.


def test_the_semantic_log_potential_is_bounded_to_its_training_range(tmp_path):
    model = _PlacementModel()
    X, _ = _Data(12, n=200, d=7)
    X *= 50.0  # Far outside the training features: the kernel would extrapolate.
    semantic = model.semantic
    # New features are clipped into the box the training features spanned.
    low_X, high_X = semantic.feature_min_, semantic.feature_max_
    assert np.any(X < low_X) and np.any(X > high_X)
    np.testing.assert_array_equal(
        semantic.decision_function(X),
        JointSvm.decision_function(semantic, np.clip(X, low_X, high_X)),
    )
    raw = JointSvm.decision_function(semantic, X)  # Unclipped: far beyond the training scores.
    train = semantic.decision_function(_Data(1, n=60, d=7)[0])  # Its training rows.
    assert np.abs(raw).max() > 10 * np.abs(train).max()
    # The log-potential saturates softly to the range of the training scores.
    model.semantic_range = (-1.5, 0.75)
    bounded = model.SemanticLogPotential(X)
    np.testing.assert_array_equal(bounded, SoftSaturate(semantic.decision_function(X), -1.5, 0.75))
    margin = SATURATION_MARGIN * 2.25
    assert np.all(bounded > -1.5 - margin) and np.all(bounded < 0.75 + margin)
    loaded = LoadPlacementModel(model.Save(tmp_path / "bounded.npz"))
    assert loaded.semantic_range == (-1.5, 0.75)
    np.testing.assert_array_equal(loaded.semantic.feature_min_, low_X)
    np.testing.assert_array_equal(loaded.SemanticLogPotential(X), bounded)


def test_a_file_of_another_version_or_format_is_refused_by_name(tmp_path):
    path = _PlacementModel().Save(tmp_path / "model.npz")
    with np.load(path) as data:
        header = json.loads(str(data["header"]))
        arrays = {k: data[k] for k in data.files if k != "header"}
    newer = WriteModelFile(tmp_path / "newer.npz", header | {"version": VERSION + 1}, arrays)
    with pytest.raises(ModelFileError) as error:
        LoadPlacementModel(newer)
    message = str(error.value)
    assert str(newer) in message
    assert f"version {VERSION + 1}" in message and f"reads version {VERSION}" in message
    other = WriteModelFile(tmp_path / "other.npz", header | {"format": "cake"}, arrays)
    with pytest.raises(ModelFileError, match=f"format 'cake', expected '{FORMAT}'"):
        LoadPlacementModel(other)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip")
    with pytest.raises(ModelFileError, match="garbage.npz: not a model file"):
        LoadPlacementModel(garbage)
    with pytest.raises(ModelFileError, match="not found"):
        LoadPlacementModel(tmp_path / "missing.npz")


# ---- Semantic features of a semantic dataset. ----


def test_semantic_features_match_the_extractor_and_are_cached(small_semantic_dataset):
    from drake_place.learning.semantic_data import (
        CloudSeed,
        LoadSemanticData,
        ModelCloud,
        SemanticFeatures,
    )
    from station.generators.library import LoadLibrary

    data = LoadSemanticData(small_semantic_dataset)
    assert data.X.shape == (6, 801) and len(data.feature_names) == 801
    np.testing.assert_array_equal(data.correct, data.grade >= 2)
    # The cached parts give exactly what the extractor computes from the clouds.
    library = LoadLibrary()
    objects, areas = data.manifest["objects"], data.manifest["areas"]
    row = 0
    o, a = objects[data.object_id[row]], areas[data.area_id[row]]
    object_cloud = ModelCloud(library.objects[o].file, 0.005, CloudSeed(0, o))
    area_cloud = ModelCloud(library.areas[a].file, 0.005, CloudSeed(0, a))
    assert object_cloud.rgb is not None  # Coloured with the model's diffuse colour.
    extractor = data.params.Extractor(data.vocabulary)
    np.testing.assert_allclose(
        data.X[row], extractor.Compute(object_cloud, area_cloud), rtol=1e-6, atol=1e-9
    )
    # A rerun reads the cache; a fold refits only the vocabulary (the BOW features).
    assert len(list(small_semantic_dataset.glob("semantic_cache/*/*.npz"))) == 5
    X, grade, object_id, area_id, manifest, names = SemanticFeatures(
        small_semantic_dataset, train_objects=objects[:2]
    )
    bow = np.array([n.startswith("bow_") for n in names])
    np.testing.assert_array_equal(X[:, ~bow], data.X[:, ~bow])
    assert not np.array_equal(X[:, bow], data.X[:, bow])
    np.testing.assert_array_equal(grade, data.grade)
    with pytest.raises(ValueError, match="not objects of"):
        SemanticFeatures(small_semantic_dataset, train_objects=["cake_1"])


# ---- The train command. ----


def test_train_command_writes_a_loadable_model(tiny_dataset, small_semantic_dataset, tmp_path):
    from drake_place.cli import main

    out, summary = tmp_path / "model.npz", tmp_path / "summary.json"
    argv = ["train", str(tiny_dataset), "--model", "shared", "--kernel", "linear"]
    argv += ["--out", str(out), "--semantic", str(small_semantic_dataset), "--json", str(summary)]
    assert main(argv) == 0
    model = LoadPlacementModel(out)
    result = json.loads(summary.read_text())
    assert result["stability_rows"] == 40 and result["semantic_rows"] == 6
    assert 0 <= result["stability_train_accuracy"] <= 1 and result["stability_seconds"] >= 0
    assert model.stability.get_params()["lambda_s"] == 1.0
    assert len(model.stability_feature_names) == 145 and len(model.semantic_feature_names) == 801
    assert model.metadata["stability_dataset"]["name"] == "tiny"
    low, high = model.semantic_range  # The semantic scores of its training pairs.
    assert low < high
    # The same command and seed write the same bytes.
    again = tmp_path / "again.npz"
    argv[argv.index(str(out))] = str(again)
    assert main(argv) == 0
    assert again.read_bytes() == out.read_bytes()


def test_train_command_rejects_bad_input_in_one_line(tmp_path, capsys):
    from drake_place.cli import main

    assert main(["train", "no_such_spec", "--out", str(tmp_path / "m.npz")]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("drake-place: error: no_such_spec") and "\n" not in error
    code = main(["train", "tiny", "--model", "shared", "--kernel", "poly", "--out", "m.npz"])
    assert code == 2 and "linear only" in capsys.readouterr().err


# ---- The shipped default model. ----


def test_shipped_default_model_prefers_a_plate_lying_flat_on_a_table():
    from drake_place.candidates.sampling import SamplePlacements
    from drake_place.features.stability_features import ComputeStabilityFeatures
    from drake_place.perception.model_points import SampleModelSurface
    from station.generators.library import LoadLibrary

    path = DefaultModelPath()
    assert path.is_file() and path.stat().st_size < 5e6
    model = LoadPlacementModel(path)
    with np.load(path) as data:
        assert json.loads(str(data["header"]))["version"] == VERSION
    assert model.semantic is not None and model.stability_feature_kind == "single"
    assert len(model.stability_feature_names) == 145 and len(model.semantic_feature_names) == 801
    # Candidates as the scorer makes them: lowered onto the table until they touch it.
    library = LoadLibrary()
    plate, table = library.objects["plate_1"], library.areas["flat_surface_table_1"]
    plate_cloud = SampleModelSurface(plate.file, 0.005, 0)
    table_cloud = SampleModelSurface(table.file, 0.005, 1)
    candidates = SamplePlacements(plate_cloud, table_cloud, seed=0, spacing_m=0.3, jitter=False)
    X_WO = candidates.X_WO
    central = np.abs(X_WO[:, :2, 3]).max(axis=1) < 0.3
    flat = np.flatnonzero(central & (X_WO[:, 2, 2] > 0.99))[0]  # Lying flat, face up.
    on_rim = np.flatnonzero(central & (np.abs(X_WO[:, 2, 2]) < 0.01))[0]  # Standing: falls.
    features = ComputeStabilityFeatures(plate_cloud, table_cloud, X_WO[[flat, on_rim]])
    raw, _, _ = model.Uncalibrated().Score(features, None)
    assert raw[0] > 0 > raw[1]  # The SVM's decision values: on the right sides of its margin.
    # Calibrated, log-probabilities: the flat plate likely stable, the one on its rim not.
    stability, _, _ = model.Score(features, None)
    assert model.calibrated and np.all(stability <= 0)
    assert stability[0] > np.log(0.5) > stability[1]
