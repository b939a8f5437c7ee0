"""`drake-place run`: perception -> scoring -> placement program -> execution for a scenario."""

from __future__ import annotations

import argparse
import copy
import dataclasses
import tempfile
from pathlib import Path

from drake_place.commands.pipeline_options import AddConfigArguments, ConfigFromArguments

NAME = "run"
HELP = "run a scenario end to end in simulation and record every object's outcome"
EXAMPLE = "drake-place run starter --trials 2 --seed 0 --json out/run.json --diagram out/run.dot"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="a shipped scenario name, a YAML, or a Table III trial scene table3/CELL (e.g. "
        "table3/plate@rack1: its start pose randomised by each trial's seed)",
    )
    parser.add_argument("--robot", choices=("panda", "polar"), default=None, help="override")
    parser.add_argument("--trials", type=int, default=1, help="trials, seeds S, S+1, ...")
    parser.add_argument(
        "--seed", type=int, default=None, help="seed of noise, sampling, motion (default 0)"
    )
    parser.add_argument("--html", type=Path, default=None, help="write the recording (trial 1)")
    parser.add_argument("--json", type=Path, required=True, metavar="OUT", help="output JSON")
    parser.add_argument("--diagram", type=Path, default=None, help="write the Graphviz diagram")
    parser.add_argument("--model", type=Path, default=None, help="model file (default: shipped)")
    parser.add_argument("--solver", choices=("lp", "exact", "bnb"), default=None, help="(lp)")
    parser.add_argument(
        "--top-k", type=int, default=None, help="candidates per (object, base) (10)"
    )
    parser.add_argument("--port", type=int, default=None, help="Meshcat port (0: any free)")
    parser.add_argument("--no-meshcat", action="store_true", help="headless")
    parser.add_argument("--step", action="store_true", help="pause after each stage")
    parser.add_argument("--scenario-text", default="{}", help="inline YAML overriding the scenario")
    parser.add_argument(
        "--known-models",
        action="store_true",
        help="the paper's known-model mode: objects registered (ICP) to their models, areas "
        "from the station's models, hanging placements sampled",
    )
    AddConfigArguments(parser)


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.io.json_output import CheckWritable, WriteJson
    from drake_place.pipeline.run import RunScenario
    from drake_place.scoring.model_loading import LoadPlacementModelForUser
    from drake_place.visualization import StepThrough
    from drake_place.visualization.meshcat_session import StartMeshcat
    from drake_place.visualization.scene_view import WriteStaticHtml

    if args.trials < 1:
        raise UserError(f"--trials {args.trials}: expected at least 1")
    if args.top_k is not None and args.top_k < 1:
        raise UserError(f"--top-k {args.top_k}: expected at least 1")
    for flag, path in (("--json", args.json), ("--html", args.html), ("--diagram", args.diagram)):
        CheckWritable(path, flag)
    config = ConfigFromArguments(
        args,
        seed=args.seed,
        solver=args.solver,
        top_k=args.top_k,
        known_models=True if args.known_models else None,
    )

    def TrialScenario(seed: int):
        """(scenario, source) of one trial: a Table III scene is drawn anew for its seed."""
        scenario, source = LoadRunScenario(args.scenario, args.scenario_text, seed)
        if args.robot is not None and args.robot != scenario.robot.kind:
            SwapRobot(scenario, args.robot)
        return scenario, source

    scenario, source = TrialScenario(config.seed)
    model = LoadPlacementModelForUser(args.model)
    use_meshcat = not args.no_meshcat and (args.html is not None or args.step)
    meshcat = StartMeshcat(args.port) if use_meshcat else None
    if meshcat is not None:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    trials = []
    for trial in range(args.trials):
        seed = config.seed + trial
        if trial > 0 and args.scenario.startswith(TRIAL_PREFIX):  # Its own start pose.
            trial_scenario, _ = TrialScenario(seed)
        else:
            trial_scenario = copy.deepcopy(scenario)
        trial_scenario.random_seed = seed
        result = RunScenario(
            trial_scenario,
            model,
            dataclasses.replace(config, seed=seed),
            meshcat=meshcat if trial == 0 else None,
            source=source,
            diagram_file=args.diagram if trial == 0 else None,
            step=StepThrough(meshcat, enabled=args.step) if trial == 0 else None,
        )
        summary = result.Summary()
        trials.append({"trial": trial, "seed": seed} | summary)
        stable = sum(o["stable"] for o in summary["objects"])
        print(f"trial {trial} (seed {seed}): {stable}/{len(summary['objects'])} stable")
    if meshcat is not None and args.html is not None:
        print(f"wrote {WriteStaticHtml(meshcat, args.html)}")
    out = {"scenario": args.scenario, "robot": scenario.robot.kind, "trials": trials}
    if len(trials) == 1:
        out |= {"objects": trials[0]["objects"], "timings": trials[0]["timings"]}
    WriteJson(args.json, out)
    if args.diagram:
        print(f"wrote {args.diagram}")
    print(f"wrote {args.json}")
    return 0


TRIAL_PREFIX = "table3/"


def LoadRunScenario(name: str, scenario_text: str, seed: int):
    """(scenario, source) of a shipped name or YAML, or of a Table III trial scene
    'table3/CELL' generated for `seed` (station.scenes.trial_scenes)."""
    from drake_place.errors import UserError
    from drake_place.visualization.scene_view import LoadUserScenario
    from station.scenario import LoadScenario, ScenarioError
    from station.scenes.trial_scenes import ParseCell, TrialCellError, TrialScenarioText

    if not name.startswith(TRIAL_PREFIX):
        return LoadUserScenario(name, scenario_text)

    try:
        cell = ParseCell(name.removeprefix(TRIAL_PREFIX))
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / f"table3_{cell.object}_{cell.area}.yaml"
            path.write_text(TrialScenarioText(cell, seed))
            scenario = LoadScenario(filename=path, scenario_text=scenario_text)
    except (TrialCellError, ScenarioError) as e:
        raise UserError(f"{name}: {e}") from e
    return scenario, f"{name} (seed {seed})"


# Height (m) of the robot base frame above the floor: PANDA stands on its pedestal, POLAR's
# mobile base on the floor.
BASE_HEIGHT_M = {"panda": 0.75, "polar": 0.0}


def SwapRobot(scenario, kind: str) -> None:
    """Puts robot `kind` where the scenario's robot stands (same x, y, yaw; its own base
    height), with its default home configuration."""
    from pydrake.common.schema import Transform
    from pydrake.math import RigidTransform

    X_WB = scenario.robot.X_WB.GetDeterministicValue()
    p = X_WB.translation().copy()
    p[2] = BASE_HEIGHT_M[kind]
    scenario.robot.kind = kind
    scenario.robot.X_WB = Transform(RigidTransform(X_WB.rotation(), p))
    scenario.robot.initial_positions = []
