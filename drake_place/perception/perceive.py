"""`PerceiveScenario`: a scenario's objects and areas as point clouds, the way the paper got them.

Two stations are rendered, each with a `PerceptionSystem` in its diagram:

- The scene station (the scenario as given): the robot's Kinect (PANDA's fixed one, POLAR's on
  its mast) and the scenario's extra cameras see the placing areas, one view each; an area's
  cloud is what those cameras see of it (occluded where objects or the robot stand in front).
- The scan station: the paper scanned every new object on its own, from 5 Kinect views "from
  above and the sides". Here each object stands alone, at its start orientation, at a scan spot
  10 m from any other (beyond the Kinect's 3.5 m range, so nothing else is seen), with no robot
  and no furniture, and `num_views` Kinects look at it: one from straight above, the rest from
  the sides at 45 degrees elevation (`station.sensors.ScanViewPoses`), far enough for the whole
  object to be in range and in view. Its underneath stays unseen. The fused cloud is then moved
  by the scan spot's offset back to the object's start pose in the scene.

Noise (`scenario.sensor_noise`) and its seed (`scenario.random_seed`) apply to every camera.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.schema import Transform
from pydrake.geometry import Meshcat, Rgba, Role
from pydrake.math import RigidTransform
from pydrake.perception import BaseField, Fields, PointCloud
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig
from tqdm import tqdm

from drake_place.cloud import Cloud
from drake_place.perception.model_points import (
    ModelGeometryError,
    SampleFrameSurface,
    SampleModelSurface,
)
from drake_place.perception.perception_system import (
    AddPerceptionSystem,
    PerceivedScene,
    StationCameraView,
)
from drake_place.perception.point_cloud_io import ReadCloud, WriteCloud
from drake_place.perception.preprocessing import EstimateNormals, PreprocessConfig
from drake_place.perception.segmentation import (
    OBJECT,
    GeometricSegmentationConfig,
    LabelSegmentMap,
    Segment,
    SegmentGeometric,
)
from station.builder import MakeStation
from station.diagram_lifetime import ReleaseDiagram
from station.robots import KinectCameraConfig
from station.scenario import ObjectInstance, Scenario, ScenarioError
from station.sensors import LookAtPose, ScanViewPoses, WorldCameraConfig

_LOG = logging.getLogger(__name__)

# Distance between scan spots (m): beyond the Kinect's range from any other spot's cameras.
SCAN_SPOT_SPACING_M = 10.0
# Elevation of the side scan views above the horizontal (deg).
SCAN_ELEVATION_DEG = 45.0
# A survey Kinect stands this many times its tile's diagonal from the tile's centre, at least
# SURVEY_MIN_DISTANCE_M (m), and sees the tile's far side within SURVEY_RANGE_M (m: the Kinect's
# depth range, 3.5 m, less a margin for the noise); an area is split into at most
# SURVEY_MAX_TILES_PER_AXIS tiles along x and along y.
SURVEY_DISTANCE_FACTOR = 1.2
SURVEY_MIN_DISTANCE_M = 1.4
SURVEY_RANGE_M = 3.3
SURVEY_MAX_TILES_PER_AXIS = 4


@dataclass(frozen=True)
class Perception:
    """What `PerceiveScenario` found, and how long it took."""

    segments: tuple[Segment, ...]  # Objects (scenario order), then areas.
    missing: tuple[str, ...]  # Objects and areas no camera saw enough of.
    seconds: dict[str, float]  # Wall time of each step (s).

    def Get(self, name: str) -> Segment:
        return PerceivedScene(self.segments, self.missing).Get(name)


@dataclass(frozen=True)
class ScanSetup:
    """Where an object is scanned (its start orientation, moved to a scan spot) and by which
    cameras."""

    name: str
    X_WStart: RigidTransform  # The object's start pose in the scene.
    X_WSpot: RigidTransform  # The object's pose while scanned.
    cameras: tuple[str, ...]


def ScanDistance(radius_m: float, z_near_m: float = 0.8, half_fov_rad: float = 0.38) -> float:
    """Camera distance (m) from an object's centre that keeps an object of bounding radius
    `radius_m` beyond the near limit and inside the narrower (vertical) half field of view."""
    return max(1.0, z_near_m + 0.05 + radius_m, radius_m * (1 + 1 / np.tan(half_fov_rad)))


def PlanScans(
    scenario: Scenario,
    num_views: int = 5,
    package_xmls: Sequence[Path] = (),
    source: str = "scenario",
) -> tuple[Scenario, list[ScanSetup]]:
    """The scan scenario (objects alone at their scan spots, `num_views` Kinects each, no robot,
    no furniture) and where each object is scanned. Does not modify `scenario`. Raises
    ScenarioError (naming `source` and the object's field) for a model it cannot sample."""
    objects, cameras, setups = [], {}, []
    for i, obj in enumerate(scenario.objects):
        X_WStart = obj.X_WO.GetDeterministicValue()
        X_WSpot = RigidTransform(X_WStart.rotation(), [SCAN_SPOT_SPACING_M * (i + 1), 0.0, 1.0])
        try:
            surface = SampleModelSurface(obj.file, spacing_m=0.01, package_xmls=package_xmls)
        except ModelGeometryError as e:
            raise ScenarioError(f"{source}: field 'objects[{i}].file': {e}") from e
        p_SP = surface.xyz
        centre_S = (p_SP.min(axis=0) + p_SP.max(axis=0)) / 2
        radius = float(np.max(np.linalg.norm(p_SP - centre_S, axis=1)))
        p_WT = X_WSpot.multiply(centre_S)
        names = []
        for k, X_WC in enumerate(
            ScanViewPoses(p_WT, ScanDistance(radius), num_views, SCAN_ELEVATION_DEG)
        ):
            name = f"scan_{obj.name}_{k}"
            cameras[name] = WorldCameraConfig(KinectCameraConfig(name, "world"), name, X_WC)
            names.append(name)
        objects.append(ObjectInstance(name=obj.name, file=obj.file, X_WO=Transform(X_WSpot)))
        setups.append(ScanSetup(obj.name, X_WStart, X_WSpot, tuple(names)))
    scan = dataclasses.replace(
        copy.deepcopy(scenario),
        directives=[],
        area_kinds={},
        robot=dataclasses.replace(copy.deepcopy(scenario.robot), kind="none"),
        objects=objects,
        cameras=cameras,
    )
    return scan, setups


def _perceive_station(
    station, views, object_names, area_names, config: PreprocessConfig
) -> PerceivedScene:
    """Evaluates a PerceptionSystem of `views` beside `station`, for the named segments."""
    builder = DiagramBuilder()
    station_system = builder.AddSystem(station.diagram)
    segment_of_label = LabelSegmentMap(station.plant, object_names, area_names)
    perception = AddPerceptionSystem(builder, station_system, views, segment_of_label, config)
    builder.ExportOutput(perception.GetOutputPort("segments"), "segments")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    segments = diagram.GetOutputPort("segments").Eval(context)
    # Built for this one evaluation: freed with the station inside it (a pydrake cycle keeps
    # diagrams with Python systems otherwise; station.diagram_lifetime).
    del context
    ReleaseDiagram(diagram)
    return segments


def _ScanObjects(
    scan_scenario: Scenario,
    setups: Sequence[ScanSetup],
    package_xmls: Sequence[Path],
    source: str,
    config: PreprocessConfig,
    batch: int,
) -> PerceivedScene:
    """The objects of `setups` scanned at their spots, `batch` objects (and their cameras) to a
    station; the segments in the setups' order. Every camera's noise is seeded by its name, so
    the batching does not change the clouds."""
    segments, missing = [], []
    for first in range(0, len(setups), max(1, batch)):
        chunk = setups[first : first + max(1, batch)]
        names = {setup.name for setup in chunk}
        cameras = {c for setup in chunk for c in setup.cameras}
        part = dataclasses.replace(
            scan_scenario,
            objects=[o for o in scan_scenario.objects if o.name in names],
            cameras={k: v for k, v in scan_scenario.cameras.items() if k in cameras},
        )
        scan = MakeStation(part, package_xmls=package_xmls, source=source)
        views = [
            StationCameraView(scan.diagram, camera, (setup.name,))
            for setup in chunk
            for camera in setup.cameras
        ]
        scanned = _perceive_station(scan, views, scan.object_names, (), config)
        segments += scanned.segments
        missing += scanned.missing
        # Freed before the next batch's station is built, not after.
        del scan, views, scanned
    return PerceivedScene(tuple(segments), tuple(missing))


def AreaBoundingBox(station, area: str) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) corners (m, in W) of the default-pose geometry of area model `area`."""
    plant = station.plant
    context = plant.CreateDefaultContext()
    inspector = station.diagram.GetSubsystemByName("scene_graph").model_inspector()
    instance = plant.GetModelInstanceByName(area)
    points = []
    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index)
        frame_id = plant.GetBodyFrameIdIfExists(index)
        if frame_id is None or not inspector.GetGeometries(frame_id, Role.kPerception):
            continue
        cloud = SampleFrameSurface(inspector, frame_id, 0.03, 0, area)
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        points.append(X_WB.multiply(cloud.xyz.T).T)
    if not points:
        raise ScenarioError(f"area '{area}' has no visible geometry")
    p = np.concatenate(points)
    return p.min(axis=0), p.max(axis=0)


def SurveyTiles(lo: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """(centre, diagonal) (m) of the tiles a survey Kinect looks at, one each, for an area of
    bounding box [lo, hi] in W: the box itself when a Kinect at SURVEY_DISTANCE_FACTOR times
    its diagonal sees all of it within SURVEY_RANGE_M, else its split along x and y into equal
    tiles small enough for that (a floor of several metres seen from one distant view would
    lie mostly beyond the Kinect's depth range)."""
    size = hi - lo
    counts = [1, 1]
    while True:
        tile = np.array([size[0] / counts[0], size[1] / counts[1], size[2]])
        diagonal = float(np.linalg.norm(tile))
        far = max(SURVEY_MIN_DISTANCE_M, SURVEY_DISTANCE_FACTOR * diagonal) + diagonal / 2
        if far <= SURVEY_RANGE_M or max(counts) >= SURVEY_MAX_TILES_PER_AXIS:
            break
        axis = 0 if tile[0] >= tile[1] else 1
        counts[axis] += 1
    tiles = []
    for i in range(counts[0]):
        for j in range(counts[1]):
            centre = lo + np.array([(i + 0.5) * tile[0], (j + 0.5) * tile[1], size[2] / 2])
            tiles.append((centre, diagonal))
    return tiles


def SurveyCameraName(area: str, tile: int) -> str:
    """The name of the survey Kinect of `area`'s tile `tile` (see SurveyTiles)."""
    return f"survey_{area}" if tile == 0 else f"survey_{area}_tile{tile}"


def SurveyedArea(camera: str, area_names: Sequence[str]) -> str | None:
    """The area a survey Kinect named by `SurveyCameraName` looks at; None for other cameras."""
    for area in area_names:
        if camera == f"survey_{area}" or re.fullmatch(rf"survey_{re.escape(area)}_tile\d+", camera):
            return area
    return None


def SurveyCameras(
    scenario: Scenario, package_xmls: Sequence[Path] = (), source: str = "scenario"
) -> dict[str, CameraConfig]:
    """Survey Kinects of each area of `scenario` (named by `SurveyCameraName`), each looking at
    the centre of a tile of the area's bounding box (`SurveyTiles`: the whole box unless it is
    too large for one view within the Kinect's range) from the robot's side,
    SCAN_ELEVATION_DEG above the horizontal, far enough to see the whole tile. Placed from the
    areas' geometry alone: a plant of the scene's directives, without robot, objects, cameras
    or renderer."""
    areas_only = dataclasses.replace(
        scenario,
        robot=dataclasses.replace(scenario.robot, kind="none"),
        objects=[],
        cameras={},
    )
    geometry = MakeStation(areas_only, package_xmls=package_xmls, source=source)
    p_WR = np.asarray(scenario.robot.X_WB.GetDeterministicValue().translation())
    elevation = np.radians(SCAN_ELEVATION_DEG)
    cameras = {}
    for area in geometry.area_names:
        lo, hi = AreaBoundingBox(geometry, area)
        centre = (lo + hi) / 2
        towards = p_WR[:2] - centre[:2]
        towards = towards / np.linalg.norm(towards) if np.linalg.norm(towards) > 1e-6 else [-1.0, 0]
        direction = np.array([*(np.cos(elevation) * np.asarray(towards)), np.sin(elevation)])
        for tile, (p_WT, diagonal) in enumerate(SurveyTiles(lo, hi)):
            eye = p_WT + direction * max(SURVEY_MIN_DISTANCE_M, SURVEY_DISTANCE_FACTOR * diagonal)
            name = SurveyCameraName(area, tile)
            cameras[name] = WorldCameraConfig(
                KinectCameraConfig(name, "world"), name, LookAtPose(eye, p_WT)
            )
    return cameras


def PerceiveScenario(
    scenario: Scenario,
    *,
    num_views: int = 5,
    noise: bool | None = None,
    seed: int | None = None,
    config: PreprocessConfig | None = None,
    package_xmls: Sequence[Path] = (),
    source: str = "scenario",
    survey_areas: bool = True,
    progress: bool = False,
    scan_batch: int = 8,
) -> Perception:
    """Renders the scenario's cameras and the objects' scans; returns one cloud per object (fused
    from `num_views` views) and per area (from the scene's cameras), in W. `noise` and `seed`,
    when given, override `scenario.sensor_noise.enabled` and `scenario.random_seed`. Raises
    ScenarioError (naming `source`) when the scenario cannot be built. `survey_areas` adds one
    Kinect per area (see SurveyCameras) so that areas out of the robot's view are seen too.
    `progress` shows a bar over the four steps (build, areas, scans, objects) on stderr.
    Objects are scanned `scan_batch` at a time, each batch in a station of its own, so that
    the memory of the cameras' renderers stays that of one batch."""
    config = config or PreprocessConfig()
    bar = tqdm(total=4, desc="perceive", unit="step", disable=not progress)
    seconds: dict[str, float] = {}
    scenario = copy.deepcopy(scenario)
    if noise is not None:
        scenario.sensor_noise = dataclasses.replace(scenario.sensor_noise, enabled=noise)
    if seed is not None:
        scenario.random_seed = int(seed)

    # Areas: the scene station's cameras, one view each, plus (with `survey_areas`) one survey
    # Kinect looking at each area from the robot's side, as the paper's robot turned to look.
    start = time.perf_counter()
    cameras: dict[str, CameraConfig] = {}
    if survey_areas and scenario.area_kinds:
        cameras = SurveyCameras(scenario, package_xmls, source)
        scenario.cameras = dict(scenario.cameras) | cameras
    scene = MakeStation(scenario, package_xmls=package_xmls, source=source)
    survey = {name: SurveyedArea(name, scene.area_names) for name in cameras}
    area_views = [
        StationCameraView(scene.diagram, c, (survey[c],) if c in survey else scene.area_names)
        for c in scene.camera_names
    ]
    seconds["build_scene"] = time.perf_counter() - start
    bar.update()
    start = time.perf_counter()
    areas = PerceivedScene(missing=scene.area_names)
    if area_views:
        areas = _perceive_station(scene, area_views, (), scene.area_names, config)
    # The scene's station, its cameras and their renderer are not needed for the scans.
    del scene, area_views
    seconds["perceive_areas"] = time.perf_counter() - start
    bar.update()

    # Objects: scanned alone from num_views views, then moved back to their start poses.
    start = time.perf_counter()
    scan_scenario, setups = PlanScans(scenario, num_views, package_xmls, source)
    seconds["build_scan"] = time.perf_counter() - start
    bar.update()
    start = time.perf_counter()
    scanned = _ScanObjects(scan_scenario, setups, package_xmls, source, config, scan_batch)
    objects = []
    for setup in setups:
        if setup.name in scanned.missing:
            continue
        segment = scanned.Get(setup.name)
        X_StartSpot = setup.X_WStart @ setup.X_WSpot.inverse()
        cloud = segment.cloud.transformed(X_StartSpot.GetAsMatrix4())
        objects.append(dataclasses.replace(segment, cloud=cloud))
    seconds["perceive_objects"] = time.perf_counter() - start
    bar.update()
    bar.close()

    missing = tuple(scanned.missing) + tuple(areas.missing)
    if missing:
        _LOG.warning("not seen (fewer than %d points): %s", config.min_segment_points, missing)
    return Perception(tuple(objects) + tuple(areas.segments), missing, seconds)


def PerceiveCloudFile(
    path: str | Path,
    config: GeometricSegmentationConfig | None = None,
    preprocess: PreprocessConfig | None = None,
    seed: int = 0,
) -> Perception:
    """Segments a cloud read from a .ply/.pcd/.npz file by geometry (plane removal, Euclidean
    clustering) and estimates the segments' normals (towards +z). Raises CloudFileError naming
    the file on bad input."""
    config = config or GeometricSegmentationConfig()
    preprocess = preprocess or PreprocessConfig()
    start = time.perf_counter()
    cloud = ReadCloud(path, min_points=3)
    segments = []
    for segment in SegmentGeometric(cloud, config, seed=seed):
        with_normals = EstimateNormals(
            segment.cloud, preprocess.normal_radius_m, preprocess.normal_max_neighbors
        )
        segments.append(dataclasses.replace(segment, cloud=with_normals))
    return Perception(tuple(segments), (), {"segment_file": time.perf_counter() - start})


def WriteSegments(segments: Sequence[Segment], out_dir: str | Path, suffix: str = ".npz") -> Path:
    """Writes one cloud file per segment (NAME.npz/.ply/.pcd) and `segments.json` (a list of
    {name, kind, point_count, bbox, file}) into `out_dir`; returns the JSON's path."""
    out_dir = Path(out_dir)
    rows = []
    for segment in segments:
        file = WriteCloud(out_dir / f"{segment.name}{suffix}", segment.cloud)
        rows.append({**segment.Summary(), "file": file.name})
    path = out_dir / "segments.json"
    path.write_text(json.dumps(rows, indent=2) + "\n")
    return path


# A colour per segment, cycled: objects get saturated colours, areas muted ones.
_OBJECT_COLOURS = [
    (230, 25, 75),
    (60, 180, 75),
    (0, 130, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 240, 240),
    (240, 50, 230),
    (210, 245, 60),
    (255, 225, 25),
    (0, 128, 128),
]
_AREA_COLOURS = [(170, 170, 170), (170, 140, 110), (120, 150, 170), (150, 170, 120)]


def ShowSegments(meshcat: Meshcat, segments: Sequence[Segment], point_size_m: float = 0.004):
    """Draws each segment's cloud in Meshcat under /perception/KIND/NAME, one colour each."""
    counts = {OBJECT: 0, "area": 0}
    for segment in segments:
        palette = _OBJECT_COLOURS if segment.kind == OBJECT else _AREA_COLOURS
        colour = palette[counts[segment.kind] % len(palette)]
        counts[segment.kind] += 1
        cloud: Cloud = segment.cloud
        pc = PointCloud(len(cloud), Fields(BaseField.kXYZs | BaseField.kRGBs))
        pc.mutable_xyzs()[:] = cloud.xyz.T
        pc.mutable_rgbs()[:] = np.tile(np.asarray(colour, dtype=np.uint8)[:, None], len(cloud))
        meshcat.SetObject(
            f"/perception/{segment.kind}s/{segment.name}",
            pc,
            point_size=point_size_m,
            rgba=Rgba(*(c / 255 for c in colour), 1.0),
        )
