"""POLAR's base placement: choose base x, y, yaw that make a gripper pose reachable, then drive
there.

The base pose candidates are stand-off points around the target, facing it, where the chassis
(and the arm, held in its travel configuration) stands clear of the furniture; the caller tries
its grasps from each in turn, with inverse kinematics for the arm alone (cheap), and keeps the
first that works. When the target is within the arm's reach of where the base stands, the base
stays. The drive is a straight, time-scaled move
in (x, y, yaw), checked for collisions with the arm (and what it carries) held still; when it is
blocked, the base backs off first (along its heading), crosses, and comes in.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from station.control.planning_scene import PlanningScene
from station.control.trajectories import (
    Concatenate,
    FindCollision,
    JointMove,
    RobotMotionLimits,
    TrajectoryError,
)

STANDOFFS_M = (0.65, 0.8, 0.5)  # Horizontal distances from the base's centre to the target.
BEARINGS_DEG = (0.0, 35.0, -35.0, 70.0, -70.0)  # Around the line from the target to the base.
BACK_OFF_M = 0.5


def BasePoseCandidates(
    scene: PlanningScene,
    p_W_target: np.ndarray,
    q_arm_travel: np.ndarray,
    *,
    max_count: int = 4,
) -> Iterator[np.ndarray]:
    """Base positions (x, y in m, yaw in rad) to reach a target point p_W_target from, best
    first: the current ones when the target lies within the arm's reach of its shoulder, then
    stand-offs (STANDOFFS_M x BEARINGS_DEG, the bearing measured from the line from the target
    to where the base is) facing the target, where the chassis, with the arm at `q_arm_travel`,
    stands clear of the scene; at most `max_count`. The caller tries its grasps from each."""
    base_now = scene.positions()[scene.base_indices]
    count = 0
    reach = scene.robot.arm.published_reach_m
    shoulder = _shoulder(scene, base_now, q_arm_travel)
    if np.linalg.norm(np.asarray(p_W_target) - shoulder) < 0.9 * reach:
        yield base_now
        count += 1
    away = base_now[:2] - np.asarray(p_W_target)[:2]
    if np.linalg.norm(away) < 1e-6:
        away = np.array([-1.0, 0.0])
    heading = np.arctan2(away[1], away[0])
    for standoff in STANDOFFS_M:
        for bearing in np.deg2rad(BEARINGS_DEG):
            if count >= max_count:
                return
            angle = heading + bearing
            xy = np.asarray(p_W_target)[:2] + standoff * np.array([np.cos(angle), np.sin(angle)])
            base = np.array([xy[0], xy[1], _wrap(angle + np.pi)])  # Facing the target.
            if _base_clear(scene, base, q_arm_travel):
                yield base
                count += 1


def _shoulder(scene: PlanningScene, base: np.ndarray, q_arm: np.ndarray) -> np.ndarray:
    q_saved = scene.positions()
    try:
        scene.SetRobotPositions(np.concatenate([q_arm, base]), with_base=True)
        frame = scene.plant.GetFrameByName("dh0", scene.arm)
        return frame.CalcPoseInWorld(scene.plant_context).translation()
    finally:
        scene.SetPositions(q_saved)


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def _base_clear(scene: PlanningScene, base: np.ndarray, q_arm: np.ndarray) -> bool:
    q_saved = scene.positions()
    try:
        scene.SetRobotPositions(np.concatenate([q_arm, base]), with_base=True)
        return scene.ClosestPair(0.005) is None
    finally:
        scene.SetPositions(q_saved)


def PlanBaseDrive(
    scene: PlanningScene,
    base_from: np.ndarray,
    base_to: np.ndarray,
    q_arm: np.ndarray,
    object_name: str = "",
    margin_m: float = 0.01,
) -> PiecewisePolynomial | None:
    """The base's (x, y, yaw) trajectory from base_from to base_to with the arm held at q_arm,
    collision-free; None when the base need not move. Raises TrajectoryError."""
    base_from = np.asarray(base_from, dtype=float)
    base_to = np.asarray(base_to, dtype=float)
    if np.abs(base_to - base_from).max() < 1e-3:
        return None
    limits = RobotMotionLimits(scene, with_base=True)
    n = len(q_arm)

    def full(b):
        return np.concatenate([q_arm, b])

    def back(b):
        return b - np.array([BACK_OFF_M * np.cos(b[2]), BACK_OFF_M * np.sin(b[2]), 0.0])

    candidates = [
        [base_from, base_to],
        [base_from, back(base_from), base_to],
        [base_from, back(base_to), base_to],
        [base_from, back(base_from), back(base_to), base_to],
    ]
    last = None
    for waypoints in candidates:
        trajectory = Concatenate(
            [
                JointMove(full(a), full(b), limits)
                for a, b in zip(waypoints[:-1], waypoints[1:], strict=True)
            ]
        )
        hit = FindCollision(scene, trajectory, with_base=True, margin_m=margin_m)
        if hit is None:
            return _rows(trajectory, n, n + 3)
        last = hit[1]
    raise TrajectoryError(object_name, "base drive", last)


def _rows(trajectory: PiecewisePolynomial, start: int, stop: int) -> PiecewisePolynomial:
    """Rows start..stop-1 of a trajectory."""
    return trajectory.Block(start, 0, stop - start, 1)
