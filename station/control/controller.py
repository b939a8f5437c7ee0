"""`PickAndPlaceController`: the motion system that turns pick-and-place tasks into the robot's
desired states, one task after another.

Control choice: the station's joint PD actuators (inside the plant, implicit in SAP, so stiff gains
are stable at the plant's time step) track our desired [q; v] through `ROBOT.desired_state`; we
add gravity compensation by offsetting the set-point by K_p^-1 tau_g(q_d), so the arm does not sag
by millimetres under its own weight. An `InverseDynamicsController` would need the plant's
actuation input instead, which the station keeps for its PD drivers, and would be explicit at the
plant's 2 ms step. The hand is a PD set-point too: its closing is force-controlled by putting the
set-point `squeeze / K_p` beyond the expected contact (`HandCommand`), capped by the actuators'
effort limits.

Each task runs through: [POLAR: drive the base where the grasp is reachable] -> transit to the
pre-grasp -> straight approach -> close the hand -> straight lift -> measure the object's pose in
the hand, re-plan the place from it -> [POLAR: drive the base where the place is reachable] ->
transit to the pre-place -> slow straight descent -> open the hand -> straight retreat. Planning
happens in the controller's own `PlanningScene`, synchronised from the measured plant state when
each phase starts. A placement that cannot be planned is skipped for the task's next
alternative; a task with none left is logged `unreachable`.

Frames: W world, G gripper frame, O object body frame.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JointActuatorIndex
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State
from pydrake.trajectories import PiecewisePolynomial

from station.control.base_placement import BasePoseCandidates, PlanBaseDrive
from station.control.grasps import (
    Grasp,
    GraspCandidates,
    HandKind,
    PivotedPose,
    PivotGripperPoses,
    RankGrasps,
)
from station.control.inverse_kinematics import (
    DEFAULT_IK_PARAMS,
    DOWN,
    IkParams,
    IkStats,
    LinePoses,
    PickPlaceConfigurations,
    SolvePickAndPlace,
    SolvePosePath,
    UnreachableError,
)
from station.control.planning_scene import PlanningScene
from station.control.tasks import PickAndPlaceTask, Placement, TaskLog
from station.control.trajectories import (
    FindCollision,
    Hold,
    MotionLimits,
    PathMove,
    PlanTransit,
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
    # offset, uniform in +-grasp_offset_m along each axis of G but the closing one (seeded by
    # the controller's seed).
    grasp_offset_m: float = 0.0


DEFAULT_MOTION_SETTINGS = MotionSettings()


def OffsetGrasp(grasp: Grasp, offset_G: np.ndarray) -> Grasp:
    """`grasp` with its gripper frame G shifted by `offset_G` (m, in G), the component along
    the closing axis left out (the closing fingers centre the object along it anyway)."""
    d = np.array(offset_G, dtype=float)
    d[grasp.closing_axis] = 0.0
    return dataclasses.replace(grasp, X_OG=grasp.X_OG.multiply(RigidTransform(d)))


_PIVOT_STEPS = 18  # IK points along a pivot (5 degrees apart for a quarter turn).


@dataclass
class _Segment:
    """A piece of the plan, absolute times (s): the arm's and the base's trajectories and a
    linear ramp of the hand's set-point."""

    name: str
    arm: PiecewisePolynomial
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


@dataclass
class _Executive:
    """The controller's abstract state: where it is in which task, and the current plan."""

    task: int = 0
    phase: str = "start"  # start -> picking -> placing -> (next task) ... -> homing -> done.
    tasks: tuple = ()  # The tasks in effect (from the constructor, or the `tasks` input port).
    segments: list[_Segment] = field(default_factory=list)
    logs: list[TaskLog] = field(default_factory=list)
    # The current task's plan: the placement index, its configurations and the hand set-points.
    placement: int = -1
    plan: PickPlaceConfigurations | None = None
    hand_closed: np.ndarray | None = None
    base_q: np.ndarray | None = None  # POLAR's base (x, y, yaw) for the current phase.
    wait_since: float = -1.0  # When waiting for the next object to come to rest began (s).
    approach_W: tuple = (0.0, 0.0, -1.0)  # How the current placement is entered (Placement).

    def end_time(self) -> float:
        return self.segments[-1].t1 if self.segments else -np.inf

    def __deepcopy__(self, memo) -> _Executive:
        # Drake clones abstract state before every update; the update never mutates a state in
        # place (it works on `Fork()`), so sharing the segments and logs is safe and cheap.
        return copy.copy(self)

    def Fork(self) -> _Executive:
        """A copy whose logs can be changed without changing this one's."""
        fork = copy.copy(self)
        fork.segments = list(self.segments)
        fork.logs = [copy.deepcopy(log) for log in self.logs]
        return fork


class PickAndPlaceController(LeafSystem):
    """Executes `tasks` (PickAndPlaceTask) in order on the robot of `scenario`.

    Input ports:
    - plant_state: the station's `plant.state` ([q; v] of the whole plant).
    - tasks (optional, abstract list[PickAndPlaceTask]): used instead of the constructor's
      `tasks` when those are empty, taken once when it first holds any.

    Output ports:
    - arm_desired_state: [q; v] of the arm's joints, for `ROBOT.desired_state`.
    - hand_desired_state: [q; v] of the hand's joints, for `ROBOT_hand.desired_state`.
    - base_desired_state (POLAR only): [x, y, yaw; velocities], for `ROBOT_base.desired_state`.
    - task_logs: list[TaskLog], one per task, as far as executed.
    """

    def __init__(
        self,
        scenario: Scenario,
        tasks: Sequence[PickAndPlaceTask],
        *,
        seed: int = 0,
        settings: MotionSettings = DEFAULT_MOTION_SETTINGS,
        ik_params: IkParams = DEFAULT_IK_PARAMS,
    ):
        super().__init__()
        self._tasks = list(tasks)
        self._settings = settings
        self._ik_params = ik_params
        self._rng = np.random.default_rng(seed)
        self.scene = PlanningScene(scenario)
        scene = self.scene
        self.stats = IkStats()
        self._hand_kind = HandKind(scenario.robot.kind)
        self._assets = ObjectAssets(scenario)
        for task in self._tasks:
            if task.object_name not in self._assets:
                raise ValueError(f"task object '{task.object_name}' is not in the scenario")
        # Tasks may instead come from the optional `tasks` input port (e.g. from a placement
        # planner in the same diagram): taken once, when it first holds any.
        self._tasks_port = self.DeclareAbstractInputPort(
            name="tasks", model_value=AbstractValue.Make([])
        )
        self._has_base = scene.base is not None
        self._limits: MotionLimits = RobotMotionLimits(scene)
        plant = scene.plant
        self._n_arm = len(scene.arm_indices)
        self._n_hand = len(scene.hand_indices)
        self._kp_arm = _stiffness(plant, scene.arm)
        self._kp_hand = _stiffness(plant, scene.hand)
        self._hand_lower = plant.GetPositionLowerLimits()[scene.hand_indices]
        self._hand_open = np.asarray(scene.robot.hand_open_positions, dtype=float)
        self._gravity_context = plant.CreateDefaultContext()
        self._arm_velocity_start = [
            plant.get_joint(i).velocity_start()
            for i in plant.GetJointIndices(scene.arm)
            if plant.get_joint(i).num_velocities() == 1
        ]
        self._q_home = np.asarray(scene.robot.arm.home_rad, dtype=float)

        n_state = plant.num_positions() + plant.num_velocities()
        self._plant_state = self.DeclareVectorInputPort(name="plant_state", size=n_state)
        self._executive_index = self.DeclareAbstractState(AbstractValue.Make(_Executive()))
        sources = {
            self.time_ticket(),
            self.abstract_state_ticket(self._executive_index),
            self._plant_state.ticket(),
        }
        self.DeclareVectorOutputPort(
            name="arm_desired_state",
            size=2 * self._n_arm,
            calc=self._CalcArmDesiredState,
            prerequisites_of_calc=sources,
        )
        self.DeclareVectorOutputPort(
            name="hand_desired_state",
            size=2 * self._n_hand,
            calc=self._CalcHandDesiredState,
            prerequisites_of_calc=sources,
        )
        if self._has_base:
            self.DeclareVectorOutputPort(
                name="base_desired_state",
                size=6,
                calc=self._CalcBaseDesiredState,
                prerequisites_of_calc=sources,
            )
        self.DeclareAbstractOutputPort(
            name="task_logs",
            alloc=lambda: AbstractValue.Make([]),
            calc=self._CalcTaskLogs,
            prerequisites_of_calc={self.abstract_state_ticket(self._executive_index)},
        )
        self.DeclareInitializationUnrestrictedUpdateEvent(self._Initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=settings.update_period_s, offset_sec=0.0, update=self._Update
        )

    @property
    def assets(self) -> dict[str, ObjectAsset]:
        """The library asset of each scenario object, by instance name."""
        return dict(self._assets)

    def Finished(self, context: Context) -> bool:
        """Whether every task is done and the robot has stopped (in this system's context)."""
        executive = self._executive(context)
        return executive.phase == "done" and context.get_time() >= executive.end_time()

    def Tasks(self, context: Context) -> tuple:
        """The tasks being carried out (in this system's context): those given at construction
        or, once read, those of the `tasks` input port. The logs follow their order."""
        return tuple(self._executive(context).tasks)

    # ---- Outputs. ----

    def _executive(self, context: Context) -> _Executive:
        return context.get_abstract_state(self._executive_index).get_value()

    def _active(self, context: Context) -> tuple[_Segment | None, float]:
        executive = self._executive(context)
        t = context.get_time()
        if not executive.segments:
            return None, t
        for segment in executive.segments:
            if t < segment.t1:
                return segment, max(t, segment.t0)
        return executive.segments[-1], executive.segments[-1].t1

    def _CalcArmDesiredState(self, context: Context, output: BasicVector) -> None:
        segment, t = self._active(context)
        if segment is None:
            q = self._measured_arm(context)
            v = np.zeros(self._n_arm)
            q = q + self._gravity_offset(q)
        else:
            # The segments' trajectories carry the gravity offset already (see _arm_segment).
            q = segment.arm.value(t).ravel()
            v = segment.arm.EvalDerivative(t, 1).ravel() if t < segment.t1 else 0 * q
        output.SetFromVector(np.concatenate([q, v]))

    def _CalcHandDesiredState(self, context: Context, output: BasicVector) -> None:
        segment, t = self._active(context)
        if segment is None:
            q = self._hand_open
        else:
            ramp = segment.hand_ramp_s
            s = 1.0 if ramp <= 0 else float(np.clip((t - segment.t0) / ramp, 0.0, 1.0))
            q = (1 - s) * segment.hand_from + s * segment.hand_to
        output.SetFromVector(np.concatenate([q, np.zeros(self._n_hand)]))

    def _CalcBaseDesiredState(self, context: Context, output: BasicVector) -> None:
        segment, t = self._active(context)
        executive = self._executive(context)
        if segment is None or segment.base is None:
            q = executive.base_q if executive.base_q is not None else self._measured_base(context)
            output.SetFromVector(np.concatenate([q, np.zeros(3)]))
            return
        q = segment.base.value(t).ravel()
        v = segment.base.EvalDerivative(t, 1).ravel() if t < segment.t1 else 0 * q
        output.SetFromVector(np.concatenate([q, v]))

    def _CalcTaskLogs(self, context: Context, output: AbstractValue) -> None:
        output.set_value(copy.deepcopy(self._executive(context).logs))

    def _gravity_offset(self, q_arm: np.ndarray) -> np.ndarray:
        """K_p^-1 tau_g: the set-point offset at which the joint PD holds the arm against
        gravity at q_arm."""
        plant = self.scene.plant
        q = plant.GetPositions(self._gravity_context)
        q[self.scene.arm_indices] = q_arm
        plant.SetPositions(self._gravity_context, q)
        tau_g = plant.CalcGravityGeneralizedForces(self._gravity_context)[self._arm_velocity_start]
        return -tau_g / self._kp_arm

    def _measured(self, context: Context) -> np.ndarray:
        x = self._plant_state.Eval(context)
        return np.asarray(x[: self.scene.plant.num_positions()])

    def _PortTasks(self, context: Context) -> tuple | None:
        """The tasks on the `tasks` input port (None when it is not connected), those whose
        object the scenario does not hold left out."""
        if not self._tasks_port.HasValue(context):
            return None
        tasks = self._tasks_port.Eval(context)
        return tuple(t for t in tasks if t.object_name in self._assets)

    def _moving(self, context: Context, name: str) -> bool:
        """Whether object `name` moves faster than the settled speed (m/s)."""
        plant = self.scene.plant
        x = self._plant_state.Eval(context)
        body = self.scene.object_body(name)
        v = x[plant.num_positions() + body.floating_velocities_start_in_v() :][:6]
        return bool(np.linalg.norm(v[3:]) > self._settings.settled_speed_m_per_s)

    def _measured_arm(self, context: Context) -> np.ndarray:
        return self._measured(context)[self.scene.arm_indices]

    def _measured_base(self, context: Context) -> np.ndarray:
        return self._measured(context)[self.scene.base_indices]

    # ---- The executive. ----

    def _Initialize(self, context: Context, state: State) -> None:
        executive = _Executive(
            tasks=tuple(self._tasks), logs=[TaskLog(t.object_name) for t in self._tasks]
        )
        q = self._measured(context)
        executive.segments = [
            _Segment(
                "hold",
                self._with_gravity_offset(
                    Hold(q[self.scene.arm_indices], 1e-3), context.get_time()
                ),
                None,
                self._hand_open,
                self._hand_open,
            )
        ]
        if self._has_base:
            executive.base_q = q[self.scene.base_indices]
        state.get_mutable_abstract_state(self._executive_index).set_value(executive)

    def _Update(self, context: Context, state: State) -> None:
        executive = self._executive(context)
        t = context.get_time()
        if executive.phase == "done" or t < executive.end_time():
            return
        executive = executive.Fork()
        q_plant = self._measured(context)
        while True:  # Until a phase produces motion or everything is done.
            if executive.phase == "start" and not executive.tasks:
                tasks = self._PortTasks(context)
                if tasks is not None and not tasks:
                    break  # Nothing to do yet: the planner has not spoken.
                executive.tasks = tasks or ()
                executive.logs = [TaskLog(task.object_name) for task in executive.tasks]
            if executive.phase in ("start", "next"):
                if executive.task >= len(executive.tasks):
                    executive.phase = "homing" if self._settings.return_home else "done"
                    continue
                if self._moving(context, executive.tasks[executive.task].object_name):
                    if executive.wait_since < 0:
                        executive.wait_since = t
                    if t - executive.wait_since < self._settings.max_settle_wait_s:
                        break  # Plan from where it comes to rest (stacks settle at first).
                executive.wait_since = -1.0
                self._PlanPick(executive, q_plant, t)
            elif executive.phase == "picking":
                self._PlanPlace(executive, q_plant, t)
            elif executive.phase == "placing":
                log = executive.logs[executive.task]
                log.t_done = t
                executive.task += 1
                executive.phase = "next"
                executive.plan = None
                continue
            elif executive.phase == "homing":
                self._PlanHome(executive, q_plant, t)
            else:
                break
            if executive.end_time() > t or executive.phase == "done":
                break
        state.get_mutable_abstract_state(self._executive_index).set_value(executive)

    # ---- Planning the phases. ----

    def _sync(self, q_plant: np.ndarray) -> None:
        self.scene.SetPositions(q_plant)

    def _PlanPick(self, executive: _Executive, q_plant: np.ndarray, t: float) -> None:
        """Plans the current task's pick (and checks its place), trying its placements and the
        grasps in order; logs the failures. On success the phase becomes `picking`."""
        start = time.perf_counter()
        solves = self.stats.solves
        task = executive.tasks[executive.task]
        log = executive.logs[executive.task]
        log.t_start = t
        scene = self.scene
        self._sync(q_plant)
        name = task.object_name
        X_WO_start = scene.X_WO(name)
        grasps = GraspCandidates(self._assets[name], self._hand_kind)
        if self._settings.grasp_offset_m > 0.0:
            offset_G = self._rng.uniform(-1.0, 1.0, 3) * self._settings.grasp_offset_m
            grasps = [OffsetGrasp(g, offset_G) for g in grasps]
            log.grasp_offset_m = [float(v) for v in offset_G]
        segments: list[_Segment] | None = None
        for k, placement in enumerate(task.placements):
            self._sync(q_plant)
            ranked = RankGrasps(
                grasps,
                X_WO_start,
                placement.X_WO,
                self.scene.p_WShoulder(),
                (self._assets[name].bbox_min, self._assets[name].bbox_max),
            )
            # A grasp known to reach this placement (the PlacementVerifier's) goes first.
            ranked.sort(key=lambda g, hint=placement.grasp_hint: g.name != hint)
            if not ranked:
                log.ik_failures.append(f"placement {k}: no grasp of this object for this hand")
                break
            bases: list[np.ndarray | None] = [None]
            if self._has_base:
                bases = list(
                    BasePoseCandidates(scene, X_WO_start.translation(), q_plant[scene.arm_indices])
                )
            approaches = self.Approaches(placement)
            max_grasps = self._settings.max_grasps
            if placement.grasp_hint:
                # Verified with that grasp (the others parked away): a few grasps each way in,
                # then the next placement.
                max_grasps = self._settings.max_grasps_verified
            for approach_W in approaches:
                executive.approach_W = approach_W
                where = f"placement {k}" + (
                    "" if approach_W == DOWN else f" (approach {np.round(approach_W, 3).tolist()})"
                )
                aligned = [g for g in ranked if _EntersAlong(g, placement.X_WO, approach_W)]
                for base_q in bases:
                    for grasp in aligned[:max_grasps]:
                        try:
                            segments = self._PickSegments(
                                executive, task, k, grasp, q_plant, t, base_q
                            )
                            executive.placement = k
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
                            self._sync(q_plant)
                    if segments is not None:
                        break
                if segments is not None:
                    break
            if segments is not None:
                break
        log.plan_wall_s += time.perf_counter() - start
        log.ik_solves += self.stats.solves - solves
        if segments is None:
            log.status = "unreachable"
            log.t_done = t
            executive.task += 1
            executive.phase = "next"
            return
        executive.segments = segments
        executive.phase = "picking"

    def _PickSegments(
        self,
        executive: _Executive,
        task: PickAndPlaceTask,
        k: int,
        grasp: Grasp,
        q_plant: np.ndarray,
        t: float,
        base_q: np.ndarray | None = None,
    ) -> list[_Segment]:
        """The segments from now to the lifted object, for placement k and one grasp (POLAR:
        from base positions base_q, driven to first); raises UnreachableError or
        TrajectoryError."""
        scene = self.scene
        settings = self._settings
        name = task.object_name
        placement = task.placements[k]
        supports = scene.Supports(name)
        segments: list[_Segment] = []
        q_arm = q_plant[scene.arm_indices]

        def solve() -> PickPlaceConfigurations:
            return SolvePickAndPlace(
                scene,
                name,
                placement.X_WO,
                [grasp],
                q_arm,
                base=placement.base,
                params=self._ik_params,
                rng=self._rng,
                stats=self.stats,
                pick_only=self._has_base,
                supports=supports,
                approach_W=executive.approach_W,
            )

        if base_q is not None:
            base_now = q_plant[scene.base_indices]
            drive = PlanBaseDrive(scene, base_now, base_q, q_arm, name)
            self._set_base(base_q)
            plan = solve()
            if drive is not None:
                segments.append(self._base_segment("drive_to_pick", drive, q_arm, t))
            executive.base_q = base_q
        else:
            plan = solve()
        hand_closed = grasp.command.closed_set_point(self._kp_hand, self._hand_lower)
        t_now = segments[-1].t1 if segments else t
        transit = PlanTransit(
            scene,
            q_arm,
            plan.q["pre_grasp"],
            self._limits,
            object_name=name,
            move="transit to the pre-grasp",
            margin_m=settings.margin_m,
            params=self._ik_params,
            stats=self.stats,
        )
        segments.append(self._arm_segment("transit_to_pre_grasp", transit, t_now))
        approach = self._line(
            plan.q["pre_grasp"],
            plan.poses.X_WG["grasp"],
            name,
            "approach",
            settings.approach_speed_m_per_s,
            ignore=[name, *supports],
        )
        segments.append(self._arm_segment("approach", approach, segments[-1].t1))
        close = Hold(plan.q["grasp"], settings.close_s + settings.hold_after_close_s)
        segments.append(
            self._arm_segment(
                "close", close, segments[-1].t1, self._hand_open, hand_closed, settings.close_s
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
                    np.linspace(0.0, 1.0, _PIVOT_STEPS + 1)[1:],
                )
                pivot, path = self._path(
                    plan.q["grasp"],
                    poses,
                    name,
                    "pivot",
                    settings.pivot_speed_m_per_s,
                    ignore=[name, *supports],
                )
                segments.append(
                    self._arm_segment("pivot", pivot, segments[-1].t1, hand_closed, hand_closed)
                )
                lift_from = path[-1]
                if grasp.command.lift_squeeze is not None:
                    # Tipped up on its edge: squeeze harder before taking its whole weight.
                    firm = grasp.command.closed_set_point(
                        self._kp_hand, self._hand_lower, grasp.command.lift_squeeze
                    )
                    segments.append(
                        self._arm_segment(
                            "tighten",
                            Hold(lift_from, settings.close_s),
                            segments[-1].t1,
                            hand_closed,
                            firm,
                            settings.close_s / 2,
                        )
                    )
                    hand_closed = firm
            lift, path = self._path(
                lift_from,
                LinePoses(scene.X_WG(lift_from), plan.poses.X_WG["lift"]),
                name,
                "lift",
                settings.lift_speed_m_per_s,
                ignore=supports,
            )
            plan.q["lift"] = path[-1]
        segments.append(self._arm_segment("lift", lift, segments[-1].t1, hand_closed, hand_closed))
        if not self._has_base:
            # Check now that the place can be reached from this lift (POLAR drives first).
            self._PlaceSegments(plan, name, placement.base, hand_closed, 0.0, placement.X_WO)
        executive.plan = plan
        executive.hand_closed = hand_closed
        return segments

    def _PlanPlace(self, executive: _Executive, q_plant: np.ndarray, t: float) -> None:
        """After the lift: measures the object in the hand, re-plans the place from there and
        schedules it; a dropped object or an unplannable place ends the task."""
        start = time.perf_counter()
        solves = self.stats.solves
        task = executive.tasks[executive.task]
        log = executive.logs[executive.task]
        log.t_grasped = t
        scene = self.scene
        self._sync(q_plant)
        name = task.object_name
        plan = executive.plan
        assert plan is not None and executive.hand_closed is not None
        X_GO = scene.X_WG().inverse() @ scene.X_WO(name)
        log.X_GO_measured = X_GO.GetAsMatrix4().tolist()
        # Dropped when the object's point that was grasped has left the gripper.
        held = np.linalg.norm(X_GO @ plan.grasp.X_OG.translation())
        placement = task.placements[executive.placement]
        segments = None
        q_lift = plan.q["lift"]
        if held > self._settings.dropped_m:
            log.status = "dropped"
        else:
            attempts = [X_GO] if self._settings.replan_with_measured_grasp else []
            attempts.append(plan.X_GO)
            for X_GO_try in attempts:
                try:
                    segments = self._PlaceFromLift(
                        executive,
                        plan,
                        X_GO_try,
                        q_lift,
                        q_plant,
                        name,
                        placement.base,
                        placement.X_WO,
                        t,
                    )
                    break
                except UnreachableError as e:
                    log.ik_failures.append(f"place from the measured grasp: {e}")
                except TrajectoryError as e:
                    log.trajectory_failures.append(f"place from the measured grasp: {e}")
                except RuntimeError as e:
                    log.trajectory_failures.append(f"place: planning failed: {e}")
                finally:
                    self._sync(q_plant)
            if segments is None:
                log.status = "failed"
        log.plan_wall_s += time.perf_counter() - start
        log.ik_solves += self.stats.solves - solves
        if segments is None:
            # Put nothing down: open the hand where it is and back off upwards.
            segments = [self._release_here(executive, q_lift, t)]
            executive.segments = segments
            executive.phase = "placing"
            return
        log.status = "placed"
        for segment in segments:
            if segment.name == "release":
                log.t_released = segment.t0 + self._settings.open_s
        executive.segments = segments
        executive.phase = "placing"

    def _PlaceFromLift(
        self,
        executive: _Executive,
        plan: PickPlaceConfigurations,
        X_GO: RigidTransform,
        q_lift: np.ndarray,
        q_plant: np.ndarray,
        name: str,
        base: str,
        X_WO_goal: RigidTransform,
        t: float,
    ) -> list[_Segment]:
        scene = self.scene
        segments: list[_Segment] = []
        t_now = t

        def solve() -> list[_Segment]:
            solved = SolvePickAndPlace(
                scene,
                name,
                X_WO_goal,
                [plan.grasp],
                q_lift,
                base=base,
                params=self._ik_params,
                rng=self._rng,
                stats=self.stats,
                place_only=(plan.grasp, q_lift, X_GO),
                hints={k: v for k, v in plan.q.items() if k != "lift"},
                approach_W=executive.approach_W,
            )
            return self._PlaceSegments(solved, name, base, executive.hand_closed, t_now, X_WO_goal)

        if not self._has_base:
            return solve()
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
            try:
                with scene.Carrying(name, X_GO, check=True):
                    drive = PlanBaseDrive(scene, base_now, base_q, q_lift, name)
                t_now = t
                if drive is not None:
                    segments.append(
                        self._base_segment(
                            "drive_to_place", drive, q_lift, t, executive.hand_closed
                        )
                    )
                    t_now = segments[-1].t1
                self._set_base(base_q)
                segments += solve()
                executive.base_q = base_q
                return segments
            except (UnreachableError, TrajectoryError) as e:
                failure = e
                segments = []
                self._set_base(base_now)
        raise failure or UnreachableError(name, "place", "no base placement reaches it")

    def _PlaceSegments(
        self,
        plan: PickPlaceConfigurations,
        name: str,
        base: str,
        hand_closed: np.ndarray,
        t: float,
        X_WO_goal: RigidTransform,
    ) -> list[_Segment]:
        """Transit to the pre-place, descend, open, retreat; raises TrajectoryError or
        UnreachableError."""
        scene = self.scene
        settings = self._settings
        q = plan.q
        scene.SetHandPositions(np.asarray(plan.grasp.command.contact_positions))
        with scene.Carrying(name, plan.X_GO, check=True):
            transit = PlanTransit(
                scene,
                q["lift"],
                q["pre_place"],
                self._limits,
                object_name=name,
                move="transit to the pre-place",
                margin_m=settings.margin_m,
                params=self._ik_params,
                stats=self.stats,
            )
        near = [base] if base else []
        segments = [self._arm_segment("transit_to_pre_place", transit, t, hand_closed, hand_closed)]
        with scene.Carrying(name, plan.X_GO, check=False):
            if "unpivot" in plan.poses.X_WG:
                # Down beside the goal, tipped up; then tipped down onto it about its edge.
                descent = self._line(
                    q["pre_place"],
                    plan.poses.X_WG["unpivot"],
                    name,
                    "descent",
                    settings.descent_speed_m_per_s,
                    ignore=near,
                )
                segments.append(
                    self._arm_segment("descent", descent, segments[-1].t1, hand_closed, hand_closed)
                )
                R_WG = plan.poses.X_WG["unpivot"].rotation()
                p_OG = plan.X_GO.inverse().translation()  # The pinched point of the object.
                poses = [
                    RigidTransform(R_WG, PivotedPose(X_WO_goal, plan.grasp.pivot, f) @ p_OG)
                    for f in np.linspace(1.0, 0.0, _PIVOT_STEPS + 1)[1:]
                ]
                unpivot, path = self._path(
                    descent.value(descent.end_time()).ravel(),
                    poses,
                    name,
                    "unpivot",
                    settings.pivot_speed_m_per_s,
                    ignore=[*near, name],
                )
                segments.append(
                    self._arm_segment("unpivot", unpivot, segments[-1].t1, hand_closed, hand_closed)
                )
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
                    move, path = self._path(
                        path[-1], LinePoses(X_from, X_to), name, stage, speed, ignore=near
                    )
                    segments.append(
                        self._arm_segment(stage, move, segments[-1].t1, hand_closed, hand_closed)
                    )
                q_place = path[-1]
        q = dict(q)
        q["place"] = q_place
        release = Hold(q["place"], settings.open_s + settings.hold_after_open_s)
        segments.append(
            self._arm_segment(
                "release", release, segments[-1].t1, hand_closed, self._hand_open, settings.open_s
            )
        )
        scene.SetHandPositions(self._hand_open)
        X_WO_start = scene.X_WO(name)
        scene.SetObjectPose(name, scene.X_WG(q["place"]) @ plan.X_GO)
        try:
            retreat = self._line(
                q["place"],
                plan.poses.X_WG["retreat"],
                name,
                "retreat",
                settings.retreat_speed_m_per_s,
                ignore=[name, *near],  # The open hand backs off what it was touching.
            )
        finally:
            scene.SetObjectPose(name, X_WO_start)
        segments.append(self._arm_segment("retreat", retreat, segments[-1].t1))
        return segments

    def _set_base(self, base_q: np.ndarray) -> None:
        """Puts POLAR's base at base_q (x, y, yaw) in the planning scene."""
        q = self.scene.positions()
        q[self.scene.base_indices] = base_q
        self.scene.SetPositions(q)

    def _release_here(self, executive: _Executive, q_arm: np.ndarray, t: float) -> _Segment:
        closed = executive.hand_closed if executive.hand_closed is not None else self._hand_open
        settings = self._settings
        return self._arm_segment(
            "release_in_place",
            Hold(q_arm, settings.open_s + settings.hold_after_open_s),
            t,
            closed,
            self._hand_open,
            settings.open_s,
        )

    def _PlanHome(self, executive: _Executive, q_plant: np.ndarray, t: float) -> None:
        executive.phase = "done"
        self._sync(q_plant)
        q_arm = q_plant[self.scene.arm_indices]
        try:
            home = PlanTransit(
                self.scene,
                q_arm,
                self._q_home,
                self._limits,
                move="return home",
                margin_m=self._settings.margin_m,
                params=self._ik_params,
                stats=self.stats,
            )
        except TrajectoryError:
            return
        executive.segments = [self._arm_segment("home", home, t)]

    # ---- Helpers. ----

    def Approaches(self, placement: Placement) -> list[tuple[float, float, float]]:
        """The directions (unit, in W) to try entering `placement` along: its `approach_W`; with
        `auto_approach`, straight down and then horizontal along -y, +y, -x, +x of its base's
        frame (the world's when it has none), for slots that a straight descent collides in."""
        first = tuple(float(a) for a in placement.approach_W)
        if not placement.auto_approach:
            return [first]
        R_WB = np.eye(3)
        plant = self.scene.plant
        if placement.base and plant.HasModelInstanceNamed(placement.base):
            bodies = plant.GetBodyIndices(plant.GetModelInstanceByName(placement.base))
            if bodies:
                body = plant.get_body(bodies[0])
                R_WB = body.EvalPoseInWorld(self.scene.plant_context).rotation().matrix()
        approaches = [DOWN] if first == DOWN else [first, DOWN]
        for d in ((0, -1, 0), (0, 1, 0), (-1, 0, 0), (1, 0, 0)):
            a = R_WB @ np.asarray(d, dtype=float)
            a[2] = 0.0  # Horizontal in W even when the base is tilted.
            a = tuple(float(x) for x in a / np.linalg.norm(a))
            if all(np.linalg.norm(np.subtract(a, b)) > 1e-6 for b in approaches):
                approaches.append(a)
        return approaches

    def _line(
        self,
        q_start: np.ndarray,
        X_WG_end: RigidTransform,
        name: str,
        move: str,
        speed: float,
        ignore: Sequence[str] = (),
    ) -> PiecewisePolynomial:
        """A straight Cartesian move of the gripper to X_WG_end (see _path)."""
        poses = LinePoses(self.scene.X_WG(q_start), X_WG_end)
        return self._path(q_start, poses, name, move, speed, ignore)[0]

    def _path(
        self,
        q_start: np.ndarray,
        poses: Sequence[RigidTransform],
        name: str,
        move: str,
        speed: float,
        ignore: Sequence[str] = (),
    ) -> tuple[PiecewisePolynomial, list[np.ndarray]]:
        """The gripper through `poses` (IK points seeded one from the next), no faster than
        `speed` (m/s) along the way, collision-checked with `ignore` not counting; returns the
        trajectory and the IK points. Raises UnreachableError or TrajectoryError."""
        scene = self.scene
        path = SolvePosePath(
            scene,
            q_start,
            poses,
            params=self._ik_params,
            object_name=name,
            pose=move,
            stats=self.stats,
        )
        points = [scene.X_WG(q_start).translation()] + [X.translation() for X in poses]
        length = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
        limits = MotionLimits(
            self._limits.velocity, self._limits.acceleration, cartesian_speed_m_per_s=speed
        )
        trajectory = PathMove(path, limits, path_length_m=length)
        with scene.Ignoring(ignore):
            hit = FindCollision(scene, trajectory, margin_m=0.0)
        if hit is not None:
            raise TrajectoryError(name, move, hit[1])
        return trajectory, path

    def _arm_segment(
        self,
        name: str,
        trajectory: PiecewisePolynomial,
        t0: float,
        hand_from: np.ndarray | None = None,
        hand_to: np.ndarray | None = None,
        ramp_s: float = 0.0,
    ) -> _Segment:
        trajectory = self._with_gravity_offset(trajectory, t0 - trajectory.start_time())
        hand_from = self._hand_open if hand_from is None else hand_from
        hand_to = hand_from if hand_to is None else hand_to
        return _Segment(name, trajectory, None, hand_from, hand_to, ramp_s)

    def _with_gravity_offset(
        self, trajectory: PiecewisePolynomial, shift_s: float
    ) -> PiecewisePolynomial:
        """The arm's set-point trajectory: `trajectory` shifted by `shift_s` (s), plus the
        gravity offset at each of its breaks (the offset's own rate of change is neglected)."""
        breaks = np.asarray(trajectory.get_segment_times())
        q = np.column_stack([trajectory.value(t).ravel() for t in breaks])
        qdot = np.column_stack([trajectory.EvalDerivative(t, 1).ravel() for t in breaks])
        q = q + np.column_stack([self._gravity_offset(q[:, k]) for k in range(q.shape[1])])
        return PiecewisePolynomial.CubicHermite(breaks + shift_s, q, qdot)

    def _base_segment(
        self,
        name: str,
        base: PiecewisePolynomial,
        q_arm: np.ndarray,
        t0: float,
        hand: np.ndarray | None = None,
    ) -> _Segment:
        base = copy.deepcopy(base)
        base.shiftRight(t0 - base.start_time())
        arm = self._with_gravity_offset(Hold(q_arm, base.end_time() - base.start_time()), t0)
        hand = self._hand_open if hand is None else hand
        return _Segment(name, arm, base, hand, hand)


def _EntersAlong(grasp: Grasp, X_WO_goal: RigidTransform, approach_W) -> bool:
    """Whether `grasp` can enter its place along `approach_W`: any grasp straight down; sideways
    (into a slot) only a grasp whose hand points along the approach at the place (within 25
    degrees), so that the hand follows the object in and backs straight out."""
    if tuple(approach_W) == DOWN:
        return True
    z_GW = (X_WO_goal @ grasp.X_GO_held().inverse()).rotation().matrix()[:, 2]
    return bool(z_GW @ np.asarray(approach_W, dtype=float) > np.cos(np.deg2rad(25.0)))


def _stiffness(plant, model) -> np.ndarray:
    """The PD stiffness of each actuated joint of `model`, in joint order (N m/rad or N/m)."""
    gains = {}
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        if actuator.model_instance() == model:
            gains[actuator.joint().velocity_start()] = actuator.get_controller_gains().p
    return np.array([gains[k] for k in sorted(gains)])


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
