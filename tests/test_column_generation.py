"""The column generation LP (Clp over a working set of columns) against HiGHS on the whole LP, on
programs that have nothing to do with placement; and the sparse row blocks it adds to Drake."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.solvers import ClpSolver, MathematicalProgram

from optimization.column_generation import AddSparseRowBlocks, ColumnGenerationLp
from optimization.milp_translation import LinearProgramData, SolveMilp, TranslateLinearProgram


def _packing_lp(seed: int, m: int = 30, n: int = 300, equalities: int = 5) -> LinearProgramData:
    """max w'x over x in [0, 1]: 0/1 packing rows (A x <= 1), `equalities` assignment rows
    (sum of a disjoint group of columns == 1), and a few rows with negative entries
    (x_j - sum of a group <= 0, like the placement program's stacking rows)."""
    rng = np.random.default_rng(seed)
    packing = sp.random(m, n, density=0.04, random_state=rng, format="csr")
    packing.data[:] = 1.0
    group = rng.integers(0, equalities, n)
    assignment = sp.csr_matrix((np.ones(n), (group, np.arange(n))), shape=(equalities, n))
    k = 4
    chain = sp.lil_matrix((k, n))
    for i in range(k):
        chain[i, rng.integers(0, n)] = 1.0
        chain[i, rng.choice(n, 3, replace=False)] = -1.0
    A = sp.vstack([packing, assignment, chain.tocsr()], format="csr")
    return LinearProgramData(
        c=-rng.uniform(0.0, 5.0, n),
        c0=1.5,
        A=A,
        row_lb=np.concatenate([np.full(m, -np.inf), np.ones(equalities), np.full(k, -np.inf)]),
        row_ub=np.concatenate([np.ones(m), np.ones(equalities), np.zeros(k)]),
        var_lb=np.zeros(n),
        var_ub=np.ones(n),
        integrality=np.zeros(n, dtype=np.int64),
        variables=np.zeros(n, dtype=object),
    )


def _highs(data: LinearProgramData, lb=None, ub=None):
    bounds = {} if lb is None else {"var_lb": lb, "var_ub": ub}
    return SolveMilp(dataclasses.replace(data, **bounds), relax=True)


@given(st.integers(0, 10_000), st.integers(0, 40), st.booleans())
@settings(max_examples=25, deadline=None)
def test_column_generation_finds_the_whole_lps_optimum(seed, initial, tight_bounds):
    data = _packing_lp(seed)
    n = data.A.shape[1]
    lb, ub = data.var_lb.copy(), data.var_ub.copy()
    if tight_bounds:  # as rounding does: some variables fixed to 1, some to 0
        rng = np.random.default_rng(seed + 1)
        lb[rng.choice(n, 2, replace=False)] = 1.0
        ub[rng.choice(n, 20, replace=False)] = 0.0
        ub = np.maximum(ub, lb)
    reference = _highs(data, lb, ub)
    lp = ColumnGenerationLp(np.arange(initial), min_batch=10)
    result = lp.Solve(data, lb, ub)
    if reference.status == "infeasible":
        assert result.status == "infeasible"
        return
    assert reference.status == "optimal"
    assert result.status == "optimal"
    assert result.objective == pytest.approx(reference.objective, abs=1e-6)
    x = result.x
    assert np.all(x >= lb - 1e-9) and np.all(x <= ub + 1e-9)
    activity = data.A @ x
    assert np.all(activity <= data.row_ub + 1e-7) and np.all(activity >= data.row_lb - 1e-7)
    assert result.columns <= n
    # The working set is kept: solving again starts from it and needs one Clp solve.
    again = lp.Solve(data, lb, ub)
    assert again.clp_solves == 1
    assert again.objective == pytest.approx(result.objective, abs=1e-7)


def test_most_columns_never_enter_and_the_answer_matches_one_clp_solve():
    data = _packing_lp(7, m=60, n=3000, equalities=20)
    lp = ColumnGenerationLp(np.arange(50))
    result = lp.Solve(data)
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(3000, "x")
    prog.AddBoundingBoxConstraint(data.var_lb, data.var_ub, x)
    prog.AddLinearCost(data.c, data.c0, x)
    AddSparseRowBlocks(prog, data.A, data.row_lb, data.row_ub, x)
    whole = ClpSolver().Solve(prog)
    assert result.objective == pytest.approx(whole.get_optimal_cost(), abs=1e-6)
    assert result.columns < 3000 // 2


def test_infeasibility_is_proven_and_a_small_big_m_still_gives_the_optimum():
    data = _packing_lp(3)
    n = data.A.shape[1]
    # Two columns of the same assignment row both fixed to 1: infeasible.
    group = data.A[data.A.shape[0] - 9].indices  # the first assignment row
    lb = np.zeros(n)
    lb[group[:2]] = 1.0
    assert _highs(data, lb, data.var_ub).status == "infeasible"
    assert ColumnGenerationLp().Solve(data, lb, data.var_ub).status == "infeasible"
    # Costs to pay for covering the assignment rows, above a tiny big_m: the artificials stay
    # in; phase 1 proves the LP feasible and Clp solves the whole LP.
    costly = dataclasses.replace(data, c=-data.c)
    small = ColumnGenerationLp(big_m=1e-3).Solve(costly)
    assert small.status == "optimal"
    assert small.objective == pytest.approx(_highs(costly).objective, abs=1e-6)


def test_lazily_separated_rows_are_satisfied():
    """max sum x over x in [0, 1] with pair rows x_a + x_b <= 1 that `separate` adds only when
    the solution violates them: the answer satisfies every pair and matches the LP written with
    all pairs up front."""
    rng = np.random.default_rng(5)
    n = 200
    pairs = np.unique(np.sort(rng.integers(0, n, (400, 2)), axis=1), axis=0)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    weight = rng.uniform(1.0, 2.0, n)
    added: list[int] = []

    def rows(which) -> sp.csr_matrix:
        which = np.asarray(which, dtype=np.int64)
        k = len(which)
        return sp.csr_matrix(
            (np.ones(2 * k), (np.repeat(np.arange(k), 2), pairs[which].reshape(-1))),
            shape=(k, n),
        )

    def data() -> LinearProgramData:
        return LinearProgramData(
            c=-weight,
            c0=0.0,
            A=rows(added),
            row_lb=np.full(len(added), -np.inf),
            row_ub=np.ones(len(added)),
            var_lb=np.zeros(n),
            var_ub=np.ones(n),
            integrality=np.zeros(n, dtype=np.int64),
            variables=np.zeros(n, dtype=object),
        )

    def separate(x: np.ndarray) -> int:
        violated = np.flatnonzero(x[pairs[:, 0]] + x[pairs[:, 1]] > 1.0 + 1e-6)
        new = [int(k) for k in violated if k not in added]
        added.extend(new)
        return len(new)

    result = ColumnGenerationLp(np.arange(20)).Solve(data, separate=separate)
    assert result.status == "optimal"
    assert result.separations >= 1
    assert np.all(result.x[pairs[:, 0]] + result.x[pairs[:, 1]] <= 1.0 + 1e-6)
    everything = dataclasses.replace(
        data(),
        A=rows(np.arange(len(pairs))),
        row_lb=np.full(len(pairs), -np.inf),
        row_ub=np.ones(len(pairs)),
    )
    assert result.objective == pytest.approx(_highs(everything).objective, abs=1e-6)
    with pytest.raises(ValueError, match="callable"):
        ColumnGenerationLp().Solve(data(), separate=separate)


@given(st.integers(0, 10_000), st.integers(1, 400))
@settings(max_examples=30, deadline=None)
def test_sparse_row_blocks_keep_every_row_and_bound_each_binding(seed, max_entries):
    rng = np.random.default_rng(seed)
    m, n = int(rng.integers(1, 40)), int(rng.integers(1, 60))
    A = sp.random(m, n, density=float(rng.uniform(0.02, 0.4)), random_state=rng, format="csr")
    lb = np.where(rng.random(m) < 0.3, 0.5, -np.inf)
    ub = np.where(np.isfinite(lb) & (rng.random(m) < 0.5), lb, 2.0)  # some equality rows
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(n, "x")
    added = AddSparseRowBlocks(prog, A, lb, ub, x, "rows", max_entries)
    assert [a for a, _, _ in added] == [0] + [b for _, b, _ in added[:-1]]
    assert added[-1][1] == m
    for start, end, binding in added:
        rows_x_vars = (end - start) * len(binding.variables())
        assert end - start == 1 or rows_x_vars <= max_entries
        assert binding.evaluator().get_description() == "rows"
    data = TranslateLinearProgram(prog)
    assert data.A.shape == (m, n)
    order = np.concatenate(
        [
            np.arange(a, b)
            for a, b, bnd in added
            if type(bnd.evaluator()).__name__ != "LinearEqualityConstraint"
        ]
        + [
            np.arange(a, b)
            for a, b, bnd in added
            if type(bnd.evaluator()).__name__ == "LinearEqualityConstraint"
        ]
    )
    np.testing.assert_array_equal(data.A.toarray(), A[order].toarray())
    np.testing.assert_array_equal(data.row_lb, lb[order])
    np.testing.assert_array_equal(data.row_ub, ub[order])
