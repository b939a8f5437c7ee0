"""`drake-place experiment table3|table7|loading`: the paper's robot experiments in simulation,
every trial recorded (JSON lines, resumable), the tables computed from the records beside the
paper's figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from drake_place.commands.pipeline_options import AddConfigArguments, ConfigFromArguments

NAME = "experiment"
HELP = (
    "run the paper's robot experiments in simulation: table3 (single-object robot trials), "
    "table7 (end-to-end scenes vs baselines), loading (the multi-object loading tasks)"
)
EXAMPLE = (
    "drake-place experiment table3 --cells bowl@flat --trials 1 --dataset table3_ci "
    "--json out/table3.json --markdown out/table3.md"
)
# The NENO models' dataset by default: the single-object spec at the shipped model's size.
DEFAULT_DATASET, DEFAULT_PLACEMENTS_PER_PAIR = "single_object", 600
EXPERIMENTS = ("table3", "table7", "loading")


def _list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiment", metavar="EXPERIMENT", choices=EXPERIMENTS, help=HELP)
    parser.add_argument("--json", type=Path, required=True, metavar="OUT", help="rows as JSON")
    parser.add_argument("--markdown", type=Path, required=True, metavar="OUT", help="the page")
    parser.add_argument(
        "--records",
        type=Path,
        default=None,
        metavar="FILE",
        help="the trials' JSON lines, appended and resumed (default "
        "out/experiments/EXPERIMENT.jsonl)",
    )
    parser.add_argument("--trials", type=int, default=None, help="trials (table3 10, else 1)")
    parser.add_argument("--seed", type=int, default=0, help="trial k has seed SEED+k")
    parser.add_argument(
        "--model", type=Path, default=None, help="SESO / our model (default: the shipped one)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument(
        "--tabulate-only",
        action="store_true",
        help="compute the tables from the records as they are and run nothing (trials not "
        "recorded yet are left out of the rows; each row says how many it holds)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="trials (scenes) run side by side, each in a process of its own (default 1; "
        "perceiving and scoring a Table VII apartment takes about 3 GB)",
    )
    AddConfigArguments(parser)
    t3 = parser.add_argument_group("table3")
    t3.add_argument(
        "--cells", type=_list, default=None, help="comma-separated cells (default all 10)"
    )
    t3.add_argument(
        "--models", type=_list, default=["SESO", "NENO"], help="SESO,NENO (default both)"
    )
    t3.add_argument("--modes", type=_list, default=["known", "raw"], help="known,raw")
    t3.add_argument(
        "--dataset",
        default=DEFAULT_DATASET,
        metavar="SPEC_OR_DATASET",
        help="stability dataset (folder, or a spec built into out/datasets first) on which "
        "the NENO models are trained with the cell's object and area held out (default "
        f"{DEFAULT_DATASET}, built with {DEFAULT_PLACEMENTS_PER_PAIR} placements a pair)",
    )
    t3.add_argument(
        "--placements-per-pair",
        type=int,
        default=None,
        help="when building a spec: its placements per pair (default: "
        f"{DEFAULT_PLACEMENTS_PER_PAIR} for {DEFAULT_DATASET}, else the spec's own)",
    )
    t3.add_argument(
        "--models-dir", type=Path, default=Path("out/experiments/models"), help="NENO cache"
    )
    t3.add_argument("--grasp-offset", type=float, default=0.005, help="largest grasp offset (m)")
    scenes = parser.add_argument_group("table7 and loading")
    scenes.add_argument("--scenes", type=_list, default=None, help="comma-separated scenes")
    scenes.add_argument(
        "--methods", type=_list, default=None, help="table7: vertical,horizontal,prior,ours"
    )
    scenes.add_argument(
        "--max-objects", type=int, default=None, help="only each scene's first N objects"
    )
    scenes.add_argument(
        "--execute", action="store_true", help="loading: carry the plans out with the arm"
    )


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.io.json_output import CheckWritable, RunRecord, WriteJson

    for flag, path in (("--json", args.json), ("--markdown", args.markdown)):
        CheckWritable(path, flag)
    trials = args.trials if args.trials is not None else (10 if args.experiment == "table3" else 1)
    if trials < 1:
        raise UserError(f"--trials {trials}: expected at least 1")
    if args.workers < 1:
        raise UserError(f"--workers {args.workers}: expected at least 1")
    if args.seed < 0:
        raise UserError(f"--seed {args.seed}: expected a seed of 0 or more")
    if not args.grasp_offset >= 0.0:
        raise UserError(f"--grasp-offset {args.grasp_offset}: expected 0 m or more")
    records = args.records or Path("out/experiments") / f"{args.experiment}.jsonl"
    CheckWritable(records, "--records")
    if args.experiment == "table3":
        rows, page = _Table3(args, trials, records)
    else:
        rows, page = _Scenes(args, trials, records)
    # The records hold each trial's seed and model digest; this run's command and commit.
    WriteJson(
        args.json,
        {"experiment": args.experiment, "records": str(records), "run": RunRecord(), "rows": rows},
    )
    args.markdown.parent.mkdir(parents=True, exist_ok=True)
    args.markdown.write_text(page)
    for row in rows:
        if row["scene"] == "average":
            shown = ", ".join(
                f"{k} {row[k]:.1f}"
                for k in ("R0", "stable", "preferred", "correct", "score")
                if row.get(k) is not None
            )
            print(f"{row['method']}: average {shown}")
    print(f"wrote {args.json}, {args.markdown} (records: {records})")
    return 0


def _Table3(args, trials: int, records: Path) -> tuple[list[dict], str]:
    from drake_place.errors import UserError
    from drake_place.evaluation.held_out_models import LearningScenarioError
    from drake_place.evaluation.robot_trials import MODELS, MODES, RecordsError
    from drake_place.evaluation.table3_experiment import (
        TABLE3_NOTES,
        RunTable3,
        Table3Config,
        Table3Markdown,
    )
    from drake_place.learning.training import ResolveDataset, TrainingError
    from station.scenes.trial_scenes import TABLE3_CELLS, ParseCell, TrialCellError

    try:
        cells = [ParseCell(c).name for c in (args.cells or [c.name for c in TABLE3_CELLS])]
    except TrialCellError as e:
        raise UserError(f"--cells: {e}") from e
    for flag, values, allowed in (
        ("--models", args.models, MODELS),
        ("--modes", args.modes, MODES),
    ):
        bad = [v for v in values if v not in allowed]
        if bad or not values:
            raise UserError(f"{flag} {','.join(values)}: expected some of {','.join(allowed)}")
    dataset = None
    if "NENO" in args.models and not args.tabulate_only:
        from drake_place.io.json_output import CheckWritableFolder

        CheckWritableFolder(args.models_dir, "--models-dir", "the NENO models")
        try:
            per_pair = args.placements_per_pair
            if per_pair is None and args.dataset == DEFAULT_DATASET:
                per_pair = DEFAULT_PLACEMENTS_PER_PAIR
            dataset = ResolveDataset(
                args.dataset, placements_per_pair=per_pair, progress=not args.no_progress
            )
        except TrainingError as e:
            raise UserError(f"--dataset: {e}") from e
    config = Table3Config(
        cells=cells,
        trials=trials,
        seed=args.seed,
        models=args.models,
        modes=args.modes,
        records=records,
        dataset=dataset,
        seso_model=args.model,
        models_dir=args.models_dir,
        grasp_offset_m=args.grasp_offset,
        progress=not args.no_progress,
        pipeline=ConfigFromArguments(args),
        workers=args.workers,
        run=not args.tabulate_only,
    )
    try:
        rows, mine = RunTable3(config)
    except (LearningScenarioError, RecordsError) as e:
        raise UserError(str(e)) from e
    return rows, Table3Markdown(rows, mine, TABLE3_NOTES)


def _Scenes(args, trials: int, records: Path) -> tuple[list[dict], str]:
    from drake_place.errors import UserError
    from drake_place.evaluation.paper_figures import Table7Figure
    from drake_place.evaluation.robot_trials import RecordsError
    from drake_place.evaluation.scene_experiments import (
        LOADING_NOTES,
        LOADING_TASKS,
        SCENE_NOTES,
        TABLE7_SCENES,
        LoadingFigure,
        RunScenes,
        SceneConfig,
        SceneMarkdown,
        SceneRows,
    )
    from drake_place.evaluation.scene_layouts import METHODS

    table7 = args.experiment == "table7"
    if args.execute and table7:
        raise UserError("--execute: only for loading (Table VII judges layouts, as the paper)")
    methods = list(dict.fromkeys(args.methods or (list(METHODS) if table7 else ["ours"])))
    if args.execute and methods != ["ours"]:
        raise UserError(f"--methods {','.join(methods)}: --execute carries out ours only")
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise UserError(f"--methods {','.join(methods)}: expected some of {','.join(METHODS)}")
    if args.max_objects is not None and args.max_objects < 1:
        raise UserError(f"--max-objects {args.max_objects}: expected at least 1")
    config = SceneConfig(
        scenes=args.scenes or list(TABLE7_SCENES if table7 else LOADING_TASKS),
        methods=methods,
        trials=trials,
        seed=args.seed,
        max_objects=args.max_objects,
        records=records,
        model=args.model,
        execute=args.execute,
        progress=not args.no_progress,
        pipeline=ConfigFromArguments(args),
        workers=args.workers,
        run=not args.tabulate_only,
    )
    from station.scenario import ScenarioError

    try:
        mine = RunScenes(config, args.experiment)
    except (RecordsError, ScenarioError) as e:
        raise UserError(str(e)) from e
    if table7:
        rows = SceneRows(mine, "table7", Table7Figure)
        title = "Table VII: end-to-end scenes, our method and the baselines"
    else:
        rows = SceneRows(mine, "loading", LoadingFigure)
        title = "Multi-object loading tasks (Fig. 10, 12, 13)" + (
            ", carried out by the arm" if args.execute else ""
        )
    return rows, SceneMarkdown(title, rows, SCENE_NOTES if table7 else LOADING_NOTES)
