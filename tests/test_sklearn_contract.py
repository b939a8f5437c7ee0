"""The placement SVMs keep scikit-learn's estimator contract, and old model files still load.

`check_estimator` runs every check of the installed scikit-learn on each estimator, in a
subprocess with SCIPY_ARRAY_API=1: scipy reads that variable when it is first imported, and
without it scikit-learn skips its array-API check.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import drake_place
from drake_place.learning import IndependentSvms, JointSvm, SharedSparsitySvm
from drake_place.learning.placement_model import (
    DefaultModelPath,
    LoadPlacementModel,
    PlacementModel,
)
from drake_place.learning.semantic import SemanticSvm

# Each estimator's repr -> how to make it (in the subprocess).
ESTIMATORS = {
    "JointSvm()": "JointSvm()",
    "JointSvm(kernel='poly')": "JointSvm(kernel='poly')",
    "IndependentSvms()": "IndependentSvms()",
    "IndependentSvms(kernel='poly')": "IndependentSvms(kernel='poly')",
    "SemanticSvm(kernel='poly')": "SemanticSvm(kernel='poly')",
    "SharedSparsitySvm()": "SharedSparsitySvm()",
}

_CHECKS = """
import json, sys, warnings
from sklearn.utils.estimator_checks import check_estimator
from drake_place.learning import IndependentSvms, JointSvm, SharedSparsitySvm
from drake_place.learning.semantic import SemanticSvm

warnings.simplefilter("ignore")
out = {}
for key, make in json.loads(sys.argv[1]).items():
    results = check_estimator(eval(make), on_skip=None, on_fail=None)
    out[key] = [
        {"check": r["check_name"], "status": r["status"], "error": repr(r["exception"])[:500]}
        for r in results
    ]
print(json.dumps(out))
"""

# Rows scored by the shipped default model with the code before issue 22's estimator change:
# stability rows mean + scale * (0.5 N(0, 1) + a u) around its scaler (u the vote's unit weight
# direction, a from -2 to 11, so both labels occur), semantic rows mean + scale * N(0, 1)
# (default_rng(22)); tasks 0, 3, 10, 38 (a one-label task) and two unseen ones; their decision
# values and predictions, with and without tasks.


@pytest.fixture(scope="module")
def check_results() -> dict[str, list[dict]]:
    root = Path(drake_place.__file__).resolve().parents[1]
    env = os.environ | {
        "SCIPY_ARRAY_API": "1",
        "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
    }
    run = subprocess.run(
        [sys.executable, "-c", _CHECKS, json.dumps(ESTIMATORS)],
        capture_output=True,
        text=True,
        env=env,
        cwd=root,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", ESTIMATORS)
def test_check_estimator_passes_every_check(check_results, name):
    results = check_results[name]
    assert len(results) >= 50  # The installed scikit-learn's full set ran.
    names = {r["check"] for r in results}
    for check in ("check_classifiers_classes", "check_array_api_input", "check_set_params"):
        assert check in names
    not_passed = [
        f"{r['check']}: {r['status']} {r['error']}" for r in results if r["status"] != "passed"
    ]
    assert not not_passed, "\n".join(not_passed)


def _Labelled(seed: int, n: int = 120, d: int = 4):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d))
    good = X[:, 0] - 0.5 * X[:, 1] + 0.2 * rng.normal(size=n) > 0
    return X, good, np.arange(n) % 3


@pytest.mark.parametrize(
    "make",
    [
        lambda: JointSvm(),
        lambda: IndependentSvms(kernel="poly"),
        lambda: SharedSparsitySvm(C=1.0, lambda_s=0.1, lambda_b=1.0),
    ],
    ids=["joint", "independent", "shared"],
)
def test_classes_are_the_fitted_labels_and_the_second_is_positive(make):
    X, good, tasks = _Labelled(0)
    labels = np.where(good, "stable", "falls")
    model = make().fit(X, labels, tasks=tasks)
    np.testing.assert_array_equal(model.classes_, ["falls", "stable"])
    assert model.n_features_in_ == 4
    predicted = model.predict(X, tasks)
    np.testing.assert_array_equal(
        predicted, np.where(model.decision_function(X, tasks) > 0, "stable", "falls")
    )
    assert model.score(X, labels, tasks=tasks) > 0.85
    # Bools, {0, 1} and {-1, 1} are the same problem: same decisions, their own classes_.
    decisions = []
    for y in (good, good.astype(int), np.where(good, 1, -1), labels):
        fitted = make().fit(X, y, tasks=tasks)
        np.testing.assert_array_equal(fitted.classes_, np.unique(y))
        decisions.append(fitted.decision_function(X, tasks))
    for other in decisions[1:]:
        np.testing.assert_array_equal(other, decisions[0])


def test_a_class_weight_dict_keys_the_fitted_labels():
    X, good, tasks = _Labelled(1)
    labels = np.where(good, "stable", "falls")
    for model in (JointSvm(), IndependentSvms(), SharedSparsitySvm(lambda_s=0.1, lambda_b=1.0)):
        heavy = model.set_params(class_weight={"falls": 1000.0, "stable": 1e-4})
        assert np.mean(heavy.fit(X, labels, tasks=tasks).predict(X, tasks) == "falls") > 0.9


def test_only_binary_labels_are_accepted():
    X, _, _ = _Labelled(2)
    with pytest.raises(ValueError, match="Only binary classification is supported"):
        JointSvm().fit(X, np.arange(len(X)) % 3)
    with pytest.raises(ValueError, match="Unknown label type"):
        JointSvm().fit(X, X[:, 0])
    with pytest.raises(ValueError, match="all of one class"):
        IndependentSvms().fit(X, np.ones(len(X)))
    with pytest.raises(ValueError, match="X has 3 features, but JointSvm is expecting 4"):
        JointSvm().fit(X, X[:, 0] > 0).decision_function(X[:, :3])


def test_independent_svms_without_tasks_are_one_task():
    X, good, _ = _Labelled(3)
    joint = JointSvm().fit(X, good)
    independent = IndependentSvms().fit(X, good)
    np.testing.assert_array_equal(independent.tasks_, [0])
    # The one task's SVM is the joint one; its vote divides it by its training std.
    np.testing.assert_allclose(
        independent.decision_function(X) * independent.vote_scales_[0],
        joint.decision_function(X),
        atol=1e-9,
    )
    np.testing.assert_array_equal(independent.predict(X), joint.predict(X))


def test_a_saved_model_keeps_its_classes(tmp_path):
    X, good, tasks = _Labelled(4)
    y = np.where(good, 1, -1)
    stability = IndependentSvms().fit(X, y, tasks=tasks)
    path = PlacementModel(stability, [f"f{i}" for i in range(4)]).Save(tmp_path / "m.npz")
    loaded = LoadPlacementModel(path).stability
    np.testing.assert_array_equal(loaded.classes_, [-1, 1])
    np.testing.assert_array_equal(loaded.predict(X, tasks), stability.predict(X, tasks))


def test_a_model_file_without_classes_loads_with_bool_labels_and_the_same_scores(tmp_path):
    """Files written before the estimators stored `classes` (the shipped model until issue 21)
    still load, as bool labels, and score exactly as the same model with its classes."""
    import zipfile

    path = DefaultModelPath()
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    header = json.loads(str(arrays["header"]))
    assert "classes" in header["stability"] and "classes" in header["semantic"]
    for part in ("stability", "semantic"):
        del header[part]["classes"]
    old = tmp_path / "without_classes.npz"
    arrays["header"] = np.array(json.dumps(header))
    np.savez(old, **arrays)
    assert zipfile.is_zipfile(old)
    model, legacy = LoadPlacementModel(path), LoadPlacementModel(old)
    for estimator in (legacy.stability, legacy.semantic):
        np.testing.assert_array_equal(estimator.classes_, [False, True])
    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, model.stability.n_features_in_))
    tasks = np.arange(40) % 5
    for got, want in (
        (legacy.stability.decision_function(X), model.stability.decision_function(X)),
        (legacy.stability.decision_function(X, tasks), model.stability.decision_function(X, tasks)),
    ):
        np.testing.assert_array_equal(got, want)
    Xs = rng.normal(size=(40, model.semantic.n_features_in_))
    np.testing.assert_array_equal(
        legacy.semantic.decision_function(Xs), model.semantic.decision_function(Xs)
    )
    assert legacy.stability.predict(X).dtype == bool
    assert isinstance(legacy.semantic, SemanticSvm)
