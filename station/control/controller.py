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

The controller is thin: the planning itself is `pick_and_place_planning`'s (pure functions);
this system keeps where it is in which task (`Executive`) in its Context's abstract state,
changed only by its initialization and periodic events, and its seed in a numeric parameter.
Two Contexts of one controller never share results.

Frames: W world, G gripper frame, O object body frame.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, EventStatus, LeafSystem, State

from station.control.inverse_kinematics import DEFAULT_IK_PARAMS, IkParams, IkStats
from station.control.motion_model import (
    DEFAULT_MOTION_SETTINGS,
    GravityOffset,
    HoldSegment,
    MakeMotionModel,
    MotionSettings,
    ObjectAssets,
    OffsetGrasp,
    Segment,
)
from station.control.pick_and_place_moves import PickPlan
from station.control.pick_and_place_planning import (
    Approaches,
    PlanHome,
    PlanPick,
    PlanPlace,
)
from station.control.tasks import PickAndPlaceTask, Placement, TaskLog
from station.generators.library import ObjectAsset
from station.scenario import Scenario

__all__ = [
    "DEFAULT_MOTION_SETTINGS",
    "Executive",
    "MotionSettings",
    "ObjectAssets",
    "OffsetGrasp",
    "PickAndPlaceController",
]

MAX_SEED = 2**53  # Seeds are kept in a numeric (double) parameter: exact below this.


@dataclass(frozen=True, eq=False)
class Executive:
    """The controller's abstract state: where it is in which task, the current plan, the random
    generator's state and the statistics. Never changed in place: an update makes a new one
    (`dataclasses.replace`, the task logs copied before they change), so a Context's copy made
    by Drake (a deep copy) is independent of the original."""

    task: int = 0
    phase: str = "start"  # start -> picking -> placing -> (next task) ... -> homing -> done.
    tasks: tuple[PickAndPlaceTask, ...] = ()  # In effect (the constructor's, or the port's).
    segments: tuple[Segment, ...] = ()
    logs: tuple[TaskLog, ...] = ()
    pick: PickPlan | None = None  # The current task's pick, once planned.
    base_q: np.ndarray | None = None  # POLAR's base (x, y in m, yaw in rad) for this phase.
    wait_since: float = -1.0  # When waiting for the next object to come to rest began (s).
    rng_state: dict = field(default_factory=dict)  # np.random.Generator.bit_generator.state.
    ik_stats: IkStats = field(default_factory=IkStats)  # Every IK solve so far.

    def end_time(self) -> float:
        """When the last planned segment ends (s); -inf with none."""
        return self.segments[-1].t1 if self.segments else -np.inf


def _Generator(state: dict) -> np.random.Generator:
    """A new generator in `state` (a bit generator's state; not shared with it)."""
    rng = np.random.default_rng()
    rng.bit_generator.state = copy.deepcopy(state)
    return rng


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

    Parameters: `seed` (numeric, default the constructor's), the random generator's seed for
    grasp offsets and IK restarts, read at initialization (`SetSeed`).

    State: one abstract `Executive`, set by the initialization event and advanced by a periodic
    unrestricted update every `settings.update_period_s`.

    On `self` there are only constants and the planner's scratch (`MotionModel`'s planning
    scene and gravity context, overwritten at the start of every use, see `motion_model`).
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
        self._tasks = tuple(tasks)
        self._settings = settings
        self._model = MakeMotionModel(scenario, settings, ik_params)
        scene = self._model.scene
        for task in self._tasks:
            if task.object_name not in self._model.assets:
                raise ValueError(f"task object '{task.object_name}' is not in the scenario")
        self._q_default = scene.positions()  # The scenario's initial positions.
        plant = scene.plant
        n_arm = len(scene.arm_indices)
        n_hand = len(scene.hand_indices)

        self._seed_index = self.DeclareNumericParameter(BasicVector([_CheckedSeed(seed)]))
        # Tasks may instead come from the optional `tasks` input port (e.g. from a placement
        # planner in the same diagram): taken once, when it first holds any.
        self._tasks_port = self.DeclareAbstractInputPort(
            name="tasks", model_value=AbstractValue.Make([])
        )
        n_state = plant.num_positions() + plant.num_velocities()
        self._plant_state = self.DeclareVectorInputPort(name="plant_state", size=n_state)
        self._executive_index = self.DeclareAbstractState(AbstractValue.Make(Executive()))
        sources = {
            self.time_ticket(),
            self.abstract_state_ticket(self._executive_index),
            self._plant_state.ticket(),
        }
        self.DeclareVectorOutputPort(
            name="arm_desired_state",
            size=2 * n_arm,
            calc=self._CalcArmDesiredState,
            prerequisites_of_calc=sources,
        )
        self.DeclareVectorOutputPort(
            name="hand_desired_state",
            size=2 * n_hand,
            calc=self._CalcHandDesiredState,
            prerequisites_of_calc=sources,
        )
        if self._model.has_base:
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

    # ---- Public queries (of one Context). ----

    @property
    def assets(self) -> dict[str, ObjectAsset]:
        """The library asset of each scenario object, by instance name."""
        return dict(self._model.assets)

    def Seed(self, context: Context) -> int:
        """The random generator's seed in `context` (this system's)."""
        return int(context.get_numeric_parameter(self._seed_index).GetAtIndex(0))

    def SetSeed(self, context: Context, seed: int) -> None:
        """Sets the random generator's seed in `context` (this system's); it takes effect when
        the context is next initialised (e.g. `Simulator.Initialize()`)."""
        context.get_mutable_numeric_parameter(self._seed_index).SetAtIndex(0, _CheckedSeed(seed))

    def Finished(self, context: Context) -> bool:
        """Whether every task is done and the robot has stopped (in this system's context)."""
        executive = self._Executive(context)
        return executive.phase == "done" and context.get_time() >= executive.end_time()

    def Tasks(self, context: Context) -> tuple:
        """The tasks being carried out (in this system's context): those given at construction
        or, once read, those of the `tasks` input port. The logs follow their order."""
        return tuple(self._Executive(context).tasks)

    def Statistics(self, context: Context) -> IkStats:
        """The inverse kinematics solved so far in this system's context (a copy)."""
        return copy.deepcopy(self._Executive(context).ik_stats)

    def Approaches(
        self, placement: Placement, context: Context | None = None
    ) -> list[tuple[float, float, float]]:
        """The directions (unit, in W) to try entering `placement` along (see
        `pick_and_place_planning.Approaches`), its base posed as measured in `context` (this
        system's; its `plant_state` must be connected) or, without one, as in the scenario."""
        q = self._q_default if context is None else self._Measured(context)
        self._model.scene.SetPositions(q)
        return Approaches(self._model.scene, placement)

    # ---- Outputs. ----

    def _Executive(self, context: Context) -> Executive:
        return context.get_abstract_state(self._executive_index).get_value()

    def _Active(self, context: Context) -> tuple[Segment | None, float]:
        """The segment being followed now, and the time (s) to evaluate it at."""
        executive = self._Executive(context)
        t = context.get_time()
        if not executive.segments:
            return None, t
        for segment in executive.segments:
            if t < segment.t1:
                return segment, max(t, segment.t0)
        return executive.segments[-1], executive.segments[-1].t1

    def _CalcArmDesiredState(self, context: Context, output: BasicVector) -> None:
        segment, t = self._Active(context)
        if segment is None:
            q = self._Measured(context)[self._model.scene.arm_indices]
            q = q + GravityOffset(self._model, q)
            v = np.zeros(len(q))
        else:
            # The segments' trajectories carry the gravity offset already (ArmSegment).
            q = segment.arm.value(t).ravel()
            v = segment.arm.EvalDerivative(t, 1).ravel() if t < segment.t1 else 0 * q
        output.SetFromVector(np.concatenate([q, v]))

    def _CalcHandDesiredState(self, context: Context, output: BasicVector) -> None:
        segment, t = self._Active(context)
        if segment is None:
            q = self._model.hand_open
        else:
            ramp = segment.hand_ramp_s
            s = 1.0 if ramp <= 0 else float(np.clip((t - segment.t0) / ramp, 0.0, 1.0))
            q = (1 - s) * segment.hand_from + s * segment.hand_to
        output.SetFromVector(np.concatenate([q, np.zeros(len(q))]))

    def _CalcBaseDesiredState(self, context: Context, output: BasicVector) -> None:
        segment, t = self._Active(context)
        if segment is None or segment.base is None:
            base_q = self._Executive(context).base_q
            if base_q is None:
                base_q = self._Measured(context)[self._model.scene.base_indices]
            output.SetFromVector(np.concatenate([base_q, np.zeros(3)]))
            return
        q = segment.base.value(t).ravel()
        v = segment.base.EvalDerivative(t, 1).ravel() if t < segment.t1 else 0 * q
        output.SetFromVector(np.concatenate([q, v]))

    def _CalcTaskLogs(self, context: Context, output: AbstractValue) -> None:
        output.set_value(copy.deepcopy(list(self._Executive(context).logs)))

    # ---- Inputs. ----

    def _Measured(self, context: Context) -> np.ndarray:
        """The plant's positions q, as measured."""
        x = self._plant_state.Eval(context)
        return np.asarray(x[: self._model.scene.plant.num_positions()])

    def _PortTasks(self, context: Context) -> tuple | None:
        """The tasks on the `tasks` input port (None when it is not connected), those whose
        object the scenario does not hold left out."""
        if not self._tasks_port.HasValue(context):
            return None
        tasks = self._tasks_port.Eval(context)
        return tuple(t for t in tasks if t.object_name in self._model.assets)

    def _Moving(self, context: Context, name: str) -> bool:
        """Whether object `name` moves faster than the settled speed (m/s)."""
        plant = self._model.scene.plant
        x = self._plant_state.Eval(context)
        body = self._model.scene.object_body(name)
        v = x[plant.num_positions() + body.floating_velocities_start_in_v() :][:6]
        return bool(np.linalg.norm(v[3:]) > self._settings.settled_speed_m_per_s)

    # ---- Events: the only places the executive changes. ----

    def _Initialize(self, context: Context, state: State) -> None:
        q = self._Measured(context)
        scene = self._model.scene
        hold = HoldSegment(self._model, "hold", q[scene.arm_indices], 1e-3, context.get_time())
        executive = Executive(
            tasks=self._tasks,
            logs=tuple(TaskLog(task.object_name) for task in self._tasks),
            segments=(hold,),
            base_q=q[scene.base_indices].copy() if self._model.has_base else None,
            rng_state=np.random.default_rng(self.Seed(context)).bit_generator.state,
        )
        state.get_mutable_abstract_state(self._executive_index).set_value(executive)

    def _Update(self, context: Context, state: State) -> EventStatus:
        executive = self._Executive(context)
        t = context.get_time()
        if executive.phase == "done" or t < executive.end_time():
            return EventStatus.DidNothing()  # The plan runs: nothing to change.
        q_plant = self._Measured(context)
        # The generator and the statistics, advanced by the planning below, then stored back.
        rng = _Generator(executive.rng_state)
        stats = copy.deepcopy(executive.ik_stats)
        while True:  # Until a phase produces motion or everything is done.
            if executive.phase == "start" and not executive.tasks:
                tasks = self._PortTasks(context)
                if tasks is not None and not tasks:
                    break  # Nothing to do yet: the planner has not spoken.
                tasks = tasks or ()
                executive = dataclasses.replace(
                    executive, tasks=tasks, logs=tuple(TaskLog(task.object_name) for task in tasks)
                )
            if executive.phase in ("start", "next"):
                if executive.task >= len(executive.tasks):
                    phase = "homing" if self._settings.return_home else "done"
                    executive = dataclasses.replace(executive, phase=phase)
                    continue
                if self._Moving(context, executive.tasks[executive.task].object_name):
                    if executive.wait_since < 0:
                        executive = dataclasses.replace(executive, wait_since=t)
                    if t - executive.wait_since < self._settings.max_settle_wait_s:
                        break  # Plan from where it comes to rest (stacks settle at first).
                executive = dataclasses.replace(executive, wait_since=-1.0)
                executive = self._Picked(executive, q_plant, t, rng, stats)
            elif executive.phase == "picking":
                executive = self._Placed(executive, q_plant, t, rng, stats)
            elif executive.phase == "placing":
                log = dataclasses.replace(executive.logs[executive.task], t_done=t)
                executive = dataclasses.replace(
                    executive,
                    logs=_Replaced(executive.logs, executive.task, log),
                    task=executive.task + 1,
                    phase="next",
                    pick=None,
                )
                continue
            elif executive.phase == "homing":
                home = PlanHome(self._model, q_plant, t, stats)
                executive = dataclasses.replace(
                    executive, phase="done", segments=home or executive.segments
                )
            else:
                break
            if executive.end_time() > t or executive.phase == "done":
                break
        executive = dataclasses.replace(
            executive, rng_state=rng.bit_generator.state, ik_stats=stats
        )
        state.get_mutable_abstract_state(self._executive_index).set_value(executive)
        return EventStatus.Succeeded()

    def _Picked(
        self,
        executive: Executive,
        q_plant: np.ndarray,
        t: float,
        rng: np.random.Generator,
        stats: IkStats,
    ) -> Executive:
        """`executive` after planning its current task's pick: `picking` it, or on to the next
        task when it is unreachable."""
        k = executive.task
        outcome = PlanPick(
            self._model, executive.tasks[k], q_plant, t, rng, executive.logs[k], stats
        )
        logs = _Replaced(executive.logs, k, outcome.log)
        pick = outcome.plan
        if pick is None:
            return dataclasses.replace(executive, logs=logs, task=k + 1, phase="next")
        return dataclasses.replace(
            executive,
            logs=logs,
            pick=pick,
            segments=pick.segments,
            phase="picking",
            base_q=pick.base_q if pick.base_q is not None else executive.base_q,
        )

    def _Placed(
        self,
        executive: Executive,
        q_plant: np.ndarray,
        t: float,
        rng: np.random.Generator,
        stats: IkStats,
    ) -> Executive:
        """`executive` after planning its current task's place (or letting go where it is)."""
        k = executive.task
        assert executive.pick is not None
        outcome = PlanPlace(
            self._model,
            executive.tasks[k],
            executive.pick,
            q_plant,
            t,
            rng,
            executive.logs[k],
            stats,
        )
        return dataclasses.replace(
            executive,
            logs=_Replaced(executive.logs, k, outcome.log),
            segments=outcome.segments,
            phase="placing",
            base_q=outcome.base_q if outcome.base_q is not None else executive.base_q,
        )


def _Replaced(logs: tuple[TaskLog, ...], k: int, log: TaskLog) -> tuple[TaskLog, ...]:
    """`logs` with its k-th replaced by `log`."""
    return (*logs[:k], log, *logs[k + 1 :])


def _CheckedSeed(seed: int) -> float:
    """`seed` as the parameter's value; raises ValueError unless an integer in [0, 2^53)."""
    if int(seed) != seed or not 0 <= seed < MAX_SEED:
        raise ValueError(f"seed must be an integer in [0, 2^53), not {seed!r}")
    return float(seed)
