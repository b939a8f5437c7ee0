"""Pick-and-place planning: pure functions from the planning scene (`MotionModel`), a task and
the measured configuration to the segments the robot follows, testable without a simulator.

Each task runs through: [POLAR: drive the base where the grasp is reachable] -> transit to the
pre-grasp -> straight approach -> close the hand -> straight lift (`PlanPick`) -> measure the
object's pose in the hand, re-plan the place from it -> [POLAR: drive the base where the place
is reachable] -> transit to the pre-place -> slow straight descent -> open the hand -> straight
retreat (`PlanPlace`); after the last task, back home (`PlanHome`). A placement that cannot be
planned is skipped for the task's next alternative; a task with none left is `unreachable`.

The functions take everything explicitly: the model (whose scene each sets to the measured
configuration `q_plant` first: nothing planned earlier shows through), the task, the time `t`
(s) the plan starts at, a random generator and an `IkStats` to count the solves in (both
advanced in place: they belong to the caller), and the task's log, which they do not change:
they return an updated copy. None is a System or touches a Context. The moves of one grasp's
pick and of one place are `pick_and_place_moves`'.

Frames: W world, G gripper frame, O object body frame.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from station.control.base_placement import BasePoseCandidates
from station.control.grasps import Grasp, GraspCandidates, RankGrasps
from station.control.inverse_kinematics import DOWN, IkStats, UnreachableError
from station.control.motion_model import ArmSegment, MotionModel, OffsetGrasp, Segment
from station.control.pick_and_place_moves import (
    PickPlan,
    PlaceFromLift,
    PlanPickSegments,
    ReleaseInPlace,
)
from station.control.planning_scene import PlanningScene
from station.control.tasks import PickAndPlaceTask, Placement, TaskLog
from station.control.trajectories import PlanTransit, TrajectoryError


@dataclass(frozen=True, eq=False)
class PickOutcome:
    """What `PlanPick` found: the task's updated log, and the plan (None when no placement could
    be planned: the log says `unreachable`)."""

    log: TaskLog
    plan: PickPlan | None


@dataclass(frozen=True, eq=False)
class PlaceOutcome:
    """What `PlanPlace` found: the task's updated log (status `placed`, `dropped` or `failed`),
    the segments (the place; or, when it failed, opening the hand where it is) and POLAR's base
    (x, y, yaw) at the place (None when it did not drive)."""

    log: TaskLog
    segments: tuple[Segment, ...]
    base_q: np.ndarray | None


def Approaches(scene: PlanningScene, placement: Placement) -> list[tuple[float, float, float]]:
    """The directions (unit, in W) to try entering `placement` along: its `approach_W`; with
    `auto_approach`, straight down and then horizontal along -y, +y, -x, +x of its base's
    frame (the world's when it has none) as posed in `scene`, for slots that a straight descent
    collides in."""
    first = tuple(float(a) for a in placement.approach_W)
    if not placement.auto_approach:
        return [first]
    R_WB = np.eye(3)
    plant = scene.plant
    if placement.base and plant.HasModelInstanceNamed(placement.base):
        bodies = plant.GetBodyIndices(plant.GetModelInstanceByName(placement.base))
        if bodies:
            body = plant.get_body(bodies[0])
            R_WB = body.EvalPoseInWorld(scene.plant_context).rotation().matrix()
    approaches = [DOWN] if first == DOWN else [first, DOWN]
    for d in ((0, -1, 0), (0, 1, 0), (-1, 0, 0), (1, 0, 0)):
        a = R_WB @ np.asarray(d, dtype=float)
        a[2] = 0.0  # Horizontal in W even when the base is tilted.
        a = tuple(float(x) for x in a / np.linalg.norm(a))
        if all(np.linalg.norm(np.subtract(a, b)) > 1e-6 for b in approaches):
            approaches.append(a)
    return approaches


def EntersAlong(grasp: Grasp, X_WO_goal: RigidTransform, approach_W) -> bool:
    """Whether `grasp` can enter its place along `approach_W`: any grasp straight down; sideways
    (into a slot) only a grasp whose hand points along the approach at the place (within 25
    degrees), so that the hand follows the object in and backs straight out."""
    if tuple(approach_W) == DOWN:
        return True
    z_GW = (X_WO_goal @ grasp.X_GO_held().inverse()).rotation().matrix()[:, 2]
    return bool(z_GW @ np.asarray(approach_W, dtype=float) > np.cos(np.deg2rad(25.0)))


# ---- The pick. ----


def PlanPick(
    model: MotionModel,
    task: PickAndPlaceTask,
    q_plant: np.ndarray,
    t: float,
    rng: np.random.Generator,
    log: TaskLog,
    stats: IkStats | None = None,
) -> PickOutcome:
    """Plans `task`'s pick from the plant's positions q_plant at time t (s) (and checks its
    place), trying its placements, their approaches, POLAR's base poses and the grasps in order;
    the failures go in the returned log."""
    start = time.perf_counter()
    stats = stats if stats is not None else IkStats()
    solves = stats.solves
    log = copy.deepcopy(log)
    log.t_start = t
    scene = model.scene
    scene.SetPositions(q_plant)
    name = task.object_name
    asset = model.assets[name]
    X_WO_start = scene.X_WO(name)
    grasps = GraspCandidates(asset, model.hand_kind)
    if model.settings.grasp_offset_m > 0.0:
        offset_G = rng.uniform(-1.0, 1.0, 3) * model.settings.grasp_offset_m
        grasps = [OffsetGrasp(g, offset_G) for g in grasps]
        log.grasp_offset_m = [float(v) for v in offset_G]
    plan: PickPlan | None = None
    for k, placement in enumerate(task.placements):
        scene.SetPositions(q_plant)
        ranked = RankGrasps(
            grasps,
            X_WO_start,
            placement.X_WO,
            scene.p_WShoulder(),
            (asset.bbox_min, asset.bbox_max),
        )
        # A grasp known to reach this placement (the PlacementVerifier's) goes first.
        ranked.sort(key=lambda g, hint=placement.grasp_hint: g.name != hint)
        if not ranked:
            log.ik_failures.append(f"placement {k}: no grasp of this object for this hand")
            break
        bases: list[np.ndarray | None] = [None]
        if model.has_base:
            bases = list(
                BasePoseCandidates(scene, X_WO_start.translation(), q_plant[scene.arm_indices])
            )
        max_grasps = model.settings.max_grasps
        if placement.grasp_hint:
            # Verified with that grasp (the others parked away): a few grasps each way in,
            # then the next placement.
            max_grasps = model.settings.max_grasps_verified
        for approach_W in Approaches(scene, placement):
            where = f"placement {k}" + (
                "" if approach_W == DOWN else f" (approach {np.round(approach_W, 3).tolist()})"
            )
            aligned = [g for g in ranked if EntersAlong(g, placement.X_WO, approach_W)]
            for base_q in bases:
                for grasp in aligned[:max_grasps]:
                    try:
                        plan = PlanPickSegments(
                            model, task, k, grasp, approach_W, q_plant, t, rng, stats, base_q
                        )
                        log.placement_index = k
                        log.grasp = grasp.name
                        log.approach_W = list(approach_W)
                        break
                    except UnreachableError as e:
                        log.ik_failures.append(f"{where}: {e}")
                    except TrajectoryError as e:
                        log.trajectory_failures.append(f"{where}: grasp {grasp.name}: {e}")
                    except RuntimeError as e:  # A solver's failure: this grasp is not planned.
                        log.trajectory_failures.append(
                            f"{where}: grasp {grasp.name}: planning failed: {e}"
                        )
                    finally:
                        scene.SetPositions(q_plant)
                if plan is not None:
                    break
            if plan is not None:
                break
        if plan is not None:
            break
    log.plan_wall_s += time.perf_counter() - start
    log.ik_solves += stats.solves - solves
    if plan is None:
        log.status = "unreachable"
        log.t_done = t
    return PickOutcome(log=log, plan=plan)


# ---- The place. ----


def PlanPlace(
    model: MotionModel,
    task: PickAndPlaceTask,
    pick: PickPlan,
    q_plant: np.ndarray,
    t: float,
    rng: np.random.Generator,
    log: TaskLog,
    stats: IkStats | None = None,
) -> PlaceOutcome:
    """After `pick`'s lift: measures the object in the hand (from q_plant), re-plans the place
    from there, from time t (s). A dropped object or an unplannable place ends the task with
    the hand opened where it is."""
    start = time.perf_counter()
    stats = stats if stats is not None else IkStats()
    solves = stats.solves
    log = copy.deepcopy(log)
    log.t_grasped = t
    scene = model.scene
    scene.SetPositions(q_plant)
    name = task.object_name
    plan = pick.configurations
    X_GO = scene.X_WG().inverse() @ scene.X_WO(name)
    log.X_GO_measured = X_GO.GetAsMatrix4().tolist()
    # Dropped when the object's point that was grasped has left the gripper.
    held = np.linalg.norm(X_GO @ plan.grasp.X_OG.translation())
    placement = task.placements[pick.placement]
    placed: tuple[list[Segment], np.ndarray | None] | None = None
    q_lift = plan.q["lift"]
    if held > model.settings.dropped_m:
        log.status = "dropped"
    else:
        attempts = [X_GO] if model.settings.replan_with_measured_grasp else []
        attempts.append(plan.X_GO)
        for X_GO_try in attempts:
            try:
                placed = PlaceFromLift(
                    model, pick, X_GO_try, q_plant, name, placement, t, rng, stats
                )
                break
            except UnreachableError as e:
                log.ik_failures.append(f"place from the measured grasp: {e}")
            except TrajectoryError as e:
                log.trajectory_failures.append(f"place from the measured grasp: {e}")
            except RuntimeError as e:
                log.trajectory_failures.append(f"place: planning failed: {e}")
            finally:
                scene.SetPositions(q_plant)
        if placed is None:
            log.status = "failed"
    log.plan_wall_s += time.perf_counter() - start
    log.ik_solves += stats.solves - solves
    if placed is None:
        # Put nothing down: open the hand where it is and back off upwards.
        release = ReleaseInPlace(model, pick.hand_closed, q_lift, t)
        return PlaceOutcome(log=log, segments=(release,), base_q=None)
    segments, base_q = placed
    log.status = "placed"
    for segment in segments:
        if segment.name == "release":
            log.t_released = segment.t0 + model.settings.open_s
    return PlaceOutcome(log=log, segments=tuple(segments), base_q=base_q)


# ---- Home. ----


def PlanHome(
    model: MotionModel, q_plant: np.ndarray, t: float, stats: IkStats | None = None
) -> tuple[Segment, ...] | None:
    """The arm's transit from q_plant back to its home configuration from time t (s), or None
    when none is found."""
    scene = model.scene
    scene.SetPositions(q_plant)
    try:
        home = PlanTransit(
            scene,
            q_plant[scene.arm_indices],
            model.q_home,
            model.limits,
            move="return home",
            margin_m=model.settings.margin_m,
            params=model.ik_params,
            stats=stats,
        )
    except TrajectoryError:
        return None
    return (ArmSegment(model, "home", home, t),)
