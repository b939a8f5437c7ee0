"""Placing many objects in a scene (Table VII, Sec. VIII-E; the loading tasks, Fig. 10, 12, 13):
plans by our method and by the paper's baselines, judged in simulation.

Methods, all on the same perceived clouds and the same sampled candidates:
- `ours`: the learnt scores (stability + semantic preference) and the placement program.
- `vertical`, `horizontal`: "objects were placed vertically, horizontally" (baselines.
  VerticalScores / HorizontalScores);
- `prior`: "according to configuration priors (e.g., flat surface prefers horizontal placing
  while dish-racks and holders prefer vertical placing)": vertical on the kinds in
  VERTICAL_PRIOR_KINDS, horizontal elsewhere.
"As no semantic cues were used in the baselines, placing areas were chosen randomly": each
object gets one area drawn (seeded) among those it has candidates on, no stacking; ties between
equal baseline scores are broken at random (seeded), and the placement program keeps the
footprints apart.
- `table-oracle` (ours, not the paper's): our stability scores and candidates, but the semantic
  log-potential replaced by one read from the preference table itself (ORACLE_LOG_POTENTIAL of
  the object's grade on the area's kind; a stacked candidate gets that of grade 1): a bound on
  what learnt semantics can reach, so the gap to it splits into semantics and the rest.

Judging (the paper asked two human raters; here everything is computed):
- stable: `station.scenes.layout_settling.SettleLayout`: the placed objects released together
  at their planned poses (each area's in a simulation of its own); still after 2 s, within 3 cm
  (horizontally) and 15 degrees of the plan, touching its base.
- correct: the library's preference table grades the object's category on the kind of area its
  pile stands on 'good' or better (`Library.is_semantically_correct`).
- preferred: within 15 degrees of a preferred orientation for that kind.
- score (0-5), RUBRIC: per area, 5 x the mean over the objects that ended up on it of
  (0.5 if stable + 0.3 if correct + 0.2 if preferred); the scene's score is the mean over the
  areas that received objects, times the fraction of the scene's objects that were placed.
Objects left unplaced count as neither stable nor correct.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Sequence

import numpy as np

from drake_place.evaluation.baselines import HorizontalScores, VerticalScores
from drake_place.pipeline.planning import PlanScenario, SolveRanked
from optimization.placement_problem import StackedCandidates
from optimization.ranked_placements import RankedPlacements
from station.control.controller import ObjectAssets
from station.generators.library import LoadLibrary
from station.scenes.layout_settling import Piles, SettleLayout

METHODS = ("vertical", "horizontal", "prior", "ours", "table-oracle")
# The oracle's semantic log-potential per preference grade (0 wrong .. 3 best): a wrong area
# outweighs any stability difference, good and best ones add what our learnt scores do.
ORACLE_LOG_POTENTIAL = {0: -10.0, 1: -1.0, 2: 1.0, 3: 2.0}
VERTICAL_PRIOR_KINDS = frozenset(
    {"dish_rack", "stemware_holder", "pen_holder", "hook", "hanging_rod", "utensil_organizer"}
)
RUBRIC = (
    "per area, 5 x mean over its objects of (0.5 stable + 0.3 semantically correct + 0.2 "
    "preferred orientation); scene = mean over the areas that received objects, times the "
    "fraction of the scene's objects that were placed"
)
STABLE_POINTS, CORRECT_POINTS, PREFERRED_POINTS = 0.5, 0.3, 0.2


def BaselineRanked(ranked, objects, area_kinds: dict[str, str], method: str, seed: int):
    """The RankedPlacements of a baseline: each object's candidates on one random area, scored
    by the baseline (plus a random tie-break below 1e-3), no stacked candidates."""
    if method not in ("vertical", "horizontal", "prior"):
        raise ValueError(f"method {method!r}: expected vertical, horizontal or prior")
    rng = np.random.default_rng(seed)
    problem = ranked.problem
    direct = problem.direct
    points = {o.name: o.cloud_O.xyz for o in objects}
    area_names = [a.name for a in problem.areas]
    keep, scores = [], []
    for i, obj in enumerate(problem.objects):
        rows = np.flatnonzero(direct.object_index == i)
        if len(rows) == 0:
            continue
        area = rng.choice(np.unique(direct.area_index[rows]))
        rows = rows[direct.area_index[rows] == area]
        R_WO = ranked.X_WO_direct[rows][:, :3, :3]
        vertical = VerticalScores(R_WO, points[obj.name])
        if method == "vertical":
            score = vertical
        elif method == "horizontal":
            score = 1.0 - vertical
        else:
            kind = area_kinds.get(area_names[area], "")
            score = (
                vertical
                if kind in VERTICAL_PRIOR_KINDS
                else HorizontalScores(R_WO, points[obj.name])
            )
        keep.append(rows)
        scores.append(score + rng.uniform(0.0, 1e-3, len(rows)))
    keep = np.concatenate(keep) if keep else np.zeros(0, dtype=int)
    score = np.concatenate(scores) if scores else np.zeros(0)
    order = np.argsort(keep, kind="stable")
    keep, score = keep[order], score[order]
    subset = direct.Subset(keep)
    subset = dataclasses.replace(subset, stability=score, preference=np.zeros(len(keep)))
    problem = dataclasses.replace(problem, direct=subset, stacked=StackedCandidates.Empty())
    return RankedPlacements(problem, ranked.X_WO_direct[keep], np.zeros((0, 4, 4)), ranked.X_OM)


def OracleRanked(ranked, categories: dict[str, str], area_kinds: dict[str, str]):
    """The RankedPlacements of `table-oracle`: every candidate's semantic log-potential set
    from the preference table (ORACLE_LOG_POTENTIAL of the grade of the object's category,
    `categories` by object name, on the area's kind); stacked candidates get grade 1's."""
    library = LoadLibrary()
    problem = ranked.problem
    direct, stacked = problem.direct, problem.stacked
    objects = [o.name for o in problem.objects]
    areas = [a.name for a in problem.areas]

    def potential(obj: str, area: str) -> float:
        try:
            grade = library.grade(categories[obj], area_kinds[area])
        except KeyError:
            grade = 0
        return ORACLE_LOG_POTENTIAL[int(grade)]

    table = {(i, r): potential(o, a) for i, o in enumerate(objects) for r, a in enumerate(areas)}
    preference = np.array(
        [
            table[(int(i), int(r))]
            for i, r in zip(direct.object_index, direct.area_index, strict=True)
        ]
    )
    direct = dataclasses.replace(direct, preference=preference)
    stacked = dataclasses.replace(
        stacked, preference=np.full(len(stacked.stability), ORACLE_LOG_POTENTIAL[1])
    )
    return dataclasses.replace(
        ranked, problem=dataclasses.replace(problem, direct=direct, stacked=stacked)
    )


def AreaOfPile(base: str, bases: dict[str, str], area_kinds: dict[str, str]) -> str:
    """The area a pile stands on, walking down from `base` ("" if none)."""
    seen = set()
    while base and base not in area_kinds and base not in seen:
        seen.add(base)
        base = bases.get(base, "")
    return base if base in area_kinds else ""


def PlanGrades(scenario, plan) -> dict | None:
    """The preference grades of a plan, without simulating it: per placed object the area its
    pile stands on and the preference table's grade of its category there (0 wrong .. 3 best),
    and the counts of correct (grade >= 2) and grade-0 objects over the scenario's objects.
    None when some object is not a library object (no preferences)."""
    library = LoadLibrary()
    assets = ObjectAssets(scenario)
    if any(o.name not in assets for o in scenario.objects):
        return None
    area_kinds = dict(scenario.area_kinds)
    bases = {p.object: p.base for p in plan.placements}
    grades = {}
    for p in plan.placements:
        area = AreaOfPile(p.base, bases, area_kinds)
        try:
            grade = library.grade(assets[p.object].category, area_kinds[area]) if area else 0
        except KeyError:
            grade = 0
        grades[p.object] = {"area": area, "grade": int(grade)}
    n = len(scenario.objects)
    correct = sum(g["grade"] >= 2 for g in grades.values())
    graded_0 = sum(g["grade"] == 0 for g in grades.values())
    return {
        "objects": n,
        "correct": correct,
        "graded_0": graded_0,
        "correct_fraction": correct / n if n else None,
        "graded_0_fraction": graded_0 / n if n else None,
        "per_object": grades,
    }


def JudgeLayout(scenario, plan, not_perceived: Sequence[str] = ()) -> list[dict]:
    """Every object of `scenario`: its planned base, the area its pile stands on, whether it
    is stable, correct and preferred (stable and in a preferred orientation) once the plan is
    settled in simulation, and its failure class: perception (in `not_perceived`), program
    (left unplaced), unstable (placed, did not stand), or None."""
    library = LoadLibrary()
    area_kinds = dict(scenario.area_kinds)
    assets = ObjectAssets(scenario)
    unknown = [o.name for o in scenario.objects if o.name not in assets]
    if unknown:
        raise ValueError(f"JudgeLayout: {unknown} are not library objects (no preferences)")
    poses = {p.object: np.asarray(p.X_WO) for p in plan.placements}
    bases = {p.object: p.base for p in plan.placements}
    # Each area's objects in a simulation of their own: one object's failed simulation
    # (a deep initial penetration) then spoils only its own area.
    by_area: dict[str, list[str]] = {}
    for name in poses:
        by_area.setdefault(AreaOfPile(bases[name], bases, area_kinds), []).append(name)
    settled = {
        s.name: s for s in SettleLayout(scenario, poses, bases, groups=list(by_area.values()))
    }
    # An area whose simulation failed (one object started deep in another and the contact
    # solver gave up): its piles again, each in a simulation of its own.
    for group in by_area.values():
        if any(not settled[n].simulated for n in group):
            piles = Piles(group, bases)
            again = SettleLayout(scenario, {n: poses[n] for n in group}, bases, groups=piles)
            settled |= {s.name: s for s in again}
    judged = []
    for o in scenario.objects:
        asset = assets[o.name]
        s = settled.get(o.name)
        area = AreaOfPile(bases.get(o.name, ""), bases, area_kinds)
        kind = area_kinds.get(area, "")
        stable = bool(s is not None and s.stable)
        correct = bool(kind) and _correct(library, asset.category, kind)
        preferred = stable and bool(kind) and asset.is_preferred(s.final_X_WO[:3, :3], kind)
        failure = None
        if s is None:
            failure = "perception" if o.name in not_perceived else "program"
        elif not stable:
            failure = "unstable"
        judged.append(
            {
                "name": o.name,
                "category": asset.category,
                "base": bases.get(o.name, ""),
                "area": area,
                "area_kind": kind,
                "placed": s is not None,
                "stable": stable,
                "correct": correct,
                "preferred": preferred,
                "translation_m": None if s is None else _finite(s.translation_m),
                "horizontal_m": None if s is None else _finite(s.horizontal_m),
                "drop_m": None if s is None else _finite(s.drop_m),
                "rotation_deg": None if s is None else _finite(s.rotation_deg),
                "failure": failure,
            }
        )
    return judged


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _correct(library, category: str, kind: str) -> bool:
    try:
        return bool(library.is_semantically_correct(category, kind))
    except KeyError:
        return False


def ObjectPoints(judged: dict) -> float:
    """An object's rubric points (0..1)."""
    return (
        STABLE_POINTS * judged["stable"]
        + CORRECT_POINTS * judged["correct"]
        + PREFERRED_POINTS * judged["preferred"]
    )


def RubricScore(judged: Sequence[dict]) -> tuple[float, dict[str, float]]:
    """(scene score 0-5, per-area scores) by RUBRIC."""
    groups: dict[str, list[float]] = {}
    for j in judged:
        if j["placed"]:
            groups.setdefault(j["area"], []).append(ObjectPoints(j))
    per_area = {a: 5.0 * float(np.mean(v)) for a, v in groups.items()}
    if not per_area:
        return 0.0, per_area
    placed = sum(len(v) for v in groups.values()) / len(judged)
    return float(np.mean(list(per_area.values()))) * placed, per_area


def Percentages(judged: Sequence[dict]) -> dict[str, float]:
    n = max(len(judged), 1)
    return {
        "stable": 100.0 * sum(j["stable"] for j in judged) / n,
        "correct": 100.0 * sum(j["correct"] for j in judged) / n,
        "preferred": 100.0 * sum(j["preferred"] for j in judged) / n,
    }


def LimitObjects(scenario, max_objects: int | None):
    """A copy of `scenario` with its first `max_objects` objects only (None: all)."""
    scenario = copy.deepcopy(scenario)
    if max_objects is not None:
        scenario.objects = list(scenario.objects)[:max_objects]
    return scenario


def PlanAndJudge(
    scenario, model, methods: Sequence[str], pipeline, *, source: str, progress: bool = True
) -> dict[str, dict]:
    """Perceives and scores `scenario` once (with the settings of `pipeline`, a
    PipelineConfig, partial plans allowed), then plans it by each method and judges the
    layouts; per method: objects (judged), stable/correct/preferred %, score, per-area
    scores, unplaced names and seconds."""
    start = time.perf_counter()
    pipeline = dataclasses.replace(pipeline, allow_unplaced=True)
    seed = pipeline.seed
    scene = PlanScenario(scenario, model, pipeline, source=source, progress=progress)
    shared_s = time.perf_counter() - start
    out = {}
    for method in methods:
        start = time.perf_counter()
        if method == "ours":
            plan = scene.plan
        elif method == "table-oracle":
            categories = {n: a.category for n, a in ObjectAssets(scenario).items()}
            ranked = OracleRanked(scene.ranked, categories, dict(scenario.area_kinds))
            plan = SolveRanked(ranked, solver="lp", top_k=10, allow_unplaced=True)
        else:
            ranked = BaselineRanked(
                scene.ranked, scene.objects, dict(scenario.area_kinds), method, seed
            )
            plan = SolveRanked(ranked, solver="lp", top_k=10, allow_unplaced=True)
        plan_s = time.perf_counter() - start
        start = time.perf_counter()
        judged = JudgeLayout(scenario, plan, scene.missing)
        score, per_area = RubricScore(judged)
        out[method] = {
            "objects": judged,
            **Percentages(judged),
            "score": score,
            "area_scores": per_area,
            "unplaced": [j["name"] for j in judged if not j["placed"]],
            "seconds": {
                "perceive_score": shared_s,
                "plan": plan_s,
                "judge": time.perf_counter() - start,
            },
        }
    return out
