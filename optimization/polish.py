"""Polishing a rounded plan: the integer program restricted to a few candidates per object.

The LP-guided rounding fixes objects one batch at a time and can strand later objects on poor
candidates; improving on it needs moving several objects at once (an object changes area so that
another can take its place). The polish solves the integer program exactly (HiGHS) over a small
set of candidates: those the LP relaxation used (x > 0), those of the rounded plan, and each
object's `top_m` candidates of highest weight; every other variable is fixed to 0. The rounded plan
is feasible there, so the polish never returns a worse plan. The pair rows of Eq. 17 among the
kept candidates are written out in full, so one solve suffices.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp

from optimization.footprint_conflicts import OverlappingPairsAmong
from optimization.milp_translation import SolveMilp
from optimization.placement_program import PlacementProgram


def RestrictedCandidates(
    program: PlacementProgram, x_lp: np.ndarray, x_round: np.ndarray | None, top_m: int
) -> np.ndarray:
    """(n_vars,) bool: the LP's support, the rounded plan, and each object's top_m by weight
    (and every unplaced slack u_i)."""
    keep = program.TopCandidates(top_m)
    keep |= np.asarray(x_lp) > 1e-6
    if x_round is not None:
        keep |= np.asarray(x_round) > 0.5
    return keep


def PolishPlan(
    program: PlacementProgram,
    x_lp: np.ndarray,
    x_round: np.ndarray | None,
    top_m: int = 10,
    time_limit_s: float | None = 30.0,
) -> np.ndarray | None:
    """The best 0/1 solution over `RestrictedCandidates` (None if HiGHS finds none in time).

    HiGHS gets only the kept columns (the others are 0) and the rows they touch."""
    keep = RestrictedCandidates(program, x_lp, x_round, top_m)
    data = program.LinearData()
    nt = len(program.t)
    pairs = OverlappingPairsAmong(
        np.flatnonzero(keep[:nt]),
        program.direct.area_index,
        program.direct.object_index,
        program.p_xy,
        program.half_extents,
        program.yaw,
        program.options.overlap_tolerance_m,
    )
    n = data.A.shape[1]
    pair_rows = sp.csr_matrix(
        (np.ones(2 * len(pairs)), (np.repeat(np.arange(len(pairs)), 2), pairs.reshape(-1))),
        shape=(len(pairs), n),
    )
    cols = np.flatnonzero(keep)
    A = sp.vstack([data.A, pair_rows], format="csc")[:, cols].tocsr()
    row_lb = np.concatenate([data.row_lb, np.full(len(pairs), -np.inf)])
    row_ub = np.concatenate([data.row_ub, np.ones(len(pairs))])
    # Rows with no kept column hold at 0 whenever they hold at all (the rounded plan is in there).
    rows = np.flatnonzero((np.diff(A.indptr) > 0) | (row_lb > 0.0) | (row_ub < 0.0))
    restricted = dataclasses.replace(
        data,
        c=data.c[cols],
        A=A[rows],
        row_lb=row_lb[rows],
        row_ub=row_ub[rows],
        integrality=np.ones(len(cols), dtype=np.int64),
        var_lb=data.var_lb[cols],
        var_ub=data.var_ub[cols],
        variables=data.variables[cols],
    )
    result = SolveMilp(restricted, time_limit_s=time_limit_s)
    if result.x is None:
        return None
    x = np.zeros(n)
    x[cols] = np.rint(result.x)
    if x_round is not None and program.Objective(x) < program.Objective(x_round):
        return np.asarray(x_round, dtype=np.float64)
    return x
