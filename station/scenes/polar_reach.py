"""Whether POLAR (the WAM on its mobile base) reaches every area and staging table of a scene
(`CheckReach`): from a base position within STANDOFF_M of the target's footprint, where its
chassis' turning circle (CHASSIS_RADIUS_M) is clear of every floor-standing footprint and inside
the room, connected to the robot's start by free floor. Footprints (`WorldFootprints`) are
boxes in the world's x-y plane, in m.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy import ndimage

from station.generators.library import Library
from station.scenes.scene_specs import SceneSpec, _footprint

# A footprint in the world's x-y plane: (xmin, xmax, ymin, ymax), m.
Box = tuple[float, float, float, float]

# POLAR's chassis (0.6 x 0.5 m, station/robot_models.omni_base_sdf): the radius of the circle it
# sweeps turning on the spot, plus 1 cm.
CHASSIS_RADIUS_M = math.hypot(0.3, 0.25) + 0.01
# The farthest stand-off (base centre to target, horizontally) that POLAR's base placement tries:
# max(station.control.base_placement.STANDOFFS_M) (a test checks they agree; importing it here
# would load pydrake for the command line's sake).
STANDOFF_M = 0.8
GRID_M = 0.05  # Cell of CheckReach's floor grid.


def _Footprint(library: Library, asset: str, x: float, y: float, yaw_deg: float) -> Box:
    a = library.areas[asset]
    return tuple(float(v) for v in _footprint(a.bbox_min, a.bbox_max, x, y, yaw_deg))


def _Traversable(library: Library, asset: str) -> bool:
    """Whether POLAR drives over an area (nothing of it stands above the ground: a floor)."""
    return library.areas[asset].bbox_max[2] <= 0.01


def WorldFootprints(spec: SceneSpec, library: Library) -> dict[str, Box]:
    """The x-y footprint (m) in the world of every area of `spec`, those standing on another
    area's `surface` included (their parent's pose composed with theirs)."""
    poses: dict[str, tuple[float, float, float]] = {}
    boxes: dict[str, Box] = {}
    for area in spec.areas:
        if area.parent == "world":
            pose = (area.xy[0], area.xy[1], area.yaw_deg)
        else:
            px, py, pyaw = poses[area.parent.split("::")[0]]
            c, s = math.cos(math.radians(pyaw)), math.sin(math.radians(pyaw))
            x, y = area.xy
            pose = (px + c * x - s * y, py + s * x + c * y, pyaw + area.yaw_deg)
        poses[area.name] = pose
        boxes[area.name] = _Footprint(library, area.asset, *pose)
    return boxes


def _DistanceToBox(x: np.ndarray, y: np.ndarray, box: Box) -> np.ndarray:
    """Horizontal distance (m) of points (x, y) to a box (0 inside)."""
    dx = np.maximum(np.maximum(box[0] - x, x - box[1]), 0.0)
    dy = np.maximum(np.maximum(box[2] - y, y - box[3]), 0.0)
    return np.hypot(dx, dy)


def _Unreachable(
    obstacles: Sequence[Box],
    targets: Mapping[str, Box],
    start_xy: tuple[float, float],
    half_size_m: float,
) -> list[str]:
    """The targets that no base position reaches: the base's centre on a GRID_M grid inside the
    room [-half, half]^2, CHASSIS_RADIUS_M clear of every obstacle and of the room's sides,
    connected (8-neighbours) to the start (where the base stands anyway), within STANDOFF_M of
    the target's footprint."""
    n = int(math.ceil(2 * half_size_m / GRID_M)) + 1
    ticks = -half_size_m + GRID_M * np.arange(n)
    x, y = np.meshgrid(ticks, ticks, indexing="ij")
    inside = half_size_m - CHASSIS_RADIUS_M
    free = (np.abs(x) <= inside) & (np.abs(y) <= inside)
    for box in obstacles:
        free &= _DistanceToBox(x, y, box) >= CHASSIS_RADIUS_M
    i = int(np.clip(round((start_xy[0] + half_size_m) / GRID_M), 0, n - 1))
    j = int(np.clip(round((start_xy[1] + half_size_m) / GRID_M), 0, n - 1))
    free[i, j] = True  # The robot stands there, whatever the circle says.
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=int))
    reached = labels == labels[i, j]
    xs, ys = x[reached], y[reached]
    return [
        name
        for name, box in targets.items()
        if float(_DistanceToBox(xs, ys, box).min()) > STANDOFF_M
    ]


def CheckReach(spec: SceneSpec, library: Library, room_half_size_m: float | None = None) -> None:
    """Raises ValueError naming every area and staging table of a POLAR scene that the robot
    cannot reach: no base position within STANDOFF_M (m) of its footprint where the chassis'
    turning circle (CHASSIS_RADIUS_M) is clear of every floor-standing footprint (areas other
    than floor patches, staging tables) and inside the room [-R, R]^2 (R =
    `room_half_size_m`; None: no walls), connected to the robot's start by free floor."""
    if spec.robot != "polar":
        raise ValueError(f"scene {spec.name}: CheckReach is for POLAR scenes, not {spec.robot}")
    boxes = WorldFootprints(spec, library)
    obstacles = [
        boxes[a.name]
        for a in spec.areas
        if a.parent == "world" and not _Traversable(library, a.asset)
    ]
    targets = dict(boxes)
    for t, (x, y, yaw) in enumerate(spec.staging):
        name = f"staging{t + 1}" if len(spec.staging) > 1 else "staging"
        targets[name] = _Footprint(library, spec.staging_asset, x, y, yaw)
        obstacles.append(targets[name])
    half = room_half_size_m
    if half is None:
        reach = max(abs(v) for box in targets.values() for v in box)
        half = reach + STANDOFF_M + CHASSIS_RADIUS_M + GRID_M
    missed = _Unreachable(obstacles, targets, spec.robot_xy, half)
    if missed:
        raise ValueError(f"scene {spec.name}: POLAR cannot reach {', '.join(missed)}")
