"""Motion benchmarks (station/control): inverse kinematics per pose, and one simulated
pick-and-place.

`motion_ik_per_pose[panda]` is the mean wall time (s) of one pose of a pick-and-place (pre-grasp to
retreat, the grasp candidates tried in order, with the distance constraint where it matters),
against solving the same gripper poses without any distance constraint, in the same run (ratio:
what the collision avoidance and the grasp retries cost). `motion_pick_and_place_rate[panda]` is
simulated seconds per wall-clock second of a whole pick-and-place of a mug from the desk to the
table, planning included (baseline 1.0 = real time); `motion_pick_and_place_wall[panda]` its wall
time (s), against its simulated time.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.math import RigidTransform

from station.control.grasps import PARALLEL, GraspCandidates
from station.control.inverse_kinematics import (
    IkStats,
    SolveGripperPose,
    SolvePickAndPlace,
    UnreachableError,
)
from station.control.placement_outcome import ExecutePlacements, ExecutionTimes
from station.control.planning_scene import PlanningScene
from station.control.tasks import PickAndPlaceTask
from station.generators.library import LoadLibrary
from station.scenario import LoadScenario

_SCENE = """
directives:
- add_model: {name: ground, file: 'package://drake_place/models/furniture/ground.sdf'}
- add_weld: {parent: world, child: 'ground::base'}
- add_model: {name: robot_pedestal, file: 'package://drake_place/models/furniture/pedestal.sdf'}
- add_weld: {parent: world, child: robot_pedestal::base}
- add_model: {name: table, file: 'package://drake_place/models/areas/flat_surface_table_1.sdf'}
- add_weld: {parent: world, child: table::base, X_PC: {translation: [0.45, 0.75, 0.0]}}
- add_model: {name: staging, file: 'package://drake_place/models/areas/flat_surface_desk_1.sdf'}
- add_weld: {parent: world, child: staging::base, X_PC: {translation: [0.35, -0.6, 0.0]}}
area_kinds: {table: flat_surface, staging: flat_surface}
robot: {kind: panda, X_WB: {translation: [0.0, 0.0, 0.75]}, add_camera: false}
objects:
- {name: mug_1, file: 'package://drake_place/models/objects/mug_1.sdf',
   X_WO: {translation: [0.15, -0.42, 0.7515]}}
- {name: box_4, file: 'package://drake_place/models/objects/box_4.sdf',
   X_WO: {translation: [0.4, -0.42, 0.7515]}}
- {name: bowl_3, file: 'package://drake_place/models/objects/bowl_3.sdf',
   X_WO: {translation: [0.6, -0.45, 0.7515]}}
"""
_GOALS = {
    "mug_1": RigidTransform([0.05, 0.45, 0.7435]),
    "box_4": RigidTransform([0.25, 0.4, 0.7435]),
    "bowl_3": RigidTransform([-0.05, 0.5, 0.7435]),
}


def bench_motion_ik_per_pose() -> list[dict]:
    scene = PlanningScene(LoadScenario(scenario_text=_SCENE))
    library = LoadLibrary()
    stats = IkStats()
    plans = []
    for name, goal in _GOALS.items():
        grasps = GraspCandidates(library.objects[name], PARALLEL)
        try:
            plans.append(
                SolvePickAndPlace(
                    scene, name, goal, grasps, scene.robot_positions(), base="table", stats=stats
                )
            )
        except UnreachableError:
            continue
    poses = len([1 for plan in plans for _ in plan.q])
    value = stats.wall_s / max(poses, 1)
    # Baseline: the same gripper poses, no distance constraint, from the home configuration.
    start = time.perf_counter()
    count = 0
    for plan in plans:
        for name in plan.q:
            try:
                SolveGripperPose(scene, plan.poses.X_WG[name], scene.robot_positions())
            except UnreachableError:
                pass
            count += 1
    baseline = (time.perf_counter() - start) / max(count, 1)
    return [
        {"name": "motion_ik_per_pose[panda]", "value": value, "unit": "s", "baseline": baseline},
        {
            "name": "motion_ik_solve_max[panda]",
            "value": float(np.max(stats.times_s)) if stats.times_s else 0.0,
            "unit": "s",
            "baseline": baseline,
        },
    ]


def bench_motion_pick_and_place_rate() -> list[dict]:
    scenario = LoadScenario(scenario_text=_SCENE)
    times = ExecutionTimes()
    ExecutePlacements(
        scenario, [PickAndPlaceTask.To("mug_1", _GOALS["mug_1"], "table")], times=times
    )
    rate = times.simulated_s / times.wall_s
    return [
        {"name": "motion_pick_and_place_rate[panda]", "value": rate, "unit": "x", "baseline": 1.0},
        {
            "name": "motion_pick_and_place_wall[panda]",
            "value": times.wall_s,
            "unit": "s",
            "baseline": times.simulated_s,
        },
    ]


BENCHMARKS = [bench_motion_ik_per_pose, bench_motion_pick_and_place_rate]
