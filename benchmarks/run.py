"""Runs every benchmark and prints one JSON line per result:
{"name": ..., "value": ..., "unit": ..., "baseline": ..., "ratio": ...} (strict JSON: a value
that was not measured, NaN, is written as null; see drake_place.io.json_lines).

Each `benchmarks/bench_*.py` module exposes BENCHMARKS, a list of functions returning such rows.
Baselines are measured side by side in the same run wherever there is something to compare with;
`ratio` is value / baseline. Usage: python -m benchmarks.run [--only SUBSTRING].
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path


def _modules():
    here = Path(__file__).resolve().parent
    for info in sorted(pkgutil.iter_modules([str(here)]), key=lambda m: m.name):
        if info.name.startswith("bench_"):
            yield importlib.import_module(f"benchmarks.{info.name}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="", help="run benchmarks whose name contains this")
    args = parser.parse_args(argv)
    from drake_place.io.json_lines import JsonLine
    from drake_place.io.json_output import RunRecord

    run = RunRecord()
    for module in _modules():
        for bench in module.BENCHMARKS:
            if args.only and args.only not in bench.__name__:
                continue
            for row in bench():
                baseline = row.get("baseline")
                row["ratio"] = row["value"] / baseline if baseline and row["value"] else None
                row["run"] = run
                print(JsonLine(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
