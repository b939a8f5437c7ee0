"""From an LP relaxation's solution to a feasible 0/1 solution (LP-guided diving).

Works on any linear MathematicalProgram whose variables are continuous in [0, 1] (the relaxation of
a binary program), with x in the order of `prog.decision_variables()`. Each round:

1. every variable the LP put at 1 is fixed to 1 (lower bound 1);
2. the fractional variables, by decreasing LP value (ties: better cost first), are accepted
   greedily while every constraint row stays within its upper bound counting only the variables
   fixed or accepted so far (so an object on top of another waits until its base is fixed, and two
   candidates sharing a row are never both accepted); equality rows are treated as <= here;
3. the accepted variables are fixed to 1 and the LP is solved again over the rest. If that LP is
   infeasible, only the first accepted variable is fixed; if even that is infeasible, it is fixed
   to 0 instead.

The rounds stop when the LP solution is integral: it then satisfies every row exactly (it is an LP
solution) and is a feasible 0/1 point. `separate(x)` is an optional callback for lazily added rows
(it adds the rows x violates to the program and returns how many); it is called on every LP
solution and on every accepted set, so the result also satisfies the lazy rows. (It may add rows
x does not violate yet; it returns only the number x violates.)

The LP re-solves are Clp solves by column generation (optimization.column_generation: the same
optimum as Clp on the whole program, over a working set of columns that grows from `columns` and
is kept from one re-solve to the next).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import MathematicalProgram

from optimization.column_generation import ColumnGenerationLp
from optimization.milp_translation import LinearProgramData, TranslateLinearProgram

Separator = Callable[[np.ndarray], int]
DataSource = Callable[[], LinearProgramData]


@dataclass(frozen=True, eq=False)
class RoundingResult:
    """The rounded solution and how it was found."""

    # 0/1 solution in the order of prog.decision_variables(); None if rounding failed.
    x: np.ndarray | None
    success: bool
    rounds: int
    lp_solves: int
    seconds: float
    message: str = ""


class _Diver:
    """The LP re-solves of one rounding run: the program's matrices with bounds over all
    variables, solved with Clp by column generation (optimization.column_generation)."""

    def __init__(
        self,
        prog: MathematicalProgram,
        separate: Separator | None,
        data: DataSource | None,
        columns: np.ndarray | None,
    ) -> None:
        self.prog = prog
        self.separate = separate
        self._source = data
        self._data: LinearProgramData | None = None
        self._translated_constraints = -1
        integral = self.data.integrality != 0
        if np.any(integral):
            names = [v.get_name() for v in self.data.variables[integral][:3]]
            raise ValueError(
                f"RoundLpSolution needs the relaxed (continuous) program; {names} are not"
            )
        self.lp = ColumnGenerationLp(columns)
        self.lp_solves = 0

    @property
    def data(self) -> LinearProgramData:
        """The program's matrices: from the `data` callable if given, else translated from prog
        (again whenever `separate` added rows)."""
        if self._source is not None:
            return self._source()
        count = len(self.prog.GetAllConstraints())
        if self._data is None or count != self._translated_constraints:
            self._data = TranslateLinearProgram(self.prog)
            self._translated_constraints = count
        return self._data

    def Solve(self, lb: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
        """LP with these variable bounds (intersected with the program's), with `separate`'s
        rows; None if infeasible."""
        self.lp_solves += 1
        data = self.data
        result = self.lp.Solve(
            lambda: self.data,
            np.maximum(data.var_lb, lb),
            np.minimum(data.var_ub, ub),
            separate=self.separate,
        )
        return None if not result.success else np.clip(result.x, 0.0, 1.0)


def _greedy(data: LinearProgramData, fixed: np.ndarray, candidates: np.ndarray) -> list[int]:
    """Candidates (in order) accepted while every row stays within its upper bound, counting the
    `fixed` (0/1) variables and those accepted before."""
    A = data.A.tocsc()
    activity = data.A @ fixed
    ub = data.row_ub + 1e-9
    accepted = []
    for v in candidates:
        rows = A.indices[A.indptr[v] : A.indptr[v + 1]]
        values = A.data[A.indptr[v] : A.indptr[v + 1]]
        if np.all(activity[rows] + values <= ub[rows]):
            activity[rows] += values
            accepted.append(int(v))
    return accepted


def RoundLpSolution(
    prog: MathematicalProgram,
    x_lp: np.ndarray,
    separate: Separator | None = None,
    max_rounds: int = 200,
    integrality_tolerance: float = 1e-6,
    max_fixed_per_round: int | None = None,
    data: DataSource | None = None,
    columns: np.ndarray | None = None,
) -> RoundingResult:
    """Rounds the LP solution `x_lp` of the relaxed program `prog` (see the module docstring).
    `prog` is not changed (apart from rows `separate` adds, which stay valid).

    `data`: a callable returning prog's matrices (as TranslateLinearProgram(prog) would, rows
    `separate` added included), for programs that keep them; None translates prog. `columns`: the
    variables the LP re-solves start their column generation from (e.g. the relaxation's working
    set; None: x_lp's support)."""
    start = time.perf_counter()
    x_lp = np.asarray(x_lp, dtype=np.float64)
    if columns is None:
        columns = np.flatnonzero(x_lp > integrality_tolerance)
    diver = _Diver(prog, separate, data, columns)
    return _round(diver, x_lp, max_rounds, integrality_tolerance, max_fixed_per_round, start)


def _round(
    diver: _Diver, x: np.ndarray, max_rounds: int, tol: float, batch: int | None, start: float
):
    n = len(x)
    lb, ub = np.zeros(n), np.ones(n)
    for round_index in range(1, max_rounds + 1):
        fractional = np.flatnonzero((x > tol) & (x < 1.0 - tol) & (ub > 0))
        if len(fractional) == 0:
            x_int = np.rint(x)
            if diver.separate is not None and diver.separate(x_int) > 0:
                x = diver.Solve(lb, ub)
                if x is None:
                    return _failed(diver, round_index, start, "LP infeasible after separation")
                continue
            return RoundingResult(
                x_int, True, round_index, diver.lp_solves, time.perf_counter() - start
            )
        lb[x >= 1.0 - tol] = 1.0
        order = fractional[np.lexsort((diver.data.c[fractional], -x[fractional]))]
        accepted = _accept(diver, lb, order)[:batch]
        x_next = None
        if accepted:
            trial = lb.copy()
            trial[accepted] = 1.0
            x_next = diver.Solve(trial, ub)
            if x_next is None and len(accepted) > 1:
                trial = lb.copy()
                trial[accepted[0]] = 1.0
                x_next = diver.Solve(trial, ub)
            if x_next is not None:
                lb = trial
        if x_next is None:
            ub[accepted[0] if accepted else order[0]] = 0.0
            x_next = diver.Solve(lb, ub)
            if x_next is None:
                return _failed(diver, round_index, start, "no feasible fixing found")
        x = x_next
    return _failed(diver, max_rounds, start, f"not integral after {max_rounds} rounds")


def _accept(diver: _Diver, lb: np.ndarray, order: np.ndarray) -> list[int]:
    """Greedy acceptance, redone while `separate` finds the accepted set violating a lazy row."""
    while True:
        accepted = _greedy(diver.data, lb, order)
        if diver.separate is None or not accepted:
            return accepted
        trial = lb.copy()
        trial[accepted] = 1.0
        if diver.separate(trial) == 0:
            return accepted


def _failed(diver: _Diver, rounds: int, start: float, message: str) -> RoundingResult:
    return RoundingResult(
        None, False, rounds, diver.lp_solves, time.perf_counter() - start, message
    )
