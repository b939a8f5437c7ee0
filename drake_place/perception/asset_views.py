"""The library's assets as a scene's cameras see them (issue 21).

A scene's scorer never sees a library model's exact surface. It sees an area through its
survey Kinect (`perceive.SurveyCameras`: one noisy view from the robot's side, far enough to
see the whole area), and an object fused from five noisy views of the scan (voxelled to the
scorer's 5 mm). A semantic model learnt on exact surface samples alone then misreads the
areas: the FPFH words of a noisy single view are other words.

`PerceiveAreaViews` renders each library area alone, welded at the origin, as `SurveyCameras`
sees it from `views` robot positions spread around the area's front (-x); `PerceiveObjectViews`
scans each library object as `PerceiveScenario` scans a scene's objects. Both run the scene's
own perception code; each view's noise is seeded by (seed, asset, view).
"""

import zlib
from collections.abc import Iterator, Sequence

import numpy as np
from pydrake.common.schema import Transform
from pydrake.multibody.parsing import AddModel, AddWeld, ModelDirective

from drake_place.cloud import Cloud
from drake_place.perception.perceive import PerceiveScenario
from drake_place.perception.preprocessing import VoxelDownsample
from station.scenario import ObjectInstance, Scenario

# The survey robot's azimuths about the area's front (-x of the library model), one per view.
VIEW_AZIMUTHS_DEG = (0.0, -35.0, 35.0, -60.0, 60.0)
# How far from the area's centre the stand-in robot stands (m; only its direction matters).
ROBOT_DISTANCE_M = 2.0
# Objects' clouds are voxelled to this (m) as the scorer voxels a scene's objects.
OBJECT_VOXEL_M = 0.005
# The version of each kind's views: a change of how they are perceived bumps it, so that
# caches of the old views (semantic_data) are not read as the new ones. Areas 2: the survey
# Kinects tile areas too large for one view within the depth range (perceive.SurveyTiles).
AREA_VIEWS_VERSION = 2
OBJECT_VIEWS_VERSION = 1
# Objects per scan scenario (each scanned alone; the scenario only batches the stations).
OBJECTS_PER_SCENARIO = 24


def ViewSeed(seed: int, name: str, view: int) -> int:
    """The noise seed of one view of one asset."""
    return int(np.random.SeedSequence([seed, zlib.crc32(name.encode()), view]).generate_state(1)[0])


def AreaViewScenario(name: str, file: str, kind: str, bbox, view: int, seed: int) -> Scenario:
    """A scenario of the area alone (welded at the origin) with a stand-in robot (no arm) on
    the side of view `view`, from which `SurveyCameras` looks."""
    if not 0 <= view < len(VIEW_AZIMUTHS_DEG):
        raise ValueError(f"view {view}: expected 0..{len(VIEW_AZIMUTHS_DEG) - 1}")
    centre = (np.asarray(bbox[0], dtype=float) + np.asarray(bbox[1], dtype=float)) / 2
    azimuth = np.radians(180.0 + VIEW_AZIMUTHS_DEG[view])
    p_WR = centre + ROBOT_DISTANCE_M * np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
    scenario = Scenario()
    scenario.random_seed = ViewSeed(seed, name, view)
    scenario.robot.kind = "none"
    scenario.robot.X_WB = Transform(translation=[float(p_WR[0]), float(p_WR[1]), 0.0])
    scenario.directives = [
        ModelDirective(add_model=AddModel(name=name, file=file)),
        ModelDirective(add_weld=AddWeld(parent="world", child=f"{name}::base")),
    ]
    scenario.area_kinds = {name: kind}
    scenario.sensor_noise.enabled = True
    return scenario


def PerceiveAreaViews(areas: Sequence, views: int, seed: int) -> Iterator[tuple[str, int, Cloud]]:
    """(area name, view, its cloud in the area's model frame) for each library area asset
    (station.generators.library AreaAsset) and view 0..views-1; a view the Kinect misses
    (too few points) is left out."""
    for area in areas:
        for view in range(views):
            scenario = AreaViewScenario(
                area.name, area.file, area.kind, (area.bbox_min, area.bbox_max), view, seed
            )
            perception = PerceiveScenario(scenario, noise=True, source=f"area '{area.name}'")
            for segment in perception.segments:
                if segment.name == area.name:
                    yield area.name, view, segment.cloud


def PerceiveObjectViews(
    objects: Sequence, views: int, seed: int
) -> Iterator[tuple[str, int, Cloud]]:
    """(object name, view, its fused scan at OBJECT_VOXEL_M, in its model frame) for each
    library object asset and view 0..views-1 (each view a scan with its own noise)."""
    for view in range(views):
        for first in range(0, len(objects), OBJECTS_PER_SCENARIO):
            chunk = objects[first : first + OBJECTS_PER_SCENARIO]
            scenario = Scenario()
            # Every scan camera's noise is seeded by its name and this: chunks do not matter.
            scenario.random_seed = ViewSeed(seed, "objects", view)
            scenario.robot.kind = "none"
            scenario.sensor_noise.enabled = True
            scenario.objects = [
                ObjectInstance(
                    name=o.name,
                    file=o.file,
                    X_WO=Transform(translation=[3.0 + 0.6 * k, 3.0, 0.0]),
                )
                for k, o in enumerate(chunk)
            ]
            X_MW = {o.name: o.X_WO.GetDeterministicValue().inverse() for o in scenario.objects}
            perception = PerceiveScenario(scenario, noise=True, source="library objects")
            for segment in perception.segments:
                cloud = segment.cloud.transformed(X_MW[segment.name].GetAsMatrix4())
                yield segment.name, view, VoxelDownsample(cloud, OBJECT_VOXEL_M)
