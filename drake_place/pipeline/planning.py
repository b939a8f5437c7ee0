"""From scored candidates to a plan: the placement program (optimization.solve_placement) on the
scorer's output, and the plan as the JSON that `solve`, `place` and `run` write."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_place.errors import UserError
from drake_place.perception.perceive import PerceiveScenario
from drake_place.perception.preprocessing import VoxelDownsample
from drake_place.perception.segmentation import AREA, OBJECT
from drake_place.pipeline.config import PipelineConfig
from drake_place.scoring.placement_scorer import ScorePlacements, ScorerConfig
from drake_place.scoring.scene_candidates import AreaCloud, ObjectCloud
from optimization.placement_program import ProgramOptions
from optimization.plan import PlacementInfeasibleError, Plan
from optimization.ranked_placements import RankedPlacements
from optimization.solve_placement import SOLVERS, SolvePlacement

# Objective units lost per unplaced object (a partial plan's program, optimization.ProgramOptions).
UNPLACED_PENALTY = 100.0


def SolveRanked(
    ranked: RankedPlacements,
    *,
    solver: str = "lp",
    top_k: int | None = 10,
    allow_unplaced: bool = False,
    unplaced_penalty: float = UNPLACED_PENALTY,
    time_limit_s: float | None = None,
) -> Plan:
    """The plan for the scorer's candidates, with every placement's X_WO. An infeasible problem
    (objects that fit nowhere, more objects than locations) raises UserError naming the objects
    and suggesting --allow-unplaced."""
    if solver not in SOLVERS:
        raise UserError(f"--solver {solver}: expected one of {', '.join(SOLVERS)}")
    try:
        plan = SolvePlacement(
            ranked.problem,
            solver=solver,
            top_k=top_k,
            allow_unplaced=allow_unplaced,
            unplaced_penalty=unplaced_penalty,
            time_limit_s=time_limit_s,
        )
    except PlacementInfeasibleError as e:
        raise UserError(f"{e} (--allow-unplaced returns a partial plan)") from e
    return ranked.WithPoses(plan)


def _quaternion_wxyz(R: np.ndarray) -> list[float]:
    q = RotationMatrix(R).ToQuaternion()
    return [float(q.w()), float(q.x()), float(q.y()), float(q.z())]


def PlanToJson(plan: Plan) -> dict:
    """`{"plan": [{"object", "base", "configuration", "translation", "quaternion_wxyz",
    "score"}], "objective", "lp_bound", "gap", "build_seconds", "solve_seconds",
    "lp_integral", "unplaced", "solver", "num_variables", "num_constraints"}`; poses are the
    objects' model frames in W (m)."""
    rows = []
    for p in plan.placements:
        X = np.eye(4) if p.X_WO is None else np.asarray(p.X_WO)
        rows.append(
            {
                "object": p.object,
                "base": p.base,
                "configuration": int(p.configuration),
                "translation": [float(v) for v in X[:3, 3]],
                "quaternion_wxyz": _quaternion_wxyz(X[:3, :3]),
                "score": float(p.weight),
            }
        )
    return {
        "plan": rows,
        "objective": float(plan.objective),
        "lp_bound": None if plan.lp_bound is None else float(plan.lp_bound),
        "gap": None if plan.gap is None else float(plan.gap),
        "build_seconds": float(plan.build_seconds),
        "solve_seconds": float(plan.solve_seconds),
        "lp_integral": plan.lp_integral,
        "unplaced": list(plan.unplaced),
        "solver": plan.solver,
        "num_variables": int(plan.num_variables),
        "num_constraints": int(plan.num_constraints),
    }


# Voxel (m) of object clouds for scoring: the density of the training datasets' clouds.
OBJECT_SCORING_VOXEL_M = 0.005


@dataclass
class ScenarioPlan:
    """A scenario's perception, scoring and plan, with the seconds each took."""

    plan: Plan
    ranked: RankedPlacements
    seconds: dict[str, float] = field(default_factory=dict)
    missing: tuple[str, ...] = ()
    objects: tuple = ()  # scoring.scene_candidates.ObjectCloud of every perceived object.
    # The scoring's own steps (sample, features, score, semantic: seconds summed over the
    # workers' tasks) and how many candidates had their features computed.
    scoring_seconds: dict[str, float] = field(default_factory=dict)
    candidates_scored: int = 0
    # (object, area) pairs scored (of objects x areas; fewer with the scorer's `price_pairs`)
    # and the scoring's pricing rounds.
    pairs_scored: int = 0
    pricing_rounds: int = 1


def PlanScenario(
    scenario,
    model,
    config=None,
    *,
    source: str = "scenario",
    progress: bool = True,
) -> ScenarioPlan:
    """Perceives the scenario's objects and areas with its Kinects, scores every candidate and
    solves the placement program, with the settings of `config` (PipelineConfig: solver,
    top_k, allow_unplaced, seed, noise, scorer, workers, scheduler). Objects are reported by
    their model frames, whose start poses the scenario gives. `config.workers` local
    processes, or the dask cluster at `config.scheduler`, score the objects in parallel (the
    same plan). No robot reach limit: every area is scored."""
    config = config or PipelineConfig()
    seed = config.seed
    seconds: dict[str, float] = {}
    start = time.perf_counter()
    perception = PerceiveScenario(
        scenario, seed=seed, noise=config.noise, source=source, progress=progress
    )
    seconds["perception"] = time.perf_counter() - start
    X_WM = {o.name: RigidTransform(o.X_WO.GetDeterministicValue()) for o in scenario.objects}
    # Objects at the training clouds' density (5 mm), which also bounds the scoring time.
    objects = [
        ObjectCloud.FromWorldCloud(
            s.name, VoxelDownsample(s.cloud, config.object_voxel_m), X_WM[s.name].GetAsMatrix4()
        )
        for s in perception.segments
        if s.kind == OBJECT
    ]
    areas = [AreaCloud.Perceived(s.name, s.cloud) for s in perception.segments if s.kind == AREA]
    missing = tuple(perception.missing)
    if not objects:
        raise UserError(f"{source}: no object was perceived (missing: {list(perception.missing)})")
    if not areas:
        raise UserError(f"{source}: no placing area was perceived")
    scorer = dataclasses.replace(config.scorer or ScorerConfig(), seed=seed)
    start = time.perf_counter()
    del perception  # Its images and station are not needed any more.
    # Only the pairs that can matter to this program are scored (scoring.placement_scorer).
    pricing = (
        ProgramOptions(
            top_k=config.top_k,
            allow_unplaced=config.allow_unplaced,
            unplaced_penalty=UNPLACED_PENALTY,
        )
        if scorer.price_pairs
        else None
    )
    scored = ScorePlacements(
        objects,
        areas,
        model,
        scorer,
        progress=progress,
        workers=config.workers,
        scheduler=config.scheduler,
        pricing=pricing,
    )
    seconds["scoring"] = time.perf_counter() - start
    start = time.perf_counter()
    plan = SolveRanked(
        scored.ranked,
        solver=config.solver,
        top_k=config.top_k,
        allow_unplaced=config.allow_unplaced,
    )
    seconds["program"] = time.perf_counter() - start
    return ScenarioPlan(
        plan,
        scored.ranked,
        seconds,
        missing,
        tuple(objects),
        scoring_seconds=dict(scored.seconds),
        candidates_scored=int(scored.num_scored),
        pairs_scored=scored.pairs_scored,
        pricing_rounds=scored.pricing_rounds,
    )
