"""Joint trajectories between the pick-and-place poses: collision-free, within velocity and
acceleration limits.

Choice: `PiecewisePolynomial` with time scaling, not `KinematicTrajectoryOptimization`. Every
move is a geometric path (a straight line in joint space, a via-point path lifted over obstacles,
or a Cartesian line sampled by IK) traversed with a quintic (minimum-jerk) time scaling
s(t) = 10 tau^3 - 15 tau^4 + 6 tau^5, whose duration is the least that keeps every joint within
its velocity and acceleration limits (peak s' = 1.875 / T, s'' = 5.774 / T^2). It is
deterministic, fast (milliseconds; no solver that may not converge), the limits hold by
construction, and the path is exactly the one checked for collisions, sampled finely in joint
space against the planning scene. KinematicTrajectoryOptimization would give shorter motions but
costs a nonlinear solve per move, may fail to converge near the scene, and its collision
constraints are only enforced at sample points anyway. The result is a C1 cubic-Hermite
`PiecewisePolynomial` through dense samples of the time-scaled path.

The final descent onto the place pose (and the approach, lift and retreat) is a straight line in
Cartesian space, IK points every centimetre, traversed slowly (`cartesian_speed_m_per_s`).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.trajectories import PiecewisePolynomial

from station.control.inverse_kinematics import (
    DEFAULT_IK_PARAMS,
    IkParams,
    IkStats,
    SolveGripperPose,
    UnreachableError,
)
from station.control.planning_scene import Collision, PlanningScene


class TrajectoryError(RuntimeError):
    """No collision-free trajectory found between two configurations: names the object, the
    move and the collision."""

    def __init__(
        self,
        object_name: str,
        move: str,
        collision: Collision | None,
        reason: str = "",
        fraction: float | None = None,
    ):
        self.object_name = object_name
        self.move = move
        self.collision = collision
        what = reason
        if collision is not None:
            what = f"{collision.body_A} would hit {collision.body_B}"
            if fraction is not None:
                what += f" {100 * fraction:.0f} % of the way"
        super().__init__(f"{object_name}: no collision-free {move} ({what})")


@dataclass(frozen=True)
class MotionLimits:
    """Per-coordinate velocity (rad/s or m/s) and acceleration (rad/s^2 or m/s^2) limits, and the
    gripper's speed along Cartesian lines (m/s)."""

    velocity: np.ndarray
    acceleration: np.ndarray
    cartesian_speed_m_per_s: float = 0.05


# Our limits, below the data sheets' maxima (Viper s850: 5.2 to 10 rad/s; WAM: 2 to 3 rad/s):
# slow enough for the plant's joint PD to track within millimetres while carrying an object.
ARM_SPEED_RAD_PER_S = 1.5
ARM_ACCELERATION_RAD_PER_S2 = 3.0
BASE_SPEED = (0.3, 0.3, 0.5)  # m/s, m/s, rad/s.
BASE_ACCELERATION = (0.4, 0.4, 0.6)


def RobotMotionLimits(scene: PlanningScene, with_base: bool = False) -> MotionLimits:
    """The limits of the robot's arm (and base) in the scene: the joints' rated speeds capped at
    ARM_SPEED_RAD_PER_S, accelerations ARM_ACCELERATION_RAD_PER_S2."""
    plant = scene.plant
    indices = scene.robot_indices(with_base)
    rated = plant.GetVelocityUpperLimits()  # Arm joints: one velocity per position.
    n_arm = len(scene.arm_indices)
    v = np.full(len(indices), ARM_SPEED_RAD_PER_S)
    a = np.full(len(indices), ARM_ACCELERATION_RAD_PER_S2)
    arm_v = np.array([rated[plant.get_joint(j).velocity_start()] for j in _arm_joints(scene)])
    v[:n_arm] = np.minimum(v[:n_arm], arm_v)
    if with_base and scene.base is not None:
        v[n_arm:] = BASE_SPEED
        a[n_arm:] = BASE_ACCELERATION
    return MotionLimits(velocity=v, acceleration=a)


def _arm_joints(scene: PlanningScene) -> list:
    plant = scene.plant
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(scene.arm)]
    return [j.index() for j in joints if j.num_positions() == 1]


def _quintic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """s(tau) and ds/dtau of the minimum-jerk time scaling on [0, 1]."""
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2
    return s, ds


def _sampled(path, dpath, duration: float, start_time: float) -> PiecewisePolynomial:
    """The cubic-Hermite trajectory of q(t) = path(s(t)) over `duration` (s)."""
    count = max(8, int(np.ceil(duration / 0.02)))
    tau = np.linspace(0.0, 1.0, count + 1)
    s, ds = _quintic(tau)
    q = np.column_stack([path(x) for x in s])
    qdot = np.column_stack([dpath(x) * d / duration for x, d in zip(s, ds, strict=True)])
    return PiecewisePolynomial.CubicHermite(start_time + tau * duration, q, qdot)


def MoveDuration(dq_ds_max: np.ndarray, d2q_ds2_max: np.ndarray, limits: MotionLimits) -> float:
    """The least duration (s) of a quintic traversal of a path whose largest |dq/ds| and
    |d2q/ds2| per coordinate are given, within `limits`."""
    v = 1.875 * dq_ds_max / limits.velocity
    a = np.sqrt((5.7735 * dq_ds_max + 1.875**2 * d2q_ds2_max) / limits.acceleration)
    # 5 % more: the cubic-Hermite samples of the quintic overshoot its peaks a little.
    return 1.05 * float(max(np.max(v), np.max(a), 0.1))


def JointMove(
    q0: np.ndarray, q1: np.ndarray, limits: MotionLimits, start_time: float = 0.0
) -> PiecewisePolynomial:
    """A straight line in joint space from q0 to q1, at rest at both ends."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    delta = q1 - q0
    duration = MoveDuration(np.abs(delta), np.zeros_like(delta), limits)
    return _sampled(lambda s: q0 + s * delta, lambda s: delta, duration, start_time)


def PathMove(
    path: Sequence[np.ndarray],
    limits: MotionLimits,
    path_length_m: float = 0.0,
    start_time: float = 0.0,
) -> PiecewisePolynomial:
    """Through the configurations `path` (e.g. IK points along a Cartesian line), at rest at
    both ends, with the gripper no faster than limits.cartesian_speed_m_per_s along a line of
    `path_length_m` (m)."""
    Q = np.column_stack([np.asarray(q, dtype=float) for q in path])
    if Q.shape[1] < 2:
        return JointMove(Q[:, 0], Q[:, 0], limits, start_time)
    steps = np.linalg.norm(np.diff(Q, axis=1), axis=0)
    knots = np.concatenate([[0.0], np.cumsum(np.maximum(steps, 1e-9))])
    knots /= knots[-1]
    if Q.shape[1] == 2:
        spline = PiecewisePolynomial.FirstOrderHold(knots, Q)
    else:
        spline = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(knots, Q, False)
    d1, d2 = spline.derivative(1), spline.derivative(2)
    fine = np.linspace(0.0, 1.0, 50 * Q.shape[1])
    dq = np.abs(np.column_stack([d1.value(s) for s in fine])).max(axis=1)
    ddq = np.abs(np.column_stack([d2.value(s) for s in fine])).max(axis=1)
    duration = MoveDuration(dq, ddq, limits)
    if path_length_m > 0:
        duration = max(duration, 1.875 * path_length_m / limits.cartesian_speed_m_per_s)
    return _sampled(
        lambda s: spline.value(s).ravel(), lambda s: d1.value(s).ravel(), duration, start_time
    )


def Hold(q: np.ndarray, duration: float, start_time: float = 0.0) -> PiecewisePolynomial:
    """Standing still at q for `duration` (s)."""
    q = np.asarray(q, dtype=float).reshape(-1, 1)
    return PiecewisePolynomial.ZeroOrderHold([start_time, start_time + duration], np.hstack([q, q]))


def Concatenate(trajectories: Sequence[PiecewisePolynomial]) -> PiecewisePolynomial:
    """The trajectories one after another, each shifted to start where the previous ends."""
    result = None
    for trajectory in trajectories:
        trajectory = copy.deepcopy(trajectory)
        if result is None:
            result = trajectory
            continue
        trajectory.shiftRight(result.end_time() - trajectory.start_time())
        result.ConcatenateInTime(trajectory)
    if result is None:
        raise ValueError("nothing to concatenate")
    return result


def FindCollision(
    scene: PlanningScene,
    trajectory: PiecewisePolynomial,
    *,
    with_base: bool = False,
    margin_m: float = 0.004,
    resolution_rad: float = 0.02,
) -> tuple[float, Collision] | None:
    """The first time (s) and pair at which the robot (and what it carries) comes nearer the
    scene than `margin_m` (m), sampling so that no coordinate moves more than `resolution_rad`
    between samples; None when clear. The scene's positions are restored."""
    q_saved = scene.positions()
    try:
        times = trajectory.get_segment_times()
        samples = [trajectory.start_time()]
        for t0, t1 in zip(times[:-1], times[1:], strict=True):
            change = np.abs(trajectory.value(t1) - trajectory.value(t0)).max()
            count = max(1, int(np.ceil(change / resolution_rad)))
            samples += list(np.linspace(t0, t1, count + 1)[1:])
        for t in samples:
            scene.SetRobotPositions(trajectory.value(t).ravel(), with_base)
            collision = scene.ClosestPair(margin_m)
            if collision is not None:
                return t, collision
        return None
    finally:
        scene.SetPositions(q_saved)


def PlanTransit(
    scene: PlanningScene,
    q0: np.ndarray,
    q1: np.ndarray,
    limits: MotionLimits,
    *,
    with_base: bool = False,
    object_name: str = "",
    move: str = "transit",
    lifts_m: Sequence[float] = (0.0, 0.12, 0.25, 0.4),
    margin_m: float = 0.004,
    params: IkParams = DEFAULT_IK_PARAMS,
    stats: IkStats | None = None,
) -> PiecewisePolynomial:
    """A collision-free move from q0 to q1: the straight joint-space line if it is clear, else
    via the gripper poses raised by each of `lifts_m` (m, in W) above both ends (the arm lifts,
    crosses over and comes down), else via the arm's home configuration, else the same through
    q1's gripper pose backed off BACK_OFF_M along its -z_G (coming in along the approach). A
    start nearer the scene than `margin_m` first backs straight up (_Escape). Raises
    TrajectoryError."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    escape = _Escape(scene, q0, limits, with_base, margin_m, params, stats)
    if escape is not None:
        q0 = escape.value(escape.end_time()).ravel()
    last: Collision | None = None
    fraction = None
    home = np.asarray(scene.robot.arm.home_rad, dtype=float)
    if with_base and scene.base is not None:
        home = np.concatenate([home, q0[len(home) :]])

    def raised(q: np.ndarray, lift: float) -> np.ndarray:
        return _raised(scene, q, lift, with_base, params, stats)

    def via(lift: float, end_waypoints) -> list[np.ndarray] | None:
        """q0 raised by `lift`, then `end_waypoints(lift)`; None when one is unreachable."""
        try:
            return [raised(q0, lift), *end_waypoints(lift)]
        except UnreachableError:
            return None

    def candidates():
        # Lazily: each costs inverse kinematics, and the first clear one is taken.
        for lift in lifts_m:  # Straight, then up, across and down.
            if lift == 0.0:
                yield [q0, q1]
            elif (w := via(lift, lambda L: [raised(q1, L)])) is not None:
                yield [q0, *w, q1]
        yield [q0, home, q1]
        # Straight down onto the end (a plate hanging from the hand into a rack's slot): the
        # raised end pose lowered through IK points LINE_STEP_M apart.
        for lift in lifts_m[1:]:
            line = via(lift, lambda L: _vertical_line(scene, q1, L, with_base, params, stats))
            if line is not None:
                yield [q0, *line, q1]
        # Coming in along the end's own approach (a side grasp under a glass's bowl, a hand
        # between neighbours): via the end pose backed off along -z_G.
        try:
            back1 = _backed(scene, q1, BACK_OFF_M, with_base, params, stats)
        except UnreachableError:
            return
        for lift in lifts_m[1:]:
            if (w := via(lift, lambda L: [raised(back1, L), back1])) is not None:
                yield [q0, *w, q1]
        yield [q0, home, back1, q1]

    for waypoints in candidates():
        trajectory = Concatenate(
            [JointMove(a, b, limits) for a, b in zip(waypoints[:-1], waypoints[1:], strict=True)]
        )
        hit = FindCollision(scene, trajectory, with_base=with_base, margin_m=margin_m)
        if hit is None:
            return trajectory if escape is None else Concatenate([escape, trajectory])
        last = hit[1]
        fraction = (hit[0] - trajectory.start_time()) / max(
            trajectory.end_time() - trajectory.start_time(), 1e-9
        )
    raise TrajectoryError(object_name, move, last, fraction=fraction)


ESCAPE_M = 0.06  # How far the gripper backs straight up out of a start within the margin (m).


def _Escape(
    scene: PlanningScene,
    q0: np.ndarray,
    limits: MotionLimits,
    with_base: bool,
    margin_m: float,
    params: IkParams,
    stats: IkStats | None,
) -> PiecewisePolynomial | None:
    """When the robot starts nearer the scene than `margin_m` (a retreat that ended close to
    what it released), a move raising the gripper ESCAPE_M straight up, clear of penetration;
    None when the start is clear or no such move exists."""
    q_saved = scene.positions()
    try:
        scene.SetRobotPositions(q0, with_base)
        near = scene.ClosestPair(margin_m)
    finally:
        scene.SetPositions(q_saved)
    if near is None:
        return None
    # What the hand touches at the start does not count on the way up (the hand may rest on
    # what it has just let go); anything else does.
    touched = [
        body.split("::")[0]
        for body in (near.body_A, near.body_B)
        if body.split("::")[0] not in scene.robot_model_names
    ]
    try:
        q_up = _raised(scene, q0, ESCAPE_M, with_base, params, stats)
    except UnreachableError:
        return None
    move = JointMove(q0, q_up, limits)
    with scene.Ignoring(touched):
        if FindCollision(scene, move, with_base=with_base, margin_m=0.0) is not None:
            return None
    return move


BACK_OFF_M = 0.08  # How far back along -z_G the last via point of a transit may stand (m).


def _backed(
    scene: PlanningScene,
    q: np.ndarray,
    back_m: float,
    with_base: bool,
    params: IkParams,
    stats: IkStats | None,
) -> np.ndarray:
    """The robot positions with the gripper `back_m` behind its pose at q, along -z_G."""
    return _displaced(scene, q, with_base, params, stats, back_m=back_m)


LINE_STEP_M = 0.04  # Spacing of the IK points of a straight vertical approach (m).


def _vertical_line(
    scene: PlanningScene,
    q: np.ndarray,
    lift_m: float,
    with_base: bool,
    params: IkParams,
    stats: IkStats | None,
) -> list[np.ndarray]:
    """Robot positions with the gripper straight above its pose at q, from `lift_m` (world z)
    down to one LINE_STEP_M above it, each IK seeded from the one below."""
    steps = max(1, int(np.ceil(lift_m / LINE_STEP_M)))
    line, seed = [], q
    for _ in range(steps):
        # Each pose one step above the last (seeded from it).
        seed = _displaced(scene, seed, with_base, params, stats, up_m=lift_m / steps)
        line.append(seed)
    return line[::-1]


def _raised(
    scene: PlanningScene,
    q: np.ndarray,
    lift_m: float,
    with_base: bool,
    params: IkParams,
    stats: IkStats | None,
) -> np.ndarray:
    """The robot positions with the gripper `lift_m` above its pose at q (world z)."""
    return _displaced(scene, q, with_base, params, stats, up_m=lift_m)


def _displaced(
    scene: PlanningScene,
    q: np.ndarray,
    with_base: bool,
    params: IkParams,
    stats: IkStats | None,
    *,
    up_m: float = 0.0,
    back_m: float = 0.0,
) -> np.ndarray:
    """IK (seeded from q, clear of the scene) for the gripper's pose at q raised `up_m` along
    world z and backed `back_m` along its own -z_G."""
    q_saved = scene.positions()
    try:
        X_WG = (
            RigidTransform([0.0, 0.0, up_m])
            @ scene.X_WG(q, with_base)
            @ RigidTransform([0.0, 0.0, -back_m])
        )
    finally:
        scene.SetPositions(q_saved)
    with scene.CarriedUncounted():  # The transit's collision check covers what is carried.
        return SolveGripperPose(
            scene,
            X_WG,
            q,
            with_base=with_base,
            clearance_m=params.clearance_m,
            params=params,
            stats=stats,
            pose="via",
        )


def CheckLimits(
    trajectory: PiecewisePolynomial, limits: MotionLimits, samples_per_s: float = 500.0
) -> tuple[float, float]:
    """The largest ratios of |velocity| and |acceleration| to their limits over the trajectory,
    sampled (within limits when both are <= 1)."""
    t = np.linspace(
        trajectory.start_time(),
        trajectory.end_time(),
        max(2, int(samples_per_s * (trajectory.end_time() - trajectory.start_time()))),
    )
    v = trajectory.derivative(1)
    a = trajectory.derivative(2)
    vr = max(float(np.max(np.abs(v.value(x).ravel()) / limits.velocity)) for x in t)
    ar = max(float(np.max(np.abs(a.value(x).ravel()) / limits.acceleration)) for x in t)
    return vr, ar
