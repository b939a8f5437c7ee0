"""Inverse kinematics of the pick-and-place poses, with Drake's `InverseKinematics`.

For each object: pre-grasp, grasp, lift, pre-place, place, release and retreat gripper poses
X_WG, each solved for the robot's joints with position and orientation constraints on the gripper
frame G, the joint limits, and `AddMinimumDistanceLowerBoundConstraint` against the scene (not
between the fingers and the object they grasp, nor for the object while it is carried, which the
decision variables cannot move: the trajectories check it). Each pose is seeded from the
previous one's solution. The grasp candidates are tried in order; when none works the pose is
unreachable and `UnreachableError` names the object and the pose, so the caller can try the next
placement of its plan (as the paper retried with the next-best placement).

Frames: W world, O the object's body frame, G the gripper frame (z_G the approach direction).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import SnoptSolver, Solve, SolverOptions

from station.control.grasps import Grasp, PivotedPose, PivotGripperPoses
from station.control.planning_scene import Collision, PlanningScene


class UnreachableError(RuntimeError):
    """No joint configuration reaches a gripper pose: names the object, the pose and why."""

    def __init__(self, object_name: str, pose: str, reason: str = "", attempts: Sequence[str] = ()):
        self.object_name = object_name
        self.pose = pose
        self.reason = reason
        self.attempts = list(attempts)  # One line per grasp tried: which pose failed and why.
        message = f"{object_name}: the {pose} pose is unreachable"
        super().__init__(message + (f" ({reason})" if reason else ""))


POSE_NAMES = ("pre_grasp", "grasp", "lift", "pre_place", "place", "release", "retreat")
# With a pivoting grasp (plates): "pivot" (tipped up, after the grasp) and "unpivot" (tipped
# up above the place, when the object is put down flat) join them.


@dataclass(frozen=True)
class IkParams:
    """Tolerances (m, rad), clearances (m) and retries of the inverse kinematics."""

    position_tolerance_m: float = 0.001
    angle_tolerance_rad: float = 0.005
    # Least distance from the robot to the scene at free-space poses, and at the contact poses
    # (grasp, place), where the object itself does not count.
    clearance_m: float = 0.008
    contact_clearance_m: float = 0.002
    influence_m: float = 0.02
    # Random restarts around the seed when the first solve fails.
    restarts: int = 4
    restart_spread_rad: float = 0.6
    # Solves with the distance constraint (slow), from distinct unconstrained solutions.
    constrained_solves: int = 2


DEFAULT_IK_PARAMS = IkParams()


@dataclass(frozen=True)
class PickPlacePoses:
    """The gripper poses X_WG of one pick-and-place, by name (see POSE_NAMES)."""

    X_WG: dict[str, RigidTransform]


def PickPlaceGripperPoses(
    X_WO_start: RigidTransform,
    X_WO_goal: RigidTransform,
    grasp: Grasp,
    X_GO_held: RigidTransform | None = None,
    lift_m: float = 0.1,
    pre_place_m: float = 0.1,
    retreat_m: float = 0.1,
    approach_W: Sequence[float] | None = None,
) -> PickPlacePoses:
    """The gripper poses of picking an object at X_WO_start with `grasp` and placing it at
    X_WO_goal (held at X_GO_held, as measured in the hand, or else as the grasp says): the
    pre-grasp stands back along -z_G; the lift and the pre-place are straight above the grasp
    (or the pivot) and the place (or the unpivot) (world z); the release is the place; the
    retreat backs off along -z_G from it. A pivoting grasp tips the object up about its far
    edge before the lift, and, when the goal lies flat (PutDownByPivot), down onto the goal
    about the same edge. A horizontal `approach_W` (the unit direction, in W, the object moves
    in to its place; None or straight down is the default) puts the pre-place back along it and
    the retreat back out along it, at least SLIDE_M (sliding into a slot and out)."""
    approach = _Approach(approach_W)
    if approach[2] > -0.999:
        # Sliding in from the side: from far enough back that the object is clear of the base.
        pre_place_m = retreat_m = max(pre_place_m, SLIDE_M)
    X_WG_grasp = X_WO_start @ grasp.X_OG
    X_OG_held = (grasp.X_GO_held() if X_GO_held is None else X_GO_held).inverse()
    X_WG_place = X_WO_goal @ X_OG_held
    back = RigidTransform([0.0, 0.0, -grasp.pre_grasp_m])
    up = RigidTransform([0.0, 0.0, lift_m])
    poses = {"pre_grasp": X_WG_grasp @ back, "grasp": X_WG_grasp}
    X_WG_lifted_from = X_WG_grasp
    X_WG_lowered_to = X_WG_place
    if grasp.pivot is not None:
        (poses["pivot"],) = PivotGripperPoses(X_WO_start, grasp.X_OG, grasp.pivot, [1.0])
        X_WG_lifted_from = poses["pivot"]
        if PutDownByPivot(X_WO_goal):
            # Down beside the goal, tipped up as held; then tipped down onto it, the hand
            # keeping its orientation.
            poses["unpivot"] = PivotedPose(X_WO_goal, grasp.pivot, 1.0) @ X_OG_held
            X_WG_place = RigidTransform(
                poses["unpivot"].rotation(), X_WO_goal @ X_OG_held.translation()
            )
            X_WG_lowered_to = poses["unpivot"]
    poses["lift"] = up @ X_WG_lifted_from
    poses["pre_place"] = RigidTransform(-pre_place_m * approach) @ X_WG_lowered_to
    poses["place"] = X_WG_place
    poses["release"] = X_WG_place
    if approach[2] < -0.999:
        poses["retreat"] = X_WG_place @ RigidTransform([0.0, 0.0, -retreat_m])
    else:
        poses["retreat"] = RigidTransform(-retreat_m * approach) @ X_WG_place
    return PickPlacePoses(poses)


DOWN = (0.0, 0.0, -1.0)
SLIDE_M = 0.2  # The length of a sideways approach (and retreat), m.


def _Approach(approach_W: Sequence[float] | None) -> np.ndarray:
    """The unit approach direction (straight down when None)."""
    a = np.asarray(DOWN if approach_W is None else approach_W, dtype=float)
    n = np.linalg.norm(a)
    if n < 1e-9:
        raise ValueError("the approach direction must not be zero")
    return a / n


def PutDownByPivot(X_WO_goal: RigidTransform) -> bool:
    """Whether an object picked by pivoting is put down by pivoting too: when its goal lies flat
    (its up axis z_O within 45 degrees of the world's up; a plate onto a table, not into a
    rack)."""
    return bool(X_WO_goal.rotation().matrix()[2, 2] > np.cos(np.pi / 4))


@dataclass
class IkStats:
    """What the solves cost: number of solves, failures, wall time (s)."""

    solves: int = 0
    failures: int = 0
    wall_s: float = 0.0
    times_s: list[float] = field(default_factory=list)


def SolveGripperPose(
    scene: PlanningScene,
    X_WG: RigidTransform,
    q_seed: np.ndarray,
    *,
    with_base: bool = False,
    clearance_m: float | None = None,
    ignore: Sequence[str] = (),
    params: IkParams = DEFAULT_IK_PARAMS,
    rng: np.random.Generator | None = None,
    object_name: str = "",
    pose: str = "",
    stats: IkStats | None = None,
    base_target: np.ndarray | None = None,
    only_seed: bool = False,
    extra_seeds: Sequence[np.ndarray] = (),
) -> np.ndarray:
    """Solves for robot positions (arm joints, then base x, y, yaw if `with_base`) that put the
    gripper frame G at X_WG, seeded from `q_seed` (then, unless `only_seed`, from the seed and
    the home configuration turned towards the target, and `params.restarts` random seeds near
    it, and `extra_seeds`); every other position stays as set in the scene. `clearance_m` None
    means no distance constraint. Raises UnreachableError."""
    start = time.perf_counter()
    plant = scene.plant
    free = scene.robot_indices(with_base)
    q_now = scene.positions()
    lower = plant.GetPositionLowerLimits()[free]
    upper = plant.GetPositionUpperLimits()[free]
    seeds = [np.clip(np.asarray(q_seed, dtype=float), lower, upper)]
    seeds += [np.clip(np.asarray(q, dtype=float), lower, upper) for q in extra_seeds]
    # The seed and the arm's home, each with the first joint turned towards the target (a
    # 6-joint arm has up to eight separate solutions; a local solver finds the nearest).
    home = np.concatenate(
        [np.asarray(scene.robot.arm.home_rad), seeds[0][len(scene.arm_indices) :]]
    )
    bearing = _bearing(scene, X_WG, seeds[0], with_base)
    for base_seed in (seeds[0], home) if not only_seed else ():
        turned = base_seed.copy()
        turned[0] = bearing
        seeds.append(np.clip(turned, lower, upper))
    rng = rng if rng is not None else np.random.default_rng(0)
    for _ in range(params.restarts if not only_seed else 0):
        spread = np.full(len(free), params.restart_spread_rad)
        if with_base:
            spread[-3:] = (0.2, 0.2, 0.3)
        seeds.append(np.clip(seeds[0] + rng.uniform(-spread, spread), lower, upper))
    reason = "no solution satisfies the pose and joint limits"
    if stats is not None:
        stats.solves += 1
    try:
        with scene.Ignoring(ignore):
            # First without the distance constraint (fast), from each seed, until a solution is
            # clear of the scene. Then, with the constraint (slow), from the first few solutions
            # that were not.
            blocked: list[np.ndarray] = []
            for seed in seeds:
                q = _solve_once(
                    scene, X_WG, seed, q_now, free, None, params, base_target, with_base
                )
                if q is None:
                    continue
                if clearance_m is None:
                    return q
                collision = _closest(scene, q, q_now, free, clearance_m)
                if collision is None:
                    return q
                if _is_hand(scene, collision):
                    # The hand's pose is what is asked: no other arm configuration frees it.
                    reason = f"the hand would touch {_other(scene, collision)}"
                    blocked = []
                    break
                if all(np.abs(q - b).max() > 0.1 for b in blocked):
                    blocked.append(q)
            for q in blocked[: params.constrained_solves]:
                q = _solve_once(
                    scene, X_WG, q, q_now, free, clearance_m, params, base_target, with_base
                )
                if q is not None:
                    return q
                reason = f"no solution keeps {clearance_m * 1000:.0f} mm from the scene"
    finally:
        scene.SetPositions(q_now)
        if stats is not None:
            elapsed = time.perf_counter() - start
            stats.wall_s += elapsed
            stats.times_s.append(elapsed)
    if stats is not None:
        stats.failures += 1
    raise UnreachableError(object_name, pose, reason)


def _bearing(
    scene: PlanningScene, X_WG: RigidTransform, q_seed: np.ndarray, with_base: bool
) -> float:
    """The first joint's angle that points the arm at X_WG (rad), from the arm's first joint
    frame at `q_seed`."""
    q_saved = scene.positions()
    try:
        scene.SetRobotPositions(q_seed, with_base)
        plant = scene.plant
        X_WB = plant.GetFrameByName("base", scene.arm).CalcPoseInWorld(scene.plant_context)
        p_B = X_WB.inverse() @ X_WG.translation()
        return float(np.arctan2(p_B[1], p_B[0]))
    finally:
        scene.SetPositions(q_saved)


def _solver_options() -> SolverOptions:
    """Bounded effort: a pose that SNOPT cannot satisfy in this many iterations is treated as
    unreachable from that seed (the next seed is tried)."""
    options = SolverOptions()
    options.SetOption(SnoptSolver().solver_id(), "Major iterations limit", 100)
    options.SetOption(SnoptSolver().solver_id(), "Iterations limit", 4000)
    return options


def _closest(
    scene: PlanningScene, q: np.ndarray, q_now: np.ndarray, free: np.ndarray, clearance_m: float
) -> Collision | None:
    q_all = q_now.copy()
    q_all[free] = q
    scene.SetPositions(q_all)
    return scene.ClosestPair(clearance_m - 1e-3)


def _is_hand(scene: PlanningScene, collision: Collision) -> bool:
    hand = scene.robot.hand + "::"
    return collision.body_A.startswith(hand) or collision.body_B.startswith(hand)


def _other(scene: PlanningScene, collision: Collision) -> str:
    robot = scene.robot.name
    a, b = collision.body_A, collision.body_B
    return b if a.startswith(robot) else a


def _solve_once(
    scene: PlanningScene,
    X_WG: RigidTransform,
    seed: np.ndarray,
    q_now: np.ndarray,
    free: np.ndarray,
    clearance_m: float | None,
    params: IkParams,
    base_target: np.ndarray | None,
    with_base: bool,
) -> np.ndarray | None:
    plant = scene.plant
    ik = InverseKinematics(plant, scene.plant_context, with_joint_limits=True)
    q = ik.q()
    prog = ik.prog()
    fixed = np.setdiff1d(np.arange(plant.num_positions()), free)
    if fixed.size:
        # Clipped to the plant's limits: a measured unit quaternion's w may exceed 1 by 1e-10.
        value = np.clip(
            q_now[fixed],
            plant.GetPositionLowerLimits()[fixed],
            plant.GetPositionUpperLimits()[fixed],
        )
        prog.AddBoundingBoxConstraint(value, value, q[fixed])
    tol = params.position_tolerance_m
    p = X_WG.translation()
    ik.AddPositionConstraint(
        frameB=scene.gripper_frame,
        p_BQ=np.zeros(3),
        frameA=plant.world_frame(),
        p_AQ_lower=p - tol,
        p_AQ_upper=p + tol,
    )
    ik.AddOrientationConstraint(
        frameAbar=plant.world_frame(),
        R_AbarA=X_WG.rotation(),
        frameBbar=scene.gripper_frame,
        R_BbarB=RotationMatrix(),
        theta_bound=params.angle_tolerance_rad,
    )
    weights = np.ones(len(free))
    target = seed.copy()
    if with_base and base_target is not None:
        weights[-3:] = 10.0
        target[-3:] = base_target
    prog.AddQuadraticErrorCost(np.diag(weights), target, q[free])
    if clearance_m is not None:
        ik.AddMinimumDistanceLowerBoundConstraint(clearance_m, params.influence_m)
    guess = q_now.copy()
    guess[fixed] = value if fixed.size else guess[fixed]
    guess[free] = seed
    result = Solve(prog, guess, _solver_options())
    if not result.is_success():
        return None
    q_all = result.GetSolution(q)
    # Check what was asked (the solver's tolerances are looser than ours).
    scene.SetPositions(q_all)
    X = scene.X_WG()
    if np.linalg.norm(X.translation() - p) > 2 * tol:
        return None
    angle = X.rotation().InvertAndCompose(X_WG.rotation()).ToAngleAxis().angle()
    if angle > 2 * params.angle_tolerance_rad:
        return None
    if clearance_m is not None:
        closest = scene.ClosestPair(clearance_m - 1e-3)
        if closest is not None:
            return None
    return q_all[free]


def LinePoses(X_WG_start: RigidTransform, X_WG_end: RigidTransform, step_m: float = 0.01):
    """Gripper poses along the straight line (in W) from X_WG_start to X_WG_end, every
    `step_m` (m), the orientation slerped; the start excluded, the end included."""
    p0, p1 = X_WG_start.translation(), X_WG_end.translation()
    R0 = X_WG_start.rotation().ToQuaternion()
    R1 = X_WG_end.rotation().ToQuaternion()
    count = max(1, int(np.ceil(np.linalg.norm(p1 - p0) / step_m)))
    poses = []
    for k in range(1, count + 1):
        s = k / count
        poses.append(RigidTransform(RotationMatrix(R0.slerp(s, R1)), (1 - s) * p0 + s * p1))
    return poses


def SolvePosePath(
    scene: PlanningScene,
    q_start: np.ndarray,
    poses: Sequence[RigidTransform],
    *,
    with_base: bool = False,
    params: IkParams = DEFAULT_IK_PARAMS,
    object_name: str = "",
    pose: str = "",
    stats: IkStats | None = None,
    max_joint_step_rad: float = 0.25,
) -> list[np.ndarray]:
    """Robot positions through the gripper poses `poses` (q_start first), each solved seeded
    from the previous one only (so the arm follows one branch). No distance constraint: the
    trajectory is checked afterwards. Raises UnreachableError when a pose is unreachable or the
    arm would jump between poses."""
    path = [np.asarray(q_start, dtype=float)]
    path_params = IkParams(
        position_tolerance_m=params.position_tolerance_m,
        angle_tolerance_rad=params.angle_tolerance_rad,
        restarts=0,
    )
    for k, X in enumerate(poses):
        q = SolveGripperPose(
            scene,
            X,
            path[-1],
            with_base=with_base,
            clearance_m=None,
            params=path_params,
            object_name=object_name,
            pose=f"{pose} (point {k + 1} of {len(poses)})",
            stats=stats,
            only_seed=True,
        )
        if np.abs(q - path[-1]).max() > max_joint_step_rad:
            raise UnreachableError(object_name, pose, "the arm would jump between path points")
        path.append(q)
    return path


def SolveLine(
    scene: PlanningScene,
    q_start: np.ndarray,
    X_WG_end: RigidTransform,
    *,
    step_m: float = 0.01,
    with_base: bool = False,
    params: IkParams = DEFAULT_IK_PARAMS,
    object_name: str = "",
    pose: str = "",
    stats: IkStats | None = None,
) -> list[np.ndarray]:
    """Robot positions along the straight line (in W) from the gripper pose at `q_start` to
    X_WG_end, every `step_m` (m) (see LinePoses, SolvePosePath)."""
    poses = LinePoses(scene.X_WG(q_start, with_base), X_WG_end, step_m)
    return SolvePosePath(
        scene,
        q_start,
        poses,
        with_base=with_base,
        params=params,
        object_name=object_name,
        pose=pose,
        stats=stats,
    )


def ClearanceDistance(
    scene: PlanningScene,
    object_name: str,
    X_WO: RigidTransform,
    models: Sequence[str],
    least_m: float = 0.1,
    clearance_m: float = 0.03,
    most_m: float = 0.3,
    corners: Mapping[str, list[np.ndarray]] | None = None,
) -> float:
    """How far straight up (m) object `object_name`, at X_WO, must go for its lowest point to
    clear by `clearance_m` every part of `models` standing within `clearance_m` of its footprint
    there: at least `least_m`, at most `most_m`. It sets where a straight-down descent starts
    (above a dish rack's spikes either side of the slot a plate goes down into, above a plate
    already standing beside it) and how high a lift goes (above the neighbour in a plate stand).
    A part standing within the footprint itself, above the object's lowest point by 1 cm or
    more (the object hangs below it), gives `least_m`: no straight descent gets there.
    Bounding boxes of the collision geometries (`corners`, by model name, when already computed
    by `PlanningScene.GeometryCorners`); the object's measured at its current pose."""

    def corners_of(model: str) -> list[np.ndarray]:
        return corners[model] if corners is not None else scene.GeometryCorners(model)

    X_OW = scene.X_WO(object_name).inverse()
    placed = [X_WO.multiply(X_OW.multiply(c.T)).T for c in corners_of(object_name)]
    if not placed:
        return least_m
    p = np.vstack(placed)
    inner_lo, inner_hi = p[:, :2].min(axis=0), p[:, :2].max(axis=0)
    lo, hi = inner_lo - clearance_m, inner_hi + clearance_m
    bottom = float(p[:, 2].min())
    top = -np.inf
    for model in models:
        if model == object_name:
            continue
        for c in corners_of(model):
            c_lo, c_hi = c[:, :2].min(axis=0), c[:, :2].max(axis=0)
            if not (np.all(c_lo <= hi) and np.all(lo <= c_hi)):
                continue
            c_top = float(c[:, 2].max())
            if c_top > bottom + 0.01 and np.all(c_lo < inner_hi) and np.all(inner_lo < c_hi):
                # Part of it stands over the object's footprint above its lowest point (a
                # holder's rail over a hanging glass's bowl): straight down cannot get there,
                # and the default distance leaves the transit to find that out.
                return least_m
            top = max(top, c_top)
    return float(np.clip(top - bottom + clearance_m, least_m, most_m))


@dataclass(frozen=True)
class PickPlaceConfigurations:
    """Robot positions at each pose of one pick-and-place (POSE_NAMES), the grasp used, the
    gripper poses and the object's pose in the gripper X_GO assumed."""

    grasp: Grasp
    poses: PickPlacePoses
    q: dict[str, np.ndarray]
    X_GO: RigidTransform


def SolvePickAndPlace(
    scene: PlanningScene,
    object_name: str,
    X_WO_goal: RigidTransform,
    grasps: Sequence[Grasp],
    q_start: np.ndarray,
    *,
    base: str = "",
    params: IkParams = DEFAULT_IK_PARAMS,
    rng: np.random.Generator | None = None,
    stats: IkStats | None = None,
    X_WO_start: RigidTransform | None = None,
    pick_only: bool = False,
    place_only: tuple[Grasp, np.ndarray, RigidTransform] | None = None,
    supports: Sequence[str] = (),
    hints: dict[str, np.ndarray] | None = None,
    approach_W: Sequence[float] | None = None,
) -> PickPlaceConfigurations:
    """Solves the seven poses of moving `object_name` from its pose in the scene (or X_WO_start)
    to X_WO_goal, trying `grasps` in order, each pose seeded from the previous one (the first
    from `q_start`). `base` is what the object is put on, `supports` what it rests on at the
    start (the hand's contact with them does not count at the grasp and the lift). `hints` are
    further seeds by pose name (e.g. an earlier plan's configurations). `approach_W` is the
    direction the object moves in to its place (see PickPlaceGripperPoses).
    With `place_only` = (grasp, q_lift, X_GO) only pre-place..retreat are solved, from the lift,
    with the object held at X_GO (as measured in the hand). Raises UnreachableError naming the
    object and the pose that failed for the last grasp."""
    X_WO_start = X_WO_start if X_WO_start is not None else scene.X_WO(object_name)
    hints = dict(hints or {})
    if place_only is not None:
        grasp, q_lift, X_GO = place_only
        candidates = [grasp]
    else:
        candidates = list(grasps)
    if not candidates:
        raise UnreachableError(object_name, "grasp", "no grasp of this object for this hand")
    failure: UnreachableError | None = None
    attempts: list[str] = []
    hand_open = np.asarray(scene.robot.hand_open_positions, dtype=float)
    # What stands near the place and the start: the base, the supports, the other objects.
    nearby = [base, *supports, *scene.object_names] if base else [*supports, *scene.object_names]
    corners = {m: scene.GeometryCorners(m) for m in {object_name, *nearby}}
    pre_place_m = ClearanceDistance(scene, object_name, X_WO_goal, nearby, corners=corners)
    lift_m = ClearanceDistance(scene, object_name, X_WO_start, nearby, corners=corners)
    for grasp in candidates:
        X_GO = grasp.X_GO_held() if place_only is None else place_only[2]
        poses = PickPlaceGripperPoses(
            X_WO_start,
            X_WO_goal,
            grasp,
            X_GO,
            lift_m=lift_m,
            pre_place_m=pre_place_m,
            approach_W=approach_W,
        )
        q: dict[str, np.ndarray] = {}
        hand_closed = np.asarray(grasp.command.contact_positions, dtype=float)

        def solve(name, seed, clearance, ignore=(), _poses=poses):
            return SolveGripperPose(
                scene,
                _poses.X_WG[name],
                seed,
                clearance_m=clearance,
                ignore=ignore,
                params=params,
                rng=rng,
                object_name=object_name,
                pose=name,
                stats=stats,
                extra_seeds=[hints[name]] if name in hints else [],
            )

        try:
            if place_only is None:
                scene.SetHandPositions(hand_open)
                q["pre_grasp"] = solve("pre_grasp", q_start, params.clearance_m)
                q["grasp"] = solve(
                    "grasp",
                    q["pre_grasp"],
                    params.contact_clearance_m,
                    [object_name, *supports],
                )
                scene.SetHandPositions(hand_closed)
                with scene.Carrying(object_name, X_GO, check=False):
                    lift_from = q["grasp"]
                    if "pivot" in poses.X_WG:
                        q["pivot"] = solve(
                            "pivot", q["grasp"], params.contact_clearance_m, supports
                        )
                        lift_from = q["pivot"]
                    q["lift"] = solve("lift", lift_from, params.contact_clearance_m)
            else:
                q["lift"] = q_lift
            if not pick_only:
                scene.SetHandPositions(hand_closed)
                with scene.Carrying(object_name, X_GO, check=False):
                    q["pre_place"] = solve("pre_place", q["lift"], params.clearance_m)
                    lower_from = q["pre_place"]
                    near = [base] if base else []
                    if "unpivot" in poses.X_WG:
                        q["unpivot"] = solve(
                            "unpivot", q["pre_place"], params.contact_clearance_m, near
                        )
                        lower_from = q["unpivot"]
                    q["place"] = solve("place", lower_from, params.contact_clearance_m, near)
                q["release"] = q["place"]
                scene.SetHandPositions(hand_open)
                scene.SetObjectPose(object_name, X_WO_goal)
                try:
                    q["retreat"] = solve(
                        "retreat", q["place"], params.contact_clearance_m, [object_name]
                    )
                finally:
                    scene.SetObjectPose(object_name, X_WO_start)
            return PickPlaceConfigurations(grasp=grasp, poses=poses, q=q, X_GO=X_GO)
        except UnreachableError as e:
            attempts.append(f"grasp {grasp.name}: {e.pose}: {e.reason}")
            failure = UnreachableError(
                object_name, e.pose, f"grasp {grasp.name}: {e.reason}", attempts
            )
        finally:
            scene.SetHandPositions(hand_open)
    assert failure is not None
    raise failure
