"""`drake-place experiment table7` and `experiment loading`: the end-to-end scenes of Table VII
and the multi-object loading tasks (Fig. 10, 12, 13), run (resumably) and tabulated.

Each (scene, trial) is perceived and scored once; every method's plan of it is judged
(`scene_layouts.PlanAndJudge`) and recorded as one JSON line (`robot_trials.TrialRecords`), so
an interrupted experiment resumes with the next scene. Trial k has seed `seed + k` (Kinect
noise, sampling, the baselines' random areas). The loading tasks can instead be carried out by
the arm (`execute`): one `RunScenario` per task, its objects' outcomes measured after the run.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from drake_place.evaluation.robot_trials import ClassifyFailure, TrialRecords
from drake_place.evaluation.scene_layouts import (
    METHODS,
    RUBRIC,
    AreaOfPile,
    LimitObjects,
    Percentages,
    PlanAndJudge,
    RubricScore,
)
from drake_place.evaluation.trial_workers import RunJobs
from drake_place.learning import DefaultModelPath, LoadPlacementModel
from drake_place.pipeline.config import PipelineConfig
from drake_place.pipeline.run import RunScenario
from drake_place.scoring.model_loading import LoadPlacementModelForUser
from drake_place.visualization.scene_view import LoadUserScenario

TABLE7_SCENES = ("office_1", "office_2", "office_3", "apt_1", "apt_2")
LOADING_TASKS = (
    "dish_rack_loading",
    "small_table",
    "closet_rod",
    "bookshelf",
    "fridge",
    "room_arrangement",
)
# What the paper reports of each loading task (they are figures, not tables).
LOADING_PAPER = {
    "dish_rack_loading": "Fig. 10 left, 13: 16 plates vertically in the rack; on the robot, "
    "less than 5 % of 80 placements (5 attempts) failed",
    "small_table": "Fig. 10 middle: 17 objects stacked on a small table; the two top-most "
    "plates in a wrong configuration",
    "closet_rod": "Fig. 10 right: hangers aligned on the rod; the right-most one off the rod",
    "bookshelf": "Fig. 12 top: items arranged on the bookshelf by POLAR",
    "fridge": "Fig. 12 bottom: items put into the fridge by POLAR",
    "room_arrangement": "Fig. 13: 14 objects arranged in a room by POLAR (bookshelf, fridge, "
    "recycle bin, whiteboard)",
}


@dataclass
class SceneConfig:
    scenes: Sequence[str]
    methods: Sequence[str] = METHODS
    trials: int = 1
    seed: int = 0
    max_objects: int | None = None
    records: Path = Path("out/experiments/table7.jsonl")
    model: Path | None = None
    execute: bool = False  # Loading only: carry the plan out with the arm.
    progress: bool = True
    run: bool = True  # False: tabulate the records as they are.
    workers: int = 1  # Scenes run side by side, each in a process of its own (apt_1: ~3 GB).
    # The pipeline's settings (drake_place.pipeline.config); each trial sets its seed.
    pipeline: PipelineConfig = field(default_factory=PipelineConfig)


def _Id(scene: str, method: str, trial: int, max_objects: int | None, execute: bool) -> str:
    limited = "" if max_objects is None else f"[:{max_objects}]"
    return f"{scene}{limited}/{method}{'/executed' if execute else ''}/{trial}"


def _Load(scene: str, max_objects: int | None):
    scenario, source = LoadUserScenario(scene)
    return LimitObjects(scenario, max_objects), source


def RunScenes(config: SceneConfig, experiment: str) -> list[dict]:
    """The records of every (scene, method, trial) asked for, running those missing."""
    if config.execute and list(config.methods) != ["ours"]:
        raise ValueError("executing a scene runs our method only (methods: ours)")
    config.scenes = list(dict.fromkeys(config.scenes))
    # Loaded now, so that a bad scene name fails before hours of work.
    scenarios = {scene: _Load(scene, config.max_objects)[0] for scene in config.scenes}
    model_path = Path(config.model) if config.model is not None else DefaultModelPath()
    LoadPlacementModelForUser(model_path)  # A bad model file fails now, in this process.
    # Records of another model (the same path retrained) are not reused.
    model_digest = hashlib.sha256(model_path.read_bytes()).hexdigest()[:16]
    records = TrialRecords(config.records)
    wanted = []
    jobs = []
    for scene in config.scenes:
        for trial in range(config.trials):
            ids = {
                m: _Id(scene, m, trial, config.max_objects, config.execute) for m in config.methods
            }
            for i in ids.values():
                expected = {
                    "seed": config.seed + trial,
                    "model_file": str(model_path),
                    "model_digest": model_digest,
                }
                records.CheckReusable(i, expected)
            wanted += ids.values()
            if config.run and any(i not in records.records for i in ids.values()):
                jobs.append((scene, trial, ids))
    bar = tqdm(
        total=len(jobs), desc=f"{experiment} scenes", unit="scene", disable=not config.progress
    )

    def done(index: int, status: str, value) -> None:
        scene, trial, ids = jobs[index]
        scenario = scenarios[scene]
        if status == "ok":
            results = value
        else:  # Recorded, and the experiment goes on.
            results = {m: _ErrorResult(scenario, value) for m in config.methods}
        for method, result in results.items():
            if ids[method] in records.records:
                continue
            records.Append(
                {
                    "id": ids[method],
                    "experiment": experiment,
                    "scene": scene,
                    "method": method,
                    "trial": trial,
                    "seed": config.seed + trial,
                    "max_objects": config.max_objects,
                    "model_file": str(model_path),
                    "model_digest": model_digest,
                    "executed": config.execute,
                    "num_objects": len(scenario.objects),
                    "num_areas": len(scenario.area_kinds),
                    **result,
                }
            )
        bar.update()
        bar.set_postfix_str(f"{scene} trial {trial}")

    work = [
        (
            SceneJob,
            (scene, config.max_objects, config.seed + trial, str(model_path),
             list(config.methods), config.execute, config.pipeline),
        )
        for scene, trial, _ in jobs
    ]  # fmt: skip
    RunJobs(work, config.workers, done)
    bar.close()
    return [records.records[i] for i in wanted if i in records.records]


def SceneJob(
    scene: str,
    max_objects: int | None,
    seed: int,
    model_path: str,
    methods: list[str],
    execute: bool,
    pipeline: PipelineConfig | None = None,
) -> dict[str, dict]:
    """One scene's results per method (for a worker process): planned and judged, or executed."""
    model = LoadPlacementModel(model_path)
    scenario, source = _Load(scene, max_objects)
    scenario.random_seed = seed
    pipeline = dataclasses.replace(pipeline or PipelineConfig(), seed=seed)
    if execute:
        return {"ours": ExecuteScene(scenario, model, source, pipeline)}
    return PlanAndJudge(scenario, model, methods, pipeline, source=source, progress=False)


def _ErrorResult(scenario, error) -> dict:
    names = [o.name for o in scenario.objects]
    return {
        "objects": [],
        "stable": 0.0,
        "correct": 0.0,
        "preferred": 0.0,
        "score": 0.0,
        "area_scores": {},
        "unplaced": names,
        "error": f"{type(error).__name__}: {' '.join(str(error).split())[:500]}",
        "seconds": {},
    }


def ExecuteScene(scenario, model, source: str, pipeline: PipelineConfig) -> dict:
    """Runs the scene with the arm; the same fields as PlanAndJudge's, from the run's
    outcomes, plus each object's failure class."""
    result = RunScenario(scenario, model, pipeline, source=source)
    summary = result.Summary()
    verdicts: dict[str, list] = {}
    if result.verification is not None:
        for v in result.verification.verdicts:
            verdicts.setdefault(v.object, []).append({"reachable": v.reachable, "stable": v.stable})
    bases = {o["name"]: o.get("base", "") for o in summary["objects"]}
    area_kinds = dict(scenario.area_kinds)
    judged = []
    for o in summary["objects"]:
        judged.append(
            {
                "name": o["name"],
                "category": o.get("category", ""),
                "base": o.get("base", ""),
                "area": AreaOfPile(o.get("base", ""), bases, area_kinds),
                "area_kind": o.get("area_kind", ""),
                "placed": o.get("status") == "placed",
                "stable": bool(o["stable"]),
                "correct": bool(o["correct"]),
                "preferred": bool(o["stable"] and o["preferred"]),
                "status": o.get("status"),
                "failure": ClassifyFailure(o, o.get("candidates", {}), verdicts.get(o["name"], [])),
            }
        )
    score, per_area = RubricScore(judged)
    return {
        "objects": judged,
        **Percentages(judged),
        "score": score,
        "area_scores": per_area,
        "unplaced": [j["name"] for j in judged if not j["placed"]],
        "seconds": summary["timings"],
    }


def _Mean(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def SceneRows(records: Sequence[dict], table: str, paper_of) -> list[dict]:
    """Per method and scene (trials averaged), then the method's `average` over scenes."""
    rows = []
    methods = list(dict.fromkeys(r["method"] for r in records))
    for method in methods:
        scene_rows = []
        for scene in dict.fromkeys(r["scene"] for r in records if r["method"] == method):
            mine = [r for r in records if r["method"] == method and r["scene"] == scene]
            failures: dict[str, int] = {}
            for r in mine:
                for o in r["objects"]:
                    # Stable but on an area not graded good for it: a failure of semantics.
                    failure = o.get("failure") or (
                        "wrong_area" if o.get("placed") and not o.get("correct") else None
                    )
                    if failure:
                        failures[failure] = failures.get(failure, 0) + 1
            # From the judged objects of the records (so the rubric can be re-applied).
            judged = [(Percentages(r["objects"]), RubricScore(r["objects"])[0]) for r in mine]
            judged = [j if r["objects"] else ({}, 0.0) for j, r in zip(judged, mine, strict=True)]
            scene_rows.append(
                {
                    "table": table,
                    "scene": scene,
                    "method": method,
                    "trials": len(mine),
                    "objects": mine[0]["num_objects"],
                    "areas": mine[0]["num_areas"],
                    "stable": _Mean(p.get("stable", 0.0) for p, _ in judged),
                    "correct": _Mean(p.get("correct", 0.0) for p, _ in judged),
                    "preferred": _Mean(p.get("preferred", 0.0) for p, _ in judged),
                    "score": _Mean(score for _, score in judged),
                    "unplaced": _Mean(len(r["unplaced"]) for r in mine),
                    "failures": failures,
                    "paper": paper_of(method, scene),
                }
            )
        rows += scene_rows
        rows.append(
            {
                "table": table,
                "scene": "average",
                "method": method,
                "trials": sum(r["trials"] for r in scene_rows),
                "stable": _Mean(r["stable"] for r in scene_rows),
                "correct": _Mean(r["correct"] for r in scene_rows),
                "preferred": _Mean(r["preferred"] for r in scene_rows),
                "score": _Mean(r["score"] for r in scene_rows),
                "paper": paper_of(method, "average"),
            }
        )
    return rows


def LoadingFigure(method: str, scene: str) -> dict:
    return {"figure": LOADING_PAPER.get(scene)}


def _fmt(value, spec: str) -> str:
    return "–" if value is None else format(value, spec)


def SceneMarkdown(title: str, rows: Sequence[dict], notes: Sequence[str]) -> str:
    """The page: one table of scenes x methods (St, Co, Sc; the paper's in brackets)."""
    lines = [f"# {title}", ""]
    has_paper = any("stable" in r["paper"] for r in rows)
    lines.append("| scene | method | St % | Co % | pref % | Sc (0-5) | unplaced |")
    lines.append("|---|---|---|---|---|---|---|")
    for r in rows:
        p = r["paper"]

        def both(key: str, spec: str, r=r, p=p) -> str:
            mine = _fmt(r.get(key), spec)
            return f"{mine} ({_fmt(p.get(key), spec)})" if has_paper and key in p else mine

        lines.append(
            f"| {r['scene']} | {r['method']} | {both('stable', '.0f')} | "
            f"{both('correct', '.0f')} | {_fmt(r.get('preferred'), '.0f')} | "
            f"{both('score', '.1f')} | {_fmt(r.get('unplaced'), '.1f')} |"
        )
    lines += _FailureLines(rows)
    figures = [r for r in rows if r["paper"].get("figure")]
    if figures:
        lines += ["", "## The paper's figures", ""]
        lines += [f"- {r['scene']}: {r['paper']['figure']}" for r in figures]
    lines += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"


def _FailureLines(rows: Sequence[dict]) -> list[str]:
    """A table of each method's failure classes summed over its scenes' trials (nothing when
    the rows carry none)."""
    totals: dict[str, dict[str, int]] = {}
    for r in rows:
        if r["scene"] != "average" and "failures" in r:
            mine = totals.setdefault(r["method"], {"objects": 0})
            mine["objects"] += r.get("objects", 0) * r.get("trials", 1)
            for failure, count in r["failures"].items():
                mine[failure] = mine.get(failure, 0) + count
    classes = sorted({k for t in totals.values() for k in t} - {"objects"})
    if not classes:
        return []
    lines = ["", "## Failure classes", ""]
    lines.append("| method | objects | " + " | ".join(classes) + " |")
    lines.append("|---|---|" + "---|" * len(classes))
    for method, t in totals.items():
        counts = " | ".join(str(t.get(c, 0)) for c in classes)
        lines.append(f"| {method} | {t['objects']} | {counts} |")
    lines += [
        "",
        "Objects over all scenes and trials. A stable object on an area its category is not "
        "graded good on is `wrong_area`; the others are the stage at which the object failed "
        "(perception: not seen; program: left out; unstable: released but did not stay).",
    ]
    return lines


SCENE_NOTES = [
    "All methods place the same perceived clouds (simulated Kinects) and the same sampled "
    "candidates; the baselines choose each object's area at random (seeded) and use no "
    "stacking, as in the paper.",
    "Judged in simulation, not by human raters: every planned object is released at its "
    "planned pose and the layout is simulated for 2 s (each area apart). St: still, within 3 "
    "cm horizontally and 15 degrees of the plan, touching its base (settling onto it from a "
    "little above is allowed). Co: the preference table grades the object's category "
    "'good' or better on the area its pile stands on. pref: within 15 degrees of a preferred "
    "orientation there.",
    f"Sc (automatic rubric): {RUBRIC}.",
    "Unplaced objects (left out by the placement program, or not seen by the Kinects) count "
    "as neither stable nor correct.",
    "Averages are the mean over the scenes (the paper's Average column).",
]
LOADING_NOTES = [
    "Our method only (the paper shows these tasks as figures, without baselines): the scene's "
    "perceived clouds, the learnt scores and the placement program; with --execute the arm "
    "carries the plan out and the outcomes are measured after the run.",
    *SCENE_NOTES[1:],
]
