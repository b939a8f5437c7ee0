"""`drake-place scenarios`: the shipped scenarios with their area and object counts."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

NAME = "scenarios"
HELP = "list the shipped scenarios with their area and object counts"
EXAMPLE = "drake-place scenarios --json out/scenarios.json"

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from drake_place.io.json_output import AddOptionalJsonArgument

    AddOptionalJsonArgument(
        parser,
        "write the rows as JSON to FILE (print them when no FILE is given)",
    )


def run(args: argparse.Namespace) -> int:
    from drake_place.io.json_output import CheckWritable, EmitJson
    from drake_place.pipeline.scenario_listing import ListScenarios

    CheckWritable(args.json)
    start = time.perf_counter()
    rows = ListScenarios()
    folder = {str(Path(row["file"]).parent) for row in rows}
    _LOG.info(
        "loaded %d shipped scenarios from %s in %.2f s",
        len(rows),
        ", ".join(sorted(folder)),
        time.perf_counter() - start,
    )
    if args.json:
        EmitJson(args.json, rows)
        return 0
    print(f"{'name':<24} {'robot':<6} {'areas':>5} {'objects':>7}")
    for row in rows:
        print(f"{row['name']:<24} {row['robot']:<6} {row['areas']:>5} {row['objects']:>7}")
    return 0
