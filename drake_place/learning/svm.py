"""Soft-margin SVMs over placement features (Sec. V-B, Eq. 2): joint and independent.

Both are scikit-learn estimators (binary classifiers; `check_estimator` passes, see
tests/test_sklearn_contract.py) over features X (n, d) with binary labels y of any two values:
`classes_` is their sorted pair and the positive class (a good placement) is `classes_[1]`, as in
scikit-learn (True of bools, 1 of {0, 1} or {-1, 1}). Optionally, a task per row (an (object,
area) pair id, any hashable):

- `JointSvm`: one SVM for every task (tasks are ignored).
- `IndependentSvms`: one SVM per task (`tasks=None` in `fit`: all rows are one task). At test
  time a row of a task seen in training is scored by that task's own SVM; a row of an unseen task
  (NENO: its object and area are new), or every row when `tasks=None`, by a vote of all task SVMs:
  the mean of their decision values, each divided by the standard deviation of its decision
  values over all training rows (so no task's scale dominates, while 0 stays the decision
  boundary). A task whose training rows have one label only gets a constant decision (+1 or -1)
  and no vote.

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
from sklearn.metrics import accuracy_score
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils.multiclass import check_classification_targets, type_of_target
from sklearn.utils.validation import check_is_fitted, validate_data

from drake_place.learning.forms import (
    PolynomialSvmForm,
    QuadraticForms,
    ScalerArrays,
    ScalerFromArrays,
)

KERNELS = ("linear", "poly")
MODELS = ("joint", "independent", "shared")


def TaskIndex(tasks: np.ndarray | None, n_rows: int) -> np.ndarray | None:
    if tasks is None:
        return None
    tasks = np.asarray(tasks)
    if tasks.shape != (n_rows,):
        raise ValueError(f"tasks: expected one task per row ({n_rows},), got {tasks.shape}")
    return tasks


class PlacementSvmBase(ClassifierMixin, BaseEstimator):
    """What the placement SVMs share: input checks, the scaler, per-task forms and the vote.

    Learnt: `classes_` (the two labels seen in `fit`, sorted; `classes_[1]` is positive),
    `n_features_in_`, `scaler_`, `tasks_` (sorted task ids seen in training; empty for a joint
    model), `forms_` (one form per task of `tasks_`, or one), `vote_` (one form), `vote_scales_`.
    """

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False  # A placement is good or not.
        return tags

    def _ValidateFit(self, X, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X as float64 (n, d), y (n,), positive (n,) bool: y == classes_[1]) of fit's input;
        sets `classes_` and `n_features_in_`. Raises ValueError for anything but binary labels
        (one label passes: each estimator says what it cannot learn from it)."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        y_type = type_of_target(y, input_name="y")
        if y_type != "binary":
            raise ValueError(
                f"Only binary classification is supported. The type of the target is {y_type}."
            )
        self.classes_ = np.unique(y)
        return X, y, y == self.classes_[-1]

    def decision_function(self, X: np.ndarray, tasks: np.ndarray | None = None) -> np.ndarray:
        """Decision values (n,): > 0 is the positive class `classes_[1]` (a good placement).
        Rows of tasks seen in training use their task's model; other rows (all with
        `tasks=None`) the vote of all task models."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        Z = self.scaler_.transform(X)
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
        """`classes_[1]` where the decision value is positive, `classes_[0]` elsewhere."""
        positive = self.decision_function(X, tasks) > 0
        return self.classes_[positive.astype(np.int64)]

    def score(self, X, y, sample_weight=None, tasks: np.ndarray | None = None) -> float:
        """Accuracy of `predict` against y."""
        return float(accuracy_score(y, self.predict(X, tasks), sample_weight=sample_weight))

    def _FitScaler(self, X: np.ndarray) -> np.ndarray:
        self.scaler_ = StandardScaler().fit(X)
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
            "classes": self.classes_.tolist(),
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
        # Files written before `classes` was stored were all trained on bool labels.
        model.classes_ = np.array(header.get("classes", [False, True]))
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

    def _FitOne(
        self, Z: np.ndarray, y: np.ndarray, positive: np.ndarray
    ) -> tuple[tuple[np.ndarray | None, np.ndarray, float], int]:
        """((A or None, w, b), libsvm's iterations) of one SVM on standardised rows Z with
        labels y (`positive` where y is `classes_[1]`), or a constant (0 iterations) for one
        label. libsvm gets the labels themselves, so a `class_weight` dict keys them."""
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel '{self.kernel}': expected one of {', '.join(KERNELS)}")
        d = Z.shape[1]
        if positive.all() or not positive.any():
            A = np.zeros((d, d)) if self.kernel == "poly" else None
            return (A, np.zeros(d), 1.0 if positive.all() else -1.0), 0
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
        n_iter = int(svc.n_iter_[0])
        if self.kernel == "linear":
            return (None, svc.coef_[0].copy(), float(svc.intercept_[0])), n_iter
        form = PolynomialSvmForm(
            svc.support_vectors_, svc.dual_coef_, svc.intercept_[0], self._Gamma(d), self.coef0
        )
        return form, n_iter


def _Stack(parts: list[tuple[np.ndarray | None, np.ndarray, float]]) -> QuadraticForms:
    quadratic = None if parts[0][0] is None else np.array([p[0] for p in parts])
    return QuadraticForms(
        np.array([p[1] for p in parts]), np.array([p[2] for p in parts]), quadratic
    )


class JointSvm(_KernelSvmParams):
    """One soft-margin SVM (Eq. 2) for all object-area tasks; `tasks` are accepted and ignored.

    Parameters: `kernel` "linear" or "poly" (quadratic); `C` the slack penalty; `gamma` and
    `coef0` of the polynomial kernel (gamma None: 1 / n_features); `class_weight` as in SVC.
    Learnt beyond `PlacementSvmBase`'s: `n_iter_` (libsvm's iterations)."""

    def fit(self, X: np.ndarray, y: np.ndarray, tasks: np.ndarray | None = None) -> JointSvm:
        X, y, positive = self._ValidateFit(X, y)
        if positive.all() or not positive.any():
            raise ValueError("JointSvm.fit: the training labels are all of one class")
        TaskIndex(tasks, len(X))
        Z = self._FitScaler(X)
        form, self.n_iter_ = self._FitOne(Z, y, positive)
        self.forms_ = _Stack([form])
        self.tasks_ = np.array([], dtype=np.int64)
        self.vote_scales_ = np.ones(1)
        self.vote_ = self.forms_
        return self


class IndependentSvms(_KernelSvmParams):
    """One soft-margin SVM (Eq. 2) per task, voting for unseen tasks (see the module docstring).
    Same parameters as `JointSvm`; `tasks` in `fit` is one task id per row (None: all rows are
    one task). Learnt beyond `PlacementSvmBase`'s: `n_iter_` (n_tasks,), libsvm's iterations
    per task (0 for a task of one label)."""

    def fit(self, X: np.ndarray, y: np.ndarray, tasks: np.ndarray | None = None) -> IndependentSvms:
        X, y, positive = self._ValidateFit(X, y)
        tasks = TaskIndex(tasks, len(X))
        if tasks is None:
            tasks = np.zeros(len(X), dtype=np.int64)
        Z = self._FitScaler(X)
        self.tasks_, index = np.unique(tasks, return_inverse=True)
        parts, usable, n_iter = [], [], []
        for k in range(len(self.tasks_)):
            rows = index == k
            form, iterations = self._FitOne(Z[rows], y[rows], positive[rows])
            parts.append(form)
            n_iter.append(iterations)
            usable.append(bool(positive[rows].any() and not positive[rows].all()))
        if not any(usable):
            raise ValueError("IndependentSvms.fit: every task's labels are all of one class")
        self.n_iter_ = np.array(n_iter)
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
        # Imported here: drake_place.learning.shared_sparsity imports this module.
        from drake_place.learning.shared_sparsity import SharedSparsitySvm

        return SharedSparsitySvm(**params)
    raise ValueError(f"model '{model}': expected one of {', '.join(MODELS)}")
