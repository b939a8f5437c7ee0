"""`drake-place dataset build|check`: labelled placement datasets from spec files."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

NAME = "dataset"
HELP = (
    "build a labelled placement dataset from a spec (resumable), check a built one, or add "
    "features from simulated Kinect clouds to one (perceive-features)"
)
EXAMPLE = "drake-place dataset build tiny --out out/tiny --workers 2 --limit 40"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    build = sub.add_parser("build", help="build (or resume) a dataset")
    build.add_argument(
        "spec", help="a shipped spec name (drake_place/labeling/specs) or a YAML path"
    )
    build.add_argument("--out", type=Path, required=True, help="dataset folder")
    build.add_argument("--workers", type=int, default=1, help="local worker processes")
    build.add_argument("--scheduler", default=None, help="dask scheduler, tcp://HOST:PORT")
    build.add_argument("--limit", type=int, default=None, help="at most this many placements")
    build.add_argument("--seed", type=int, default=None, help="override the spec's seed")
    build.add_argument(
        "--placements-per-pair",
        type=int,
        default=None,
        help="override the spec's placements_per_pair (a smaller or larger version of it)",
    )
    build.add_argument("--json", type=Path, default=None, help="write the summary as JSON")
    check = sub.add_parser("check", help="verify a finished dataset")
    check.add_argument("dir", type=Path)
    check.add_argument("--json", type=Path, default=None, help="write the summary as JSON")
    perceive = sub.add_parser(
        "perceive-features",
        help="the same labelled placements plus their features from simulated Kinect clouds "
        "(resumable)",
    )
    perceive.add_argument("dir", type=Path, help="a built stability dataset")
    perceive.add_argument("--out", type=Path, required=True, help="the derived dataset's folder")
    perceive.add_argument("--workers", type=int, default=1, help="local worker processes")
    perceive.add_argument("--json", type=Path, default=None, help="write the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.io.json_output import CheckWritable, CheckWritableFolder, WriteJson
    from drake_place.labeling.dataset_build import (
        BuildDataset,
        CheckDataset,
        DatasetError,
    )
    from drake_place.labeling.dataset_spec import DatasetSpecError, LoadDatasetSpec

    try:
        if args.action == "check":
            CheckWritable(args.json)
            summary = CheckDataset(args.dir)
            print(f"{args.dir}: complete; " + ", ".join(f"{k} {v}" for k, v in summary.items()))
            if args.json:
                WriteJson(args.json, summary)
            return 0
        if args.action == "perceive-features":
            from drake_place.labeling.perceived_features import DerivePerceivedDataset

            if args.workers < 1:
                raise UserError(f"--workers {args.workers}: expected at least 1")
            CheckWritableFolder(args.out, "--out", "the derived dataset")
            CheckWritable(args.json)
            summary = DerivePerceivedDataset(args.dir, args.out, workers=args.workers)
            print(json.dumps(summary))
            if args.json:
                WriteJson(args.json, summary)
            return 0
        spec = LoadDatasetSpec(args.spec)
        if args.seed is not None:
            spec = dataclasses.replace(spec, seed=args.seed)
        if args.placements_per_pair is not None:
            if args.placements_per_pair < 2:
                raise UserError(
                    f"--placements-per-pair {args.placements_per_pair}: expected at least 2"
                )
            spec = dataclasses.replace(spec, placements_per_pair=args.placements_per_pair)
        if args.workers < 1:
            raise UserError(f"--workers {args.workers}: expected at least 1")
        CheckWritableFolder(args.out, "--out", "the dataset")
        CheckWritable(args.json)
        summary = BuildDataset(
            spec, args.out, workers=args.workers, scheduler=args.scheduler, limit=args.limit
        )
    except (DatasetError, DatasetSpecError) as e:
        raise UserError(str(e)) from e
    result = dataclasses.asdict(summary) | {"tests_per_s": summary.tests_per_s}
    if spec.kind == "semantic":
        print(f"{summary.tests} (object, area) pairs graded in {summary.seconds:.1f} s")
    else:
        print(
            f"{summary.tests} tests ({summary.shards_done} shards, "
            f"{summary.shards_skipped} already done) in {summary.seconds:.1f} s: "
            f"{summary.tests_per_s:.1f} tests/s, {summary.stable} stable"
        )
    check = CheckDataset(args.out)
    print(json.dumps(check))
    if args.json:
        from drake_place.io.json_output import RunRecord

        result |= {
            "spec": spec.name,
            "spec_digest": spec.digest(),
            "seed": spec.seed,
            "placements_per_pair": spec.placements_per_pair,
            "check": check,
            "run": RunRecord(),
        }
        WriteJson(args.json, result)
    return 0
