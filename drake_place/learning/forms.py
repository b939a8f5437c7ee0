"""Decision functions as stored arrays: linear or quadratic forms on standardised features.

Every placement model here ends as, per task k, f_k(z) = z' A_k z + w_k . z + b_k, where
z = (x - mean) / scale are the features standardised with the training data's `StandardScaler`.
A linear SVM has A_k = 0. A quadratic-polynomial SVM, K(s, z) = (gamma s . z + coef0)^2, is
expanded exactly: with dual coefficients a_i and support vectors s_i,

    sum_i a_i K(s_i, z) + b = gamma^2 z' (sum_i a_i s_i s_i') z
                              + 2 gamma coef0 (sum_i a_i s_i) . z + coef0^2 sum_i a_i + b,

so a model is (d x d + d + 1) numbers per task however many support vectors it has, and it is
evaluated (and saved, and loaded) without scikit-learn or pickle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.preprocessing import StandardScaler


@dataclass(frozen=True)
class QuadraticForms:
    """K decision forms f_k(z) = z' A_k z + w_k . z + b_k on standardised features z (d,)."""

    weights: np.ndarray  # (K, d) w_k.
    intercepts: np.ndarray  # (K,) b_k.
    quadratic: np.ndarray | None = None  # (K, d, d) symmetric A_k; None for linear forms.

    def __post_init__(self) -> None:
        w = np.atleast_2d(np.asarray(self.weights, dtype=np.float64))
        b = np.atleast_1d(np.asarray(self.intercepts, dtype=np.float64))
        if b.shape != (len(w),):
            raise ValueError(f"QuadraticForms: {len(w)} weight rows but intercepts {b.shape}")
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "intercepts", b)
        if self.quadratic is not None:
            A = np.asarray(self.quadratic, dtype=np.float64)
            if A.shape != (len(w), w.shape[1], w.shape[1]):
                raise ValueError(f"QuadraticForms: quadratic part {A.shape} for weights {w.shape}")
            object.__setattr__(self, "quadratic", A)

    @property
    def n_forms(self) -> int:
        return len(self.weights)

    @property
    def n_features(self) -> int:
        return self.weights.shape[1]

    def Evaluate(self, Z: np.ndarray, form: int | np.ndarray = 0) -> np.ndarray:
        """f_{form[i]}(Z[i]) for each row of Z (n, d); `form` is one index or one per row."""
        Z = np.asarray(Z, dtype=np.float64)
        index = np.broadcast_to(np.asarray(form, dtype=np.int64), (len(Z),))
        out = np.empty(len(Z))
        for k in np.unique(index):
            rows = index == k
            Zk = Z[rows]
            f = Zk @ self.weights[k] + self.intercepts[k]
            if self.quadratic is not None:
                f += np.einsum("ni,ni->n", Zk @ self.quadratic[k], Zk)
            out[rows] = f
        return out

    def Mean(self, scales: np.ndarray) -> QuadraticForms:
        """The one form (1/K) sum_k f_k / scales_k: a vote of the K forms, each divided by its
        scale (forms with scale 0 or inf are left out)."""
        scales = np.asarray(scales, dtype=np.float64)
        use = np.isfinite(scales) & (scales > 0)
        if not np.any(use):
            raise ValueError("QuadraticForms.Mean: no form has a positive finite scale")
        c = np.where(use, 1.0 / np.where(use, scales, 1.0), 0.0) / use.sum()
        quadratic = None
        if self.quadratic is not None:
            quadratic = np.einsum("k,kij->ij", c, self.quadratic)[None]
        return QuadraticForms((c @ self.weights)[None], np.array([c @ self.intercepts]), quadratic)

    def Arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """The arrays to store, named `prefix` + weights/intercepts/quadratic_upper (the
        quadratic part as its packed upper triangle, row-major: half the numbers, exactly)."""
        arrays = {f"{prefix}weights": self.weights, f"{prefix}intercepts": self.intercepts}
        if self.quadratic is not None:
            rows, cols = np.triu_indices(self.n_features)
            arrays[f"{prefix}quadratic_upper"] = self.quadratic[:, rows, cols]
        return arrays

    @staticmethod
    def FromArrays(arrays: dict[str, np.ndarray], prefix: str) -> QuadraticForms:
        weights = np.atleast_2d(arrays[f"{prefix}weights"])
        quadratic = None
        if f"{prefix}quadratic_upper" in arrays:
            K, d = weights.shape
            rows, cols = np.triu_indices(d)
            quadratic = np.zeros((K, d, d))
            quadratic[:, rows, cols] = arrays[f"{prefix}quadratic_upper"]
            quadratic[:, cols, rows] = arrays[f"{prefix}quadratic_upper"]
        return QuadraticForms(weights, arrays[f"{prefix}intercepts"], quadratic)


def PolynomialSvmForm(
    support_vectors: np.ndarray,
    dual_coef: np.ndarray,
    intercept: float,
    gamma: float,
    coef0: float,
) -> tuple[np.ndarray, np.ndarray, float]:
    """(A, w, b) of the degree-2 kernel expansion sum_i a_i (gamma s_i . z + coef0)^2 + b."""
    S = np.asarray(support_vectors, dtype=np.float64)
    a = np.asarray(dual_coef, dtype=np.float64).ravel()
    A = gamma**2 * (S.T * a) @ S
    w = 2.0 * gamma * coef0 * (a @ S)
    b = coef0**2 * a.sum() + float(intercept)
    return (A + A.T) / 2, w, b


def ScalerArrays(scaler: StandardScaler, prefix: str) -> dict[str, np.ndarray]:
    return {
        f"{prefix}scaler_mean": np.asarray(scaler.mean_, dtype=np.float64),
        f"{prefix}scaler_scale": np.asarray(scaler.scale_, dtype=np.float64),
        f"{prefix}scaler_n_samples": np.asarray(scaler.n_samples_seen_, dtype=np.int64),
    }


def ScalerFromArrays(arrays: dict[str, np.ndarray], prefix: str) -> StandardScaler:
    """A fitted `StandardScaler` rebuilt from its stored mean and scale."""
    scaler = StandardScaler()
    scaler.mean_ = np.asarray(arrays[f"{prefix}scaler_mean"], dtype=np.float64)
    scaler.scale_ = np.asarray(arrays[f"{prefix}scaler_scale"], dtype=np.float64)
    scaler.var_ = scaler.scale_**2
    scaler.n_features_in_ = len(scaler.mean_)
    scaler.n_samples_seen_ = np.asarray(arrays[f"{prefix}scaler_n_samples"]).astype(np.int64)
    return scaler
