"""The moves of one pick and one place, for `pick_and_place_planning`: the segments from the
measured configuration to the lifted object with one grasp (`PlanPickSegments`), and from the lift
to the retreat after letting go (`PlaceFromLift`, `PlaceSegments`). Pure functions of their
arguments (the model's planning scene is scratch, see `motion_model`); each raises
UnreachableError or TrajectoryError when its moves cannot be planned.

Frames: W world, G gripper frame, O object body frame.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from station.control.base_placement import BasePoseCandidates, PlanBaseDrive
from station.control.grasps import Grasp, PivotedPose, PivotGripperPoses
from station.control.inverse_kinematics import (
    IkStats,
    LinePoses,
    PickPlaceConfigurations,
    SolvePickAndPlace,
    UnreachableError,
)
from station.control.motion_model import (
    ArmSegment,
    BaseSegment,
    CartesianLine,
    CartesianPath,
    HoldSegment,
    MotionModel,
    Segment,
    SetBase,
)
from station.control.tasks import PickAndPlaceTask, Placement
from station.control.trajectories import PlanTransit, TrajectoryError

PIVOT_STEPS = 18  # IK points along a pivot (5 degrees apart for a quarter turn).


@dataclass(frozen=True, eq=False)
class PickPlan:
    """A planned pick: the segments from the plan's start to the lifted object, and what the
    place is planned from."""

    segments: tuple[Segment, ...]
    placement: int  # Which of the task's placements it is for.
    configurations: PickPlaceConfigurations  # Its configurations (`lift` as actually reached).
    hand_closed: np.ndarray  # The hand's closed set-point (rad or m).
    approach_W: tuple[float, float, float]  # How the placement is entered (Placement).
    base_q: np.ndarray | None  # POLAR's base (x, y, yaw) at the pick; None for a fixed arm.


# ---- The pick. ----


def PlanPickSegments(
    model: MotionModel,
    task: PickAndPlaceTask,
    k: int,
    grasp: Grasp,
    approach_W: tuple[float, float, float],
    q_plant: np.ndarray,
    t: float,
    rng: np.random.Generator,
    stats: IkStats,
    base_q: np.ndarray | None = None,
) -> PickPlan:
    """The pick of placement k of `task` with `grasp`, entering the place along `approach_W`,
    from q_plant at time t (s) (POLAR: from base pose base_q, driven to first); raises
    UnreachableError or TrajectoryError. Leaves `model.scene` changed."""
    scene = model.scene
    settings = model.settings
    name = task.object_name
    placement = task.placements[k]
    supports = scene.Supports(name)
    segments: list[Segment] = []
    q_arm = q_plant[scene.arm_indices]

    def solve() -> PickPlaceConfigurations:
        return SolvePickAndPlace(
            scene,
            name,
            placement.X_WO,
            [grasp],
            q_arm,
            base=placement.base,
            params=model.ik_params,
            rng=rng,
            stats=stats,
            pick_only=model.has_base,
            supports=supports,
            approach_W=approach_W,
        )

    if base_q is not None:
        drive = PlanBaseDrive(scene, q_plant[scene.base_indices], base_q, q_arm, name)
        SetBase(scene, base_q)
        plan = solve()
        if drive is not None:
            segments.append(BaseSegment(model, "drive_to_pick", drive, q_arm, t))
    else:
        plan = solve()
    hand_closed = grasp.command.closed_set_point(model.kp_hand, model.hand_lower)
    t_now = segments[-1].t1 if segments else t
    transit = PlanTransit(
        scene,
        q_arm,
        plan.q["pre_grasp"],
        model.limits,
        object_name=name,
        move="transit to the pre-grasp",
        margin_m=settings.margin_m,
        params=model.ik_params,
        stats=stats,
    )
    segments.append(ArmSegment(model, "transit_to_pre_grasp", transit, t_now))
    approach = CartesianLine(
        model,
        plan.q["pre_grasp"],
        plan.poses.X_WG["grasp"],
        name,
        "approach",
        settings.approach_speed_m_per_s,
        ignore=[name, *supports],
        stats=stats,
    )
    segments.append(ArmSegment(model, "approach", approach, segments[-1].t1))
    segments.append(
        HoldSegment(
            model,
            "close",
            plan.q["grasp"],
            settings.close_s + settings.hold_after_close_s,
            segments[-1].t1,
            model.hand_open,
            hand_closed,
            settings.close_s,
        )
    )
    scene.SetHandPositions(np.asarray(grasp.command.contact_positions))
    with scene.Carrying(name, plan.X_GO, check=False):
        lift_from = plan.q["grasp"]
        if grasp.pivot is not None:
            poses = PivotGripperPoses(
                scene.X_WO(name),
                grasp.X_OG,
                grasp.pivot,
                np.linspace(0.0, 1.0, PIVOT_STEPS + 1)[1:],
            )
            pivot, path = CartesianPath(
                model,
                plan.q["grasp"],
                poses,
                name,
                "pivot",
                settings.pivot_speed_m_per_s,
                ignore=[name, *supports],
                stats=stats,
            )
            segments.append(
                ArmSegment(model, "pivot", pivot, segments[-1].t1, hand_closed, hand_closed)
            )
            lift_from = path[-1]
            if grasp.command.lift_squeeze is not None:
                # Tipped up on its edge: squeeze harder before taking its whole weight.
                firm = grasp.command.closed_set_point(
                    model.kp_hand, model.hand_lower, grasp.command.lift_squeeze
                )
                segments.append(
                    HoldSegment(
                        model,
                        "tighten",
                        lift_from,
                        settings.close_s,
                        segments[-1].t1,
                        hand_closed,
                        firm,
                        settings.close_s / 2,
                    )
                )
                hand_closed = firm
        lift, path = CartesianPath(
            model,
            lift_from,
            LinePoses(scene.X_WG(lift_from), plan.poses.X_WG["lift"]),
            name,
            "lift",
            settings.lift_speed_m_per_s,
            ignore=supports,
            stats=stats,
        )
    plan = dataclasses.replace(plan, q={**plan.q, "lift": path[-1]})
    segments.append(ArmSegment(model, "lift", lift, segments[-1].t1, hand_closed, hand_closed))
    if not model.has_base:
        # Check now that the place can be reached from this lift (POLAR drives first).
        PlaceSegments(model, plan, name, placement.base, hand_closed, 0.0, placement.X_WO, stats)
    return PickPlan(
        segments=tuple(segments),
        placement=k,
        configurations=plan,
        hand_closed=hand_closed,
        approach_W=tuple(approach_W),
        base_q=None if base_q is None else np.array(base_q, dtype=float),
    )


# ---- The place. ----


def PlaceFromLift(
    model: MotionModel,
    pick: PickPlan,
    X_GO: RigidTransform,
    q_plant: np.ndarray,
    name: str,
    placement: Placement,
    t: float,
    rng: np.random.Generator,
    stats: IkStats,
) -> tuple[list[Segment], np.ndarray | None]:
    """The place of `pick`'s object held at X_GO, from its lift at time t (s), and POLAR's
    base pose for it (None for a fixed arm); raises UnreachableError or TrajectoryError."""
    scene = model.scene
    plan = pick.configurations
    q_lift = plan.q["lift"]
    X_WO_goal = placement.X_WO

    def solve(t_now: float) -> list[Segment]:
        solved = SolvePickAndPlace(
            scene,
            name,
            X_WO_goal,
            [plan.grasp],
            q_lift,
            base=placement.base,
            params=model.ik_params,
            rng=rng,
            stats=stats,
            place_only=(plan.grasp, q_lift, X_GO),
            hints={k: v for k, v in plan.q.items() if k != "lift"},
            approach_W=pick.approach_W,
        )
        return PlaceSegments(
            model, solved, name, placement.base, pick.hand_closed, t_now, X_WO_goal, stats
        )

    if not model.has_base:
        return solve(t), None
    # Drive, carrying the object as lifted, where the place is reachable.
    q = scene.positions()
    q[scene.arm_indices] = q_lift
    scene.SetPositions(q)
    X_WG_place = X_WO_goal @ X_GO.inverse()
    scene.SetHandPositions(np.asarray(plan.grasp.command.contact_positions))
    base_now = q_plant[scene.base_indices]
    failure: Exception | None = None
    with scene.Carrying(name, X_GO, check=True):
        candidates = list(BasePoseCandidates(scene, X_WG_place.translation(), q_lift))
    for base_q in candidates:
        segments: list[Segment] = []
        try:
            with scene.Carrying(name, X_GO, check=True):
                drive = PlanBaseDrive(scene, base_now, base_q, q_lift, name)
            t_now = t
            if drive is not None:
                segments.append(
                    BaseSegment(model, "drive_to_place", drive, q_lift, t, pick.hand_closed)
                )
                t_now = segments[-1].t1
            SetBase(scene, base_q)
            segments += solve(t_now)
            return segments, np.array(base_q, dtype=float)
        except (UnreachableError, TrajectoryError) as e:
            failure = e
            SetBase(scene, base_now)
    raise failure or UnreachableError(name, "place", "no base placement reaches it")


def PlaceSegments(
    model: MotionModel,
    plan: PickPlaceConfigurations,
    name: str,
    base: str,
    hand_closed: np.ndarray,
    t: float,
    X_WO_goal: RigidTransform,
    stats: IkStats,
) -> list[Segment]:
    """Transit to the pre-place, descend, open, retreat, from time t (s); raises
    TrajectoryError or UnreachableError. Restores the object's pose in `model.scene`."""
    scene = model.scene
    settings = model.settings
    q = plan.q
    scene.SetHandPositions(np.asarray(plan.grasp.command.contact_positions))
    with scene.Carrying(name, plan.X_GO, check=True):
        transit = PlanTransit(
            scene,
            q["lift"],
            q["pre_place"],
            model.limits,
            object_name=name,
            move="transit to the pre-place",
            margin_m=settings.margin_m,
            params=model.ik_params,
            stats=stats,
        )
    near = [base] if base else []
    closed = hand_closed
    segments = [ArmSegment(model, "transit_to_pre_place", transit, t, closed, closed)]
    with scene.Carrying(name, plan.X_GO, check=False):
        if "unpivot" in plan.poses.X_WG:
            # Down beside the goal, tipped up; then tipped down onto it about its edge.
            descent = CartesianLine(
                model,
                q["pre_place"],
                plan.poses.X_WG["unpivot"],
                name,
                "descent",
                settings.descent_speed_m_per_s,
                ignore=near,
                stats=stats,
            )
            segments.append(ArmSegment(model, "descent", descent, segments[-1].t1, closed, closed))
            R_WG = plan.poses.X_WG["unpivot"].rotation()
            p_OG = plan.X_GO.inverse().translation()  # The pinched point of the object.
            poses = [
                RigidTransform(R_WG, PivotedPose(X_WO_goal, plan.grasp.pivot, f) @ p_OG)
                for f in np.linspace(1.0, 0.0, PIVOT_STEPS + 1)[1:]
            ]
            unpivot, path = CartesianPath(
                model,
                descent.value(descent.end_time()).ravel(),
                poses,
                name,
                "unpivot",
                settings.pivot_speed_m_per_s,
                ignore=[*near, name],
                stats=stats,
            )
            segments.append(ArmSegment(model, "unpivot", unpivot, segments[-1].t1, closed, closed))
            q_place = path[-1]
        else:
            # Down the line from the pre-place: quickly to `final_descent_m` short of the
            # place, then slowly.
            X_WG_pre = scene.X_WG(q["pre_place"])
            X_WG_place = plan.poses.X_WG["place"]
            p_pre, p_place = X_WG_pre.translation(), X_WG_place.translation()
            length = float(np.linalg.norm(p_place - p_pre))
            stages = [(X_WG_pre, X_WG_place, "descent", settings.descent_speed_m_per_s)]
            if length > settings.final_descent_m + 0.01:
                s = 1.0 - settings.final_descent_m / length
                X_WG_mid = RigidTransform(X_WG_place.rotation(), p_pre + s * (p_place - p_pre))
                stages = [
                    (X_WG_pre, X_WG_mid, "lower", settings.lower_speed_m_per_s),
                    (X_WG_mid, X_WG_place, "descent", settings.descent_speed_m_per_s),
                ]
            path = [q["pre_place"]]
            for X_from, X_to, stage, speed in stages:
                move, path = CartesianPath(
                    model,
                    path[-1],
                    LinePoses(X_from, X_to),
                    name,
                    stage,
                    speed,
                    ignore=near,
                    stats=stats,
                )
                segments.append(ArmSegment(model, stage, move, segments[-1].t1, closed, closed))
            q_place = path[-1]
    segments.append(
        HoldSegment(
            model,
            "release",
            q_place,
            settings.open_s + settings.hold_after_open_s,
            segments[-1].t1,
            closed,
            model.hand_open,
            settings.open_s,
        )
    )
    scene.SetHandPositions(model.hand_open)
    X_WO_start = scene.X_WO(name)
    scene.SetObjectPose(name, scene.X_WG(q_place) @ plan.X_GO)
    try:
        retreat = CartesianLine(
            model,
            q_place,
            plan.poses.X_WG["retreat"],
            name,
            "retreat",
            settings.retreat_speed_m_per_s,
            ignore=[name, *near],  # The open hand backs off what it was touching.
            stats=stats,
        )
    finally:
        scene.SetObjectPose(name, X_WO_start)
    segments.append(ArmSegment(model, "retreat", retreat, segments[-1].t1))
    return segments


def ReleaseInPlace(
    model: MotionModel, hand_closed: np.ndarray | None, q_arm: np.ndarray, t: float
) -> Segment:
    """Opening the hand (from `hand_closed`, or open) with the arm held at q_arm (rad), from
    time t (s)."""
    closed = hand_closed if hand_closed is not None else model.hand_open
    settings = model.settings
    return HoldSegment(
        model,
        "release_in_place",
        q_arm,
        settings.open_s + settings.hold_after_open_s,
        t,
        closed,
        model.hand_open,
        settings.open_s,
    )
