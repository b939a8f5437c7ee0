"""The scenario format: what a station holds, loaded from YAML with `yaml_load_typed`.

In the style of Drake's `examples/hardware_sim` and the manipulation course's `station.Scenario`:
every field has a safe default, so an empty YAML document is a valid scenario (an empty room with
PANDA). Loading is layered: a file (optionally a named child of it) first, then inline YAML text
overriding it (`--scenario-text '{simulation_duration: 1.0}'`).

Shipped scenarios live in `station/scenarios/NAME.yaml`; `LoadScenario(name="NAME")` finds them.
"""

import dataclasses
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import SceneGraphConfig
from pydrake.multibody.parsing import ModelDirective
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.sensors import CameraConfig
from pydrake.visualization import VisualizationConfig

from station.parsing import ResolveUrl
from station.sensors import KinectNoiseConfig

SCENARIOS_DIR = Path(__file__).resolve().parent / "scenarios"


class ScenarioError(ValueError):
    """A scenario that cannot be loaded or built; the message names the file and the field."""


@dataclass
class ObjectInstance:
    """An object to be placed, free-floating, starting at a known pose."""

    # Model instance name; unique within the scenario.
    name: str = ""
    # URL of its SDFormat model (package://drake_place/..., file://..., or a path).
    file: str = ""
    # Start pose of the object's model frame O in the world W.
    X_WO: Transform = field(default_factory=Transform)


@dataclass
class RobotConfig:
    """Which robot the station holds and where."""

    # "panda" (Adept Viper s850, parallel gripper, fixed Kinect), "polar" (Barrett WAM on an
    # omnidirectional base, three-fingered hand, Kinect on the base's mast), or "none".
    kind: str = "panda"
    # Pose of the robot's base B in the world W: the arm's mounting plate (PANDA) or the mobile
    # base's odometry origin (POLAR).
    X_WB: Transform = field(default_factory=Transform)
    # Initial arm joint angles (rad); empty means the arm's home pose.
    initial_positions: list[float] = field(default_factory=list)
    # PANDA only: pose of its fixed Kinect's body K in the world W (x out of the Kinect's face).
    X_WK: Transform = field(default_factory=lambda: Transform(translation=[1.6, 0.0, 1.6]))
    # Joint PD gains of the position driver: stiffness (N m/rad or N/m) and damping.
    kp: float = 20000.0
    kd: float = 400.0
    # Whether the robot's own Kinect is added as a camera (named ROBOT_kinect).
    add_camera: bool = True


@dataclass
class Scenario:
    """Everything a station holds: the scene, the robot, the objects and the sensors."""

    # Seed of every random choice made while building or running this scenario.
    random_seed: int = 0
    # How long `drake-place show/demo` simulate (s).
    simulation_duration: float = 2.0
    # The MultibodyPlant: discrete time step (s) and contact model. Point contact by default: our
    # models carry point-contact stiffness, friction and dissipation, and support spheres at box
    # corners and cylinder rims (see station/generators/geometry_parts.py). For hydroelastic
    # contact, set contact_model: hydroelastic_with_fallback and scene_graph_config below.
    plant_config: MultibodyPlantConfig = field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=0.002,
            discrete_contact_approximation="sap",
            contact_model="point",
        )
    )
    # SceneGraph: default proximity properties of geometries that have none, e.g.
    # {default_proximity_properties: {compliance_type: compliant}} for hydroelastic contact
    # (with plant_config.contact_model: hydroelastic_with_fallback).
    scene_graph_config: SceneGraphConfig = field(default_factory=SceneGraphConfig)
    # Model directives: placing areas and furniture, welded into the scene.
    directives: list[ModelDirective] = field(default_factory=list)
    # Which semantic kind each area model instance is (e.g. {table: flat_surface}).
    area_kinds: dict[str, str] = field(default_factory=dict)
    # The robot.
    robot: RobotConfig = field(default_factory=RobotConfig)
    # The objects to be placed.
    objects: list[ObjectInstance] = field(default_factory=list)
    # Extra cameras beyond the robot's own, by name.
    cameras: dict[str, CameraConfig] = field(default_factory=dict)
    # The Kinect depth noise applied to every camera's depth image (see station/sensors.py);
    # `{enabled: false}` gives ideal depth.
    sensor_noise: KinectNoiseConfig = field(default_factory=KinectNoiseConfig)
    # Meshcat visualisation.
    visualization: VisualizationConfig = field(
        default_factory=lambda: VisualizationConfig(publish_contacts=False, publish_inertia=False)
    )


def ShippedScenarioNames() -> list[str]:
    """Names of the scenarios shipped in `station/scenarios/`."""
    return sorted(p.stem for p in SCENARIOS_DIR.glob("*.yaml"))


def ScenarioPath(name_or_path: str) -> Path:
    """Resolves a shipped scenario name, or a path to a YAML file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ScenarioError(f"{path}: scenario file not found")
        return path
    shipped = SCENARIOS_DIR / f"{name_or_path}.yaml"
    if shipped.is_file():
        return shipped
    raise ScenarioError(
        f"{name_or_path}: no such scenario (shipped: {', '.join(ShippedScenarioNames())}; "
        "or give a path to a .yaml file)"
    )


def LoadScenario(
    *,
    name: str | None = None,
    filename: str | Path | None = None,
    scenario_name: str | None = None,
    scenario_text: str = "{}",
) -> Scenario:
    """Loads a Scenario: from a shipped `name` or a `filename` (optionally its child
    `scenario_name`), then overridden by `scenario_text`. Raises ScenarioError naming the file and
    field on bad input."""
    if name is not None and filename is not None:
        raise ValueError("give a scenario name or a filename, not both")
    scenario = Scenario()
    if name is not None:
        filename = ScenarioPath(name)
    if filename is not None:
        path = Path(filename)
        scenario = _load_layer(path.read_text(), str(path), scenario_name, scenario)
    scenario = _load_layer(scenario_text, "--scenario-text", None, scenario)
    ValidateScenario(scenario, source=str(filename) if filename else "--scenario-text")
    return scenario


class _Tagged:
    """A YAML node with a tag such as `!Rpy`, kept so that it can be written back."""

    def __init__(self, tag: str, value: Any):
        self.tag, self.value = tag, value


class _TagKeepingLoader(yaml.SafeLoader):
    pass


class _TagKeepingDumper(yaml.SafeDumper):
    pass


def _construct_tagged(loader: yaml.SafeLoader, suffix: str, node: yaml.Node) -> _Tagged:
    if isinstance(node, yaml.MappingNode):
        value: Any = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return _Tagged("!" + suffix, value)


def _represent_tagged(dumper: yaml.SafeDumper, data: _Tagged) -> yaml.Node:
    if isinstance(data.value, dict):
        return dumper.represent_mapping(data.tag, data.value)
    if isinstance(data.value, list):
        return dumper.represent_sequence(data.tag, data.value)
    return dumper.represent_scalar(data.tag, data.value)


_TagKeepingLoader.add_multi_constructor("!", _construct_tagged)
_TagKeepingDumper.add_representer(_Tagged, _represent_tagged)


def _load_layer(text: str, source: str, child: str | None, defaults: Scenario) -> Scenario:
    try:
        raw = yaml.load(text, Loader=_TagKeepingLoader) if text.strip() else {}
    except yaml.YAMLError as e:
        raise ScenarioError(f"{source}: not valid YAML ({_one_line(e)})") from e
    if child is not None:
        if not isinstance(raw, dict) or child not in raw:
            raise ScenarioError(f"{source}: no scenario named '{child}' in this file")
        raw = raw[child]
    if not raw:
        return defaults
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: expected a mapping of scenario fields, got {raw!r}")
    try:
        return yaml_load_typed(schema=Scenario, data=text, child_name=child, defaults=defaults)
    except Exception as e:  # Drake's loader raises RuntimeError or TypeError; find the field.
        where = _locate(Scenario, raw)
        raise ScenarioError(f"{source}: field '{where}': {_one_line(e)}") from e


def _locate(schema: Any, raw: Any, prefix: str = "") -> str:
    """Returns the dotted path of the first field of `raw` that `schema` refuses, trying each
    field (and each list item) on its own."""
    if not (dataclasses.is_dataclass(schema) and isinstance(raw, dict)):
        return prefix or "<root>"
    hints = typing.get_type_hints(schema)
    for key, value in raw.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if key not in hints:
            return path
        if _loads(schema, {key: value}):
            continue
        field_type = hints[key]
        if isinstance(value, list):
            item_type = (typing.get_args(field_type) or (None,))[0]
            for i, item in enumerate(value):
                if not _loads(schema, {key: [item]}):
                    return _locate(item_type, item, f"{path}[{i}]")
        if isinstance(value, dict) and dataclasses.is_dataclass(field_type):
            return _locate(field_type, value, path)
        return path
    return prefix or "<root>"


def _loads(schema: Any, raw: dict) -> bool:
    try:
        yaml_load_typed(schema=schema, data=yaml.dump(raw, Dumper=_TagKeepingDumper))
        return True
    except Exception:
        return False


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return text[:300]


def ValidateScenario(scenario: Scenario, source: str = "scenario") -> None:
    """Checks what the YAML schema cannot: names, kinds and files. Raises ScenarioError."""
    if scenario.robot.kind not in ("panda", "polar", "none"):
        raise ScenarioError(
            f"{source}: field 'robot.kind': expected 'panda', 'polar' or 'none', "
            f"got '{scenario.robot.kind}'"
        )
    names = [o.name for o in scenario.objects]
    for i, obj in enumerate(scenario.objects):
        if not obj.name:
            raise ScenarioError(f"{source}: field 'objects[{i}].name': must not be empty")
        if names.count(obj.name) > 1:
            raise ScenarioError(f"{source}: field 'objects[{i}].name': '{obj.name}' repeats")
        try:
            ResolveUrl(obj.file)
        except FileNotFoundError as e:
            raise ScenarioError(f"{source}: field 'objects[{i}].file': {e}") from e
    for i, directive in enumerate(scenario.directives):
        if directive.add_model is not None:
            try:
                ResolveUrl(directive.add_model.file)
            except FileNotFoundError as e:
                raise ScenarioError(f"{source}: field 'directives[{i}].add_model.file': {e}") from e
    for i, obj in enumerate(scenario.objects):
        if obj.name in scenario.area_kinds:
            raise ScenarioError(
                f"{source}: field 'objects[{i}].name': '{obj.name}' is also an area name"
            )
