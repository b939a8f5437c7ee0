"""`drake-place solve`: perception -> scoring -> the placement program for a scenario."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from drake_place.commands.pipeline_options import AddConfigArguments, ConfigFromArguments

NAME = "solve"
HELP = "perceive a scenario, score every placement and solve the placement program (JSON plan)"
EXAMPLE = "drake-place solve small_table --solver lp --top-k 10 --json out/plan.json"

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="SCENARIO", help="a shipped scenario name or a YAML")
    parser.add_argument(
        "--solver",
        choices=("lp", "exact", "bnb"),
        default=None,
        help="lp (default): LP relaxation + rounding (the paper's); exact: HiGHS; bnb: Drake's B&B",
    )
    parser.add_argument(
        "--top-k", type=int, default=None, help="candidates kept per (object, base) pair (10)"
    )
    parser.add_argument("--json", type=Path, required=True, metavar="OUT", help="output JSON")
    parser.add_argument("--model", type=Path, default=None, help="model file (default: shipped)")
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of sensor noise and sampling (default: the scenario's random_seed)",
    )
    parser.add_argument("--allow-unplaced", action="store_true", help="return partial plans")
    parser.add_argument("--no-noise", action="store_true", help="ideal depth, no Kinect noise")
    parser.add_argument("--scenario-text", default="{}", help="inline YAML overriding the scenario")
    parser.add_argument(
        "--workers", type=int, default=None, help="local processes scoring the objects (default 1)"
    )
    parser.add_argument(
        "--scheduler", default=None, help="a dask scheduler (tcp://HOST:PORT) to score on"
    )
    AddConfigArguments(parser)


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.evaluation.scene_layouts import PlanGrades
    from drake_place.io.json_output import CheckWritable, RunRecord, WriteJson
    from drake_place.pipeline.config import PipelineConfig
    from drake_place.pipeline.planning import PlanScenario, PlanToJson
    from drake_place.scoring.model_loading import LoadPlacementModelForUser, ModelRecord
    from drake_place.visualization.scene_view import LoadUserScenario
    from station.scenario import ScenarioError

    if args.top_k is not None and args.top_k < 1:
        raise UserError(f"--top-k {args.top_k}: expected at least 1")
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers {args.workers}: expected at least 1")
    CheckWritable(args.json)
    scenario, source = LoadUserScenario(args.scenario, args.scenario_text)
    # One seed for perception and sampling alike: --seed, else the config's, else the
    # scenario's. Partial plans only when asked for.
    config = ConfigFromArguments(
        args,
        PipelineConfig(seed=scenario.random_seed, allow_unplaced=False),
        seed=args.seed,
        solver=args.solver,
        top_k=args.top_k,
        allow_unplaced=True if args.allow_unplaced else None,
        noise=False if args.no_noise else None,
        workers=args.workers,
        scheduler=args.scheduler,
    )
    seed = config.seed
    model = LoadPlacementModelForUser(args.model)
    _LOG.info(
        "scenario from %s: %d objects, %d areas; seed %d",
        source,
        len(scenario.objects),
        len(scenario.area_kinds),
        seed,
    )
    try:
        result = PlanScenario(scenario, model, config, source=source)
    except ScenarioError as e:
        raise UserError(str(e)) from e
    out = PlanToJson(result.plan) | {
        # The preference table's grades of the plan (library objects only; no simulation).
        "semantics": PlanGrades(scenario, result.plan),
        "seconds": result.seconds,
        # Scoring's steps (CPU-side seconds summed over the workers' tasks) and its size.
        "scoring_seconds": result.scoring_seconds,
        "candidates_scored": result.candidates_scored,
        "pairs_scored": result.pairs_scored,
        "pricing_rounds": result.pricing_rounds,
        "seed": seed,
        "not_perceived": list(result.missing),
        "workers": config.workers,
        "model": ModelRecord(args.model),
        "run": RunRecord(),
    }
    _LOG.info("seconds: %s", ", ".join(f"{k} {v:.2f}" for k, v in result.seconds.items()))
    WriteJson(args.json, out)
    for p in out["plan"]:
        print(f"{p['object']:>24} -> {p['base']:<28} score {p['score']:8.3f}")
    if result.missing:
        print(f"not seen (left out of the plan): {', '.join(result.missing)}")
    if out["semantics"] is not None:
        grades = out["semantics"]
        print(
            f"semantically correct (preference grade >= 2): {grades['correct']} of "
            f"{grades['objects']}; on an area graded 0: {grades['graded_0']}"
        )
    gap = "n/a" if out["gap"] is None else f"{100 * out['gap']:.2f} %"
    print(
        f"objective {out['objective']:.3f}, LP bound {out['lp_bound']}, gap {gap}, "
        f"build {out['build_seconds']:.2f} s, solve {out['solve_seconds']:.2f} s; wrote {args.json}"
    )
    return 0
