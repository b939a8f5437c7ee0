"""Runs every benchmark and prints one JSON line per result:
{"name": ..., "value": ..., "unit": ..., "baseline": ..., "ratio": ...}.

Each `benchmarks/bench_*.py` module exposes BENCHMARKS, a list of functions returning such rows.
Baselines are measured side by side in the same run wherever there is something to compare with;
`ratio` is value / baseline. Usage: python -m benchmarks.run [--only SUBSTRING].
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import pkgutil
import sys
from pathlib import Path


def _modules():
    here = Path(__file__).resolve().parent
    for info in sorted(pkgutil.iter_modules([str(here)]), key=lambda m: m.name):
        if info.name.startswith("bench_"):
            yield importlib.import_module(f"benchmarks.{info.name}")


def _Finite(value):
    """`value` with every NaN or infinite float (not JSON) made None (null), in dicts and lists."""
    if isinstance(value, dict):
        return {k: _Finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_Finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="", help="run benchmarks whose name contains this")
    args = parser.parse_args(argv)
    from drake_place.json_output import RunRecord

    run = RunRecord()
    for module in _modules():
        for bench in module.BENCHMARKS:
            if args.only and args.only not in bench.__name__:
                continue
            for row in bench():
                row = _Finite(row)
                baseline = row.get("baseline")
                row["ratio"] = row["value"] / baseline if baseline and row["value"] else None
                row["run"] = run
                print(json.dumps(row, allow_nan=False), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
