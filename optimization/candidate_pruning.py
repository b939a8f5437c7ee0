"""Which candidates become variables of the program.

Three steps, in this order:

1. Stacked candidates the model forbids are dropped: on a base configuration that does not support
   stacking, or against the stacking order (`PlacementProblem.StackingKey`: i-on-r needs key(r, t)
   > key(i, j), the paper's projected-area order with ties broken by object index). Dropping them
   is the same as fixing their s_ijrtk to 0.
2. Stacked candidates that differ only in the location k on the base are interchangeable in every
   constraint (chain stacking, coverage and the order do not look at k, and stacked objects are not
   in the non-overlap rows), so only the best k of each (i, j, r, t) is kept. This is lossless.
3. Top-K: per (object, base) pair, base an area or another object, only the `top_k` candidates of
   highest weight are kept (ties broken deterministically). `top_k=None` keeps all. This is the
   one lossy step; the benchmark reports its effect on the objective.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optimization.integer_keys import DenseIds
from optimization.placement_problem import AREA_QUANTUM_M2, PlacementProblem


@dataclass(frozen=True, eq=False)
class PrunedCandidates:
    """Rows of `problem.direct` and `problem.stacked` that become variables, and counts."""

    direct_rows: np.ndarray
    stacked_rows: np.ndarray
    # Stacked candidates dropped: on an unstackable base configuration, against the order, and
    # as a worse location of the same (i, j, r, t).
    dropped_unstackable_base: int = 0
    dropped_against_order: int = 0
    dropped_duplicate_location: int = 0
    # Candidates dropped by top-K.
    dropped_by_top_k: int = 0


def AllowedStackedRows(problem: PlacementProblem) -> tuple[np.ndarray, int, int]:
    """Rows of stacked candidates the model allows (step 1), and how many were dropped for an
    unstackable base and against the order."""
    s = problem.stacked
    if len(s) == 0:
        return np.zeros(0, dtype=np.int64), 0, 0
    table = problem.ConfigurationTable()
    offsets = problem.ConfigurationOffsets()
    top = offsets[s.object_index] + s.configuration
    base = offsets[s.base_object] + s.base_configuration
    stackable = table["supports_stacking"][base]
    area_key = np.rint(table["projected_area_m2"] / AREA_QUANTUM_M2).astype(np.int64)
    top_key, base_key = area_key[top], area_key[base]
    in_order = (base_key > top_key) | ((base_key == top_key) & (s.base_object > s.object_index))
    keep = stackable & in_order
    return (
        np.flatnonzero(keep),
        int(np.sum(~stackable)),
        int(np.sum(stackable & ~in_order)),
    )


def _best_per_group(groups: np.ndarray, weight: np.ndarray, k: int | None) -> np.ndarray:
    """Positions of the (at most k) highest-weight entries of each group, sorted.

    One float sort on group + (scaled, reversed) weight, ten times faster than a lexsort at apt-1
    scale; weights closer than ~1e-11 of their range count as ties, broken deterministically."""
    if len(groups) == 0:
        return np.zeros(0, dtype=np.int64)
    dense = DenseIds(groups)
    span = float(weight.max() - weight.min())
    reversed_weight = (weight.max() - weight) / span if span > 0 else np.zeros(len(weight))
    order = np.argsort(dense.reshape(-1) + 0.999 * reversed_weight)
    g = dense.reshape(-1)[order]
    first = np.r_[True, g[1:] != g[:-1]]
    start = np.maximum.accumulate(np.where(first, np.arange(len(g)), 0))
    rank = np.arange(len(g)) - start
    keep = order if k is None else order[rank < k]
    return np.sort(keep)


def PruneCandidates(problem: PlacementProblem, top_k: int | None = 10) -> PrunedCandidates:
    """Applies the three steps above."""
    if top_k is not None and top_k < 1:
        raise ValueError(f"top_k must be a positive integer or None, got {top_k}")
    allowed, unstackable, against_order = AllowedStackedRows(problem)
    s = problem.stacked
    n_obj = max(len(problem.objects), 1)
    max_config = int(problem.NumConfigurations().max()) if problem.objects else 1
    # Step 2: best location per (i, j, r, t).
    key = (
        (s.object_index[allowed] * max_config + s.configuration[allowed]) * n_obj
        + s.base_object[allowed]
    ) * max_config + s.base_configuration[allowed]
    _, group = np.unique(key, return_inverse=True)
    distinct = allowed[_best_per_group(group.reshape(-1), s.weight[allowed], 1)]
    # Step 3: top-K per (object, base).
    stacked_rows = distinct[
        _best_per_group(
            s.object_index[distinct] * n_obj + s.base_object[distinct], s.weight[distinct], top_k
        )
    ]
    d = problem.direct
    direct_rows = _best_per_group(
        d.object_index * max(len(problem.areas), 1) + d.area_index, d.weight, top_k
    )
    return PrunedCandidates(
        direct_rows=direct_rows.astype(np.int64),
        stacked_rows=stacked_rows.astype(np.int64),
        dropped_unstackable_base=unstackable,
        dropped_against_order=against_order,
        dropped_duplicate_location=len(allowed) - len(distinct),
        dropped_by_top_k=(len(d) - len(direct_rows)) + (len(distinct) - len(stacked_rows)),
    )
