"""`MakeStation`: builds the Drake diagram of a scenario.

Exported ports (stable dotted names, connect by name):
- `ROBOT.desired_state` (input): desired [q; v] of the arm's joints, tracked by joint PD
  actuators in the plant; likewise `ROBOT_hand.desired_state` and, for POLAR,
  `ROBOT_base.desired_state` (x, y, yaw of the base).
- `ROBOT.state`, `ROBOT_hand.state`, `ROBOT_base.state` (output): measured [q; v].
- `CAMERA.color_image`, `CAMERA.depth_image`, `CAMERA.label_image` (output) for each camera.
- `CAMERA.body_pose_in_world` (output): X_WB of the camera body.
- `plant.state`, `plant.contact_results`, `body_poses`, `query_object` (output).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote

import numpy as np
from pydrake.geometry import (
    CollisionFilterDeclaration,
    MakeRenderEngineVtk,
    Mesh,
    Meshcat,
    RenderEngineVtkParams,
    Role,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, PdControllerGains
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.sensors import CameraConfig, RgbdSensor
from pydrake.visualization import ApplyVisualizationConfig

from station.parsing import MakeParser
from station.robots import KinectCameraConfig, MakeRobotAssembly, RobotAssembly
from station.scenario import Scenario, ScenarioError
from station.sensors import CameraNoiseSeed, KinectDepthNoise


@dataclass
class Station:
    """A built station: the diagram and handles into it."""

    diagram: Diagram
    plant: MultibodyPlant
    scenario: Scenario
    robot: RobotAssembly | None
    camera_names: tuple[str, ...]
    object_names: tuple[str, ...]
    area_names: tuple[str, ...]

    def HomeState(self, instance: str) -> np.ndarray:
        """The desired state [q; v] that holds model instance `instance` at its start pose."""
        model = self.plant.GetModelInstanceByName(instance)
        q = self.plant.GetDefaultPositions(model)
        return np.concatenate([q, np.zeros(self.plant.num_velocities(model))])


def MakeStation(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    package_xmls: Sequence[Path] = (),
    source: str = "scenario",
) -> Station:
    """Builds the station diagram of `scenario`, visualised in `meshcat` when given.
    Raises ScenarioError (naming `source` and the field) when a model cannot be added."""
    builder = DiagramBuilder()

    # Make the plant.
    plant, scene_graph = AddMultibodyPlant(
        plant_config=scenario.plant_config,
        scene_graph_config=scenario.scene_graph_config,
        builder=builder,
    )
    parser = MakeParser(plant, package_xmls)

    # Add the scene's directives, then the robot's.
    robot = MakeRobotAssembly(scenario.robot)
    directives = list(scenario.directives)
    robot_directives = list(robot.directives) if robot else []
    _process_directives(parser, directives, "directives", source)
    _process_directives(parser, robot_directives, "robot", source)

    # Add the objects, free-floating at their start poses.
    for i, obj in enumerate(scenario.objects):
        _add_object(plant, parser, obj.name, obj.file, obj.X_WO, f"objects[{i}]", source)

    # Drive the robot's joints with PD actuators in the plant.
    if robot is not None:
        for instance in robot.driven_instances:
            _add_pd_gains(plant, instance, scenario.robot.kp, scenario.robot.kd)

    plant.Finalize()

    if robot is not None:
        _set_robot_defaults(plant, robot, scenario)
        _filter_robot_self_collisions(plant, scene_graph, robot)

    # Add the cameras (VTK throws on a glTF whose textures are missing: name the file first).
    cameras = _camera_configs(scenario, robot)
    if cameras:
        _require_gltf_resources(scene_graph, source)
    for config in cameras:
        _add_camera(builder, plant, scene_graph, config, source, scenario)

    # Add visualisation.
    if meshcat is not None:
        ApplyVisualizationConfig(scenario.visualization, builder, meshcat=meshcat)

    # Export the ports.
    if robot is not None:
        for instance in robot.driven_instances:
            model = plant.GetModelInstanceByName(instance)
            builder.ExportInput(
                plant.get_desired_state_input_port(model), f"{instance}.desired_state"
            )
            builder.ExportOutput(plant.get_state_output_port(model), f"{instance}.state")
    builder.ExportOutput(plant.get_state_output_port(), "plant.state")
    builder.ExportOutput(plant.get_contact_results_output_port(), "plant.contact_results")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")

    diagram = builder.Build()
    diagram.set_name("station")
    object_names = tuple(o.name for o in scenario.objects)
    return Station(
        diagram=diagram,
        plant=plant,
        scenario=scenario,
        robot=robot,
        camera_names=tuple(c.name for c in cameras),
        object_names=object_names,
        area_names=tuple(scenario.area_kinds),
    )


def StopPerceptionRendering(station: Station, root_context: Context) -> int:
    """Removes the perception role of every geometry in `root_context`'s copy of the station's
    scene, so that its cameras see nothing from then on; returns how many geometries lost it.
    For runs that perceive once and then only simulate: SceneGraph moves every render engine's
    copy of the geometry to its new pose at each pose update (every plant step), which with a
    camera in the scene costs as much as the physics."""
    scene_graph = station.diagram.GetSubsystemByName("scene_graph")
    context = scene_graph.GetMyMutableContextFromRoot(root_context)
    inspector = scene_graph.get_query_output_port().Eval(context).inspector()
    source = station.plant.get_source_id()
    removed = 0
    for geometry_id in inspector.GetAllGeometryIds(Role.kPerception):
        if inspector.GetOwningSourceName(geometry_id) == inspector.GetName(source):
            removed += scene_graph.RemoveRole(context, source, geometry_id, Role.kPerception)
    return removed


def SetSensorNoiseSeed(station: Station, root_context: Context, random_seed: int) -> int:
    """Sets every camera's depth-noise seed in `root_context` as a station built with
    `random_seed` would have it (CameraNoiseSeed per camera); returns how many cameras have
    noise."""
    count = 0
    for camera in station.camera_names:
        name = f"depth_noise_{camera}"
        if not station.diagram.HasSubsystemNamed(name):
            continue
        noise = station.diagram.GetSubsystemByName(name)
        noise.SetSeed(
            noise.GetMyMutableContextFromRoot(root_context), CameraNoiseSeed(random_seed, camera)
        )
        count += 1
    return count


def _process_directives(parser, directives, field_name: str, source: str) -> None:
    try:
        ProcessModelDirectives(directives=ModelDirectives(directives=directives), parser=parser)
    except Exception as e:
        message = " ".join(str(e).split())[:400]
        raise ScenarioError(f"{source}: field '{field_name}': {message}") from e


def _add_object(plant, parser, name, url, X_WO, field_name, source) -> None:
    try:
        (model,) = parser.AddModels(url=url) if "://" in url else parser.AddModels(file_name=url)
    except Exception as e:
        message = " ".join(str(e).split())[:400]
        raise ScenarioError(f"{source}: field '{field_name}.file': {message}") from e
    plant.RenameModelInstance(model, name)
    bodies = [plant.get_body(index) for index in plant.GetBodyIndices(model)]
    if len(bodies) != 1:
        raise ScenarioError(
            f"{source}: field '{field_name}.file': an object must be one rigid body, "
            f"{url} has {len(bodies)}"
        )
    plant.SetDefaultFloatingBaseBodyPose(bodies[0], X_WO.GetDeterministicValue())


def _add_pd_gains(plant: MultibodyPlant, instance: str, kp: float, kd: float) -> None:
    model = plant.GetModelInstanceByName(instance)
    # (GetJointActuatorIndices(model) is empty before Finalize; walk all actuators instead.)
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        if actuator.model_instance() != model:
            continue
        # Stiffness scaled by the effort limit, so light finger joints are not made stiffer than
        # their motors can hold.
        scale = min(1.0, actuator.effort_limit() / 100.0)
        actuator.set_controller_gains(PdControllerGains(p=kp * scale, d=kd * scale))


def _set_robot_defaults(plant: MultibodyPlant, robot: RobotAssembly, scenario: Scenario) -> None:
    arm = plant.GetModelInstanceByName(robot.name)
    q0 = scenario.robot.initial_positions or list(robot.arm.home_rad)
    if len(q0) != robot.arm.num_joints:
        raise ScenarioError(
            f"scenario: field 'robot.initial_positions': expected {robot.arm.num_joints} joint "
            f"angles for {scenario.robot.kind}, got {len(q0)}"
        )
    plant.SetDefaultPositions(arm, np.asarray(q0, dtype=float))
    hand = plant.GetModelInstanceByName(robot.hand)
    plant.SetDefaultPositions(hand, np.asarray(robot.hand_open_positions, dtype=float))


def _filter_robot_self_collisions(plant, scene_graph, robot: RobotAssembly) -> None:
    """The robot's own links do not collide with each other (its joint limits keep them apart);
    they still collide with the scene and the objects."""
    instances = [robot.name, robot.hand, robot.kinect] + ([robot.base] if robot.base else [])
    bodies = []
    for instance in instances:
        model = plant.GetModelInstanceByName(instance)
        bodies += [plant.get_body(index) for index in plant.GetBodyIndices(model)]
    geometries = plant.CollectRegisteredGeometries(bodies)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries)
    )


def _camera_configs(scenario: Scenario, robot: RobotAssembly | None) -> list[CameraConfig]:
    configs = []
    if robot is not None and scenario.robot.add_camera:
        configs.append(KinectCameraConfig(f"{robot.kinect}", f"{robot.kinect}::optical"))
    for name, config in scenario.cameras.items():
        config.name = name
        configs.append(config)
    return configs


def MissingGltfResources(gltf: Path) -> list[str]:
    """The files a glTF names (images and buffers, not data URIs) that are missing or empty."""
    try:
        document = json.loads(gltf.read_text())
    except (OSError, ValueError) as e:
        return [f"{gltf} itself ({e})"]
    missing = []
    for entry in document.get("images", []) + document.get("buffers", []):
        uri = entry.get("uri")
        if not uri or uri.startswith("data:"):
            continue
        path = gltf.parent / unquote(uri)
        if not path.is_file() or path.stat().st_size == 0:
            missing.append(str(path))
    return missing


def _require_gltf_resources(scene_graph, source: str) -> None:
    """Raises ScenarioError naming the glTF and its first missing file, if any perceivable
    glTF mesh of the scene lacks a texture or buffer file."""
    inspector = scene_graph.model_inspector()
    checked: set[str] = set()
    for geometry_id in inspector.GetAllGeometryIds(Role.kPerception):
        shape = inspector.GetShape(geometry_id)
        if not isinstance(shape, Mesh) or shape.extension() != ".gltf":
            continue
        mesh_source = shape.source()
        if not mesh_source.is_path():
            continue
        gltf = str(mesh_source.path())
        if gltf in checked:
            continue
        checked.add(gltf)
        missing = MissingGltfResources(Path(gltf))
        if missing:
            raise ScenarioError(
                f"{source}: mesh {gltf}: missing or empty file {missing[0]} (the renderer cannot "
                "load a glTF without its textures)"
            )


def _add_camera(
    builder, plant, scene_graph, config: CameraConfig, source: str, scenario: Scenario
) -> None:
    """Adds an RgbdSensor and, after its depth output, the scenario's Kinect noise: exports
    `CAM.depth_image` (noisy), `CAM.depth_image_ideal`, `CAM.color_image`, `CAM.label_image` and
    `CAM.body_pose_in_world`."""
    if not scene_graph.HasRenderer(config.renderer_name):
        scene_graph.AddRenderer(config.renderer_name, MakeRenderEngineVtk(RenderEngineVtkParams()))
    base_frame = config.X_PB.base_frame or "world"
    try:
        frame = plant.GetFrameByName(base_frame) if "::" not in base_frame else None
    except Exception:
        frame = None
    if frame is None:
        try:
            frame = _scoped_frame(plant, base_frame)
        except Exception as e:
            raise ScenarioError(
                f"{source}: field 'cameras.{config.name}.X_PB.base_frame': no frame '{base_frame}'"
            ) from e
    X_FB = config.X_PB.GetDeterministicValue()
    X_PB = frame.GetFixedPoseInBodyFrame() @ X_FB
    color, depth = config.MakeCameras()
    parent_id = plant.GetBodyFrameIdOrThrow(frame.body().index())
    sensor = builder.AddSystem(
        RgbdSensor(
            parent_id=parent_id, X_PB=RigidTransform(X_PB), color_camera=color, depth_camera=depth
        )
    )
    sensor.set_name(f"rgbd_sensor_{config.name}")
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    builder.ExportOutput(sensor.color_image_output_port(), f"{config.name}.color_image")
    depth_out = sensor.depth_image_32F_output_port()
    if scenario.sensor_noise.enabled:
        try:
            noise = KinectDepthNoise(
                camera_info=depth.core().intrinsics(),
                depth_range_m=(depth.depth_range().min_depth(), depth.depth_range().max_depth()),
                config=scenario.sensor_noise,
                seed=CameraNoiseSeed(scenario.random_seed, config.name),
            )
        except ValueError as e:
            raise ScenarioError(f"{source}: {e}") from e
        builder.AddSystem(noise).set_name(f"depth_noise_{config.name}")
        builder.Connect(depth_out, noise.GetInputPort("depth_image_ideal"))
        depth_out = noise.GetOutputPort("depth_image")
    builder.ExportOutput(depth_out, f"{config.name}.depth_image")
    builder.ExportOutput(sensor.depth_image_32F_output_port(), f"{config.name}.depth_image_ideal")
    builder.ExportOutput(sensor.label_image_output_port(), f"{config.name}.label_image")
    builder.ExportOutput(
        sensor.body_pose_in_world_output_port(), f"{config.name}.body_pose_in_world"
    )


def _scoped_frame(plant: MultibodyPlant, scoped_name: str):
    instance_name, _, frame_name = scoped_name.rpartition("::")
    model = plant.GetModelInstanceByName(instance_name)
    return plant.GetFrameByName(frame_name, model)
