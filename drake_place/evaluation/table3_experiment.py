"""`drake-place experiment table3`: the robot trials of Table III, run (resumably) and tabulated.

For every requested cell, learning scenario (SESO, NENO) and mode (known, raw), trials 0..N-1
run one after another (`robot_trials.RunTrial`), each record appended to the JSON-lines file as
it ends; trials already in the file are not run again. The rows are then computed from the
records of the requested trials only.

Models: SESO uses `seso_model` (the shipped model by default), which must have seen the cell's
object category and area (`held_out_models.CheckSaw`; whether it saw the very pair is recorded).
NENO trains one stability model per (category, area) from `dataset` with both held out
(`held_out_models.HeldOutModel`, cached in `models_dir`), and refuses a cached model that saw
either.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from drake_place.evaluation.held_out_models import CheckSaw, DatasetDigest, HeldOutModel
from drake_place.evaluation.paper_figures import Table3Figure
from drake_place.evaluation.robot_trials import (
    DEFAULT_GRASP_OFFSET_M,
    FAILURES,
    MODELS,
    MODES,
    ErrorRecord,
    RunTrialJob,
    Table3Rows,
    TrialKey,
    TrialRecords,
)
from drake_place.evaluation.trial_workers import RunJobs
from drake_place.learning import DefaultModelPath
from drake_place.pipeline.config import PipelineConfig
from drake_place.scoring.model_loading import LoadPlacementModelForUser
from station.scenes.trial_scenes import ParseCell

TITLE = "Table III: single-object robot trials (simulated PANDA, Kinect)"


@dataclass
class Table3Config:
    cells: Sequence[str]
    trials: int = 10
    seed: int = 0
    models: Sequence[str] = MODELS
    modes: Sequence[str] = MODES
    records: Path = Path("out/experiments/table3.jsonl")
    dataset: Path | None = None  # The stability dataset NENO models are trained on.
    seso_model: Path | None = None  # None: the shipped model.
    models_dir: Path = Path("out/experiments/models")
    grasp_offset_m: float = DEFAULT_GRASP_OFFSET_M
    progress: bool = True
    workers: int = 1  # Trials run side by side, each in a process of its own.
    run: bool = True  # False: tabulate the records as they are.
    notes: list[str] = field(default_factory=list)
    # The pipeline's settings (drake_place.pipeline.config); each trial sets its seed, mode
    # and grasp offset.
    pipeline: PipelineConfig = field(default_factory=PipelineConfig)


def _Keys(config: Table3Config) -> list[TrialKey]:
    return [
        TrialKey(cell, model, mode, trial)
        for model in config.models
        for mode in config.modes
        for cell in config.cells
        for trial in range(config.trials)
    ]


def RunTable3(config: Table3Config) -> tuple[list[dict], list[dict]]:
    """(rows, records): runs the trials missing from `config.records`, then tabulates."""
    config.cells = list(dict.fromkeys(ParseCell(c).name for c in config.cells))
    cells = [ParseCell(c) for c in config.cells]
    records = TrialRecords(config.records)
    keys = _Keys(config)
    if not config.run:
        mine = records.Of(keys)
        return Table3Rows(mine, list(config.cells), Table3Figure), mine
    todo = [k for k in keys if k not in records]
    seso_path = config.seso_model
    seso = None
    neno: dict[str, tuple] = {}
    seen_pair: dict[str, bool] = {}
    digest = None
    if "SESO" in config.models:
        seso_path = Path(seso_path) if seso_path is not None else DefaultModelPath()
        seso = LoadPlacementModelForUser(seso_path)
        for cell in cells:
            seen_pair[cell.name] = CheckSaw(seso, seso_path, cell.object_asset, cell.area_asset)
    if "NENO" in config.models:
        if config.dataset is None:
            raise ValueError("NENO trials need a stability dataset to train held-out models on")
        digest = DatasetDigest(config.dataset)
    for key in keys:
        expected = {"seed": config.seed + key.trial, "grasp_offset_m": config.grasp_offset_m}
        if key.model == "SESO":
            expected["model_file"] = str(seso_path)
        else:
            expected["dataset_digest"] = digest
        records.CheckReusable(key.Id(), expected)
    if "NENO" in config.models:
        # Trained (or loaded) only for the cells with NENO trials left to run.
        for cell in cells:
            if not any(k.model == "NENO" and k.cell == cell.name for k in todo):
                continue
            neno[cell.name] = HeldOutModel(
                config.dataset,
                cell.object_asset,
                cell.area_asset,
                config.models_dir,
                seed=config.seed,
                progress=config.progress,
            )
    paths = {
        key.Id(): str(seso_path) if key.model == "SESO" else str(neno[key.cell][1]) for key in todo
    }
    bar = tqdm(total=len(todo), desc="table3 trials", unit="trial", disable=not config.progress)

    def done(index: int, status: str, value) -> None:
        key = todo[index]
        seed = config.seed + key.trial
        if status == "ok":
            record = value
        else:  # Recorded, and the experiment goes on.
            record = ErrorRecord(key, seed, paths[key.Id()], config.grasp_offset_m, value)
        if key.model == "SESO":
            record["seso_pair_in_training"] = seen_pair[key.cell]
        else:
            record["dataset_digest"] = digest
        records.Append(record)
        bar.update()
        bar.set_postfix_str(key.Id())

    jobs = [
        (
            RunTrialJob,
            (key, config.seed + key.trial, paths[key.Id()], config.grasp_offset_m, config.pipeline),
        )  # fmt: skip
        for key in todo
    ]
    RunJobs(jobs, config.workers, done)
    bar.close()
    mine = records.Of(keys)
    rows = Table3Rows(mine, list(config.cells), Table3Figure)
    return rows, mine


def _fmt(value, spec: str) -> str:
    return "–" if value is None else format(value, spec)


def Table3Markdown(rows: Sequence[dict], records: Sequence[dict], notes: Sequence[str]) -> str:
    """The page: per method a table of cells x (R0, P_stability, P_preference), ours beside the
    paper's, then the failure classification."""
    lines = [f"# {TITLE}", ""]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for method in methods:
        of = [r for r in rows if r["method"] == method]
        lines += [f"## {method}", ""]
        lines.append("| cell | trials | R0 (paper) | P_stability % (paper) | P_pref % (paper) |")
        lines.append("|---|---|---|---|---|")
        for r in of:
            p = r["paper"]
            lines.append(
                f"| {r['scene']} | {r['trials']} | {_fmt(r['R0'], '.1f')} ({_fmt(p['R0'], '.1f')}) "
                f"| {_fmt(r['stable'], '.0f')} ({_fmt(p['stable'], '.0f')}) "
                f"| {_fmt(r['preferred'], '.0f')} ({_fmt(p['preferred'], '.0f')}) |"
            )
        lines.append("")
    lines += ["## Failures", "", "| method | " + " | ".join(FAILURES) + " |"]
    lines.append("|---|" + "---|" * len(FAILURES))
    for method in methods:
        mine = [r for r in records if f"{r['model']} {r['mode']}" == method]
        counts = [sum(r.get("failure") == f for r in mine) for f in FAILURES]
        lines.append(f"| {method} | " + " | ".join(str(c) for c in counts) + " |")
    lines += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"


TABLE3_NOTES = [
    "Each trial: the simulated PANDA perceives the object and the designated area with its "
    "Kinect, scores the placements, solves the placement program, and carries the object there. "
    "A trial succeeds (P_stability) when the object is placed, still over the last second and "
    "touching its area; P_pref also needs it within 15 degrees of its preferred orientation.",
    "Randomised by the trial seed: the object's start (a shift of up to 2 cm and any yaw on "
    "the desk; a plate stand shifted up to 1 cm), the Kinect depth noise, and a grasp offset of "
    "up to 5 mm along the gripper's approach and sliding axes.",
    "known: ICP to the object's model, the station's area models, and the simulated stability "
    "test of the top placements before executing (the next one when one fails); R0 is the rank "
    "of the first predicted placement that passed. raw: the raw clouds, no stability test.",
    "SESO uses the shipped model (trained on every pair of the single-object dataset); "
    "martini@rack1 is not one of its pairs (it saw martini glasses and the spike rack, not "
    "together). NENO models are trained by the experiment without the object's category and "
    "without the area.",
    "The paper's 'without object models' half of Table III is illegible in our copy; its "
    "caption gives the NENO average (82 % stable, 72 % preferred), shown on that row.",
    "Averages are the mean of the cells' figures (the paper's Average column). R0 is averaged "
    "over the trials in which some checked placement passed the stability test; the JSON's "
    "R0_undefined counts the others (they fail, and count in P_stability).",
]
