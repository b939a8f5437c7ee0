"""Platt scaling of an SVM's decision values into log-probabilities.

The paper sums the stability and semantic log-potentials (Eq. 6-9). Two SVMs' raw decision
values are not on one scale, though: a margin of 1 means different things to each, so their
sum lets the stronger-scaled one decide. Calibrated, each becomes log P(label | features) =
log sigma(a f + b), with (a, b) fitted by logistic regression on held-out decision values
(Platt 1999), so that the sum is the log-probability that a placement is both good
(independently): one scale, in nats, bounded above by 0.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.special import log_expit
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GroupKFold


def PlattScaling(decisions: np.ndarray, labels: np.ndarray) -> tuple[float, float]:
    """(a, b) of P(label | f) = sigma(a f + b) fitted on decision values f (n,) and boolean
    labels (n,), by (almost unregularised) logistic regression. Raises ValueError unless both
    labels occur and a > 0 (a decreasing calibration would turn the model's ranking over)."""
    f = np.asarray(decisions, dtype=np.float64).reshape(-1, 1)
    y = np.asarray(labels, dtype=bool)
    if y.all() or not y.any():
        raise ValueError("PlattScaling: needs both positive and negative examples")
    fit = LogisticRegression(C=1e6, max_iter=1000).fit(f, y)
    a, b = float(fit.coef_[0, 0]), float(fit.intercept_[0])
    if not a > 0:
        raise ValueError(
            f"the held-out decision values do not rise with the label (Platt slope {a:.3g}): "
            "the model does not carry over to held-out groups, so calibrating would invert it"
        )
    return a, b


def CalibratedLogPotential(decisions: np.ndarray, calibration: tuple[float, float]) -> np.ndarray:
    """log sigma(a f + b) of decision values f, computed without overflow."""
    a, b = calibration
    return log_expit(a * np.asarray(decisions, dtype=np.float64) + b)


def HeldOutDecisions(
    fit_and_decide: Callable[[np.ndarray, np.ndarray], np.ndarray],
    groups: np.ndarray,
    n_splits: int = 5,
) -> np.ndarray:
    """Every row's decision value from a model that did not see its group: for each of
    `n_splits` folds of GroupKFold over `groups` (n,), `fit_and_decide(train, test)` (index
    arrays) fits on the train rows and returns the test rows' decision values."""
    groups = np.asarray(groups)
    out = np.empty(len(groups))
    n_splits = min(n_splits, len(np.unique(groups)))
    for train, test in GroupKFold(n_splits=n_splits).split(np.zeros(len(groups)), groups=groups):
        out[test] = fit_and_decide(train, test)
    return out


def DecisionFromLogPotential(
    log_potential: np.ndarray, calibration: tuple[float, float]
) -> np.ndarray:
    """The decision values f whose calibrated log-potential is `log_potential`: the inverse of
    `CalibratedLogPotential` (f = (logit p - b) / a, from log p without cancellation)."""
    a, b = calibration
    log_p = np.minimum(np.asarray(log_potential, dtype=np.float64), -1e-300)
    logit = log_p - np.log(-np.expm1(log_p))
    return (logit - b) / a
