"""The semantic-preference model of Sec. VII-C (Eq. 11-13).

Eq. 11 learns the stability weights theta_s and the semantic weights theta_p in one max-margin
problem, but its cost (1/2 (||theta_s||^2 + ||theta_p||^2) + C (sum xi^s + sum xi^p)) and its
constraints (Eq. 12 on theta_s only, Eq. 13 on theta_p only) separate, so it is two soft-margin
SVMs, as the paper says ("to learn theta_s and theta_p respectively"). The semantic one is
`SemanticSvm`: a soft-margin SVM on the 801 semantic features phi_p of an (object, base) pair,
labelled by semantic correctness (preference grade >= 2), with log psi_p = theta_p . phi_p + b.
We keep a bias b (the OCR of Eq. 12-13 shows none; Eq. 2 has one) and standardise the features
as for the stability SVMs; the polynomial kernel (Table VI) is available too.

A new pair's features are first clipped into the box its training features spanned
(`feature_min_`, `feature_max_`): a histogram bin that no training cloud filled has a standard
deviation near zero, so a new object that fills it (a pen of an unseen colour) would stand
thousands of deviations away, and the quadratic kernel would square that into a score beyond
any seen in training, the same on every area.
"""

from __future__ import annotations

import numpy as np
from sklearn.utils.validation import check_is_fitted, validate_data

from drake_place.learning.svm import JointSvm


class SemanticSvm(JointSvm):
    """Soft-margin SVM on semantic features (Eq. 13); the parameters of `JointSvm`. Learnt
    beyond `JointSvm`'s: `feature_min_`, `feature_max_` (d,), the training features' range,
    into which `decision_function` clips its input."""

    def _FitScaler(self, X: np.ndarray) -> np.ndarray:
        self.feature_min_ = X.min(axis=0)
        self.feature_max_ = X.max(axis=0)
        return super()._FitScaler(X)

    def decision_function(self, X: np.ndarray, tasks: np.ndarray | None = None) -> np.ndarray:
        """Decision values (n,) of the rows of X clipped into the training features' box (files
        written before the box was stored have none, and are not clipped)."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        if getattr(self, "feature_min_", None) is not None:
            X = np.clip(X, self.feature_min_, self.feature_max_)
        return super().decision_function(X, tasks)

    def _ExtraArrays(self, prefix: str) -> dict[str, np.ndarray]:
        if getattr(self, "feature_min_", None) is None:
            return {}
        return {
            f"{prefix}feature_min": self.feature_min_,
            f"{prefix}feature_max": self.feature_max_,
        }

    def _ImportExtra(self, arrays: dict[str, np.ndarray], prefix: str) -> None:
        self.feature_min_ = self.feature_max_ = None
        if f"{prefix}feature_min" in arrays:
            self.feature_min_ = np.asarray(arrays[f"{prefix}feature_min"], dtype=np.float64)
            self.feature_max_ = np.asarray(arrays[f"{prefix}feature_max"], dtype=np.float64)
