"""Solving the placement program: the LP relaxation with rounding (the paper's method), the exact
integer program with HiGHS, or Drake's MixedIntegerBranchAndBound (for small instances).

Each solver re-solves while `PlacementProgram.SeparateOverlaps` adds pair rows the solution
violates (thin footprint overlaps no lattice clique catches), so what it returns satisfies every
constraint of Eq. 14-18.

When no plan places every object, a `PlacementInfeasibleError` names the objects that the best
partial plan leaves out (found by solving the program with `allow_unplaced` and a penalty larger
than any gain); `allow_unplaced=True` returns that partial plan instead.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClpSolver, MixedIntegerBranchAndBound, SolutionResult

from optimization.candidate_pruning import PruneCandidates
from optimization.column_generation import ColumnGenerationLp
from optimization.milp_translation import MilpResult, SolveMilp
from optimization.placement_problem import PlacementProblem
from optimization.placement_program import BuildPlacementProgram, PlacementProgram, ProgramOptions
from optimization.plan import PlacedObject, PlacementInfeasibleError, Plan
from optimization.polish import PolishPlan
from optimization.rounding import RoundLpSolution

SOLVERS = ("lp", "exact", "bnb")
INTEGRALITY_TOLERANCE = 1e-6


# Candidates per object in the LP's first working set (see SolveRelaxationClp).
INITIAL_COLUMNS_PER_OBJECT = 5


@dataclass(frozen=True, eq=False)
class RelaxationSolution:
    """The LP relaxation's optimum (after separation)."""

    x: np.ndarray | None  # None if infeasible
    objective: float | None  # maximised objective
    solves: int  # Clp solves (restricted LPs of the column generation)
    seconds: float
    separations: int = 0  # separation rounds that found violated pair rows
    # The column generation's working set at the end (variable indices), to start rounding from.
    columns: np.ndarray | None = None
    # Row duals of the optimum (program.LinearData()'s rows; reduced costs c - A'y), or None.
    duals: np.ndarray | None = None

    @property
    def integral(self) -> bool:
        return self.x is not None and bool(
            np.all(np.minimum(self.x, 1.0 - self.x) <= INTEGRALITY_TOLERANCE)
        )


def SolveRelaxationClp(program: PlacementProgram) -> RelaxationSolution:
    """Solves the relaxed program with Clp (Drake's ClpSolver) by column generation
    (optimization.column_generation: the optimum of one Clp solve of the whole program),
    separating pair rows on the way. The first working set is each object's
    INITIAL_COLUMNS_PER_OBJECT best candidates."""
    if not program.options.relaxed:
        raise ValueError("SolveRelaxationClp needs a program built with relaxed=True")
    start = time.perf_counter()
    lp = ColumnGenerationLp(np.flatnonzero(program.TopCandidates(INITIAL_COLUMNS_PER_OBJECT)))
    solution = lp.Solve(program.LinearData, separate=program.SeparateOverlaps)
    x = None if solution.x is None else np.clip(solution.x, 0.0, 1.0)
    return RelaxationSolution(
        x,
        None if x is None else program.Objective(x),
        solution.clp_solves,
        time.perf_counter() - start,
        solution.separations,
        lp.columns,
        solution.y,
    )


def SolveHighs(
    program: PlacementProgram, relax: bool = False, time_limit_s: float | None = None
) -> tuple[MilpResult, int]:
    """Solves the program (its LP relaxation with relax=True) with HiGHS through the generic
    translation, re-solving after separation; `time_limit_s` bounds all solves together. Returns
    HiGHS' last result and the solve count. If time runs out while the last solution still
    violates a lazily separated row, the result has status "limit" and no x."""
    solves, start = 0, time.perf_counter()
    while True:
        solves += 1
        remaining = None
        if time_limit_s is not None:
            remaining = max(time_limit_s - (time.perf_counter() - start), 1e-3)
        result = SolveMilp(program.LinearData(), relax=relax, time_limit_s=remaining)
        if result.x is None or program.SeparateOverlaps(result.x) == 0:
            return result, solves
        if time_limit_s is not None and time.perf_counter() - start >= time_limit_s:
            return dataclasses.replace(result, status="limit", x=None, objective=None), solves


def IntegerNonOverlapMode(
    problem: PlacementProblem, options: ProgramOptions, max_pair_tests: float = 2e7
) -> str:
    """How integer solves write Eq. 17: with `non_overlap="cliques"`, the pairs no clique holds
    are enumerated up front ("cliques+pairs", one HiGHS solve instead of one per separation
    round) unless that means more than `max_pair_tests` candidate pairs to test (sum over areas
    of n_r^2 / 2), when they stay lazy ("cliques")."""
    if options.non_overlap != "cliques":
        return options.non_overlap
    rows = PruneCandidates(problem, options.top_k).direct_rows
    per_area = np.bincount(problem.direct.area_index[rows], minlength=len(problem.areas))
    return (
        "cliques+pairs"
        if float(np.sum(per_area.astype(float) ** 2) / 2) <= max_pair_tests
        else "cliques"
    )


def SolveBranchAndBound(program: PlacementProgram) -> tuple[np.ndarray | None, int]:
    """Solves the binary program with Drake's MixedIntegerBranchAndBound (Clp at the nodes), for
    small instances. Returns x (None if infeasible) and the solve count."""
    solves = 0
    while True:
        solves += 1
        bnb = MixedIntegerBranchAndBound(program.prog, ClpSolver.id())
        if bnb.Solve() != SolutionResult.kSolutionFound:
            return None, solves
        x = np.rint(bnb.GetSolution(program.variables))
        if program.SeparateOverlaps(x) == 0:
            return x, solves


def DecodePlan(program: PlacementProgram, x: np.ndarray, **bookkeeping) -> Plan:
    """The plan that a 0/1 solution x (aligned with program.variables) describes."""
    problem = program.problem
    nt, ns = len(program.t), len(program.s)
    chosen: dict[int, PlacedObject] = {}
    d, s = program.direct, program.stacked
    for c in np.flatnonzero(x[:nt] > 0.5):
        chosen[int(d.object_index[c])] = PlacedObject(
            object=problem.objects[d.object_index[c]].name,
            base=problem.areas[d.area_index[c]].name,
            base_kind="area",
            configuration=int(d.configuration[c]),
            location=int(d.location[c]),
            candidate=int(program.pruned.direct_rows[c]),
            weight=float(d.weight[c]),
        )
    for c in np.flatnonzero(x[nt : nt + ns] > 0.5):
        chosen[int(s.object_index[c])] = PlacedObject(
            object=problem.objects[s.object_index[c]].name,
            base=problem.objects[s.base_object[c]].name,
            base_kind="object",
            configuration=int(s.configuration[c]),
            location=int(s.location[c]),
            candidate=int(program.pruned.stacked_rows[c]),
            weight=float(s.weight[c]),
            base_configuration=int(s.base_configuration[c]),
        )
    placements = tuple(chosen[i] for i in sorted(chosen))
    unplaced = tuple(o.name for i, o in enumerate(problem.objects) if i not in chosen)
    return Plan(
        placements=placements,
        unplaced=unplaced,
        objective=program.Objective(x),
        num_variables=program.num_variables,
        num_constraints=program.num_constraints,
        **bookkeeping,
    )


def _gap(lp_bound: float | None, objective: float) -> float | None:
    if lp_bound is None:
        return None
    return max(lp_bound - objective, 0.0) / max(1.0, abs(lp_bound))


def _infeasible(problem: PlacementProblem, options: ProgramOptions) -> PlacementInfeasibleError:
    """The error for a problem no plan covers, naming what the best partial plan leaves out."""
    weights = np.abs(np.concatenate([problem.direct.weight, problem.stacked.weight, [0.0]]))
    penalty = 1.0 + 2.0 * len(problem.objects) * float(weights.max())
    partial_options = dataclasses.replace(
        options, relaxed=False, allow_unplaced=True, unplaced_penalty=penalty
    )
    program = BuildPlacementProgram(problem, partial_options)
    result, _ = SolveHighs(program)
    if result.x is None:
        return PlacementInfeasibleError(f"no plan places all objects ({result.message})")
    plan = DecodePlan(program, np.rint(result.x))
    n = len(problem.objects)
    return PlacementInfeasibleError(
        f"cannot place all {n} objects under the constraints (Eq. 14-18, top_k="
        f"{options.top_k}): at most {n - len(plan.unplaced)} fit together; the best partial plan "
        f"leaves {list(plan.unplaced)} unplaced. Pass allow_unplaced=True to get that plan.",
        unplaced=plan.unplaced,
    )


def _solve_lp(problem: PlacementProblem, options: ProgramOptions, settings: dict) -> Plan:
    program = BuildPlacementProgram(problem, dataclasses.replace(options, relaxed=True))
    start = time.perf_counter()
    lp = SolveRelaxationClp(program)
    if lp.x is None:
        raise _infeasible(problem, options)
    notes = [
        f"LP: {lp.solves} Clp solves of restricted LPs (column generation), "
        f"{lp.separations} separation rounds, {lp.seconds:.3f} s"
    ]
    x, rounded_objective = (np.rint(lp.x), None) if lp.integral else (None, None)
    if not lp.integral:
        rounded = RoundLpSolution(
            program.prog,
            lp.x,
            separate=program.SeparateOverlaps,
            data=program.LinearData,
            columns=lp.columns,
        )
        notes.append(
            f"rounding: {rounded.rounds} rounds, {rounded.lp_solves} LP solves, "
            f"{rounded.seconds:.3f} s" + ("" if rounded.success else f"; failed: {rounded.message}")
        )
        x = rounded.x
        rounded_objective = None if x is None else program.Objective(x)
        if settings["polish"]:
            polish_start = time.perf_counter()
            polished = PolishPlan(
                program, lp.x, x, settings["polish_top_m"], settings["time_limit_s"]
            )
            if polished is not None:
                x = polished
            notes.append(
                f"polish over {settings['polish_top_m']} candidates per object: "
                f"{'none found' if polished is None else f'{program.Objective(polished):.6g}'}, "
                f"{time.perf_counter() - polish_start:.3f} s"
            )
    if x is None:
        # Rounding (and polish) found no feasible plan: fall back on the exact program.
        notes.append("fell back on exact HiGHS")
        plan = _solve_integer(problem, options, "exact", settings)
        return dataclasses.replace(
            plan,
            solver="lp",
            lp_bound=lp.objective,
            lp_integral=False,
            gap=_gap(lp.objective, plan.objective),
            notes=tuple(notes) + plan.notes,
            build_seconds=program.build_seconds + plan.build_seconds,
            solve_seconds=time.perf_counter() - start,
        )
    objective = program.Objective(x)
    return DecodePlan(
        program,
        x,
        lp_bound=lp.objective,
        gap=_gap(lp.objective, objective),
        lp_integral=lp.integral,
        rounded_objective=rounded_objective,
        build_seconds=program.build_seconds,
        solve_seconds=time.perf_counter() - start,
        solver="lp",
        notes=tuple(notes),
    )


def _solve_integer(
    problem: PlacementProblem, options: ProgramOptions, solver: str, settings: dict
) -> Plan:
    non_overlap = IntegerNonOverlapMode(problem, options)
    program = BuildPlacementProgram(
        problem, dataclasses.replace(options, relaxed=False, non_overlap=non_overlap)
    )
    start = time.perf_counter()
    relaxation, _ = SolveHighs(program, relax=True)
    if relaxation.x is None:
        raise _infeasible(problem, options)
    lp_bound = -relaxation.objective
    lp_integral = bool(np.all(np.minimum(relaxation.x, 1 - relaxation.x) <= INTEGRALITY_TOLERANCE))
    notes = []
    if solver == "exact":
        result, solves = SolveHighs(program, time_limit_s=settings["time_limit_s"])
        if result.x is None and result.status == "limit":
            raise RuntimeError(
                f"HiGHS found no plan within time_limit_s={settings['time_limit_s']} "
                f"({result.message})"
            )
        if result.x is None:
            raise _infeasible(problem, options)
        x = np.rint(result.x)
        notes.append(f"HiGHS solves (with separation): {solves}; status {result.status}")
    else:
        x, solves = SolveBranchAndBound(program)
        if x is None:
            raise _infeasible(problem, options)
        notes.append(f"branch-and-bound solves (with separation): {solves}")
    objective = program.Objective(x)
    return DecodePlan(
        program,
        x,
        lp_bound=lp_bound,
        gap=_gap(lp_bound, objective),
        lp_integral=lp_integral,
        build_seconds=program.build_seconds,
        solve_seconds=time.perf_counter() - start,
        solver=solver,
        notes=tuple(notes),
    )


def SolvePlacement(
    problem: PlacementProblem,
    solver: str = "lp",
    top_k: int | None = 10,
    allow_unplaced: bool = False,
    unplaced_penalty: float = 100.0,
    non_overlap: str = "cliques",
    lattice_spacing_m: float = 0.05,
    polish: bool = True,
    polish_top_m: int = 10,
    time_limit_s: float | None = None,
) -> Plan:
    """Chooses one placement per object maximising the total log-potential under Eq. 14-18.

    solver: "lp" (LP relaxation with Clp, rounding, then with `polish` the restricted exact solve
    of optimization.polish; the paper's method), "exact" (the integer program with HiGHS) or "bnb"
    (Drake's MixedIntegerBranchAndBound; small instances only).
    top_k: candidates kept per (object, base) pair (None: all). allow_unplaced: "at most once"
    instead of full coverage, paying unplaced_penalty per unplaced object. non_overlap and
    lattice_spacing_m: how Eq. 17 is written (see ProgramOptions). time_limit_s bounds each HiGHS
    solve (the plan may then not be optimal; see Plan.notes).
    Raises PlacementInfeasibleError (a ValueError) naming the objects that cannot be placed."""
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    if polish_top_m < 1:
        raise ValueError(f"polish_top_m must be >= 1, got {polish_top_m}")
    options = ProgramOptions(
        top_k=top_k,
        allow_unplaced=allow_unplaced,
        unplaced_penalty=unplaced_penalty,
        non_overlap=non_overlap,
        lattice_spacing_m=lattice_spacing_m,
    )
    settings = {"polish": polish, "polish_top_m": polish_top_m, "time_limit_s": time_limit_s}
    if solver == "lp":
        return _solve_lp(problem, options, settings)
    return _solve_integer(problem, options, solver, settings)
