"""The station builder: named ports, a robot that holds its pose, objects at rest, cameras."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_place.visualization.scene_view import HoldRobot
from station.builder import MakeStation
from station.scenario import LoadScenario, ScenarioError


def _simulate(station, seconds):
    simulator = Simulator(station.diagram)
    context = simulator.get_mutable_context()
    HoldRobot(station, context)
    simulator.AdvanceTo(seconds)
    return context


def test_starter_station_exports_named_ports(starter_station):
    diagram = starter_station.diagram
    for name in ("panda.desired_state", "panda_hand.desired_state"):
        assert diagram.HasInputPort(name)
    for name in (
        "panda.state",
        "panda_hand.state",
        "plant.state",
        "plant.contact_results",
        "body_poses",
        "query_object",
        "panda_kinect.color_image",
        "panda_kinect.depth_image",
        "panda_kinect.label_image",
    ):
        assert diagram.HasOutputPort(name), name
    assert starter_station.area_names == ("table", "dish_rack")
    assert set(starter_station.object_names) == {"plate_1", "plate_3", "cup_1", "box_2"}


@pytest.mark.parametrize("fixture", ["starter_station", "polar_station"])
def test_robot_holds_its_pose_and_objects_come_to_rest(fixture, request):
    station = request.getfixturevalue(fixture)
    context = _simulate(station, 1.5)
    plant = station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    arm = plant.GetModelInstanceByName(station.robot.name)
    q0 = station.HomeState(station.robot.name)[: station.robot.arm.num_joints]
    assert np.abs(plant.GetPositions(plant_context, arm) - q0).max() < 0.02
    default = plant.CreateDefaultContext()
    for name in station.object_names:
        body = plant.GetBodyByName("body", plant.GetModelInstanceByName(name))
        X_start = body.EvalPoseInWorld(default)
        X_end = body.EvalPoseInWorld(plant_context)
        assert np.all(np.isfinite(X_end.GetAsMatrix4()))
        # Objects start resting on their staging table: they stay within 1 cm of where they were
        # put (horizontally; piled plates nest a little) and none falls off.
        moved = X_end.translation() - X_start.translation()
        assert np.linalg.norm(moved[:2]) < 0.01 and -0.04 < moved[2] < 0.005, (name, moved)
        assert np.linalg.norm(body.EvalSpatialVelocityInWorld(plant_context).translational()) < 0.01


def test_polar_base_is_driven(polar_station):
    diagram = polar_station.diagram
    assert diagram.HasInputPort("polar_base.desired_state")
    base = polar_station.plant.GetModelInstanceByName("polar_base")
    assert polar_station.plant.num_actuated_dofs(base) == 3


def test_kinect_sees_every_object_and_area(starter_station):
    context = starter_station.diagram.CreateDefaultContext()
    HoldRobot(starter_station, context)
    depth = starter_station.diagram.GetOutputPort("panda_kinect.depth_image").Eval(context)
    assert (depth.width(), depth.height()) == (640, 480)
    d = depth.data.squeeze()
    valid = d[np.isfinite(d) & (d > 0)]
    assert valid.min() >= 0.8 and valid.max() <= 3.5  # The Kinect's valid range.
    labels = starter_station.diagram.GetOutputPort("panda_kinect.label_image").Eval(context)
    seen = set(np.unique(labels.data).tolist())
    plant = starter_station.plant
    for name in starter_station.object_names + starter_station.area_names:
        model = plant.GetModelInstanceByName(name)
        bodies = [plant.get_body(i) for i in plant.GetBodyIndices(model)]
        assert any(int(b.index()) in seen for b in bodies), f"{name} not in the Kinect's view"


def test_missing_model_in_a_directive_is_a_clear_error(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        "directives:\n- add_model: {name: t, file: package://drake_place/models/areas/t.sdf}\n"
    )
    with pytest.raises(ScenarioError, match=r"bad.yaml: field 'directives\[0\].add_model.file'"):
        LoadScenario(filename=path)


def test_a_weld_to_a_missing_frame_is_a_clear_error():
    scenario = LoadScenario(
        scenario_text="{directives: [{add_weld: {parent: world, child: x::y}}]}"
    )
    with pytest.raises(ScenarioError, match="field 'directives'"):
        MakeStation(scenario, source="inline")


def test_stopping_perception_rendering_blanks_the_cameras(starter_station):
    """StopPerceptionRendering removes every geometry's perception role in that context only:
    its Kinect then sees nothing (no valid depth, no body's label), a fresh context still
    does."""
    from station.builder import StopPerceptionRendering

    diagram = starter_station.diagram

    def seen(context):
        depth = diagram.GetOutputPort("panda_kinect.depth_image").Eval(context).data
        labels = diagram.GetOutputPort("panda_kinect.label_image").Eval(context).data
        valid = np.isfinite(depth) & (depth > 0)
        bodies = {int(i) for i in range(starter_station.plant.num_bodies())}
        return int(valid.sum()), bodies & set(np.unique(labels).tolist())

    context = diagram.CreateDefaultContext()
    HoldRobot(starter_station, context)
    pixels, labels = seen(context)
    assert pixels > 1000 and labels
    assert StopPerceptionRendering(starter_station, context) > 10
    assert seen(context) == (0, set())
    fresh = diagram.CreateDefaultContext()
    HoldRobot(starter_station, fresh)
    assert seen(fresh)[0] == pixels
