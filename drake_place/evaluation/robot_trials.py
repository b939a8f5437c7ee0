"""The single-object robot trials of Table III (Sec. VI-F), in simulation.

Each trial is one run of the one-diagram pipeline (`run_scenario.RunScenario`) on a trial scene
(`station.scenes.trial_scenes`): perceive with the Kinect, score, plan, and carry the object to its
designated area with the arm. A trial is randomised by its seed: the object's start pose, the
Kinect's depth noise (the scenario's `random_seed`) and the grasp offset (the controller's
`MotionSettings.grasp_offset_m`, seeded by the run's seed). Trial k of every cell, model and mode
has seed `seed + k`, so all methods see the same starts and noise.

Modes:
- `known` ("with object models"): objects registered (ICP) to their models, areas from the
  station's models, and the PlacementVerifier's simulated stability test of the top placements
  before executing, the next one taken when one fails (as the paper did). R0 is the rank of the
  first predicted placement that passed the stability test.
- `raw` ("without object models"): the raw clouds only; no stability test (R0 not applicable).
  The verifier still drops placements the arm cannot reach, as the paper's robot needed "a
  feasible grasp".

Every trial's record is one JSON line (`TrialRecords`), appended and flushed as soon as the trial
ends, so that an interrupted experiment resumes where it stopped. The tables are computed from
the records (`Table3Rows`). A failed trial is classified (`ClassifyFailure`) by the first stage
that failed: perception, scoring, program, ik, trajectory, grasp_slip, unstable.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_place.io.json_lines import AppendJsonLine, JsonLinesError, ReadJsonLines
from drake_place.learning import LoadPlacementModel
from drake_place.pipeline.config import PipelineConfig
from drake_place.pipeline.run import RunScenario
from drake_place.scoring.placement_verification import VerificationConfig
from station.control.controller import MotionSettings
from station.scenario import LoadScenario
from station.scenes.trial_scenes import ParseCell, TrialScenarioText, TrialStart

MODELS = ("SESO", "NENO")
MODES = ("known", "raw")
FAILURES = (
    "perception",
    "scoring",
    "program",
    "ik",
    "trajectory",
    "grasp_slip",
    "unstable",
    "error",  # The run raised (a solver or simulator failure): its message is recorded.
)
DEFAULT_GRASP_OFFSET_M = 0.005


@dataclass(frozen=True)
class TrialKey:
    """Which trial: a Table III cell, a learning scenario, a mode and a trial index."""

    cell: str  # e.g. "plate@rack1"
    model: str  # SESO or NENO
    mode: str  # known or raw
    trial: int

    def Id(self) -> str:
        return f"{self.cell}/{self.model}/{self.mode}/{self.trial}"


class RecordsError(ValueError):
    """A records file that cannot be read; names the file and line."""


class TrialRecords:
    """The JSON-lines file of trial records: one object per line, with an `id`."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.records: dict[str, dict] = {}
        if not self.path.is_file():
            return
        try:
            # A last line cut short by an interruption is dropped: its trial runs again.
            rows = ReadJsonLines(self.path, drop_cut_last_line=True)
        except JsonLinesError as e:
            raise RecordsError(f"{e}; expected trial records, one JSON object a line") from None
        for number, record in rows:
            if not (isinstance(record, dict) and "id" in record):
                raise RecordsError(
                    f"{self.path}:{number}: not a trial record (expected a JSON object "
                    "with an 'id')"
                )
            self.records[record["id"]] = record

    def __contains__(self, key: TrialKey) -> bool:
        return key.Id() in self.records

    def Append(self, record: dict) -> None:
        """Appends `record` as a line (non-finite numbers as null) and keeps it."""
        AppendJsonLine(self.path, record, sort_keys=True)
        self.records[record["id"]] = record

    def CheckReusable(self, record_id: str, expected: dict) -> None:
        """Raises RecordsError when the record `record_id` was made with other settings
        (`expected`: field -> value; fields the record lacks are not compared)."""
        record = self.records.get(record_id)
        if record is None:
            return
        for name, value in expected.items():
            if name in record and record[name] != value:
                raise RecordsError(
                    f"{self.path}: trial {record_id} was recorded with {name} "
                    f"{record[name]!r}, not {value!r}; give another --records file (or remove "
                    "this one) to run with these settings"
                )

    def Of(self, keys: Iterable[TrialKey]) -> list[dict]:
        return [self.records[k.Id()] for k in keys if k.Id() in self.records]


def ClassifyFailure(outcome: dict, candidates: dict, verdicts: Sequence[dict]) -> str | None:
    """The stage at which a trial failed (one of FAILURES), or None when the object ended
    stable. `outcome` is the object's run summary (status, stable, ik/trajectory failures),
    `candidates` its {perceived, scored, verified} counts, `verdicts` the verifier's checks of
    its candidates ({reachable, stable})."""
    if outcome.get("stable"):
        return None
    if not candidates.get("perceived", False):
        return "perception"
    if candidates.get("scored", 0) == 0:
        return "scoring"
    status = outcome.get("status", "unplaced")
    if status == "unplaced":
        if candidates.get("verified", 0) > 0:
            return "program"
        # The verifier left nothing: none it tested stood (the model's top placements were
        # unstable), or none could be reached.
        if any(v.get("reachable") and v.get("stable") is False for v in verdicts):
            return "scoring"
        return "ik"
    if status == "dropped":
        return "grasp_slip"
    if status == "placed":
        return "unstable"
    # unreachable / failed / pending: IK found no pose, or every pose's path was blocked.
    return "trajectory" if outcome.get("trajectory_failures") else "ik"


def FirstStableRank(verdicts: Sequence[dict]) -> float | None:
    """R0 of the known-model mode: 1 + the number of checked candidates, in score order, that
    failed the stability test before the first that passed (candidates the arm could not reach
    were not tested and do not count); None when none passed."""
    failed = 0
    for v in verdicts:
        if v.get("stable") is True:
            return float(1 + failed)
        if v.get("stable") is False:
            failed += 1
    return None


def RunTrial(
    key: TrialKey,
    seed: int,
    model,
    model_path: str,
    *,
    grasp_offset_m: float = DEFAULT_GRASP_OFFSET_M,
    pipeline=None,
) -> dict:
    """Runs one trial and returns its record (JSON-ready). `pipeline` (a PipelineConfig, else
    the defaults) gives the settings; the trial sets its seed, the mode (known models, and
    stability verification with them) and the grasp offset."""
    cell = ParseCell(key.cell)
    scenario = LoadScenario(scenario_text=TrialScenarioText(cell, seed))
    known = key.mode == "known"
    start = time.perf_counter()
    pipeline = pipeline or PipelineConfig()
    config = dataclasses.replace(
        pipeline,
        seed=seed,
        known_models=known,
        verification=dataclasses.replace(
            pipeline.verification or VerificationConfig(), stability=known
        ),
        motion=dataclasses.replace(
            pipeline.motion or MotionSettings(), grasp_offset_m=grasp_offset_m
        ),
    )
    result = RunScenario(scenario, model, config, source=f"table3 {key.Id()}")
    wall = time.perf_counter() - start
    summary = result.Summary()
    outcome = next(o for o in summary["objects"] if o["name"] == cell.object_asset)
    verdicts = []
    if result.verification is not None:
        verdicts = [
            {"candidate": v.candidate, "reachable": v.reachable, "stable": v.stable}
            for v in result.verification.verdicts
            if v.object == cell.object_asset
        ]
    candidates = outcome.get("candidates", {})
    failure = ClassifyFailure(outcome, candidates, verdicts)
    return RecordHead(key, seed, model_path, grasp_offset_m) | {
        "grasp_offset_drawn_m": outcome.get("grasp_offset_m"),
        "start": TrialStart(cell, seed),
        "status": outcome.get("status"),
        "base": outcome.get("base", ""),
        "stable": bool(outcome.get("stable")),
        "preferred": bool(outcome.get("stable") and outcome.get("preferred")),
        "correct": bool(outcome.get("correct")),
        "R0": FirstStableRank(verdicts) if known else None,
        "failure": failure,
        "candidates": candidates,
        "verdicts": verdicts,
        "translation_error_m": _finite(outcome.get("translation_error_m")),
        "tilt_error_deg": _finite(outcome.get("tilt_error_deg")),
        "grasp": outcome.get("grasp", ""),
        "ik_failures": outcome.get("ik_failures", [])[:20],
        "trajectory_failures": outcome.get("trajectory_failures", [])[:20],
        "timings": summary["timings"] | {"trial_wall_s": wall},
    }


def RunTrialJob(
    key: TrialKey, seed: int, model_path: str, grasp_offset_m: float, pipeline=None
) -> dict:
    """RunTrial with the model read from `model_path` (for a worker process)."""
    model = LoadPlacementModel(model_path)
    return RunTrial(key, seed, model, model_path, grasp_offset_m=grasp_offset_m, pipeline=pipeline)


def RecordHead(key: TrialKey, seed: int, model_path: str, grasp_offset_m: float) -> dict:
    """What every trial record starts with: which trial, and the settings it ran with."""
    cell = ParseCell(key.cell)
    return {
        "id": key.Id(),
        "experiment": "table3",
        "cell": key.cell,
        "object": cell.object,
        "area": cell.area,
        "object_asset": cell.object_asset,
        "area_asset": cell.area_asset,
        "model": key.model,
        "mode": key.mode,
        "trial": key.trial,
        "seed": seed,
        "model_file": model_path,
        "grasp_offset_m": grasp_offset_m,
    }


def ErrorRecord(key: TrialKey, seed: int, model_path: str, grasp_offset_m: float, error) -> dict:
    """The record of a trial whose run raised: failed, class `error`, the message kept."""
    return RecordHead(key, seed, model_path, grasp_offset_m) | {
        "status": "error",
        "stable": False,
        "preferred": False,
        "correct": False,
        "R0": None,
        "failure": "error",
        "error": f"{type(error).__name__}: {' '.join(str(error).split())[:500]}",
    }


def _finite(value) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if np.isfinite(value) else None


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def _percent(flags: list[bool]) -> float | None:
    return 100.0 * float(np.mean(flags)) if flags else None


def CellRow(records: Sequence[dict], cell: str, model: str, mode: str, paper: dict) -> dict:
    """One row of Table III: a cell (or "average") under one learning scenario and mode. R0
    is the mean over the trials where some checked placement passed the stability test;
    `R0_undefined` counts the others (none of the verifier's checks passed)."""
    r0 = [r["R0"] for r in records if r.get("R0") is not None]
    failures = {f: sum(r.get("failure") == f for r in records) for f in FAILURES}
    return {
        "table": "table3",
        "scene": cell,
        "method": f"{model} {mode}",
        "model": model,
        "mode": mode,
        "trials": len(records),
        "R0": _mean(r0) if mode == "known" else None,
        "R0_undefined": sum(r.get("R0") is None for r in records) if mode == "known" else None,
        "stable": _percent([r["stable"] for r in records]),
        "preferred": _percent([r["preferred"] for r in records]),
        "failures": {f: n for f, n in failures.items() if n},
        "paper": paper,
    }


def Table3Rows(records: Sequence[dict], cells: Sequence[str], paper_of) -> list[dict]:
    """Rows per (model, mode) and cell, then that (model, mode)'s `average` row (the mean of
    the cells' figures, as the paper's Average column). `paper_of(model, mode, cell)` gives the
    paper's {R0, stable, preferred} (None where it has none)."""
    rows = []
    for model in MODELS:
        for mode in MODES:
            of_method = [r for r in records if r["model"] == model and r["mode"] == mode]
            if not of_method:
                continue
            cell_rows = []
            for cell in cells:
                mine = [r for r in of_method if r["cell"] == cell]
                if mine:
                    cell_rows.append(CellRow(mine, cell, model, mode, paper_of(model, mode, cell)))
            rows += cell_rows
            average = CellRow(of_method, "average", model, mode, paper_of(model, mode, "average"))
            for metric in ("R0", "stable", "preferred"):
                values = [row[metric] for row in cell_rows if row[metric] is not None]
                average[metric] = _mean(values)
            rows.append(average)
    return rows
