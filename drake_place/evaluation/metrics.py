"""The paper's ranking metrics (Sec. VI-D): R0, P@5 and AUC of one test case, and their averages.

A *test case* is one ranking problem: the candidate placements of one (object, area) pair
(Tables I, II, V), or the placing areas of one object (Table VI). Candidates are sorted by score,
best (highest) first; a candidate is *valid* when its ground-truth label is positive.

- R0: the rank (1-based) of the first valid candidate; 1 is ideal.
- P@5: the fraction of valid candidates among the top 5 (among all of them when there are fewer).
- AUC: `sklearn.metrics.roc_auc_score` of the scores against the labels, over all candidates.

Ties. Candidates with equal scores are in no particular order, so R0 and P@5 are the *expected*
values over a uniformly random order of each group of tied candidates (exact, hence
deterministic): a method that scores everything alike (chance) gets R0 = (n + 1) / (v + 1) and
P@5 = v / n for n candidates of which v are valid. AUC counts a tied (valid, invalid) pair as half
a correct ordering, which is the same expectation and what `roc_auc_score` does.

Degenerate cases. A case without any valid candidate has no R0 (nor a meaningful P@5 or AUC): it
is excluded from every average and counted in `Summary.n_without_valid`. A case whose candidates
are all valid has R0 = 1 and P@5 = 1 but no AUC (ROC needs both classes): it is excluded from the
AUC average only.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.metrics import roc_auc_score, roc_curve


@dataclass(frozen=True)
class CaseMetrics:
    """The metrics of one test case (NaN where undefined, see the module docstring)."""

    R0: float
    P5: float
    AUC: float
    n: int  # Candidates.
    n_valid: int


@dataclass(frozen=True)
class Summary:
    """Averages over a group of test cases."""

    R0: float
    P5: float
    AUC: float
    n_cases: int  # Cases in the group, including excluded ones.
    n_without_valid: int  # Cases excluded because no candidate is valid.

    def as_dict(self) -> dict[str, float | None]:
        """{"R0", "P@5", "AUC"} as the JSON rows hold them (None for NaN)."""
        return {"R0": _or_none(self.R0), "P@5": _or_none(self.P5), "AUC": _or_none(self.AUC)}


def _or_none(x: float) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


def _tie_groups(scores: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sizes and valid counts of the groups of equal scores, best group first."""
    unique, inverse = np.unique(-np.asarray(scores, dtype=float), return_inverse=True)
    sizes = np.bincount(inverse, minlength=len(unique))
    valid_counts = np.bincount(inverse, weights=valid.astype(float), minlength=len(unique))
    return sizes, valid_counts


def FirstValidRank(scores: Sequence[float], valid: Sequence[bool]) -> float:
    """Expected rank (1-based) of the first valid candidate; NaN when none is valid."""
    scores, valid = _check(scores, valid)
    if not valid.any():
        return float("nan")
    sizes, valid_counts = _tie_groups(scores, valid)
    before = 0
    for m, v in zip(sizes, valid_counts, strict=True):
        if v > 0:
            # The first of v valid among m randomly ordered candidates is at (m + 1) / (v + 1).
            return float(before + (m + 1) / (v + 1))
        before += m
    raise AssertionError("unreachable")


def PrecisionAtK(scores: Sequence[float], valid: Sequence[bool], k: int = 5) -> float:
    """Expected fraction of valid candidates among the top k (top n when n < k)."""
    scores, valid = _check(scores, valid)
    k = min(k, len(scores))
    sizes, valid_counts = _tie_groups(scores, valid)
    taken = hits = 0.0
    for m, v in zip(sizes, valid_counts, strict=True):
        t = min(m, k - taken)
        hits += t * v / m
        taken += t
        if taken >= k:
            break
    return float(hits / k)


def Auc(scores: Sequence[float], valid: Sequence[bool]) -> float:
    """ROC AUC (`sklearn.metrics.roc_auc_score`); NaN unless both classes are present."""
    scores, valid = _check(scores, valid)
    if valid.all() or not valid.any():
        return float("nan")
    return float(roc_auc_score(valid, scores))


def _check(scores, valid) -> tuple[np.ndarray, np.ndarray]:
    scores = np.asarray(scores, dtype=float).ravel()
    valid = np.asarray(valid, dtype=bool).ravel()
    if scores.shape != valid.shape or len(scores) == 0:
        raise ValueError(f"scores {scores.shape} and labels {valid.shape}: need equal, non-empty")
    if not np.all(np.isfinite(scores)):
        raise ValueError("scores must be finite")
    return scores, valid


def CaseMetricsOf(scores: Sequence[float], valid: Sequence[bool], k: int = 5) -> CaseMetrics:
    """R0, P@k and AUC of one test case (all NaN but n when no candidate is valid)."""
    scores, valid = _check(scores, valid)
    n, v = len(valid), int(valid.sum())
    if v == 0:
        nan = float("nan")
        return CaseMetrics(nan, nan, nan, n, 0)
    return CaseMetrics(
        FirstValidRank(scores, valid), PrecisionAtK(scores, valid, k), Auc(scores, valid), n, v
    )


def EvaluateCases(
    scores: np.ndarray, valid: np.ndarray, case_ids: np.ndarray, k: int = 5
) -> dict[Hashable, CaseMetrics]:
    """The metrics of every test case; candidates are grouped by `case_ids`."""
    scores, valid = _check(scores, valid)
    case_ids = np.asarray(case_ids)
    out = {}
    for case in np.unique(case_ids):
        rows = case_ids == case
        out[case.item() if hasattr(case, "item") else case] = CaseMetricsOf(
            scores[rows], valid[rows], k
        )
    return out


def Summarise(cases: Sequence[CaseMetrics]) -> Summary:
    """Means over cases, leaving out the undefined values (see the module docstring)."""
    cases = list(cases)
    usable = [c for c in cases if c.n_valid > 0]

    def mean(values: list[float]) -> float:
        values = [x for x in values if np.isfinite(x)]
        return float(np.mean(values)) if values else float("nan")

    return Summary(
        R0=mean([c.R0 for c in usable]),
        P5=mean([c.P5 for c in usable]),
        AUC=mean([c.AUC for c in usable]),
        n_cases=len(cases),
        n_without_valid=len(cases) - len(usable),
    )


def MeanOfSummaries(summaries: Sequence[Summary]) -> Summary:
    """The unweighted mean of group summaries (Table V's and VI's `Average` columns)."""
    summaries = list(summaries)

    def mean(values: list[float]) -> float:
        values = [x for x in values if np.isfinite(x)]
        return float(np.mean(values)) if values else float("nan")

    return Summary(
        R0=mean([s.R0 for s in summaries]),
        P5=mean([s.P5 for s in summaries]),
        AUC=mean([s.AUC for s in summaries]),
        n_cases=sum(s.n_cases for s in summaries),
        n_without_valid=sum(s.n_without_valid for s in summaries),
    )


@dataclass(frozen=True)
class RocCurve:
    """A mean ROC curve: true-positive rates at fixed false-positive rates, averaged vertically
    over test cases (each case's curve interpolated), so that its area is close to the mean of
    the per-case AUCs the tables report."""

    fpr: np.ndarray
    tpr: np.ndarray
    auc: float  # Mean per-case AUC.
    n_cases: int


def MeanRocCurve(
    scores: np.ndarray, valid: np.ndarray, case_ids: np.ndarray, n_points: int = 101
) -> RocCurve:
    """The vertically averaged ROC curve over the cases that have both classes."""
    scores, valid = _check(scores, valid)
    case_ids = np.asarray(case_ids)
    grid = np.linspace(0.0, 1.0, n_points)
    curves, aucs = [], []
    for case in np.unique(case_ids):
        rows = case_ids == case
        y, s = valid[rows], scores[rows]
        if y.all() or not y.any():
            continue
        fpr, tpr, _ = roc_curve(y, s)
        curves.append(np.interp(grid, fpr, tpr))
        aucs.append(Auc(s, y))
    if not curves:
        return RocCurve(grid, np.full_like(grid, np.nan), float("nan"), 0)
    tpr = np.mean(curves, axis=0)
    tpr[0] = 0.0
    return RocCurve(grid, tpr, float(np.mean(aucs)), len(curves))
