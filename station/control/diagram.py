"""`MakePickAndPlaceDiagram`: the station wired to the pick-and-place controller.

    plant.state -> PickAndPlaceController -> ROBOT.desired_state, ROBOT_hand.desired_state
                                             (, ROBOT_base.desired_state for POLAR)

Exported ports: every port of the station (same names), plus `task_logs` (list[TaskLog]) and,
as an input, `tasks` (list[PickAndPlaceTask]; used when `tasks` is empty: connect a planner).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from pydrake.geometry import Meshcat
from pydrake.systems.framework import Diagram, DiagramBuilder

from station.builder import MakeStation, Station
from station.control.controller import (
    DEFAULT_MOTION_SETTINGS,
    MotionSettings,
    PickAndPlaceController,
)
from station.control.inverse_kinematics import DEFAULT_IK_PARAMS, IkParams
from station.control.tasks import PickAndPlaceTask
from station.scenario import Scenario


@dataclass
class PickAndPlaceDiagram:
    """The built diagram and handles into it: the station (as a subsystem) and the
    controller."""

    diagram: Diagram
    station: Station
    controller: PickAndPlaceController


def MakePickAndPlaceDiagram(
    scenario: Scenario,
    tasks: Sequence[PickAndPlaceTask],
    meshcat: Meshcat | None = None,
    *,
    seed: int = 0,
    settings: MotionSettings = DEFAULT_MOTION_SETTINGS,
    ik_params: IkParams = DEFAULT_IK_PARAMS,
) -> PickAndPlaceDiagram:
    """Builds the station of `scenario` (visualised in `meshcat` when given) and a
    PickAndPlaceController executing `tasks`, wired together. `scenario` is not modified."""
    builder = DiagramBuilder()
    station = MakeStation(scenario, meshcat=meshcat)
    if station.robot is None:
        raise ValueError("pick-and-place needs a robot (robot.kind panda or polar)")
    builder.AddSystem(station.diagram)
    controller = builder.AddSystem(
        PickAndPlaceController(scenario, tasks, seed=seed, settings=settings, ik_params=ik_params)
    )
    controller.set_name("pick_and_place_controller")
    ConnectController(builder, station, controller)
    for i in range(station.diagram.num_output_ports()):
        port = station.diagram.get_output_port(i)
        builder.ExportOutput(port, port.get_name())
    builder.ExportOutput(controller.GetOutputPort("task_logs"), "task_logs")
    builder.ExportInput(controller.GetInputPort("tasks"), "tasks")
    diagram = builder.Build()
    diagram.set_name("pick_and_place")
    return PickAndPlaceDiagram(diagram=diagram, station=station, controller=controller)


def ConnectController(builder: DiagramBuilder, station: Station, controller) -> None:
    """Wires a PickAndPlaceController (already in `builder`) to the station (also in it):
    plant.state in; the arm's, the hand's (and POLAR's base's) desired states out."""
    robot = station.robot
    builder.Connect(
        station.diagram.GetOutputPort("plant.state"), controller.GetInputPort("plant_state")
    )
    builder.Connect(
        controller.GetOutputPort("arm_desired_state"),
        station.diagram.GetInputPort(f"{robot.name}.desired_state"),
    )
    builder.Connect(
        controller.GetOutputPort("hand_desired_state"),
        station.diagram.GetInputPort(f"{robot.hand}.desired_state"),
    )
    if robot.base is not None:
        builder.Connect(
            controller.GetOutputPort("base_desired_state"),
            station.diagram.GetInputPort(f"{robot.base}.desired_state"),
        )
