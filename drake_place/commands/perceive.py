"""`drake-place perceive`: a scenario's objects and areas as point clouds (or a cloud file's
segments), written one file per segment with a `segments.json` summary (and, with `--json`, a
summary of the run: the segments, what was not seen, the seconds of each step)."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

NAME = "perceive"
HELP = "render a scenario's Kinects (or read a cloud file) and write one cloud per object/area"
EXAMPLE = "drake-place perceive starter --out out/starter_clouds --html out/clouds.html"

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "input",
        metavar="SCENARIO",
        help="a shipped scenario name, a scenario YAML, or a .ply/.pcd/.npz cloud to segment",
    )
    parser.add_argument("--out", type=Path, required=True, help="directory for the clouds")
    parser.add_argument("--views", type=int, default=5, help="views fused per object (default 5)")
    parser.add_argument("--no-noise", action="store_true", help="ideal depth, no Kinect noise")
    parser.add_argument("--seed", type=int, default=None, help="seed of the noise (and RANSAC)")
    parser.add_argument(
        "--format", choices=("npz", "ply", "pcd"), default="npz", help="cloud file format"
    )
    parser.add_argument("--html", type=Path, default=None, help="also write a static Meshcat page")
    parser.add_argument("--scenario-text", default="{}", help="inline YAML overriding the scenario")
    parser.add_argument(
        "--json",
        type=Path,
        default=None,
        metavar="OUT",
        help='write {"input", "out", "segments" (the rows of segments.json), "missing", '
        '"seconds", "html"} as JSON',
    )


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.io.json_output import CheckWritable, CheckWritableFolder, WriteJson

    if args.views < 1:
        raise UserError(f"--views {args.views}: expected at least 1 view per object")
    # The outputs first, before Drake and the renderer load.
    CheckWritableFolder(args.out, "--out", "the clouds")
    CheckWritable(args.json)
    CheckWritable(args.html, "--html")
    from drake_place.perception.perceive import (
        PerceiveCloudFile,
        PerceiveScenario,
        ShowSegments,
        WriteSegments,
    )
    from drake_place.perception.point_cloud_io import IsCloudFile
    from drake_place.visualization.scene_view import LoadUserScenario, WriteStaticHtml
    from station.scenario import ScenarioError

    if IsCloudFile(args.input):
        perception = PerceiveCloudFile(args.input, seed=args.seed or 0)
    else:
        scenario, source = LoadUserScenario(args.input, args.scenario_text)
        _LOG.info(
            "scenario from %s: %d objects, %d views each, seed %s",
            source,
            len(scenario.objects),
            args.views,
            scenario.random_seed if args.seed is None else args.seed,
        )
        try:
            perception = PerceiveScenario(
                scenario,
                num_views=args.views,
                noise=False if args.no_noise else None,
                seed=args.seed,
                source=source,
                progress=True,
            )
        except ScenarioError as e:
            raise UserError(str(e)) from e
    try:
        summary = WriteSegments(perception.segments, args.out, suffix=f".{args.format}")
    except OSError as e:
        raise UserError(f"{args.out}: cannot write the clouds ({e.strerror or e})") from e
    for step, seconds in perception.seconds.items():
        _LOG.info("%s: %.2f s", step, seconds)
    for segment in perception.segments:
        print(f"{segment.kind:6s} {segment.name:24s} {len(segment.cloud):7d} points")
    if perception.missing:
        print(f"not seen: {', '.join(perception.missing)}")
    print(f"perceived in {sum(perception.seconds.values()):.1f} s; wrote {summary}")
    if args.html:
        from drake_place.visualization.meshcat_session import StartMeshcat

        meshcat = StartMeshcat(0)
        ShowSegments(meshcat, perception.segments)
        print(f"wrote {WriteStaticHtml(meshcat, args.html)}")
    if args.json:
        result = {
            "input": args.input,
            "out": str(args.out),
            "segments": json.loads(summary.read_text()),
            "missing": list(perception.missing),
            "seconds": perception.seconds,
            "html": None if args.html is None else str(args.html),
        }
        print(f"wrote {WriteJson(args.json, result)}")
    return 0
