"""Platt scaling: known parameters recovered, the inverse, calibrated models and training."""

from __future__ import annotations

import numpy as np
import pytest
from test_learning import _Data, _PlacementModel

from drake_place.learning.calibration import (
    CalibratedLogPotential,
    DecisionFromLogPotential,
    HeldOutDecisions,
    PlattScaling,
)


def test_platt_scaling_recovers_the_logistic_it_was_drawn_from():
    rng = np.random.default_rng(0)
    f = rng.normal(0.0, 2.0, 20000)
    y = rng.random(len(f)) < 1.0 / (1.0 + np.exp(-(1.5 * f - 0.7)))
    a, b = PlattScaling(f, y)
    assert a == pytest.approx(1.5, abs=0.06) and b == pytest.approx(-0.7, abs=0.06)
    with pytest.raises(ValueError, match="both"):
        PlattScaling(f, np.ones(len(f), bool))


def test_log_potentials_are_log_probabilities_and_invert():
    f = np.array([-800.0, -30.0, -1.0, 0.0, 2.5, 30.0])
    log_p = CalibratedLogPotential(f, (1.2, -0.3))
    assert np.all(log_p <= 0) and np.all(np.isfinite(log_p))
    np.testing.assert_allclose(log_p[2:5], np.log(1 / (1 + np.exp(-(1.2 * f[2:5] - 0.3)))))
    np.testing.assert_allclose(
        DecisionFromLogPotential(log_p, (1.2, -0.3)), f, rtol=1e-9, atol=1e-9
    )


def test_held_out_decisions_come_from_models_that_never_saw_the_group():
    groups = np.repeat(np.arange(6), 4)
    seen = []

    def fit_and_decide(train, test):
        assert not set(groups[train]) & set(groups[test])
        seen.append(set(groups[test]))
        return groups[test].astype(float)

    out = HeldOutDecisions(fit_and_decide, groups, n_splits=3)
    np.testing.assert_array_equal(out, groups)
    assert len(seen) == 3 and set().union(*seen) == set(range(6))


def test_a_calibrated_model_round_trips_and_uncalibrates(tmp_path):
    from drake_place.learning import LoadPlacementModel

    model = _PlacementModel()
    model.stability_calibration, model.semantic_calibration = (0.8, 0.1), (1.3, -0.4)
    X, _ = _Data(3, n=30, d=5)
    Xs, _ = _Data(4, n=30, d=7)
    s, p, total = model.Score(X, Xs)
    np.testing.assert_allclose(
        s, CalibratedLogPotential(model.stability.decision_function(X), (0.8, 0.1))
    )
    np.testing.assert_allclose(
        p, CalibratedLogPotential(model.semantic.decision_function(Xs), (1.3, -0.4))
    )
    assert np.all(total <= 0)
    raw = model.Uncalibrated()
    assert not raw.calibrated and model.calibrated
    np.testing.assert_array_equal(raw.Score(X, Xs)[0], model.stability.decision_function(X))
    loaded = LoadPlacementModel(model.Save(tmp_path / "calibrated.npz"))
    assert loaded.stability_calibration == (0.8, 0.1)
    assert loaded.semantic_calibration == (1.3, -0.4)
    for got, want in zip(loaded.Score(X, Xs), (s, p, total), strict=True):
        np.testing.assert_array_equal(got, want)


def test_train_calibrate_refuses_a_calibration_that_would_invert_the_model(
    tiny_dataset, small_semantic_dataset, tmp_path, capsys
):
    """On 2 areas, the semantic model trained on one scores the other backwards: calibrating
    would turn its ranking over, so training says so in one line instead."""
    from drake_place.cli import main

    out = tmp_path / "model.npz"
    argv = ["train", str(tiny_dataset), "--model", "independent", "--kernel", "linear"]
    argv += ["--out", str(out), "--semantic", str(small_semantic_dataset), "--calibrate"]
    assert main(argv) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(err) == 1 and "calibration" in err[0] and "Platt slope" in err[0]
    assert not out.exists()
