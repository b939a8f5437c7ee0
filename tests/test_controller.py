"""The pick-and-place planner and controller (station/control): the planner's pure functions
without a simulator; the controller through its ports and a Simulator, alone or in the station's
diagram, its state and seed per Context. The scenes are test_motion's (inline YAML)."""

from __future__ import annotations

import numpy as np
import pytest
from test_motion import OnTable, PandaScene

from station.control.controller import MotionSettings, PickAndPlaceController
from station.control.grasps import PARALLEL, GraspCandidates
from station.control.tasks import PickAndPlaceTask, Placement, TaskLog
from station.scenario import LoadScenario


@pytest.fixture(scope="module")
def panda_model(panda_scenario):
    from station.control.motion_model import MakeMotionModel

    return MakeMotionModel(panda_scenario)


# ---- The planner, without a simulator. ----


def test_the_next_placement_is_tried_when_the_first_is_unreachable(panda_model):
    """The pure planner, no simulator: the first placement is out of reach, the second is
    planned; the log given is left as it was, the one returned says what was tried."""
    from station.control.pick_and_place_planning import PlanPick

    task = PickAndPlaceTask(
        "mug_1",
        (Placement(OnTable(2.0, 2.0), "table"), Placement(OnTable(0.05, 0.45), "table")),
    )
    q_plant = panda_model.scene.positions()
    given = TaskLog("mug_1")
    outcome = PlanPick(panda_model, task, q_plant, 0.0, np.random.default_rng(0), given)
    log = outcome.log
    assert outcome.plan is not None and outcome.plan.placement == 1
    assert log.placement_index == 1 and log.grasp == outcome.plan.configurations.grasp.name
    assert any(f.startswith("placement 0: mug_1: the") for f in log.ik_failures)
    assert given == TaskLog("mug_1")
    np.testing.assert_array_equal(panda_model.scene.positions(), q_plant)


def test_planned_pick_and_place_segments_follow_one_another(panda_model):
    """The pure planner, no simulator: the pick starts now from the measured arm (plus the
    gravity offset) and its segments follow one another to the lift; the place, planned from
    the object held as lifted, goes down, lets go and retreats; without the object in the hand
    the place reports it dropped and opens the hand where it is. Equal seeds plan equally."""
    from station.control.motion_model import GravityOffset
    from station.control.pick_and_place_planning import PlanPick, PlanPlace

    scene = panda_model.scene
    task = PickAndPlaceTask.To("mug_1", OnTable(0.05, 0.45), "table")
    q_plant = scene.positions()
    t0 = 1.5
    picks = [
        PlanPick(panda_model, task, q_plant, t0, np.random.default_rng(7), TaskLog("mug_1"))
        for _ in range(2)
    ]
    pick = picks[0].plan
    assert pick is not None and picks[1].plan is not None
    names = [s.name for s in pick.segments]
    assert names == ["transit_to_pre_grasp", "approach", "close", "lift"]
    assert [s.t1 for s in pick.segments] == [s.t1 for s in picks[1].plan.segments]
    assert pick.segments[0].t0 == pytest.approx(t0)
    for before, after in zip(pick.segments, pick.segments[1:], strict=False):
        assert after.t0 == pytest.approx(before.t1)
    q_arm = q_plant[scene.arm_indices]
    np.testing.assert_allclose(
        pick.segments[0].arm.value(t0).ravel(), q_arm + GravityOffset(panda_model, q_arm)
    )
    # The object held in the hand as planned, the arm at the lift.
    q_lift = pick.configurations.q["lift"]
    scene.SetPositions(q_plant)
    scene.SetRobotPositions(q_lift)
    scene.SetHandPositions(np.asarray(pick.configurations.grasp.command.contact_positions))
    scene.SetObjectPose("mug_1", scene.X_WG() @ pick.configurations.X_GO)
    q_lifted = scene.positions()
    t_lift = pick.segments[-1].t1
    rng = np.random.default_rng(0)
    placed = PlanPlace(panda_model, task, pick, q_lifted, t_lift, rng, picks[0].log)
    assert placed.log.status == "placed", placed.log.trajectory_failures[-3:]
    names = [s.name for s in placed.segments]
    assert names[0] == "transit_to_pre_place" and names[-2:] == ["release", "retreat"]
    assert "descent" in names and placed.segments[0].t0 == pytest.approx(t_lift)
    assert placed.log.t_released > t_lift
    dropped = PlanPlace(panda_model, task, pick, q_plant, t_lift, rng, picks[0].log)
    assert dropped.log.status == "dropped"
    assert [s.name for s in dropped.segments] == ["release_in_place"]
    assert picks[0].log.status == "pending"  # The given log is not changed.


# ---- The controller, through its ports. ----


def _RunController(controller, scene, tasks=None, until_s=0.06, context=None, seed=None):
    """Simulates `controller` alone until `until_s` (s), its `plant_state` fixed at the
    scenario's initial state (everything at rest) and, when given, its `tasks` port fixed and
    its seed set; returns its context: a new one initialised, or `context` carried on."""
    from pydrake.common.value import AbstractValue
    from pydrake.systems.analysis import InitializeParams, Simulator

    carry_on = context is not None
    if not carry_on:
        context = controller.CreateDefaultContext()
        x = np.concatenate([scene.positions(), np.zeros(scene.plant.num_velocities())])
        controller.GetInputPort("plant_state").FixValue(context, x)
        if tasks is not None:
            controller.GetInputPort("tasks").FixValue(context, AbstractValue.Make(list(tasks)))
        if seed is not None:
            controller.SetSeed(context, seed)
    simulator = Simulator(controller, context)
    simulator.Initialize(InitializeParams(suppress_initialization_events=carry_on))
    simulator.AdvanceTo(until_s)
    return context


def _Logs(controller, context):
    return controller.GetOutputPort("task_logs").Eval(context)


def test_tasks_can_come_from_the_input_port(panda_scenario, panda_scene):
    controller = PickAndPlaceController(panda_scenario, [])
    task = PickAndPlaceTask.To("mug_1", OnTable(0.05, 0.45), "table")
    context = _RunController(controller, panda_scene, [task])  # Planned at t = 0.05 s.
    (log,) = _Logs(controller, context)
    assert log.object_name == "mug_1" and log.placement_index == 0 and log.grasp
    assert [t.object_name for t in controller.Tasks(context)] == ["mug_1"]
    assert not controller.Finished(context)
    assert controller.Statistics(context).solves > 0


def test_a_grasp_hint_is_tried_first(panda_scenario, panda_scene, library):
    """A placement's grasp_hint (a grasp the PlacementVerifier reached it with) is planned
    before the usual order; without one the usual first reachable grasp is taken."""
    controller = PickAndPlaceController(panda_scenario, [])

    def planned_grasp(hint: str) -> str:
        task = PickAndPlaceTask(
            "mug_1", (Placement(OnTable(0.05, 0.45), "table", grasp_hint=hint),)
        )
        (log,) = _Logs(controller, _RunController(controller, panda_scene, [task]))
        return log.grasp

    usual = planned_grasp("")
    others = [g.name for g in GraspCandidates(library.objects["mug_1"], PARALLEL)]
    hint = next(n for n in others if n != usual and n.startswith("body_p00"))
    assert planned_grasp(hint) == hint


def _Outcome(log) -> tuple:
    """What a log says was planned (its wall-clock time left out)."""
    return (
        log.status,
        log.placement_index,
        log.grasp,
        log.grasp_offset_m,
        tuple(log.ik_failures),
        tuple(log.trajectory_failures),
        log.ik_solves,
        log.t_grasped,
        log.t_released,
        log.t_done,
    )


def test_two_contexts_of_one_controller_keep_their_own_seeds_and_results(
    panda_scenario, panda_scene
):
    """One controller, contexts with seeds 1, 2 and 1 again (a Context parameter): the grasp
    offsets drawn differ between the seeds and agree for equal seeds; running one context
    leaves the others' results as they were."""
    settings = MotionSettings(grasp_offset_m=0.005)
    task = PickAndPlaceTask.To("mug_1", OnTable(0.05, 0.45), "table")
    controller = PickAndPlaceController(panda_scenario, [task], seed=1, settings=settings)
    first = _RunController(controller, panda_scene, seed=1)
    (log_first,) = _Logs(controller, first)
    second = _RunController(controller, panda_scene, seed=2)
    (log_second,) = _Logs(controller, second)
    assert controller.Seed(first) == 1 and controller.Seed(second) == 2
    assert log_first.grasp_offset_m != log_second.grasp_offset_m
    assert _Outcome(_Logs(controller, first)[0]) == _Outcome(log_first)  # Untouched by `second`.
    again = _RunController(controller, panda_scene, seed=1)
    assert _Outcome(_Logs(controller, again)[0]) == _Outcome(log_first)
    with pytest.raises(ValueError, match="seed"):
        controller.SetSeed(again, -1)


def test_a_cloned_context_runs_on_independently_to_the_same_end(panda_scenario, panda_scene):
    """A context cloned mid-run (the pick planned) and the original, advanced one after the
    other to the end (the object, not really held, is reported dropped; then home), end equal;
    advancing the original does not move the clone."""
    task = PickAndPlaceTask.To("mug_1", OnTable(0.05, 0.45), "table")
    controller = PickAndPlaceController(panda_scenario, [task], seed=3)
    original = _RunController(controller, panda_scene)
    clone = original.Clone()
    (planned,) = _Logs(controller, clone)
    _RunController(controller, panda_scene, until_s=30.0, context=original)
    assert controller.Finished(original)
    (log,) = _Logs(controller, original)
    assert log.status == "dropped" and log.t_done > 0.0
    assert _Outcome(_Logs(controller, clone)[0]) == _Outcome(planned)
    assert clone.get_time() == pytest.approx(0.06) and not controller.Finished(clone)
    _RunController(controller, panda_scene, until_s=30.0, context=clone)
    assert controller.Finished(clone)
    assert _Outcome(_Logs(controller, clone)[0]) == _Outcome(log)
    assert controller.Statistics(clone).solves == controller.Statistics(original).solves


def test_one_diagram_run_with_two_seeds_keeps_each_runs_results():
    """The station and the controller, one diagram, two simulations (contexts) with seeds 1
    and 2 set on the controller's context: each plans its pick with its own grasp offset, and
    the first run's logs are the same after the second ran."""
    from pydrake.systems.analysis import Simulator

    from station.control.diagram import MakePickAndPlaceDiagram

    scenario = LoadScenario(scenario_text=PandaScene(["mug_1"]))
    task = PickAndPlaceTask.To("mug_1", OnTable(0.05, 0.45), "table")
    settings = MotionSettings(grasp_offset_m=0.005)
    built = MakePickAndPlaceDiagram(scenario, [task], settings=settings)
    logs = built.diagram.GetOutputPort("task_logs")

    def planned(seed: int):
        """A simulation with `seed`, run until the pick is planned (once the mug rests)."""
        simulator = Simulator(built.diagram)
        context = simulator.get_mutable_context()
        built.controller.SetSeed(built.controller.GetMyMutableContextFromRoot(context), seed)
        simulator.Initialize()
        while not logs.Eval(context)[0].grasp and context.get_time() < 3.0:
            simulator.AdvanceTo(context.get_time() + 0.1)
        return context

    first = planned(1)
    (log_first,) = logs.Eval(first)
    second = planned(2)
    (log_second,) = logs.Eval(second)
    assert log_first.grasp and log_second.grasp
    assert log_first.grasp_offset_m != log_second.grasp_offset_m
    assert _Outcome(logs.Eval(first)[0]) == _Outcome(log_first)
