"""`drake-place scenes generate`: a random, valid scenario composed from the libraries (an
office, an apartment or a kitchen for POLAR), written as a scenario YAML that every command
taking a SCENARIO accepts (`experiment table7 --scenes FILE.yaml`, `solve FILE.yaml`, ...)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

NAME = "scenes"
HELP = (
    "generate a random, valid scene from the libraries (an office, an apartment or a kitchen "
    "for POLAR) as a scenario YAML"
)
EXAMPLE = (
    "drake-place scenes generate --seed 7 --kind apartment --out out/scenes/apartment_7.yaml "
    "--json out/scenes/apartment_7.json"
)
ACTIONS = ("generate",)
# station.scenes.random_scenes.SCENE_KINDS (a test checks); not imported, so --help stays quick.
KINDS = ("office", "apartment", "kitchen")

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from drake_place.io.json_output import AddOptionalJsonArgument

    parser.add_argument(
        "action",
        metavar="ACTION",
        choices=ACTIONS,
        help="generate: compose a scene (areas laid out within POLAR's reach, 20-50 objects of "
        "the categories its areas suit, on staging tables) and write its scenario",
    )
    parser.add_argument("--kind", required=True, choices=KINDS, help="the kind of scene")
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of every choice (the same seed, the same file)"
    )
    parser.add_argument(
        "--out", type=Path, required=True, metavar="FILE.yaml", help="the scenario to write"
    )
    AddOptionalJsonArgument(
        parser,
        "write a summary (areas, objects per category, staging tables) as JSON to FILE (print it "
        "when no FILE is given)",
    )


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.io.json_output import STDOUT, CheckWritable, EmitJson, RunRecord
    from station.generators.library import LoadLibrary
    from station.scenes.random_scenes import (
        GeneratedSceneText,
        GenerateScene,
        SceneGenerationError,
        SceneSummary,
    )

    if args.seed < 0:
        raise UserError(f"--seed {args.seed}: expected a seed of 0 or more")
    if args.out.suffix not in (".yaml", ".yml"):
        raise UserError(f"--out {args.out}: expected a .yaml file")
    CheckWritable(args.out, "--out")
    CheckWritable(args.json)
    library = LoadLibrary()
    try:
        spec = GenerateScene(args.kind, args.seed, library)
    except SceneGenerationError as e:
        raise UserError(str(e)) from e
    text = GeneratedSceneText(spec, library)
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    except OSError as e:
        raise UserError(f"--out {args.out}: cannot write the scenario ({e.strerror})") from e
    summary = SceneSummary(spec, library)
    _LOG.info("%s: areas %s", spec.name, ", ".join(a["name"] for a in summary["areas"]))
    if str(args.json) != STDOUT:  # Standard output, when it carries the JSON, carries only it.
        print(
            f"wrote {args.out} ({args.kind}, seed {args.seed}): {len(spec.areas)} areas, "
            f"{summary['num_objects']} objects on {summary['staging_tables']} staging table(s)"
        )
    if args.json:
        EmitJson(args.json, {"file": str(args.out), **summary, "run": RunRecord()})
    return 0
