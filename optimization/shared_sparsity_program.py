"""The shared-sparsity max-margin program of Eq. 3 as a Drake MathematicalProgram (a convex QP).

For r tasks with rows phi_ij (d,) and labels y_ij in {-1, 1}, per task i: theta_i = S_i + B_i,

    minimise   sum_i 1/2 ||theta_i||^2 + sum_ij c_ij xi_ij + lambda_S ||S||_{1,1}
               + lambda_B ||B||_{1,inf}
    subject to y_ij (theta_i . phi_ij + b_i) >= 1 - xi_ij,  xi_ij >= 0,

with ||S||_{1,1} = sum_ij |S_i^j| and ||B||_{1,inf} = sum_j max_i |B_i^j|; c_ij is the slack
penalty of row j of task i (C, times a class weight). The norms become linear with auxiliary
variables: U >= |S| elementwise (-U <= S <= U) and, per feature j, m_j >= |B_i^j| for every task
i (-m <= B_i <= m), so the cost is sum_i 1/2 ||theta_i||^2 + c . xi + lambda_S sum U
+ lambda_B sum m. theta is its own variable, tied by theta = S + B, so each hinge row touches
only d + 2 variables.

Every constraint family is one matrix-valued call (a scipy.sparse matrix per task for the hinge
rows, one d x d identity cost per task); nothing is added one row per Python call. A negligible
1/2 ORDERING_WEIGHT (sum_j m_j)^2 keeps the solver's sparse factorisation from filling in
across tasks (see `BuildSharedSparsityProgram`): the 39-task, 23k-row single-object problem
solves in ~25 s. The default solver is Clarabel (an interior
point method; `solver` may also be "osqp" or "scs"). This module knows nothing of drake_place.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from pydrake.solvers import (
    ClarabelSolver,
    MathematicalProgram,
    OsqpSolver,
    ScsSolver,
    SolverOptions,
)

# Weight of the ordering aid of `BuildSharedSparsityProgram` (see there).
ORDERING_WEIGHT = 1e-10

SOLVERS = {"clarabel": ClarabelSolver, "osqp": OsqpSolver, "scs": ScsSolver}


class SharedSparsityError(RuntimeError):
    """The solver did not solve the program; the message names the solver and its status."""


@dataclass(frozen=True)
class SharedSparsitySolution:
    S: np.ndarray  # (r, d) self-owned weights.
    B: np.ndarray  # (r, d) shared weights.
    b: np.ndarray  # (r,) biases.
    slack: np.ndarray  # (n,) xi, in the order of the rows given.
    cost: float  # The optimal cost.
    solver: str
    build_s: float  # Seconds to build the program.
    solve_s: float  # Seconds in the solver.

    @property
    def theta(self) -> np.ndarray:
        """(r, d) task weights theta_i = S_i + B_i."""
        return self.S + self.B


def _abs_bound_rows(n: int) -> sp.csc_matrix:
    """[I -I; -I -I]: with variables (v, u), rows v - u <= 0 and -v - u <= 0, i.e. |v| <= u."""
    eye = sp.identity(n, format="csc")
    return sp.vstack([sp.hstack([eye, -eye]), sp.hstack([-eye, -eye])]).tocsc()


def BuildSharedSparsityProgram(
    features: np.ndarray,
    labels: np.ndarray,
    task: np.ndarray,
    n_tasks: int,
    slack_cost: np.ndarray,
    lambda_s: float,
    lambda_b: float,
) -> tuple[MathematicalProgram, dict[str, np.ndarray]]:
    """The program of Eq. 3 and its variables {"theta", "S", "B", "b", "xi", "U", "m"} (U is
    None when lambda_s = 0, m when lambda_s or lambda_b is 0).

    `features` (n, d), `labels` (n,) in {-1, 1}, `task` (n,) in [0, n_tasks), `slack_cost` (n,)
    the penalty c of each row's slack. Every task needs rows of both labels (else its bias is
    unbounded). With lambda_s = 0, B is fixed at 0 (S = theta: independent SVMs); with
    lambda_b = 0 the norm of B has no cost and m is not made."""
    phi = np.asarray(features, dtype=np.float64)
    y = np.asarray(labels, dtype=np.float64)
    task = np.asarray(task, dtype=np.int64)
    n, d = phi.shape
    if y.shape != (n,) or task.shape != (n,) or np.shape(slack_cost) != (n,):
        raise ValueError("BuildSharedSparsityProgram: labels, task, slack_cost must be (n,)")
    if not np.all(np.abs(y) == 1):
        raise ValueError("BuildSharedSparsityProgram: labels must be -1 or 1")
    if lambda_s < 0 or lambda_b < 0:
        raise ValueError("BuildSharedSparsityProgram: lambda_s and lambda_b must be >= 0")
    for i in range(n_tasks):
        if not (np.any(y[task == i] > 0) and np.any(y[task == i] < 0)):
            raise ValueError(f"BuildSharedSparsityProgram: task {i} lacks rows of both labels")
    prog = MathematicalProgram()
    theta = prog.NewContinuousVariables(n_tasks, d, "theta")
    S = prog.NewContinuousVariables(n_tasks, d, "S")
    B = prog.NewContinuousVariables(n_tasks, d, "B")
    b = prog.NewContinuousVariables(n_tasks, "b")
    xi = prog.NewContinuousVariables(n, "xi")
    rd = n_tasks * d
    # Costs: sum_i 1/2 ||theta_i||^2 (one d x d identity per task: a dense rd x rd one would
    # be huge) and the slacks.
    for i in range(n_tasks):
        prog.AddQuadraticCost(Q=np.eye(d), b=np.zeros(d), vars=theta[i], is_convex=True)
    prog.AddLinearCost(np.asarray(slack_cost, dtype=np.float64), 0.0, xi)
    # theta = S + B.
    eye = sp.identity(rd, format="csc")
    prog.AddLinearEqualityConstraint(
        sp.hstack([eye, -eye, -eye]).tocsc(),
        np.zeros(rd),
        np.concatenate([theta.ravel(), S.ravel(), B.ravel()]),
    )
    U = m = None
    if lambda_s == 0:
        # Unpenalised S takes all of theta; B = 0 keeps the split unique.
        prog.AddBoundingBoxConstraint(0.0, 0.0, B.ravel())
    else:
        # lambda_S sum U with |S| <= U elementwise.
        U = prog.NewContinuousVariables(n_tasks, d, "U")
        prog.AddLinearCost(np.full(rd, float(lambda_s)), 0.0, U.ravel())
        prog.AddLinearConstraint(
            _abs_bound_rows(rd),
            np.full(2 * rd, -np.inf),
            np.zeros(2 * rd),
            np.concatenate([S.ravel(), U.ravel()]),
        )
    if lambda_s > 0 and lambda_b > 0:
        # lambda_B sum m with |B_i^j| <= m_j for every task i: [I, -(1_r kron I_d)] over
        # (B, m), and its mirror.
        m = prog.NewContinuousVariables(d, "m")
        prog.AddLinearCost(np.full(d, float(lambda_b)), 0.0, m)
        tile = sp.kron(np.ones((n_tasks, 1)), sp.identity(d)).tocsc()
        abs_b = sp.vstack([sp.hstack([eye, -tile]), sp.hstack([-eye, -tile])]).tocsc()
        prog.AddLinearConstraint(
            abs_b, np.full(2 * rd, -np.inf), np.zeros(2 * rd), np.concatenate([B.ravel(), m])
        )
        # An ordering aid, not a model term: 1/2 ORDERING_WEIGHT (sum_j m_j)^2 makes m one
        # clique of the KKT matrix, so that the solver's minimum-degree ordering eliminates
        # every task's block before m (m is the separator between tasks). Without it, m goes
        # first and the factor fills in across all tasks: 20 tasks x 100 rows took 161 s
        # instead of 10 s, growing as r^3. Its cost is below the solver's tolerance.
        prog.AddQuadraticCost(
            Q=np.full((d, d), ORDERING_WEIGHT), b=np.zeros(d), vars=m, is_convex=True
        )
    prog.AddBoundingBoxConstraint(0.0, np.inf, xi)
    # Hinge rows, one sparse matrix per task: y (phi . theta_i + b_i) + xi >= 1.
    for i in range(n_tasks):
        rows = np.flatnonzero(task == i)
        A = sp.hstack(
            [
                sp.csc_matrix(y[rows, None] * phi[rows]),
                sp.csc_matrix(y[rows, None]),
                sp.identity(len(rows), format="csc"),
            ]
        ).tocsc()
        prog.AddLinearConstraint(
            A,
            np.ones(len(rows)),
            np.full(len(rows), np.inf),
            np.concatenate([theta[i], [b[i]], xi[rows]]),
        )
    return prog, {"theta": theta, "S": S, "B": B, "b": b, "xi": xi, "U": U, "m": m}


def SolveSharedSparsity(
    features: np.ndarray,
    labels: np.ndarray,
    task: np.ndarray,
    n_tasks: int,
    slack_cost: np.ndarray,
    lambda_s: float,
    lambda_b: float,
    *,
    solver: str = "clarabel",
    tolerance: float = 1e-8,
) -> SharedSparsitySolution:
    """Builds and solves Eq. 3 (see `BuildSharedSparsityProgram`); raises SharedSparsityError
    when the solver fails."""
    if solver not in SOLVERS:
        raise ValueError(f"solver '{solver}': expected one of {', '.join(SOLVERS)}")
    start = time.perf_counter()
    prog, v = BuildSharedSparsityProgram(
        features, labels, task, n_tasks, slack_cost, lambda_s, lambda_b
    )
    built = time.perf_counter()
    engine = SOLVERS[solver]()
    if not engine.available() or not engine.enabled():
        raise SharedSparsityError(f"solver '{solver}' is not available in this Drake")
    options = SolverOptions()
    if solver == "clarabel":
        for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            options.SetOption(engine.id(), name, tolerance)
    elif solver == "osqp":
        options.SetOption(engine.id(), "eps_abs", tolerance)
        options.SetOption(engine.id(), "eps_rel", tolerance)
        options.SetOption(engine.id(), "max_iter", 200000)
    else:
        options.SetOption(engine.id(), "eps_abs", tolerance)
        options.SetOption(engine.id(), "eps_rel", tolerance)
    result = engine.Solve(prog, None, options)
    solved = time.perf_counter()
    almost = solver == "clarabel" and result.get_solver_details().status == "AlmostSolved"
    if not result.is_success() and not almost:  # Clarabel's reduced accuracy is still fine.
        raise SharedSparsityError(
            f"shared-sparsity program: {solver} failed ({result.get_solution_result().name})"
        )
    return SharedSparsitySolution(
        S=result.GetSolution(v["S"]),
        B=result.GetSolution(v["B"]),
        b=np.atleast_1d(result.GetSolution(v["b"])),
        slack=result.GetSolution(v["xi"]),
        cost=float(result.get_optimal_cost()),
        solver=solver,
        build_s=built - start,
        solve_s=solved - built,
    )
