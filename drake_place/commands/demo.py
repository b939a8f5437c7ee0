"""`drake-place demo`: the main job on the embedded default scenario."""

from __future__ import annotations

import argparse
from pathlib import Path

from drake_place.commands.pipeline_options import AddConfigArguments, ConfigFromArguments
from drake_place.io.json_output import CheckWritable, WriteJson

NAME = "demo"
HELP = "run the main job on the embedded default scenario (perceive, score, plan, place)"
EXAMPLE = "drake-place demo --no-meshcat --json out/demo.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="kitchen_corner", help=argparse.SUPPRESS)
    parser.add_argument("--scenario-text", default="{}", help="inline YAML overriding the scenario")
    parser.add_argument("--no-meshcat", action="store_true", help="headless: no Meshcat, no HTML")
    parser.add_argument("--port", type=int, default=None, help="Meshcat port (0: any free port)")
    parser.add_argument(
        "--html", type=Path, default=Path("out/demo.html"), help="where to write the recording"
    )
    parser.add_argument("--json", type=Path, default=None, help="write the summary as JSON")
    parser.add_argument("--model", type=Path, default=None, help="model file (default: shipped)")
    parser.add_argument(
        "--seed", type=int, default=None, help="seed of noise, sampling, motion (default 0)"
    )
    parser.add_argument(
        "--max-objects", type=int, default=None, help="place only the first N objects"
    )
    parser.add_argument(
        "--objects", default=None, help="place only these objects (comma-separated names)"
    )
    parser.add_argument(
        "--step", action="store_true", help="pause after each stage (Meshcat 'Next stage')"
    )
    parser.add_argument(
        "--known-models",
        action="store_true",
        help="the paper's known-model mode: objects registered (ICP) to their models, areas "
        "from the station's models, hanging placements sampled",
    )
    AddConfigArguments(parser)


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.pipeline.demo import RunDemo

    if args.step and args.no_meshcat:
        raise UserError("--step needs Meshcat (drop --no-meshcat)")
    CheckWritable(args.json, "--json")
    if not args.no_meshcat:
        CheckWritable(args.html, "--html")
    config = ConfigFromArguments(
        args, seed=args.seed, known_models=True if args.known_models else None
    )
    result = RunDemo(
        scenario_name=args.scenario,
        scenario_text=args.scenario_text,
        use_meshcat=not args.no_meshcat,
        port=args.port,
        html_path=args.html,
        on_meshcat_ready=lambda url: print(f"Meshcat: {url}", flush=True),
        model_path=args.model,
        max_objects=args.max_objects,
        only_objects=None if args.objects is None else args.objects.split(","),
        config=config,
        step=args.step,
    )
    print(f"demo: {result.scenario} ({result.robot}), {len(result.objects)} objects")
    print(f"  {'object':<18} {'placed on':<18} stable preferred correct")
    for o in result.objects:
        print(
            f"  {o['name']:<18} {o['base'] or '-':<18} {_yes(o['stable']):<6} "
            f"{_yes(o['preferred']):<9} {_yes(o['correct'])}"
        )
    for key, value in result.timings.items():
        print(f"  {key:<28} {value:8.2f}")
    if result.html:
        print(f"wrote {result.html}")
    if args.json:
        print(f"wrote {WriteJson(args.json, result.to_json())}")
    return 0


def _yes(value: bool) -> str:
    return "yes" if value else "no"
