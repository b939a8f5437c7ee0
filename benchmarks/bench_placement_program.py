"""Placement ILP benchmarks (Sec. VII-D): build and LP time, rounding quality against the exact
optimum, the exact HiGHS time, the effect of top-K pruning, and a scale series.

All on seeded synthetic problems (optimization.synthetic): apt-1 scale is 51 objects, 13 areas,
24 configurations, a location per 10 cm x 10 cm, every candidate before pruning. The process is
pinned to one CPU while it measures (the target is "on one core").

Rows and baselines:
- `placement_build[apt_1]` (s): pruning + conflicts + building the program; baseline 1.0 s.
- `placement_lp_build_solve[apt_1]` (s): build + Clp LP relaxation (with separation); baseline
  2.0 s, the issue's target.
- `placement_rounding[apt_1]` (s): rounding + polish; baseline the build + LP time.
- `placement_rounding_gap[apt_1]` (%): (exact - LP method) / |exact| with polish; baseline 1 %,
  the target. `..._unpolished` is the same for the rounding alone.
- `placement_exact_highs[apt_1]` (s): the integer program with HiGHS; baseline the whole LP
  method's time (ratio: how much slower exact is).
- `placement_lp_build_solve_pairs[apt_1]` (s): the paper's one-row-per-pair formulation;
  baseline the clique formulation's time.
- `placement_variables/constraints/lp_integral[apt_1]`: sizes (baseline None).
- `placement_top_k_objective[apt_1,K=k]` (%): the LP method's objective and the LP bound at
  top-K = k, relative to K = 40.
- `placement_scale_*[n=N]`: the same measurements for N = 10, 25, 50, 100, 200 objects with
  round(13 N / 51) areas (at most 300 sampled candidates per object-area pair for memory); the
  exact solve is capped at `SCALE_EXACT_LIMIT_S` and its row says whether it proved optimality;
  `placement_scale_gap_to_bound` compares with HiGHS' dual bound (valid even when not optimal).
  Where enumerating every overlapping pair would be too large (n = 200), the exact solve keeps
  them lazy (`IntegerNonOverlapMode`). The LP method's time is split into `build`, `lp_solve`
  (baseline: one Clp solve of the whole relaxed program per separation round, as
  SolveRelaxationClp did before column generation, measured in the same run; `lp_bound` has that
  solve's bound as baseline) and `rounding` (rounding + polish); `lp_method` is their sum
  (baseline 5 s, the issue's target at n = 200) and `lp_method_cpu` the process CPU time of it
  (baseline the wall time: below 1 when other work shared the core). Every scale row carries its
  `inputs` (problem
  size, seed, caps); benchmarks.run adds the command line and commit.
"""

from __future__ import annotations

import contextlib
import os
import time

import numpy as np
from pydrake.solvers import ClpSolver

from optimization.placement_program import BuildPlacementProgram, ProgramOptions
from optimization.polish import PolishPlan
from optimization.rounding import RoundLpSolution
from optimization.solve_placement import IntegerNonOverlapMode, SolveHighs, SolveRelaxationClp
from optimization.synthetic import MakeApt1Problem, MakeSyntheticProblem

APT1_EXACT_LIMIT_S = 900.0
SCALE_EXACT_LIMIT_S = 300.0
SCALE_SIZES = (10, 25, 50, 100, 200)
TOP_KS = (1, 2, 5, 10, 20, 40)


@contextlib.contextmanager
def _one_core():
    """Pins this process to one CPU for the measurement (Linux; a no-op elsewhere)."""
    if not hasattr(os, "sched_setaffinity"):
        yield
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(before)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def _lp_method(problem, top_k: int = 10, non_overlap: str = "cliques") -> dict:
    """Build, LP, rounding and polish, timed apart (wall clock), and the process CPU time of the
    whole (`cpu_s`: what the wall clock would be with the core to itself)."""
    cpu_start = time.process_time()
    program = BuildPlacementProgram(
        problem, ProgramOptions(top_k=top_k, relaxed=True, non_overlap=non_overlap)
    )
    lp = SolveRelaxationClp(program)
    start = time.perf_counter()
    polish_s = 0.0
    if lp.integral:
        rounded = polished = program.Objective(lp.x.round())
    else:
        result = RoundLpSolution(
            program.prog,
            lp.x,
            separate=program.SeparateOverlaps,
            data=program.LinearData,
            columns=lp.columns,
        )
        rounded = None if result.x is None else program.Objective(result.x)
        polish_start = time.perf_counter()
        x = PolishPlan(program, lp.x, result.x)
        polish_s = time.perf_counter() - polish_start
        polished = None if x is None else program.Objective(x)
    return {
        "build_s": program.build_seconds,
        "lp_s": lp.seconds,
        "round_s": time.perf_counter() - start,
        "polish_s": polish_s,
        "cpu_s": time.process_time() - cpu_start,
        "lp_bound": lp.objective,
        "lp_integral": lp.integral,
        "rounded": rounded,
        "polished": polished,
        "variables": program.num_variables,
        "constraints": program.num_constraints,
    }


def _whole_clp(problem, top_k: int = 10) -> dict:
    """The LP relaxation as SolveRelaxationClp solved it before column generation: Clp on the
    whole relaxed program, again after each separation round."""
    program = BuildPlacementProgram(problem, ProgramOptions(top_k=top_k, relaxed=True))
    solver, variables, solves = ClpSolver(), program.variables, 0
    start = time.perf_counter()
    while True:
        solves += 1
        result = solver.Solve(program.prog)
        x = np.clip(result.GetSolution(variables), 0.0, 1.0)
        if not result.is_success() or program.SeparateOverlaps(x) == 0:
            break
    return {
        "lp_s": time.perf_counter() - start,
        "lp_bound": program.Objective(x) if result.is_success() else None,
        "solves": solves,
    }


def _exact(problem, top_k: int = 10, time_limit_s: float | None = None) -> dict:
    options = ProgramOptions(top_k=top_k)
    mode = IntegerNonOverlapMode(problem, options)
    program = BuildPlacementProgram(problem, ProgramOptions(top_k=top_k, non_overlap=mode))
    start = time.perf_counter()
    result, solves = SolveHighs(program, time_limit_s=time_limit_s)
    return {
        "build_s": program.build_seconds,
        "solve_s": time.perf_counter() - start,
        "objective": None if result.objective is None else -result.objective,
        "bound": None if result.dual_bound is None else -result.dual_bound,
        "status": result.status,
        "mode": mode,
        "solves": solves,
    }


def _gap_percent(exact: float | None, value: float | None) -> float | None:
    """None where either is missing (JSON null)."""
    if exact is None or value is None:
        return None
    return 100.0 * (exact - value) / max(1e-9, abs(exact))


def _number(value: float | None) -> float | None:
    return None if value is None else float(value)


def _row(name, value, unit, baseline=None) -> dict:
    return {"name": name, "value": value, "unit": unit, "baseline": baseline}


def bench_placement_apt1() -> list[dict]:
    problem = MakeApt1Problem(seed=0)
    with _one_core():
        lp = _lp_method(problem)
        pairs = _lp_method(problem, non_overlap="pairs")
        exact = _exact(problem, time_limit_s=APT1_EXACT_LIMIT_S)
    build_lp = lp["build_s"] + lp["lp_s"]
    lp_method = build_lp + lp["round_s"]
    tag = "[apt_1]"
    return [
        _row(f"placement_build{tag}", lp["build_s"], "s", 1.0),
        _row(f"placement_lp_build_solve{tag}", build_lp, "s", 2.0),
        _row(f"placement_rounding{tag}", lp["round_s"], "s", build_lp),
        _row(
            f"placement_rounding_gap{tag}",
            _gap_percent(exact["objective"], lp["polished"]),
            "%",
            1.0,
        ),
        _row(
            f"placement_rounding_gap_unpolished{tag}",
            _gap_percent(exact["objective"], lp["rounded"]),
            "%",
            1.0,
        ),
        _row(f"placement_exact_highs{tag}", exact["solve_s"], "s", lp_method),
        _row(f"placement_exact_optimal{tag}", float(exact["status"] == "optimal"), "bool"),
        _row(f"placement_exact_objective{tag}", _number(exact["objective"]), "log-potential"),
        _row(
            f"placement_lp_objective{tag}",
            _number(lp["polished"]),
            "log-potential",
            exact["objective"],
        ),
        _row(f"placement_lp_bound{tag}", lp["lp_bound"], "log-potential", exact["objective"]),
        _row(f"placement_lp_integral{tag}", float(lp["lp_integral"]), "bool"),
        _row(f"placement_variables{tag}", float(lp["variables"]), "count"),
        _row(f"placement_constraints{tag}", float(lp["constraints"]), "count"),
        _row(
            f"placement_lp_build_solve_pairs{tag}", pairs["build_s"] + pairs["lp_s"], "s", build_lp
        ),
        _row(f"placement_constraints_pairs{tag}", float(pairs["constraints"]), "count"),
    ]


def bench_placement_top_k() -> list[dict]:
    problem = MakeApt1Problem(seed=0)
    with _one_core():
        results = {k: _lp_method(problem, top_k=k) for k in TOP_KS}
    reference = results[max(TOP_KS)]
    rows = []
    for k, r in results.items():
        rows.append(
            _row(
                f"placement_top_k_objective[apt_1,K={k}]",
                100.0 * r["polished"] / reference["polished"],
                "% of K=40",
                100.0,
            )
        )
        rows.append(
            _row(
                f"placement_top_k_lp_bound[apt_1,K={k}]",
                100.0 * r["lp_bound"] / reference["lp_bound"],
                "% of K=40",
                100.0,
            )
        )
        rows.append(
            _row(f"placement_top_k_lp_build_solve[apt_1,K={k}]", r["build_s"] + r["lp_s"], "s", 2.0)
        )
    return rows


def _scale_rows(n: int) -> list[dict]:
    inputs = {
        "n_objects": n,
        "n_areas": max(2, round(13 * n / 51)),
        "seed": n,
        "max_candidates_per_pair": 300,
        "top_k": 10,
        "exact_time_limit_s": SCALE_EXACT_LIMIT_S,
    }
    problem = MakeSyntheticProblem(
        n_objects=n,
        n_areas=inputs["n_areas"],
        seed=inputs["seed"],
        max_candidates_per_pair=inputs["max_candidates_per_pair"],
    )
    with _one_core():
        lp = _lp_method(problem, top_k=inputs["top_k"])
        whole = _whole_clp(problem, top_k=inputs["top_k"])
        exact = _exact(problem, top_k=inputs["top_k"], time_limit_s=SCALE_EXACT_LIMIT_S)
    tag = f"[n={n}]"
    build_lp = lp["build_s"] + lp["lp_s"]
    lp_method = build_lp + lp["round_s"]
    rows = [
        _row(f"placement_scale_variables{tag}", float(lp["variables"]), "count"),
        _row(f"placement_scale_constraints{tag}", float(lp["constraints"]), "count"),
        _row(f"placement_scale_build{tag}", lp["build_s"], "s"),
        _row(f"placement_scale_lp_solve{tag}", lp["lp_s"], "s", whole["lp_s"]),
        _row(f"placement_scale_lp_build_solve{tag}", build_lp, "s", 2.0),
        _row(f"placement_scale_rounding{tag}", lp["round_s"], "s", build_lp),
        _row(f"placement_scale_polish{tag}", lp["polish_s"], "s", lp["round_s"]),
        _row(f"placement_scale_lp_method{tag}", lp_method, "s", 5.0),
        _row(f"placement_scale_lp_method_cpu{tag}", lp["cpu_s"], "s", lp_method),
        _row(f"placement_scale_exact_highs{tag}", exact["solve_s"], "s", lp_method),
        _row(f"placement_scale_exact_optimal{tag}", float(exact["status"] == "optimal"), "bool"),
        _row(
            f"placement_scale_gap{tag}", _gap_percent(exact["objective"], lp["polished"]), "%", 1.0
        ),
        _row(
            f"placement_scale_gap_unpolished{tag}",
            _gap_percent(exact["objective"], lp["rounded"]),
            "%",
            1.0,
        ),
        # Against HiGHS' proven bound: an upper bound on the true gap, also when not optimal.
        _row(
            f"placement_scale_gap_to_bound{tag}",
            _gap_percent(exact["bound"], lp["polished"]),
            "%",
            1.0,
        ),
        _row(f"placement_scale_lp_bound{tag}", lp["lp_bound"], "log-potential", whole["lp_bound"]),
        _row(
            f"placement_scale_lp_objective{tag}",
            _number(lp["polished"]),
            "log-potential",
            _number(exact["objective"]),
        ),
        _row(f"placement_scale_exact_objective{tag}", _number(exact["objective"]), "log-potential"),
        _row(f"placement_scale_exact_bound{tag}", _number(exact["bound"]), "log-potential"),
    ]
    return [row | {"inputs": inputs} for row in rows]


def _scale_benchmark(n: int):
    def bench() -> list[dict]:
        return _scale_rows(n)

    bench.__name__ = f"bench_placement_scale_n{n}"
    return bench


BENCHMARKS = [
    bench_placement_apt1,
    bench_placement_top_k,
    *[_scale_benchmark(n) for n in SCALE_SIZES],
]
