"""Large linear programs solved with Drake's ClpSolver by column generation.

Drake's ClpSolver (solvers/clp_solver.cc) loads the whole program into a fresh ClpSimplex and runs
Clp's primal simplex from scratch on every Solve: no presolve, no warm start. The placement LP has
many columns of which few are ever nonzero (at n = 200 objects 118k columns and 16k rows, about 5k
columns used), and one Clp solve of it takes 4-10 s. `ColumnGenerationLp` solves the same LP,
min c'x + c0 s.t. row_lb <= A x <= row_ub, var_lb <= x <= var_ub (a `LinearProgramData`; its
integrality is ignored), over a working set of columns:

1. Clp solves the restricted LP: the working set's columns, every other column held at 0, and one
   artificial column of cost `big_m` on each row that x0 (every column at the bound nearest 0)
   violates, so that the restricted LP is always feasible and has row duals y. Rows that cannot
   bind over the set's bounds are left out (their dual is 0).
2. Every column outside the set is priced: reduced cost c_j - A_j' y. If some are below
   -`tolerance`, the most negative join the set (as many as are negative, up to the set's size,
   and at least `min_batch`: the next ones often turn negative in the next round, and a round
   costs more than a few columns), and 1 repeats. When none is negative, the restricted optimum is
   optimal for the whole LP with the artificials, a relaxation of the LP: with the artificials at
   0 it is the LP's optimum. The set only grows, so this ends.
3. If artificials stay positive, the same loop minimises the artificials alone (phase 1): a
   positive minimum proves the LP infeasible; a zero one means `big_m` was too small, and Clp then
   solves the whole LP once.

`separate(x)` (optional) adds lazily generated rows that x violates and returns how many; it is
called on each restricted optimum without artificials, and the loop ends only when it returns 0
(rows it adds without x violating them keep y optimal, with dual 0). Columns a row at its upper
bound already holds at 0 (a_ij > 0, lower bound 0, the row's least activity over the bounds at
row_ub) are fixed at 0 before pricing; columns that cannot rest at 0 (var_lb != 0, var_ub < 0)
are always in the set. The working set is kept between solves, so a sequence of related LPs (more
rows, tighter bounds) starts warm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from pydrake.solvers import ClpSolver, MathematicalProgram

from optimization.milp_translation import LinearProgramData

# Bound on rows x variables of one constraint binding (see AddSparseRowBlocks).
MAX_BINDING_ENTRIES = 2_000_000


def _row_blocks(A: sp.csr_matrix, max_entries: int) -> list[tuple[int, int]]:
    """Consecutive row ranges [a, b), each as long as (rows) x (distinct columns used) stays
    <= max_entries (at least one row each): rows x variables of a binding over the columns the
    block uses."""
    m, indices, indptr = A.shape[0], A.indices, A.indptr.astype(np.int64)
    # prev[p]: the previous position in `indices` holding the same column (-1: none). The
    # distinct columns of rows [a, b) are the positions p in [indptr[a], indptr[b]) with
    # prev[p] < indptr[a]. The positions sorted by column (stably) are the data of the CSC of a
    # matrix holding its own positions.
    positions = np.arange(1, len(indices) + 1, dtype=np.int64)
    order = sp.csr_matrix((positions, indices, A.indptr), shape=A.shape).tocsc().data - 1
    prev = np.full(len(indices), -1, dtype=np.int64)
    same = indices[order[1:]] == indices[order[:-1]]
    prev[order[1:][same]] = order[:-1][same]
    blocks, start = [], 0
    while start < m:
        window = 256
        while True:
            stop = min(m, start + window)
            first = indptr[start]
            new = np.cumsum(prev[first : indptr[stop]] < first)
            ends = indptr[start + 1 : stop + 1] - first  # positions past each row's end
            distinct = np.where(ends > 0, new[np.maximum(ends - 1, 0)] if len(new) else 0, 0)
            rows = np.arange(1, stop - start + 1)
            fits = rows * np.maximum(distinct, 1) <= max_entries
            count = len(fits) if fits.all() else int(np.argmin(fits))
            if count < len(fits) or stop == m:
                break
            window *= 2
        end = start + max(count, 1)
        blocks.append((start, end))
        start = end
    return blocks


def AddSparseRowBlocks(
    prog: MathematicalProgram,
    A: sp.spmatrix,
    lb: np.ndarray,
    ub: np.ndarray,
    x: np.ndarray,
    description: str = "",
    max_entries: int = MAX_BINDING_ENTRIES,
) -> list[tuple[int, int, object]]:
    """Adds the rows lb <= A x <= ub of a sparse A; returns (first row, end row, binding) of each
    binding added.

    One binding per block of consecutive rows, each over only the variables its rows use (a block
    whose rows all have lb == ub is a LinearEqualityConstraint). Drake's ClpSolver reserves
    (rows x bound variables) coefficients per binding (clp_solver.cc, AddLinearConstraints), so
    one binding of 16k rows over 118k variables would ask for 30 GB; blocks keep that product
    under `max_entries`."""
    A = sp.csr_matrix(A)
    lb = np.broadcast_to(np.asarray(lb, dtype=np.float64), (A.shape[0],))
    ub = np.broadcast_to(np.asarray(ub, dtype=np.float64), (A.shape[0],))
    used = np.zeros(A.shape[1], dtype=bool)
    local_index = np.zeros(A.shape[1], dtype=np.int64)
    added = []
    for start, end in _row_blocks(A, max_entries):
        a, b = A.indptr[start], A.indptr[end]
        used[A.indices[a:b]] = True
        cols = np.flatnonzero(used)
        used[cols] = False
        local_index[cols] = np.arange(len(cols))
        local = local_index[A.indices[a:b]]
        block = sp.csr_matrix(
            (A.data[a:b], local, A.indptr[start : end + 1] - a), shape=(end - start, len(cols))
        ).tocsc()
        if np.array_equal(lb[start:end], ub[start:end]):
            binding = prog.AddLinearEqualityConstraint(block, ub[start:end], x[cols])
        else:
            binding = prog.AddLinearConstraint(block, lb[start:end], ub[start:end], x[cols])
        if description:
            binding.evaluator().set_description(description)
        added.append((start, end, binding))
    return added


class _Matrices:
    """A LinearProgramData's A as CSR, as CSC blocks of consecutive rows (for column slices), and
    the blocks' negative entries (CSR). Rows appended to the first A seen (lazily separated rows)
    make a second block; anything else starts over."""

    def __init__(self) -> None:
        self.data: LinearProgramData | None = None
        self.A = sp.csr_matrix((0, 0))
        self.starts: list[int] = []  # first row of each block
        self.blocks: list[sp.csc_matrix] = []
        self.negative: list[sp.csr_matrix] = []

    def Update(self, data: LinearProgramData) -> int:
        """Takes `data`'s A; returns the index of the first block made again (0: all, 1: the
        appended rows, len(blocks): none)."""
        if data is self.data:
            return len(self.blocks)
        A, old = sp.csr_matrix(data.A), self.A
        m0, nnz0 = old.shape[0], old.nnz
        appended = (
            self.data is not None
            and A.shape[1] == old.shape[1]
            and A.shape[0] >= m0
            and np.array_equal(A.indptr[: m0 + 1], old.indptr)
            and np.array_equal(A.indices[:nnz0], old.indices)
            and np.array_equal(A.data[:nnz0], old.data)
        )
        if not appended:
            self.starts, self.blocks, self.negative = [], [], []
        # At most two blocks: the rows first seen, and all rows appended since (made again).
        first = min(len(self.blocks), 1)
        del self.starts[first:], self.blocks[first:], self.negative[first:]
        m0 = self.starts[0] + self.blocks[0].shape[0] if self.blocks else 0
        if A.shape[0] > m0 or not self.blocks:
            new = A[m0:]
            self.starts.append(m0)
            self.blocks.append(new.tocsc())
            negative = new.copy()
            negative.data = np.minimum(negative.data, 0.0)
            negative.eliminate_zeros()
            self.negative.append(negative)
        self.A, self.data = A, data
        return first

    def Columns(self, cols: np.ndarray) -> sp.csr_matrix:
        """A[:, cols] as CSR."""
        slices = [b[:, cols].tocsr() for b in self.blocks]
        return slices[0] if len(slices) == 1 else sp.vstack(slices, format="csr")

    def ImpliedZeros(
        self, row_ub: np.ndarray, lb: np.ndarray, ub: np.ndarray, first: int = 0
    ) -> np.ndarray:
        """The columns (lower bound 0) that a row of blocks[first:] already at its upper bound
        holds at 0: the row's least activity over the bounds, sum_j min(a_ij lb_j, a_ij ub_j),
        reaches row_ub, so a column with a_ij > 0 above 0 would exceed it. (With x = 1 fixed on
        one candidate of an object, its coverage row holds every other candidate at 0.)"""
        lifted = np.flatnonzero(lb != 0.0)
        held = []
        for k in range(first, len(self.blocks)):
            least = self.negative[k] @ ub
            if len(lifted):
                sub = self.blocks[k][:, lifted]
                sub.data = np.maximum(sub.data, 0.0)
                least += sub @ lb[lifted]
            start = self.starts[k]
            tight = np.flatnonzero(least >= row_ub[start : start + len(least)] - 1e-9)
            if len(tight):
                sub = self.A[start + tight]
                held.append(sub.indices[sub.data > 0.0])
        held = np.concatenate(held) if held else np.zeros(0, dtype=np.int64)
        return held[(lb[held] == 0.0) & (ub[held] > 0.0)]


@dataclass(frozen=True, eq=False)
class LpSolution:
    """An LP's solution by `ColumnGenerationLp`."""

    # "optimal", "infeasible", or "error" (Clp stopped without a solution: unbounded, limits).
    status: str
    x: np.ndarray | None  # in the data's column order; None unless optimal
    objective: float | None  # c'x + c0; None unless optimal
    clp_solves: int  # Clp solves of this call (restricted LPs, and the whole LP if it came to it)
    separations: int  # calls of `separate` that found violated rows
    columns: int  # size of the working set at the end
    # Row duals y (the data's row order; 0 on rows the last restricted LP left out), so that
    # c - A'y are the reduced costs; None unless optimal.
    y: np.ndarray | None = None

    @property
    def success(self) -> bool:
        return self.status == "optimal"


@dataclass(frozen=True, eq=False)
class _Restricted:
    status: str
    x: np.ndarray | None  # (n,) the set's values, 0 elsewhere
    artificial: float  # sum of the artificial columns' values
    y: np.ndarray | None  # (m,) row duals


Data = LinearProgramData | Callable[[], LinearProgramData]


class ColumnGenerationLp:
    """Solves LPs with Drake's ClpSolver over a growing working set of columns (see the module
    docstring). `columns`: the initial working set (indices; None starts empty). `big_m`: cost of
    an artificial column (None: 1e3 x max(1, max |c|)). `tolerance`: reduced costs below -tolerance
    join the set. `min_batch`: at least this many columns join per round, if any is negative."""

    def __init__(
        self,
        columns: np.ndarray | None = None,
        big_m: float | None = None,
        tolerance: float = 1e-7,
        min_batch: int = 200,
    ) -> None:
        self._initial = np.zeros(0, dtype=np.int64) if columns is None else np.asarray(columns)
        self._in_set: np.ndarray | None = None
        self.big_m = big_m
        self.tolerance = tolerance
        self.min_batch = min_batch
        self.solver = ClpSolver()
        self._matrices = _Matrices()

    @property
    def columns(self) -> np.ndarray:
        """The working set (sorted indices)."""
        if self._in_set is None:
            return np.unique(self._initial.astype(np.int64))
        return np.flatnonzero(self._in_set)

    def Solve(
        self,
        data: Data,
        var_lb: np.ndarray | None = None,
        var_ub: np.ndarray | None = None,
        separate: Callable[[np.ndarray], int] | None = None,
    ) -> LpSolution:
        """The LP of `data`, with var_lb / var_ub (if given) in place of the data's bounds. With
        `separate`, `data` must be a callable returning the LP's current data (read again after
        `separate` added rows)."""
        if separate is not None and not callable(data):
            raise ValueError("with `separate`, pass `data` as a callable returning the current LP")
        read = data if callable(data) else (lambda: data)
        current = read()
        n = current.A.shape[1]
        lb = current.var_lb if var_lb is None else np.asarray(var_lb, dtype=np.float64)
        ub = current.var_ub if var_ub is None else np.asarray(var_ub, dtype=np.float64)
        if self._in_set is None:
            self._in_set = np.zeros(n, dtype=bool)
            self._in_set[self._initial.astype(np.int64)] = True
        if len(self._in_set) != n:
            raise ValueError(f"the working set is over {len(self._in_set)} columns, the LP has {n}")
        self._in_set |= (lb != 0.0) | (ub < 0.0)
        x0 = np.clip(0.0, lb, ub)
        big_m = self.big_m
        if big_m is None:
            big_m = 1e3 * max(1.0, float(np.max(np.abs(current.c), initial=0.0)))
        counts = {"solves": 0, "separations": 0}
        violation = np.maximum(current.row_lb - current.A @ x0, current.A @ x0 - current.row_ub)
        feasibility = 1e-6 * max(1.0, float(np.max(violation, initial=0.0)))

        # Per row of the current data: the artificial's sign (+1: x0 is below row_lb, -1: above
        # row_ub, 0: none); and the bounds with the implied zeros. Kept up to date block by block.
        state = {"blocks": 0, "sign": np.zeros(0), "bounds": ub.copy()}

        def refresh() -> None:
            first = min(self._matrices.Update(current), state["blocks"])
            matrices = self._matrices
            if first == 0:
                state["bounds"] = ub.copy()
            state["bounds"][matrices.ImpliedZeros(current.row_ub, lb, ub, first)] = 0.0
            start = matrices.starts[first] if first < len(matrices.starts) else matrices.A.shape[0]
            activity = matrices.A[start:] @ x0
            row_lb, row_ub = current.row_lb[start:], current.row_ub[start:]
            sign = np.where(activity < row_lb, 1.0, np.where(activity > row_ub, -1.0, 0.0))
            state["sign"] = np.concatenate([state["sign"][:start], sign])
            state["blocks"] = len(matrices.blocks)

        def generate(phase1: bool) -> _Restricted:
            nonlocal current
            while True:
                refresh()
                A, bounds, sign = self._matrices.A, state["bounds"], state["sign"]
                cost = np.zeros(n) if phase1 else current.c
                counts["solves"] += 1
                r = self._SolveRestricted(current, cost, lb, bounds, sign, 1.0 if phase1 else big_m)
                if r.status != "optimal":
                    return r
                violated = 0
                if separate is not None and not phase1 and r.artificial <= feasibility:
                    violated = separate(r.x)
                    counts["separations"] += violated > 0
                reduced = cost - A.T @ r.y
                outside = np.flatnonzero(~self._in_set & (bounds > 0.0))
                negative = int(np.sum(reduced[outside] < -self.tolerance))
                if negative:
                    self._in_set[self._Entering(outside, reduced, negative)] = True
                current = read()
                if negative == 0 and violated == 0:
                    return r

        r = generate(phase1=False)
        if r.status == "optimal" and r.artificial <= feasibility:
            return self._Result("optimal", r.x, current, counts, r.y)
        if r.status == "optimal":
            phase1 = generate(phase1=True)
            if phase1.status == "optimal" and phase1.artificial > feasibility:
                return self._Result("infeasible", None, current, counts)
        # Clp failed on a restricted LP, or big_m did not drive the artificials out of a feasible
        # LP: Clp on the whole LP at once (and again while `separate` adds violated rows).
        while True:
            self._matrices.Update(current)
            counts["solves"] += 1
            r = self._SolveRestricted(current, current.c, lb, ub, None, None, whole=True)
            if r.status != "optimal" or separate is None or separate(r.x) == 0:
                return self._Result(r.status, r.x, current, counts, r.y)
            counts["separations"] += 1
            current = read()

    def _Entering(self, outside: np.ndarray, reduced: np.ndarray, negative: int) -> np.ndarray:
        """The columns of `outside` that join the set: the most negative reduced costs, as many
        as are negative, up to the set's size and at least `min_batch`."""
        size = int(self._in_set.sum())
        batch = min(len(outside), max(self.min_batch, min(negative, size)))
        if batch < len(outside):
            outside = outside[np.argpartition(reduced[outside], batch - 1)[:batch]]
        return outside

    def _Result(
        self, status, x, data: LinearProgramData, counts: dict, y: np.ndarray | None = None
    ) -> LpSolution:
        objective = None if x is None else float(data.c @ x + data.c0)
        optimal = status == "optimal"
        if y is not None and len(y) < data.A.shape[0]:
            # Rows `separate` added that x does not violate: their dual is 0.
            y = np.concatenate([y, np.zeros(data.A.shape[0] - len(y))])
        return LpSolution(
            status,
            x if optimal else None,
            objective if optimal else None,
            counts["solves"],
            counts["separations"],
            int(self._in_set.sum()),
            y if optimal else None,
        )

    def _SolveRestricted(
        self,
        data: LinearProgramData,
        cost: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        sign: np.ndarray | None,
        art_cost: float | None,
        whole: bool = False,
    ) -> _Restricted:
        """Clp on the working set's columns (every column with `whole`), and unless `sign` is
        None an artificial column of cost art_cost on each row with sign != 0."""
        m, n = data.A.shape
        # Columns held at 0 by their bounds are left out.
        cols = np.flatnonzero(((ub != lb) | (lb != 0.0)) & (True if whole else self._in_set))
        sub = self._matrices.Columns(cols)
        art_rows = np.zeros(0, dtype=np.int64) if sign is None else np.flatnonzero(sign)
        n_art = len(art_rows)
        # Rows that cannot bind over the columns' bounds (and have no artificial) are left out.
        a, lo, hi = sub.data, lb[cols][sub.indices], ub[cols][sub.indices]
        row = np.repeat(np.arange(m), np.diff(sub.indptr))
        top = np.where(a == 0.0, 0.0, a * np.where(a > 0.0, hi, lo))
        bottom = np.where(a == 0.0, 0.0, a * np.where(a > 0.0, lo, hi))
        top = np.bincount(row, top, minlength=m)
        bottom = np.bincount(row, bottom, minlength=m)
        binds = (top > data.row_ub) | (bottom < data.row_lb)
        binds[art_rows] = True
        rows = np.flatnonzero(binds)
        sub = sub[rows]
        if n_art:
            position = np.searchsorted(rows, art_rows)
            art = sp.csr_matrix(
                (sign[art_rows], (position, np.arange(n_art))), shape=(len(rows), n_art)
            )
            sub = sp.hstack([sub, art], format="csr")
        prog = MathematicalProgram()
        x = prog.NewContinuousVariables(len(cols) + n_art, "x")
        prog.AddBoundingBoxConstraint(
            np.concatenate([lb[cols], np.zeros(n_art)]),
            np.concatenate([ub[cols], np.full(n_art, np.inf)]),
            x,
        )
        prog.AddLinearCost(np.concatenate([cost[cols], np.full(n_art, art_cost or 0.0)]), 0.0, x)
        bindings = AddSparseRowBlocks(prog, sub, data.row_lb[rows], data.row_ub[rows], x)
        result = self.solver.Solve(prog)
        if not result.is_success():
            infeasible = "Infeasible" in str(result.get_solution_result())
            return _Restricted("infeasible" if infeasible else "error", None, 0.0, None)
        values = result.GetSolution(x)
        full = np.zeros(n)
        full[cols] = values[: len(cols)]
        y = np.zeros(m)
        for start, end, binding in bindings:
            y[rows[start:end]] = result.GetDualSolution(binding)
        return _Restricted("optimal", full, float(np.sum(values[len(cols) :])), y)
