"""Soft-margin SVMs over placement features (Sec. V-B, Eq. 2): joint and independent.

Both are scikit-learn estimators over features X (n, d) with binary labels y (True / 1 is a good
placement) and, optionally, a task per row (an (object, area) pair id, any hashable):

- `JointSvm`: one SVM for every task (tasks are ignored).
- `IndependentSvms`: one SVM per task. At test time a row of a task seen in training is scored by
  that task's own SVM; a row of an unseen task (NENO: its object and area are new), or every row
  when `tasks=None`, by a vote of all task SVMs: the mean of their decision values, each divided
  by the standard deviation of its decision values over all training rows (so no task's scale
  dominates, while 0 stays the decision boundary). A task whose training rows have one label
  only gets a constant decision (+1 or -1) and no vote.

Features are standardised with a `StandardScaler` fitted on the training rows. Kernels: "linear"
and "poly" (quadratic, K(s, z) = (gamma s . z + coef0)^2, gamma = 1 / d by default). The solver
is libsvm (`sklearn.svm.SVC`), which, like Eq. 2, does not regularise the bias. The learnt
models are kept as arrays (`forms.QuadraticForms`), so a loaded model scores exactly as a
freshly trained one. `MakeStabilityModel` builds any of the three stability models by name.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils.validation import check_is_fitted

from drake_place.learning.forms import (
    PolynomialSvmForm,
    QuadraticForms,
    ScalerArrays,
    ScalerFromArrays,
)

KERNELS = ("linear", "poly")
MODELS = ("joint", "independent", "shared")


def BinaryLabels(y: np.ndarray, what: str = "y") -> np.ndarray:
    """Labels as bool (True = positive): bool arrays as they are, numbers as y > 0 (so both
    {-1, 1} and {0, 1} work)."""
    y = np.asarray(y)
    if y.ndim != 1:
        raise ValueError(f"{what}: expected a 1-D array of labels, got shape {y.shape}")
    return y.astype(bool) if y.dtype == bool else y > 0


def CheckFeatures(X: np.ndarray, n_features: int | None = None, what: str = "X") -> np.ndarray:
    """X as a finite float64 (n, d) array, of `n_features` columns when given."""
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2:
        raise ValueError(f"{what}: expected a 2-D array (n, d), got shape {X.shape}")
    if n_features is not None and X.shape[1] != n_features:
        raise ValueError(f"{what}: {X.shape[1]} features, the model was fitted on {n_features}")
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{what}: features must be finite")
    return X


def TaskIndex(tasks: np.ndarray | None, n_rows: int) -> np.ndarray | None:
    if tasks is None:
        return None
    tasks = np.asarray(tasks)
    if tasks.shape != (n_rows,):
        raise ValueError(f"tasks: expected one task per row ({n_rows},), got {tasks.shape}")
    return tasks


class PlacementSvmBase(ClassifierMixin, BaseEstimator):
    """What the placement SVMs share: the scaler, per-task forms and the vote.

    Learnt: `scaler_`, `tasks_` (sorted task ids seen in training; empty for a joint model),
    `forms_` (one form per task of `tasks_`, or one), `vote_` (one form), `vote_scales_`,
    `n_features_in_`, `classes_` ([False, True])."""

    def decision_function(self, X: np.ndarray, tasks: np.ndarray | None = None) -> np.ndarray:
        """Decision values (n,): > 0 is a good placement. Rows of tasks seen in training use
        their task's model; other rows (all with `tasks=None`) the vote of all task models."""
        check_is_fitted(self, "vote_")
        Z = self.scaler_.transform(CheckFeatures(X, self.n_features_in_))
        out = self.vote_.Evaluate(Z, 0)
        tasks = TaskIndex(tasks, len(Z))
        if tasks is None or not len(self.tasks_):
            return out
        index = np.searchsorted(self.tasks_, tasks).clip(0, len(self.tasks_) - 1)
        known = self.tasks_[index] == tasks
        if np.any(known):
            out[known] = self.forms_.Evaluate(Z[known], index[known])
        return out

    def predict(self, X: np.ndarray, tasks: np.ndarray | None = None) -> np.ndarray:
        """True where the decision value is positive."""
        return self.decision_function(X, tasks) > 0

    def score(self, X, y, sample_weight=None, tasks: np.ndarray | None = None) -> float:
        """Accuracy of `predict` against y."""
        correct = self.predict(X, tasks) == BinaryLabels(y)
        return float(np.average(correct, weights=sample_weight))

    def _FitScaler(self, X: np.ndarray) -> np.ndarray:
        self.scaler_ = StandardScaler().fit(X)
        self.n_features_in_ = X.shape[1]
        self.classes_ = np.array([False, True])
        return self.scaler_.transform(X)

    def _SetVote(self, Z: np.ndarray, usable: np.ndarray) -> None:
        """The vote of the task forms, each scaled by its decision values' std over Z."""
        scales = np.array([self.forms_.Evaluate(Z, k).std() for k in range(self.forms_.n_forms)])
        self.vote_scales_ = np.where(usable, scales, 0.0)
        self.vote_ = self.forms_.Mean(self.vote_scales_)

    # ---- Arrays for model files (see drake_place.learning.model_file). ----

    def ExportArrays(self, prefix: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """(header, arrays) that `ImportArrays` turns back into this fitted estimator."""
        check_is_fitted(self, "vote_")
        header = {
            "class": type(self).__name__,
            "params": self.get_params(),
            "tasks": self.tasks_.tolist(),
            "n_features": int(self.n_features_in_),
        }
        arrays = ScalerArrays(self.scaler_, prefix)
        arrays |= self.forms_.Arrays(f"{prefix}forms_")
        if self.vote_ is not self.forms_:  # A joint model votes with its one form.
            arrays |= self.vote_.Arrays(f"{prefix}vote_")
        arrays[f"{prefix}vote_scales"] = self.vote_scales_
        arrays |= self._ExtraArrays(prefix)
        return header, arrays

    def _ExtraArrays(self, prefix: str) -> dict[str, np.ndarray]:
        return {}

    def _ImportExtra(self, arrays: dict[str, np.ndarray], prefix: str) -> None:
        pass

    @classmethod
    def ImportArrays(
        cls, header: dict[str, Any], arrays: dict[str, np.ndarray], prefix: str
    ) -> PlacementSvmBase:
        model = cls(**header["params"])
        model.scaler_ = ScalerFromArrays(arrays, prefix)
        model.n_features_in_ = int(header["n_features"])
        model.classes_ = np.array([False, True])
        model.tasks_ = np.array(header["tasks"])
        model.forms_ = QuadraticForms.FromArrays(arrays, f"{prefix}forms_")
        model.vote_ = model.forms_
        if f"{prefix}vote_weights" in arrays:
            model.vote_ = QuadraticForms.FromArrays(arrays, f"{prefix}vote_")
        model.vote_scales_ = np.asarray(arrays[f"{prefix}vote_scales"])
        model._ImportExtra(arrays, prefix)
        return model


class _KernelSvmParams(PlacementSvmBase):
    def __init__(
        self,
        kernel: str = "linear",
        C: float = 1.0,
        *,
        gamma: float | None = None,
        coef0: float = 1.0,
        class_weight: str | dict | None = None,
        tol: float = 1e-3,
        cache_size: float = 500.0,
        max_iter: int = -1,
        random_state: int = 0,
    ):
        self.kernel = kernel
        self.C = C
        self.gamma = gamma
        self.coef0 = coef0
        self.class_weight = class_weight
        self.tol = tol
        self.cache_size = cache_size
        self.max_iter = max_iter
        self.random_state = random_state

    def _Gamma(self, n_features: int) -> float:
        return float(self.gamma) if self.gamma is not None else 1.0 / n_features

    def _FitOne(self, Z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray | None, np.ndarray, float]:
        """(A or None, w, b) of one SVM on standardised rows Z, or a constant for one label."""
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel '{self.kernel}': expected one of {', '.join(KERNELS)}")
        d = Z.shape[1]
        if y.all() or not y.any():
            A = np.zeros((d, d)) if self.kernel == "poly" else None
            return A, np.zeros(d), 1.0 if y.all() else -1.0
        svc = SVC(
            kernel=self.kernel,
            C=self.C,
            degree=2,
            gamma=self._Gamma(d),
            coef0=self.coef0,
            class_weight=self.class_weight,
            tol=self.tol,
            cache_size=self.cache_size,
            max_iter=self.max_iter,
            random_state=self.random_state,
        ).fit(Z, y)
        if self.kernel == "linear":
            return None, svc.coef_[0].copy(), float(svc.intercept_[0])
        return PolynomialSvmForm(
            svc.support_vectors_, svc.dual_coef_, svc.intercept_[0], self._Gamma(d), self.coef0
        )


def _Stack(parts: list[tuple[np.ndarray | None, np.ndarray, float]]) -> QuadraticForms:
    quadratic = None if parts[0][0] is None else np.array([p[0] for p in parts])
    return QuadraticForms(
        np.array([p[1] for p in parts]), np.array([p[2] for p in parts]), quadratic
    )


class JointSvm(_KernelSvmParams):
    """One soft-margin SVM (Eq. 2) for all object-area tasks; `tasks` are accepted and ignored.

    Parameters: `kernel` "linear" or "poly" (quadratic); `C` the slack penalty; `gamma` and
    `coef0` of the polynomial kernel (gamma None: 1 / n_features); `class_weight` as in SVC."""

    def fit(self, X: np.ndarray, y: np.ndarray, tasks: np.ndarray | None = None) -> JointSvm:
        X = CheckFeatures(X)
        y = BinaryLabels(y)
        if len(y) != len(X):
            raise ValueError(f"y: {len(y)} labels for {len(X)} rows")
        if y.all() or not y.any():
            raise ValueError("JointSvm.fit: the training labels are all of one class")
        TaskIndex(tasks, len(X))
        Z = self._FitScaler(X)
        self.forms_ = _Stack([self._FitOne(Z, y)])
        self.tasks_ = np.array([], dtype=np.int64)
        self.vote_scales_ = np.ones(1)
        self.vote_ = self.forms_
        return self


class IndependentSvms(_KernelSvmParams):
    """One soft-margin SVM (Eq. 2) per task, voting for unseen tasks (see the module docstring).
    Same parameters as `JointSvm`; `fit` needs `tasks` (one per row)."""

    def fit(self, X: np.ndarray, y: np.ndarray, tasks: np.ndarray | None = None) -> IndependentSvms:
        X = CheckFeatures(X)
        y = BinaryLabels(y)
        if len(y) != len(X):
            raise ValueError(f"y: {len(y)} labels for {len(X)} rows")
        tasks = TaskIndex(tasks, len(X))
        if tasks is None:
            raise ValueError("IndependentSvms.fit: needs tasks (one task id per row)")
        Z = self._FitScaler(X)
        self.tasks_, index = np.unique(tasks, return_inverse=True)
        parts, usable = [], []
        for k in range(len(self.tasks_)):
            rows = index == k
            parts.append(self._FitOne(Z[rows], y[rows]))
            usable.append(bool(y[rows].any() and not y[rows].all()))
        if not any(usable):
            raise ValueError("IndependentSvms.fit: every task's labels are all of one class")
        self.forms_ = _Stack(parts)
        self._SetVote(Z, np.array(usable))
        return self


def MakeStabilityModel(model: str, kernel: str = "linear", **params) -> PlacementSvmBase:
    """A stability model by name: `model` "joint", "independent" or "shared" (the
    shared-sparsity SVM of Eq. 3, linear only), `kernel` "linear" or "poly"; `params` go to
    the estimator (C, class_weight, random_state, and lambda_s, lambda_b for "shared")."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel '{kernel}': expected one of {', '.join(KERNELS)}")
    if model == "joint":
        return JointSvm(kernel=kernel, **params)
    if model == "independent":
        return IndependentSvms(kernel=kernel, **params)
    if model == "shared":
        if kernel != "linear":
            raise ValueError(
                f"kernel '{kernel}': the shared-sparsity SVM (Eq. 3) is linear only; "
                "use model 'joint' or 'independent' for the polynomial kernel"
            )
        from drake_place.learning.shared_sparsity import SharedSparsitySvm

        return SharedSparsitySvm(**params)
    raise ValueError(f"model '{model}': expected one of {', '.join(MODELS)}")
