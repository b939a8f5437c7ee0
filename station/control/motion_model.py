"""What the pick-and-place planner works with: its settings (`MotionSettings`), what it knows of
the robot and the scene (`MotionModel`), the pieces a plan is made of (`Segment`, with its
`ArmTrajectory`) and the moves that make them (`ArmSegment`, `BaseSegment`, `CartesianPath`,
`CartesianLine`).

Everything here is a function of its arguments; nothing is a System or touches a System's
Context. `MotionModel` holds constants, and two scratch objects that carry nothing from one
call to the next:
- `scene` (a `PlanningScene`): every planning function first sets it to the measured
  configuration it is given (see `pick_and_place_planning`), and what a call changes within it
  (carried objects, ignored geometries) is restored by the call;
- `gravity_context` (a plant context): only the arm's positions are ever written into it, just
  before the gravity forces at them are read (`GravityOffset`), so it is a pure function of q_arm.

Frames: W world, G gripper frame, O object body frame.
"""

import copy
import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, ModelInstanceIndex
from pydrake.systems.framework import Context
from pydrake.trajectories import PiecewisePolynomial

from station.control.grasps import Grasp, HandKind
from station.control.inverse_kinematics import (
    DEFAULT_IK_PARAMS,
    IkParams,
    IkStats,
    LinePoses,
    SolvePosePath,
)
from station.control.planning_scene import PlanningScene
from station.control.trajectories import (
    FindCollision,
    Hold,
    MotionLimits,
    PathMove,
    RobotMotionLimits,
    TrajectoryError,
)
from station.generators.library import LoadLibrary, ObjectAsset
from station.scenario import Scenario


@dataclass
class MotionSettings:
    """Timings (s), speeds (m/s) and margins (m) of the motion system."""

    close_s: float = 0.6  # Ramping the hand shut.
    hold_after_close_s: float = 0.4  # Letting the grasp settle before lifting.
    open_s: float = 0.5  # Ramping the hand open.
    hold_after_open_s: float = 0.3
    approach_speed_m_per_s: float = 0.1
    lift_speed_m_per_s: float = 0.12
    lower_speed_m_per_s: float = 0.15  # From the pre-place to `final_descent_m` above the place.
    final_descent_m: float = 0.03  # The last stretch of the descent, slow and straight.
    descent_speed_m_per_s: float = 0.05
    retreat_speed_m_per_s: float = 0.15
    margin_m: float = 0.004  # Least distance kept by the transits (robot and load vs scene).
    max_grasps: int = 16  # Grasps tried per placement before moving to the next placement.
    # Grasps tried for a placement with a grasp hint (the verifier reached it with that one).
    max_grasps_verified: int = 4
    dropped_m: float = 0.03  # The object is dropped if it is this far from where it was held.
    return_home: bool = True  # Go back to the home configuration after the last task.
    pivot_speed_m_per_s: float = 0.05  # The hand's speed while tipping an object on its edge.
    update_period_s: float = 0.05
    replan_with_measured_grasp: bool = True  # Re-plan the place from the in-hand pose.
    settled_speed_m_per_s: float = 0.005  # An object slower than this is at rest.
    max_settle_wait_s: float = 2.0  # Longest wait for an object to come to rest before picking.
    # Grasp imprecision (the robot trials'): every grasp of a task is shifted by one random
    # offset, uniform in +-grasp_offset_m along each axis of G but the closing one (drawn from
    # the generator the planner is given: the controller's, seeded by its `seed` parameter).
    grasp_offset_m: float = 0.0


DEFAULT_MOTION_SETTINGS = MotionSettings()


@dataclass(frozen=True, eq=False)
class MotionModel:
    """The robot and scene as the planner sees them (see the module's docstring on `scene` and
    `gravity_context`, the two scratch members). Make one with `MakeMotionModel`."""

    scene: PlanningScene  # Scratch: set to the measured configuration by each planning call.
    settings: MotionSettings
    ik_params: IkParams
    limits: MotionLimits  # The arm's joint velocity and acceleration limits.
    assets: Mapping[str, ObjectAsset]  # The library asset of each scenario object, by name.
    hand_kind: HandKind
    kp_arm: np.ndarray  # The arm's joint PD stiffnesses (N m/rad).
    kp_hand: np.ndarray  # The hand's (N m/rad or N/m).
    hand_lower: np.ndarray  # The hand's lower position limits (rad or m).
    hand_open: np.ndarray  # The hand's open set-point (rad or m).
    q_home: np.ndarray  # The arm's home configuration (rad).
    arm_velocity_start: tuple[int, ...]  # Each arm joint's index in v.
    gravity_context: Context  # Scratch: only the arm's positions are written (GravityOffset).

    @property
    def has_base(self) -> bool:
        """Whether the robot drives on a mobile base (POLAR)."""
        return self.scene.base is not None


def MakeMotionModel(
    scenario: Scenario,
    settings: MotionSettings = DEFAULT_MOTION_SETTINGS,
    ik_params: IkParams = DEFAULT_IK_PARAMS,
) -> MotionModel:
    """The planner's model of `scenario`'s robot and scene (a planning scene of its own)."""
    scene = PlanningScene(scenario)
    plant = scene.plant
    return MotionModel(
        scene=scene,
        settings=settings,
        ik_params=ik_params,
        limits=RobotMotionLimits(scene),
        assets=ObjectAssets(scenario),
        hand_kind=HandKind(scenario.robot.kind),
        kp_arm=Stiffness(plant, scene.arm),
        kp_hand=Stiffness(plant, scene.hand),
        hand_lower=plant.GetPositionLowerLimits()[scene.hand_indices],
        hand_open=np.asarray(scene.robot.hand_open_positions, dtype=float),
        q_home=np.asarray(scene.robot.arm.home_rad, dtype=float),
        arm_velocity_start=tuple(
            plant.get_joint(i).velocity_start()
            for i in plant.GetJointIndices(scene.arm)
            if plant.get_joint(i).num_velocities() == 1
        ),
        gravity_context=plant.CreateDefaultContext(),
    )


def ObjectAssets(scenario: Scenario) -> dict[str, ObjectAsset]:
    """The library asset of each object in the scenario, by instance name (matched by file)."""
    library = LoadLibrary()
    by_file = {asset.file: asset for asset in library.objects.values()}
    assets = {}
    for obj in scenario.objects:
        asset = by_file.get(obj.file)
        if asset is None:
            stem = obj.file.rsplit("/", 1)[-1].removesuffix(".sdf")
            asset = library.objects.get(stem)
        if asset is not None:
            assets[obj.name] = asset
    return assets


def Stiffness(plant: MultibodyPlant, model: ModelInstanceIndex) -> np.ndarray:
    """The PD stiffness of each actuated joint of `model`, in joint order (N m/rad or N/m)."""
    gains = {}
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        if actuator.model_instance() == model:
            gains[actuator.joint().velocity_start()] = actuator.get_controller_gains().p
    return np.array([gains[k] for k in sorted(gains)])


def OffsetGrasp(grasp: Grasp, offset_G: np.ndarray) -> Grasp:
    """`grasp` with its gripper frame G shifted by `offset_G` (m, in G), the component along
    the closing axis left out (the closing fingers centre the object along it anyway)."""
    d = np.array(offset_G, dtype=float)
    d[grasp.closing_axis] = 0.0
    return dataclasses.replace(grasp, X_OG=grasp.X_OG.multiply(RigidTransform(d)))


# ---- Segments: the pieces of a plan. ----


@dataclass(frozen=True, eq=False)
class ArmTrajectory:
    """The arm's set-point trajectory (rad, over absolute times in s), the cubic Hermite spline
    through `q` with derivatives `qdot` (rad/s, one column per break) at `breaks` (s).

    Kept as its data, never changed once made, so that copying it (Drake deep-copies the
    controller's state at every update) is cheap; the `PiecewisePolynomial` it evaluates with
    is built from the data on first use and belongs to this copy alone (a copy rebuilds its
    own)."""

    breaks: np.ndarray
    q: np.ndarray
    qdot: np.ndarray

    def __getstate__(self) -> dict:
        # Copies and pickles carry the data, not the polynomial built from it.
        return {"breaks": self.breaks, "q": self.q, "qdot": self.qdot}

    def polynomial(self) -> PiecewisePolynomial:
        """The trajectory as a PiecewisePolynomial (built once per copy)."""
        built = self.__dict__.get("_polynomial")
        if built is None:
            built = PiecewisePolynomial.CubicHermite(self.breaks, self.q, self.qdot)
            self.__dict__["_polynomial"] = built  # A frozen dataclass: not through setattr.
        return built

    def value(self, t: float) -> np.ndarray:
        return self.polynomial().value(t)

    def EvalDerivative(self, t: float, derivative_order: int = 1) -> np.ndarray:
        return self.polynomial().EvalDerivative(t, derivative_order)

    def start_time(self) -> float:
        return float(self.breaks[0])

    def end_time(self) -> float:
        return float(self.breaks[-1])


@dataclass(frozen=True, eq=False)
class Segment:
    """A piece of the plan, absolute times (s): the arm's set-point trajectory (gravity offset
    included, rad), the base's (x, y in m, yaw in rad; None when it stands) and a linear ramp of
    the hand's set-point from `hand_from` to `hand_to` over `hand_ramp_s` (s). Never changed
    once made."""

    name: str
    arm: ArmTrajectory
    base: PiecewisePolynomial | None
    hand_from: np.ndarray
    hand_to: np.ndarray
    hand_ramp_s: float = 0.0

    @property
    def t0(self) -> float:
        return self.arm.start_time()

    @property
    def t1(self) -> float:
        return self.arm.end_time()


def GravityOffset(model: MotionModel, q_arm: np.ndarray) -> np.ndarray:
    """K_p^-1 tau_g (rad): the set-point offset at which the joint PD holds the arm against
    gravity at q_arm."""
    plant = model.scene.plant
    context = model.gravity_context
    q = plant.GetPositions(context)
    q[model.scene.arm_indices] = q_arm
    plant.SetPositions(context, q)
    tau_g = plant.CalcGravityGeneralizedForces(context)[list(model.arm_velocity_start)]
    return -tau_g / model.kp_arm


def WithGravityOffset(
    model: MotionModel, trajectory: PiecewisePolynomial, shift_s: float
) -> ArmTrajectory:
    """The arm's set-point trajectory: `trajectory` shifted by `shift_s` (s), plus the gravity
    offset at each of its breaks (the offset's own rate of change is neglected)."""
    breaks = np.asarray(trajectory.get_segment_times())
    q = np.column_stack([trajectory.value(t).ravel() for t in breaks])
    qdot = np.column_stack([trajectory.EvalDerivative(t, 1).ravel() for t in breaks])
    q = q + np.column_stack([GravityOffset(model, q[:, k]) for k in range(q.shape[1])])
    return ArmTrajectory(breaks + shift_s, q, qdot)


def ArmSegment(
    model: MotionModel,
    name: str,
    trajectory: PiecewisePolynomial,
    t0: float,
    hand_from: np.ndarray | None = None,
    hand_to: np.ndarray | None = None,
    ramp_s: float = 0.0,
) -> Segment:
    """The arm along `trajectory` from time t0 (s), the base still; the hand from `hand_from`
    (open by default) to `hand_to` (the same by default) over `ramp_s` (s)."""
    trajectory = WithGravityOffset(model, trajectory, t0 - trajectory.start_time())
    hand_from = model.hand_open if hand_from is None else hand_from
    hand_to = hand_from if hand_to is None else hand_to
    return Segment(name, trajectory, None, hand_from, hand_to, ramp_s)


def BaseSegment(
    model: MotionModel,
    name: str,
    base: PiecewisePolynomial,
    q_arm: np.ndarray,
    t0: float,
    hand: np.ndarray | None = None,
) -> Segment:
    """POLAR's base along `base` from time t0 (s), the arm held at q_arm (rad) and the hand at
    `hand` (open by default). `base` is not changed."""
    base = copy.deepcopy(base)
    base.shiftRight(t0 - base.start_time())
    arm = WithGravityOffset(model, Hold(q_arm, base.end_time() - base.start_time()), t0)
    hand = model.hand_open if hand is None else hand
    return Segment(name, arm, base, hand, hand)


def HoldSegment(
    model: MotionModel,
    name: str,
    q_arm: np.ndarray,
    duration_s: float,
    t0: float,
    hand_from: np.ndarray | None = None,
    hand_to: np.ndarray | None = None,
    ramp_s: float = 0.0,
) -> Segment:
    """The arm held at q_arm (rad) for `duration_s` (s) from t0 (s), the hand as in
    ArmSegment."""
    return ArmSegment(model, name, Hold(q_arm, duration_s), t0, hand_from, hand_to, ramp_s)


def SetBase(scene: PlanningScene, base_q: np.ndarray) -> None:
    """Puts POLAR's base at base_q (x, y in m, yaw in rad) in the planning scene."""
    q = scene.positions()
    q[scene.base_indices] = base_q
    scene.SetPositions(q)


# ---- Cartesian moves of the gripper. ----


def CartesianPath(
    model: MotionModel,
    q_start: np.ndarray,
    poses: Sequence[RigidTransform],
    name: str,
    move: str,
    speed_m_per_s: float,
    ignore: Sequence[str] = (),
    stats: IkStats | None = None,
) -> tuple[PiecewisePolynomial, list[np.ndarray]]:
    """The gripper from q_start (rad) through `poses` (IK points seeded one from the next), no
    faster than `speed_m_per_s` along the way, collision-checked with `ignore` not counting;
    returns the trajectory and the IK points. `name` is the object concerned and `move` what
    the move is, for the errors. Raises UnreachableError or TrajectoryError."""
    scene = model.scene
    path = SolvePosePath(
        scene,
        q_start,
        poses,
        params=model.ik_params,
        object_name=name,
        pose=move,
        stats=stats,
    )
    points = [scene.X_WG(q_start).translation()] + [X.translation() for X in poses]
    length = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    limits = MotionLimits(
        model.limits.velocity, model.limits.acceleration, cartesian_speed_m_per_s=speed_m_per_s
    )
    trajectory = PathMove(path, limits, path_length_m=length)
    with scene.Ignoring(ignore):
        hit = FindCollision(scene, trajectory, margin_m=0.0)
    if hit is not None:
        raise TrajectoryError(name, move, hit[1])
    return trajectory, path


def CartesianLine(
    model: MotionModel,
    q_start: np.ndarray,
    X_WG_end: RigidTransform,
    name: str,
    move: str,
    speed_m_per_s: float,
    ignore: Sequence[str] = (),
    stats: IkStats | None = None,
) -> PiecewisePolynomial:
    """A straight Cartesian move of the gripper from q_start (rad) to X_WG_end (see
    CartesianPath)."""
    poses = LinePoses(model.scene.X_WG(q_start), X_WG_end)
    return CartesianPath(model, q_start, poses, name, move, speed_m_per_s, ignore, stats)[0]
