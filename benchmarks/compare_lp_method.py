"""The LP method of two source trees side by side, in one run, on the scale series' problems.

Usage: python -m benchmarks.compare_lp_method --before DIR --after DIR [--sizes 10 25 ...]
[--repeats K] [--json FILE]

Each tree is a checkout (or `git archive` export) holding `optimization/` and `benchmarks/`, e.g.
`git archive 1cc24a1 optimization benchmarks drake_place | tar -x -C /tmp/before`. For each size
n, and each repeat, the two trees' `benchmarks.bench_placement_program._lp_method` run in turn
(alternating which goes first) in fresh processes pinned to one CPU, on the scale series' problem
(`MakeSyntheticProblem(n, round(13 n / 51), seed=n, max_candidates_per_pair=300)`; its making is
not timed). Prints one JSON line per run: build, LP solve and rounding + polish seconds (wall
clock), the whole's wall and process CPU seconds, the LP bound and the rounded and polished
objectives; with --json, writes them all with the run record.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

SIZES = (10, 25, 50, 100, 200)

_WORKER = """
import json, os, sys, time
os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
from benchmarks.bench_placement_program import _lp_method
from optimization.synthetic import MakeSyntheticProblem
n = int(sys.argv[1])
problem = MakeSyntheticProblem(
    n_objects=n, n_areas=max(2, round(13 * n / 51)), seed=n, max_candidates_per_pair=300
)
start, cpu = time.perf_counter(), time.process_time()
r = _lp_method(problem)
r["total_s"], r["cpu_s"] = time.perf_counter() - start, time.process_time() - cpu
print(json.dumps({k: r[k] for k in (
    "build_s", "lp_s", "round_s", "total_s", "cpu_s", "lp_bound", "rounded", "polished",
    "variables", "constraints")}))
"""


def _Run(tree: Path, n: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", _WORKER, str(n)],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, required=True, help="source tree of the baseline")
    parser.add_argument("--after", type=Path, required=True, help="source tree measured")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="objects n")
    parser.add_argument("--repeats", type=int, default=1, help="runs of each tree per size")
    parser.add_argument("--json", type=Path, default=None, help="write all runs to this file")
    args = parser.parse_args(argv)
    from drake_place.io.json_output import RunRecord, WriteJson

    runs = []
    for n in args.sizes:
        for repeat in range(args.repeats):
            order = ("before", "after") if repeat % 2 == 0 else ("after", "before")
            for label in order:
                row = {"n": n, "tree": label, "repeat": repeat}
                row |= _Run(getattr(args, label).resolve(), n)
                row = {
                    k: None if isinstance(v, float) and not math.isfinite(v) else v
                    for k, v in row.items()
                }
                print(json.dumps(row), flush=True)
                runs.append(row)
    if args.json is not None:
        trees = {"before": str(args.before), "after": str(args.after)}
        WriteJson(args.json, {"run": RunRecord(), "trees": trees, "runs": runs})
    return 0


if __name__ == "__main__":
    sys.exit(main())
