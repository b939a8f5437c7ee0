"""The motion stack (station/control): grasps, inverse kinematics, trajectories, the controller and
the physical success check. The stations are built from inline YAML, like tests/test_station.py;
the physical pick-and-places simulate the whole station with the controller."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from station.control.controller import PickAndPlaceController
from station.control.grasps import (
    PARALLEL,
    PARALLEL_PAD_LENGTH_M,
    PARALLEL_TIP_BEYOND_G_M,
    THREE_FINGER,
    GraspCandidates,
    PivotedPose,
    RankGrasps,
)
from station.control.inverse_kinematics import (
    IkParams,
    SolveGripperPose,
    SolveLine,
    SolvePickAndPlace,
    UnreachableError,
)
from station.control.planning_scene import PlanningScene
from station.control.tasks import PickAndPlaceTask, Placement
from station.control.trajectories import (
    CheckLimits,
    FindCollision,
    JointMove,
    PathMove,
    PlanTransit,
    RobotMotionLimits,
)
from station.generators.library import LoadLibrary
from station.scenario import LoadScenario

TABLE_TOP_M = 0.741484  # flat_surface_table_1's surface height.
STAGING_TOP_M = 0.750236  # flat_surface_desk_1's.

# PANDA on its pedestal; a desk in front with objects within reach; a table with a dish rack
# behind.
PANDA_SCENE = """
directives:
- add_model: {name: ground, file: 'package://drake_place/models/furniture/ground.sdf'}
- add_weld: {parent: world, child: 'ground::base'}
- add_model: {name: robot_pedestal, file: 'package://drake_place/models/furniture/pedestal.sdf'}
- add_weld: {parent: world, child: robot_pedestal::base}
- add_model: {name: table, file: 'package://drake_place/models/areas/flat_surface_table_1.sdf'}
- add_weld: {parent: world, child: table::base, X_PC: {translation: [0.45, 0.75, 0.0]}}
- add_model: {name: dish_rack, file: 'package://drake_place/models/areas/dish_rack_spikes_1.sdf'}
- add_weld: {parent: table::surface, child: dish_rack::base, X_PC: {translation: [0.0, -0.2, 0.0]}}
- add_model: {name: staging, file: 'package://drake_place/models/areas/flat_surface_desk_1.sdf'}
- add_weld: {parent: world, child: staging::base, X_PC: {translation: [0.35, -0.6, 0.0]}}
area_kinds: {table: flat_surface, dish_rack: dish_rack, staging: flat_surface}
robot: {kind: panda, X_WB: {translation: [0.0, 0.0, 0.75]}, add_camera: false}
objects:
"""
SPOTS = [(0.15, -0.42), (0.4, -0.42), (0.6, -0.45), (0.25, -0.62), (0.5, -0.65)]


def PandaScene(names: list[str]) -> str:
    """The scenario text with objects `names` on the desk, one per spot."""
    lines = [
        f"- {{name: {n}, file: 'package://drake_place/models/objects/{n}.sdf', "
        f"X_WO: {{translation: [{x}, {y}, 0.7515]}}}}"
        for n, (x, y) in zip(names, SPOTS, strict=False)
    ]
    return PANDA_SCENE + "\n".join(lines) + "\n"


def OnTable(x: float, y: float, yaw_deg: float = 0.0) -> RigidTransform:
    """An upright pose on the table, 2 mm above its top."""
    return RigidTransform(RollPitchYaw(0, 0, np.deg2rad(yaw_deg)), [x, y, TABLE_TOP_M + 0.002])


# ---- Grasps. ----


@pytest.mark.parametrize(
    "name",
    ["mug_1", "cup_1", "box_4", "bowl_3", "plate_1", "martini_glass_4", "can_1", "pen_1"],
)
def test_parallel_grasps_fit_the_gripper(library, name):
    grasps = GraspCandidates(library.objects[name], PARALLEL)
    assert grasps, name
    for grasp in grasps:
        R = grasp.X_OG.rotation().matrix()
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        assert 0.0 <= grasp.width_m <= 0.11
        assert len(grasp.command.contact_positions) == 2


@pytest.mark.parametrize("name", ["mug_1", "cup_1", "bowl_3", "plate_1", "martini_glass_4"])
def test_three_finger_hand_pinches_thin_parts(library, name):
    grasps = GraspCandidates(library.objects[name], THREE_FINGER)
    assert grasps and all(g.width_m < 0.028 for g in grasps)
    assert all(len(g.command.contact_positions) == 6 for g in grasps)


def test_mug_grasps_keep_clear_of_its_handle(library):
    mug = library.objects["mug_1"]
    r = -mug.bbox_min[0]  # The body's radius; the handle loop stands on the +x side.
    for grasp in GraspCandidates(mug, PARALLEL):
        # Points over both pads, closed on the body (in G: across y, along the pads' length z).
        pads = [
            (x, side * (grasp.width_m / 2 + 0.006), z)
            for side in (1, -1)
            for x in (-0.01, 0.0, 0.01)
            for z in np.linspace(-0.045, 0.025, 8)
        ]
        for p_G in pads:
            p_O = grasp.X_OG @ np.asarray(p_G)
            in_handle = p_O[0] > r - 0.004 and abs(p_O[1]) < 0.006 + 0.008
            assert not in_handle, (grasp.name, p_O)


def test_hand_closing_is_force_controlled_through_its_set_point(library):
    grasp = GraspCandidates(library.objects["mug_1"], PARALLEL)[0]
    command = grasp.command
    stiffness = np.array([12000.0, 12000.0])
    set_point = command.closed_set_point(stiffness, np.zeros(2))
    beyond = np.asarray(command.contact_positions) - set_point
    np.testing.assert_allclose(beyond, command.squeeze / stiffness + command.margin)


def test_plate_pivot_rolls_on_its_far_edge(library):
    (grasp, *_) = [g for g in GraspCandidates(library.objects["plate_1"], PARALLEL) if g.pivot]
    pivot = grasp.pivot
    X_WO = RigidTransform([0.3, -0.4, 0.75])
    (p_foot, first), (p_rim, _) = pivot.stages
    for f in np.linspace(0.0, first / pivot.angle_rad, 5):
        # During the first stage the far foot point does not move.
        np.testing.assert_allclose(
            PivotedPose(X_WO, pivot, f) @ np.asarray(p_foot), X_WO @ np.asarray(p_foot), atol=1e-9
        )
    tipped = PivotedPose(X_WO, pivot, 1.0)
    assert abs(tipped.rotation().matrix()[2, 2]) < np.cos(np.deg2rad(60))  # Tipped up.


def test_rim_panel_grasps_lie_flat_on_one_rim_panel(library):
    """Each rim_panel grasp closes along its panel's normal (the pads parallel to the panel's
    faces), centred on the panel's mid-surface, and both pads' spheres nearest the fingertips
    fall on the panel (inside its slant length), the tips short of its inner end."""
    from station.generators.object_models import (
        PLATE_RIM_INNER_FRACTION,
        PLATE_RIM_PANELS,
        PLATE_RIM_WALL_M,
    )

    plate = library.objects["plate_1"]
    r, depth = plate.bbox_max[0], plate.bbox_max[2]
    inner = PLATE_RIM_INNER_FRACTION * r
    tilt = np.arctan2(r - inner, depth)
    slant = np.hypot(r - inner, depth)
    panels = [g for g in GraspCandidates(plate, PARALLEL) if g.name.startswith("rim_panel_")]
    assert len(panels) == PLATE_RIM_PANELS
    for k, grasp in enumerate(panels):
        theta = 2 * np.pi * k / PLATE_RIM_PANELS
        radial = np.array([np.cos(theta), np.sin(theta), 0.0])
        up_slope = np.sin(tilt) * radial + [0.0, 0.0, np.cos(tilt)]
        normal = np.cos(tilt) * radial - [0.0, 0.0, np.sin(tilt)]
        R = grasp.X_OG.rotation().matrix()
        np.testing.assert_allclose(R[:, 1], normal, atol=1e-9)  # Closing along the normal.
        np.testing.assert_allclose(R[:, 2], -up_slope, atol=1e-9)  # Down the slope.
        # The panel box's centre, as geometry_parts.frustum_wall puts it (PLATE_RIM_WALL_M
        # thick along the normal); where along it (from its inner end, m) G is.
        r_mid = 0.5 * (inner + r) - 0.5 * PLATE_RIM_WALL_M * np.cos(tilt)
        centre = r_mid * radial + [0.0, 0.0, 0.5 * depth]
        p = grasp.X_OG.translation()
        assert (p - centre) @ normal == pytest.approx(0.0, abs=1e-9)  # On the mid-surface.
        along = (p - centre) @ up_slope + 0.5 * slant
        tip = along - PARALLEL_TIP_BEYOND_G_M
        assert 0.0 < tip < 0.012  # Short of the inner end, where the disc is.
        rows = [tip + (1 - f) * PARALLEL_PAD_LENGTH_M for f in (0.9, 0.633)]
        assert all(0.0 < row < slant for row in rows)


def test_pre_place_starts_above_the_rack_spikes_beside_the_slot(panda_scenario):
    """ClearanceDistance: a plate going down between two spike columns starts its descent with
    its lowest point 3 cm above the spikes' tips, though no spike is under it; on a flat table
    the default 10 cm; a neighbour within 3 cm of the footprint counts, one further does not, and a
    part standing in the footprint (the object would hang below it) gives the default."""
    from station.control.inverse_kinematics import ClearanceDistance

    scene = PlanningScene(LoadScenario(name="kitchen_corner", scenario_text=_StandPlate("plate_1")))
    goal = RackPlacements(LoadLibrary(), (0.15, 0.53))[0].X_WO
    spikes_top = max(c[:, 2].max() for c in scene.GeometryCorners("dish_rack"))
    X = goal @ scene.X_WO("plate_1").inverse()
    bottom = min(X.multiply(c.T).T[:, 2].min() for c in scene.GeometryCorners("plate_1"))
    distance = ClearanceDistance(scene, "plate_1", goal, ["dish_rack"])
    assert bottom + distance == pytest.approx(spikes_top + 0.03, abs=1e-6)
    assert ClearanceDistance(scene, "plate_1", OnTable(0.3, 0.9), ["table"]) == 0.1
    # In the stand plate_2 is 8 cm beside plate_1, out of its footprint: the default lift; 4 cm
    # further along (1.4 cm from plate_2, clear of the stand's middle ridge) it is cleared; over
    # the middle ridge (3 cm along: the ridge stands in its footprint, above its lowest point)
    # no straight move gets there: the default.
    both = PlanningScene(LoadScenario(name="kitchen_corner", scenario_text="{}"))
    start = both.X_WO("plate_1")
    assert ClearanceDistance(both, "plate_1", start, ["plate_stand", "plate_2"]) == 0.1
    over_ridge = RigidTransform([0.03, 0.0, 0.0]) @ start
    assert ClearanceDistance(both, "plate_1", over_ridge, ["plate_stand", "plate_2"]) == 0.1
    beside = RigidTransform([0.04, 0.0, 0.0]) @ start
    neighbour_top = max(c[:, 2].max() for c in both.GeometryCorners("plate_2"))
    lowest = min(c[:, 2].min() for c in both.GeometryCorners("plate_1"))
    lift = ClearanceDistance(both, "plate_1", beside, ["plate_stand", "plate_2"])
    assert lowest + lift == pytest.approx(neighbour_top + 0.03, abs=1e-6)


def test_grasps_that_hang_the_object_below_the_hand_rank_first(library):
    plate = library.objects["plate_1"]
    grasps = GraspCandidates(plate, PARALLEL)
    X_goal = RigidTransform(RollPitchYaw(np.deg2rad([0, -90, 0])), [0.45, 0.55, 0.9])
    ranked = RankGrasps(
        grasps,
        RigidTransform([0.3, -0.4, 0.75]),
        X_goal,
        [0, 0, 1.0],
        (plate.bbox_min, plate.bbox_max),
    )
    X_WG = X_goal @ ranked[0].X_GO_held().inverse()
    p_centre = X_goal @ (0.5 * (np.asarray(plate.bbox_min) + np.asarray(plate.bbox_max)))
    assert p_centre[2] < X_WG.translation()[2]
    assert np.linalg.norm(p_centre[:2] - X_WG.translation()[:2]) < 0.05


# ---- Inverse kinematics. ----


def test_ik_solution_satisfies_its_constraints(panda_scene):
    scene = panda_scene
    X_WG = RigidTransform(RollPitchYaw(np.pi, 0, 0.3), [0.35, -0.3, 1.0])
    q_seed = scene.robot_positions()
    params = IkParams()
    q = SolveGripperPose(scene, X_WG, q_seed, clearance_m=params.clearance_m, params=params)
    plant = scene.plant
    lower = plant.GetPositionLowerLimits()[scene.arm_indices]
    upper = plant.GetPositionUpperLimits()[scene.arm_indices]
    assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)
    q_saved = scene.positions()
    X = scene.X_WG(q)  # Forward kinematics.
    assert np.linalg.norm(X.translation() - X_WG.translation()) < 2 * params.position_tolerance_m
    angle = X.rotation().InvertAndCompose(X_WG.rotation()).ToAngleAxis().angle()
    assert angle < 2 * params.angle_tolerance_rad
    assert scene.ClosestPair(params.clearance_m - 1e-3) is None
    scene.SetPositions(q_saved)


def test_unreachable_pose_raises_a_clear_error(panda_scene):
    far = RigidTransform(RollPitchYaw(np.pi, 0, 0), [2.5, 0.0, 1.0])
    with pytest.raises(UnreachableError, match="mug_1: the place pose is unreachable") as info:
        SolveGripperPose(
            panda_scene, far, panda_scene.robot_positions(), object_name="mug_1", pose="place"
        )
    assert info.value.object_name == "mug_1" and info.value.pose == "place"


def test_every_pose_of_a_pick_and_place_is_solved(panda_scene, library):
    scene = panda_scene
    grasps = GraspCandidates(library.objects["mug_1"], PARALLEL)
    plan = SolvePickAndPlace(
        scene, "mug_1", OnTable(0.05, 0.45), grasps, scene.robot_positions(), base="table"
    )
    q_saved = scene.positions()
    for name in ("pre_grasp", "grasp", "lift", "pre_place", "place", "retreat"):
        X = scene.X_WG(plan.q[name])
        assert np.linalg.norm(X.translation() - plan.poses.X_WG[name].translation()) < 0.003
    scene.SetPositions(q_saved)
    # The place puts the object at its goal, held as planned.
    X_WO = plan.poses.X_WG["place"] @ plan.X_GO
    np.testing.assert_allclose(X_WO.translation(), OnTable(0.05, 0.45).translation(), atol=1e-6)


def test_unreachable_placement_names_the_object_and_the_pose(panda_scene, library):
    grasps = GraspCandidates(library.objects["mug_1"], PARALLEL)
    with pytest.raises(UnreachableError) as info:
        SolvePickAndPlace(
            panda_scene, "mug_1", OnTable(2.0, 2.0), grasps, panda_scene.robot_positions()
        )
    assert info.value.object_name == "mug_1"
    assert len(info.value.attempts) == len(grasps)  # One line per grasp tried, in order.
    assert any(": pre_place: " in a or ": place: " in a for a in info.value.attempts)


def test_a_sideways_approach_slides_in_and_backs_out_along_it(library):
    """A placement entered along +x: the pre-place stands 0.15 m back along -x at the place's
    height, the retreat backs out the same way; the default stays straight down."""
    from station.control.inverse_kinematics import SLIDE_M, PickPlaceGripperPoses

    (grasp, *_) = GraspCandidates(library.objects["martini_glass_1"], PARALLEL)
    start = RigidTransform([0.3, -0.45, 0.75])
    goal = RigidTransform(RollPitchYaw(np.pi, 0, 0), [0.45, 0.45, 1.09])
    side = PickPlaceGripperPoses(start, goal, grasp, approach_W=(1.0, 0.0, 0.0)).X_WG
    p_place = side["place"].translation()
    np.testing.assert_allclose(side["pre_place"].translation(), p_place - [SLIDE_M, 0, 0])
    np.testing.assert_allclose(side["retreat"].translation(), p_place - [SLIDE_M, 0, 0])
    down = PickPlaceGripperPoses(start, goal, grasp).X_WG
    np.testing.assert_allclose(down["pre_place"].translation(), p_place + [0, 0, 0.1])


def test_automatic_approaches_try_straight_down_then_the_areas_sides(panda_scenario):
    from station.control.pick_and_place_planning import EntersAlong

    controller = PickAndPlaceController(panda_scenario, [])
    approaches = controller.Approaches(Placement(OnTable(0.05, 0.45), "table", auto_approach=True))
    np.testing.assert_allclose(
        approaches, [(0, 0, -1), (0, -1, 0), (0, 1, 0), (-1, 0, 0), (1, 0, 0)], atol=1e-9
    )
    assert controller.Approaches(Placement(OnTable(0.05, 0.45))) == [(0.0, 0.0, -1.0)]
    # Sideways, only the grasps whose hand points along the approach at the place.
    grasps = GraspCandidates(controller.assets["mug_1"], PARALLEL)
    goal = OnTable(0.05, 0.45)
    along = [g for g in grasps if EntersAlong(g, goal, (1.0, 0.0, 0.0))]
    assert grasps and len(along) < len(grasps)
    assert all(EntersAlong(g, goal, (0.0, 0.0, -1.0)) for g in grasps)


# ---- Trajectories. ----


def test_joint_moves_respect_velocity_and_acceleration_limits(panda_scene):
    limits = RobotMotionLimits(panda_scene)
    q0 = panda_scene.robot_positions()
    q1 = q0 + np.array([1.5, -0.4, 0.6, 1.0, -0.8, 2.0])
    move = JointMove(q0, q1, limits)
    v, a = CheckLimits(move, limits)
    assert v <= 1.0 and a <= 1.0
    assert v > 0.5 or a > 0.5  # Not needlessly slow either.
    np.testing.assert_allclose(move.value(move.end_time()).ravel(), q1, atol=1e-9)
    np.testing.assert_allclose(move.EvalDerivative(move.end_time(), 1).ravel(), 0, atol=1e-9)


def test_cartesian_descent_is_straight_slow_and_within_limits(panda_scene):
    scene = panda_scene
    X_top = RigidTransform(RollPitchYaw(np.pi, 0, 0), [0.3, -0.35, 1.05])
    q_top = SolveGripperPose(scene, X_top, scene.robot_positions())
    X_bottom = RigidTransform([0, 0, -0.1]) @ X_top
    path = SolveLine(scene, q_top, X_bottom)
    limits = RobotMotionLimits(scene)
    slow = type(limits)(limits.velocity, limits.acceleration, cartesian_speed_m_per_s=0.05)
    descent = PathMove(path, slow, path_length_m=0.1)
    v, a = CheckLimits(descent, slow)
    assert v <= 1.0 and a <= 1.0
    q_saved = scene.positions()
    for t in np.linspace(descent.start_time(), descent.end_time(), 25):
        p = scene.X_WG(descent.value(t).ravel()).translation()
        assert np.linalg.norm(p[:2] - X_top.translation()[:2]) < 0.002  # On the vertical line.
        speed = np.linalg.norm(
            scene.X_WG(descent.value(min(t + 0.01, descent.end_time())).ravel()).translation() - p
        )
        assert speed / 0.01 < 0.05 * 1.1
    scene.SetPositions(q_saved)


def test_transits_are_collision_free_and_within_limits(panda_scene):
    scene = panda_scene
    limits = RobotMotionLimits(scene)
    q0 = scene.robot_positions()
    # From above the desk to above the table: the arm swings round over the scene.
    X_goal = RigidTransform(RollPitchYaw(np.pi, 0, 0), [0.1, 0.45, 0.95])
    q1 = SolveGripperPose(scene, X_goal, q0, clearance_m=0.01)
    transit = PlanTransit(scene, q0, q1, limits)
    assert FindCollision(scene, transit, margin_m=0.004) is None
    v, a = CheckLimits(transit, limits)
    assert v <= 1.0 and a <= 1.0


# ---- The diagram and the physical pick-and-place. ----


def test_pick_and_place_diagram_is_wired_by_name(panda_scenario):
    from station.control.diagram import MakePickAndPlaceDiagram

    built = MakePickAndPlaceDiagram(
        panda_scenario, [PickAndPlaceTask.To("mug_1", OnTable(0.05, 0.45), "table")]
    )
    assert built.diagram.HasOutputPort("task_logs")
    assert built.diagram.HasOutputPort("plant.contact_results")
    assert "pick_and_place_controller" in built.diagram.GetGraphvizString()


def _check_record(record, max_error_m=0.01, max_error_deg=5.0, round_about_z=False):
    """`round_about_z`: the object is round about its up axis, whose turn about it (e.g. in the
    hand) does not count."""
    assert record.status == "placed", (record.status, record.ik_failures[-3:])
    assert record.still and record.supported and record.stable
    assert record.translation_error_m < max_error_m
    error = record.tilt_error_deg if round_about_z else record.rotation_error_deg
    assert error < max_error_deg


def test_panda_puts_a_mug_from_the_desk_on_the_table():
    """The fast physical test (about 25 s of simulation): the grasp really holds the mug (no
    weld), and it ends stable, within 1 cm and 5 degrees of its goal, preferred and correct."""
    from station.control.placement_outcome import ExecutePlacements, ExecutionTimes

    scenario = LoadScenario(scenario_text=PandaScene(["mug_1"]))
    times = ExecutionTimes()
    (record,) = ExecutePlacements(
        scenario, [PickAndPlaceTask.To("mug_1", OnTable(0.05, 0.45), "table")], times=times
    )
    _check_record(record)
    assert record.preferred and record.correct and record.area_kind == "flat_surface"
    assert times.simulated_s > 10.0


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,goal",
    [
        ("box_4", OnTable(0.2, 0.4, 30.0)),
        ("bowl_3", OnTable(0.05, 0.45)),
        ("cup_1", OnTable(-0.05, 0.4)),
        ("martini_glass_4", OnTable(0.05, 0.45)),
    ],
)
def test_panda_puts_objects_on_the_table(name, goal):
    from station.control.placement_outcome import ExecutePlacements

    scenario = LoadScenario(scenario_text=PandaScene([name]))
    (record,) = ExecutePlacements(scenario, [PickAndPlaceTask.To(name, goal, "table")])
    # A round object may turn about its axis in the rubber pads' pinch (bowl_3 by 7 degrees).
    _check_record(record, round_about_z=name.split("_")[0] in ("bowl", "cup", "martini"))


@pytest.mark.slow
def test_panda_puts_two_objects_on_the_table_one_after_the_other():
    from station.control.placement_outcome import ExecutePlacements

    scenario = LoadScenario(scenario_text=PandaScene(["mug_1", "box_4"]))
    tasks = [
        PickAndPlaceTask.To("mug_1", OnTable(0.05, 0.45), "table"),
        PickAndPlaceTask.To("box_4", OnTable(-0.05, 0.62, 90.0), "table"),
    ]
    for record in ExecutePlacements(scenario, tasks):
        _check_record(record)


PLATE_ON_DESK = (
    "{robot: {add_camera: false}, objects: [{name: plate_1, "
    "file: 'package://drake_place/models/objects/plate_1.sdf', "
    "X_WO: {translation: [0.23882, -0.51393, 0.75224]}}]}"
)


def RackPlacements(library, rack_xy) -> tuple[Placement, ...]:
    """plate_1 standing in dish_rack_spikes_1 (welded at rack_xy on the table), between the two
    middle spike columns, facing either way."""
    plate = library.objects["plate_1"]
    n, pitch = 11, 0.038  # dish_rack_spikes_1: slots and pitch.
    thickness, radius = plate.bbox_max[2], plate.bbox_max[0]
    gap = (n // 2 - 0.5 - (n - 1) / 2) * pitch
    z = TABLE_TOP_M + 0.012 + radius + 0.002
    return tuple(
        Placement(
            RigidTransform(
                RollPitchYaw(np.deg2rad([0, side * 90, 0])),
                [rack_xy[0] + gap - side * thickness / 2, rack_xy[1], z],
            ),
            "dish_rack",
        )
        for side in (1, -1)
    )


@pytest.mark.slow
@pytest.mark.xfail(
    reason="the pivot of a plate lying flat is fragile: with the rack 5 cm further right the "
    "transit of the first grasp collides and the next (rim_210deg) lets the plate slip back onto "
    "the desk; kitchen_corner's plates now start standing (rim_panel grasps). Issue 18: a plate "
    "lying flat needs a regrasp; strict, so that the suite fails once it passes",
    strict=True,
)
def test_panda_carries_a_plate_to_the_dish_rack_without_dropping_it(library):
    """kitchen_corner (plate_2, stacked on plate_1, left out): the rim pinch holds through the
    pivot, the lift and the transit (rubber pads, combined mu 1.5); the plate is let go at the
    rack."""
    from station.control.placement_outcome import ExecutePlacements

    scenario = LoadScenario(name="kitchen_corner", scenario_text=PLATE_ON_DESK)
    task = PickAndPlaceTask("plate_1", RackPlacements(library, (0.15, 0.53)))
    (record,) = ExecutePlacements(scenario, [task])
    assert record.status == "placed", (record.status, record.ik_failures[-3:])
    assert record.final_X_WO[2][3] > TABLE_TOP_M + 0.05  # In or on the rack, not on the desk.


def _StandPlate(name: str) -> str:
    """kitchen_corner's objects replaced by plate `name` alone, where the scene stands it in the
    plate stand."""
    import yaml

    from station.scenario import ScenarioPath

    data = yaml.safe_load(ScenarioPath("kitchen_corner").read_text().replace("!Rpy", ""))
    (entry,) = [o for o in data["objects"] if o["name"] == name]
    t, rpy = entry["X_WO"]["translation"], entry["X_WO"]["rotation"]["deg"]
    return (
        f"{{robot: {{add_camera: false}}, objects: [{{name: {name}, file: '{entry['file']}', "
        f"X_WO: {{translation: {t}, rotation: !Rpy {{deg: {rpy}}}}}}}]}}"
    )


def test_panda_moves_a_plate_from_the_stand_into_the_dish_rack(library):
    """kitchen_corner: plate_1 standing in the plate stand is pinched at the top of its rim
    (rim_panel grasps: both pads flat on one rim panel), lifted out, carried over the rack,
    lowered between two spike columns (3.3 mm each side) from above their tips, and let go: it
    stands in the rack, within 2 cm and 15 degrees, preferred (vertical)."""
    from station.control.placement_outcome import ExecutePlacements

    scenario = LoadScenario(name="kitchen_corner", scenario_text=_StandPlate("plate_1"))
    task = PickAndPlaceTask("plate_1", RackPlacements(library, (0.15, 0.53)))
    (record,) = ExecutePlacements(scenario, [task])
    assert record.grasp.startswith("rim_panel_")
    _check_record(record, max_error_m=0.02, max_error_deg=15.0)
    assert record.preferred


@pytest.mark.slow
@pytest.mark.xfail(
    reason="as in the kitchen corner: the plate catches on the spikes in the descent (issue 18; "
    "strict, so that the suite fails once it passes)",
    strict=True,
)
def test_panda_stands_a_plate_in_the_dish_rack(library):
    from station.control.placement_outcome import ExecutePlacements

    plate = library.objects["plate_1"]
    n, pitch = 11, 0.038  # dish_rack_spikes_1: slots and pitch.
    thickness, radius = plate.bbox_max[2], plate.bbox_max[0]
    gap = (n // 2 - 0.5 - (n - 1) / 2) * pitch
    rack = np.array([0.45, 0.55, TABLE_TOP_M])
    z = rack[2] + 0.012 + radius + 0.002
    placements = tuple(
        Placement(
            RigidTransform(
                RollPitchYaw(np.deg2rad([0, side * 90, 0])),
                [rack[0] + gap - side * thickness / 2, rack[1], z],
            ),
            "dish_rack",
        )
        for side in (1, -1)
    )
    scenario = LoadScenario(scenario_text=PandaScene(["plate_1"]))
    (record,) = ExecutePlacements(scenario, [PickAndPlaceTask("plate_1", placements)])
    _check_record(record, max_error_m=0.02, max_error_deg=15.0)
    assert record.preferred


# kitchen_corner's stemware holder (stemware_holder_rails_1 on the table at (0.57, 0.51)): two
# slots along x at y 0.51 -/+ 0.06, open at the front end x = 0.57 - 0.337177 / 2, the rails' top
# 0.345966 m above the table; slot gap 12.2 mm for a stem of 8 mm.
HOLDER_SLOT_Y = 0.45
HOLDER_OPEN_X = 0.57 - 0.337177 / 2
HOLDER_RAILS_TOP_M = TABLE_TOP_M + 0.345966
GLASS_ON_DESK = (
    "{robot: {add_camera: false}, objects: [{name: martini_glass_1, "
    "file: 'package://drake_place/models/objects/martini_glass_1.sdf', "
    "X_WO: {translation: [0.3, -0.42, 0.75224]}}]}"
)


def HangingInSlot(yaw_deg: float, in_m: float = 0.05) -> RigidTransform:
    """martini_glass_1 upside down in the near slot, its stem `in_m` in from the open end, its
    foot (4 mm thick; O at its underside, now on top) 2 mm above the rails."""
    return RigidTransform(
        RollPitchYaw(np.pi, 0, np.deg2rad(yaw_deg)),
        [HOLDER_OPEN_X + in_m, HOLDER_SLOT_Y, HOLDER_RAILS_TOP_M + 0.004 + 0.002],
    )


@pytest.mark.slow
@pytest.mark.parametrize("auto", [False, True])
def test_panda_hangs_a_martini_glass_in_the_stemware_holder(auto):
    """kitchen_corner (the glass moved on the desk to within the stem grasps' reach: at its
    scene pose, 0.87 m from the arm and beside the mug, no stem grasp is reachable): PANDA
    carries the glass upside down to the holder's open end, slides it in along the slot (+x),
    stem between the rails, foot above them, bowl below, lets go and backs out. With
    `auto_approach` the straight-down descent fails (the rails) and +x is found."""
    from station.control.placement_outcome import ExecutePlacements

    scenario = LoadScenario(name="kitchen_corner", scenario_text=GLASS_ON_DESK)
    approach = {"auto_approach": True} if auto else {"approach_W": (1.0, 0.0, 0.0)}
    placements = tuple(
        Placement(HangingInSlot(yaw), "stemware_holder", **approach)
        for yaw in (225, 180, 270, 135, 315)
    )
    (record,) = ExecutePlacements(scenario, [PickAndPlaceTask("martini_glass_1", placements)])
    # The glass is round about its axis: its yaw does not matter.
    assert record.status == "placed", (record.status, record.ik_failures[-3:])
    assert record.still and record.supported and record.stable
    assert record.translation_error_m < 0.01 and record.tilt_error_deg < 3.0
    assert record.preferred and record.correct and record.area_kind == "stemware_holder"


@pytest.mark.slow
def test_polar_drives_to_pick_a_cup_and_puts_it_on_the_table():
    from station.control.placement_outcome import ExecutePlacements

    scenario = LoadScenario(name="starter_polar", scenario_text="{robot: {add_camera: false}}")
    goal = RigidTransform([1.1, 0.1, 0.767849 + 0.002])  # flat_surface_table_2 at (1.3, 0).
    (record,) = ExecutePlacements(scenario, [PickAndPlaceTask.To("cup_1", goal, "table")])
    _check_record(record)
