"""Any linear MathematicalProgram (binary, integer and continuous variables) to HiGHS.

`TranslateLinearProgram` reads the program's linear costs, linear (in)equality constraints and
bounding boxes into matrices, min c'x + c0 s.t. row_lb <= A x <= row_ub, var_lb <= x <= var_ub,
with x in the order of `prog.decision_variables()`. Binary variables become integer variables with
bounds intersected with [0, 1]. Anything else (quadratic costs, cones, generic constraints) is
refused with a ValueError naming it.

`SolveMilp` solves that with HiGHS through `scipy.optimize.milp` (highspy is not installed in
this environment; scipy ships HiGHS). `relax=True` drops integrality: the LP relaxation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from pydrake.solvers import MathematicalProgram
from pydrake.symbolic import Variable
from scipy.optimize import Bounds, LinearConstraint, milp


@dataclass(frozen=True, eq=False)
class LinearProgramData:
    """min c'x + c0  s.t.  row_lb <= A x <= row_ub,  var_lb <= x <= var_ub,  x_i integer where
    integrality_i = 1."""

    c: np.ndarray
    c0: float
    A: sp.csr_matrix
    row_lb: np.ndarray
    row_ub: np.ndarray
    var_lb: np.ndarray
    var_ub: np.ndarray
    integrality: np.ndarray
    variables: np.ndarray  # the program's decision variables, in column order


@dataclass(frozen=True, eq=False)
class MilpResult:
    """What HiGHS returned, in the program's own (minimising) terms."""

    # "optimal", "infeasible", "unbounded", "limit" (time or node limit) or "error".
    status: str
    # Solution in the order of prog.decision_variables() (None if there is none).
    x: np.ndarray | None
    # c'x + c0 at x, i.e. the program's optimal cost (None if there is no x).
    objective: float | None
    message: str
    solve_seconds: float
    # HiGHS' final relative MIP gap and dual bound (a bound on the optimal cost); None if not
    # reported (LPs).
    mip_gap: float | None = None
    dual_bound: float | None = None

    @property
    def success(self) -> bool:
        return self.status == "optimal"


_SUPPORTED_COSTS = ("linear_costs",)
_SUPPORTED_CONSTRAINTS = (
    "linear_constraints",
    "linear_equality_constraints",
    "bounding_box_constraints",
)


def _unsupported(prog: MathematicalProgram) -> list[str]:
    names = []
    n_costs = sum(len(getattr(prog, name)()) for name in _SUPPORTED_COSTS)
    if len(prog.GetAllCosts()) != n_costs:
        kinds = {type(b.evaluator()).__name__ for b in prog.GetAllCosts()} - {"LinearCost"}
        names += [f"cost {k}" for k in sorted(kinds)]
    n_constraints = sum(len(getattr(prog, name)()) for name in _SUPPORTED_CONSTRAINTS)
    if len(prog.GetAllConstraints()) != n_constraints:
        supported = {"LinearConstraint", "LinearEqualityConstraint", "BoundingBoxConstraint"}
        kinds = {type(b.evaluator()).__name__ for b in prog.GetAllConstraints()} - supported
        names += [f"constraint {k}" for k in sorted(kinds)]
    return names


def _columns(prog: MathematicalProgram, binding) -> np.ndarray:
    return np.asarray(prog.FindDecisionVariableIndices(binding.variables()), dtype=np.int64)


def TranslateLinearProgram(prog: MathematicalProgram) -> LinearProgramData:
    """Reads a linear MathematicalProgram into matrices (see the module docstring)."""
    unsupported = _unsupported(prog)
    if unsupported:
        raise ValueError(f"only linear programs translate to HiGHS; this one has {unsupported}")
    variables = prog.decision_variables()
    n = len(variables)
    integrality = np.zeros(n, dtype=np.int64)
    var_lb, var_ub = np.full(n, -np.inf), np.full(n, np.inf)
    for k, v in enumerate(variables):
        kind = v.get_type()
        if kind == Variable.Type.BINARY:
            integrality[k], var_lb[k], var_ub[k] = 1, 0.0, 1.0
        elif kind == Variable.Type.INTEGER:
            integrality[k] = 1
        elif kind != Variable.Type.CONTINUOUS:
            raise ValueError(f"variable {v.get_name()} has unsupported type {kind}")
    c, c0 = np.zeros(n), 0.0
    for binding in prog.linear_costs():
        np.add.at(c, _columns(prog, binding), binding.evaluator().a())
        c0 += binding.evaluator().b()
    for binding in prog.bounding_box_constraints():
        cols = _columns(prog, binding)
        var_lb[cols] = np.maximum(var_lb[cols], binding.evaluator().lower_bound())
        var_ub[cols] = np.minimum(var_ub[cols], binding.evaluator().upper_bound())
    blocks, lbs, ubs = [], [], []
    for binding in [*prog.linear_constraints(), *prog.linear_equality_constraints()]:
        local = binding.evaluator().get_sparse_A().tocoo()
        cols = _columns(prog, binding)
        blocks.append(
            sp.csr_matrix((local.data, (local.row, cols[local.col])), shape=(local.shape[0], n))
        )
        lbs.append(binding.evaluator().lower_bound())
        ubs.append(binding.evaluator().upper_bound())
    A = sp.vstack(blocks, format="csr") if blocks else sp.csr_matrix((0, n))
    return LinearProgramData(
        c=c,
        c0=float(c0),
        A=A,
        row_lb=np.concatenate(lbs) if lbs else np.zeros(0),
        row_ub=np.concatenate(ubs) if ubs else np.zeros(0),
        var_lb=var_lb,
        var_ub=var_ub,
        integrality=integrality,
        variables=variables,
    )


_STATUS = {0: "optimal", 1: "limit", 2: "infeasible", 3: "unbounded", 4: "error"}


def SolveMilp(
    program: MathematicalProgram | LinearProgramData,
    relax: bool = False,
    time_limit_s: float | None = None,
    mip_rel_gap: float = 1e-9,
) -> MilpResult:
    """Solves a linear MathematicalProgram (or its translation) with HiGHS via scipy.optimize.milp.
    `mip_rel_gap` is HiGHS' relative optimality tolerance (its default 1e-4 is not "exact")."""
    data = program if isinstance(program, LinearProgramData) else TranslateLinearProgram(program)
    options: dict = {"disp": False, "mip_rel_gap": mip_rel_gap, "presolve": True}
    if time_limit_s is not None:
        options["time_limit"] = float(time_limit_s)
    constraints = []
    if data.A.shape[0]:
        constraints.append(LinearConstraint(data.A, data.row_lb, data.row_ub))
    start = time.perf_counter()
    result = milp(
        c=data.c,
        integrality=np.zeros_like(data.integrality) if relax else data.integrality,
        bounds=Bounds(data.var_lb, data.var_ub),
        constraints=constraints,
        options=options,
    )
    seconds = time.perf_counter() - start
    status = _STATUS.get(result.status, "error")
    x = None if result.x is None else np.asarray(result.x, dtype=np.float64)
    objective = None if x is None else float(data.c @ x + data.c0)
    gap = getattr(result, "mip_gap", None)
    bound = getattr(result, "mip_dual_bound", None)
    return MilpResult(
        status=status,
        x=x,
        objective=objective,
        message=str(result.message),
        solve_seconds=seconds,
        mip_gap=None if gap is None else float(gap),
        dual_bound=None if bound is None else float(bound),
    )
