"""Running pick-and-place tasks in simulation and measuring the outcome (issue 9's criteria).

A placement succeeds (`stable`) when, some seconds after the last release, the object is still
(it moved less than 1 cm and turned less than 5 degrees over the last second) and supported by its
planned base (in contact with it, from the plant's contact results). It is `preferred` when its
orientation is within 15 degrees of a preferred one for the base's area kind
(`ObjectAsset.is_preferred`), and `correct` when the library grades the (category, area kind)
pair at least "good" (`Library.is_semantically_correct`). Each record also keeps the planned and
final poses, the IK and trajectory failures, and the times.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from station.builder import Station
from station.control.controller import DEFAULT_MOTION_SETTINGS, MotionSettings
from station.control.diagram import MakePickAndPlaceDiagram, PickAndPlaceDiagram
from station.control.inverse_kinematics import DEFAULT_IK_PARAMS, IkParams
from station.control.tasks import PickAndPlaceTask, TaskLog
from station.generators.library import LoadLibrary
from station.scenario import Scenario

STILL_M = 0.01
STILL_DEG = 5.0
PREFERRED_DEG = 15.0


@dataclass
class ObjectRecord:
    """The outcome of one task's object. Poses are 4x4 (nested lists, m); times in s."""

    name: str
    category: str
    base: str  # The planned base (area or object) of the placement used ("" if none).
    area_kind: str  # The area kind the object ends up on (through stacks), "" if unknown.
    status: str  # TaskLog.status: placed, unreachable, dropped, failed, pending.
    placement_index: int
    grasp: str
    planned_X_WO: list | None
    final_X_WO: list
    translation_error_m: float  # |planned - final| position (inf when not placed).
    rotation_error_deg: float  # The whole rotation between planned and final.
    tilt_error_deg: float  # Between the planned and final up axes z_O (ignores turns about it).
    moved_last_s_m: float  # Motion over the last second of the settling.
    turned_last_s_deg: float
    still: bool
    supported: bool  # In contact with the planned base at the end.
    stable: bool  # Placed, still and supported: the placement succeeded.
    preferred: bool
    correct: bool
    ik_failures: list[str] = field(default_factory=list)
    trajectory_failures: list[str] = field(default_factory=list)
    plan_wall_s: float = 0.0
    ik_solves: int = 0
    pick_and_place_s: float = 0.0  # Simulated time from the task's start to its end.
    t_released: float = -1.0
    grasp_offset_m: list | None = None  # The grasp offset drawn (m, in G), if any.

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class ExecutionTimes:
    """Simulated and wall-clock seconds of a run."""

    simulated_s: float = 0.0
    wall_s: float = 0.0


def _angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    cos = (np.trace(np.asarray(R_a).T @ np.asarray(R_b)) - 1.0) / 2.0
    return float(np.rad2deg(np.arccos(np.clip(cos, -1.0, 1.0))))


def _contacts(built: PickAndPlaceDiagram, context) -> set[tuple[int, int]]:
    """Pairs of body indices in contact (both orders)."""
    station = built.station
    results = built.diagram.GetOutputPort("plant.contact_results").Eval(context)
    pairs = set()
    plant = station.plant
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        a, b = int(info.bodyA_index()), int(info.bodyB_index())
        pairs |= {(a, b), (b, a)}
    inspector = None
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        if inspector is None:
            query = built.diagram.GetOutputPort("query_object").Eval(context)
            inspector = query.inspector()
        ids = [surface.id_M(), surface.id_N()]
        bodies = [int(plant.GetBodyFromFrameId(inspector.GetFrameId(g)).index()) for g in ids]
        pairs |= {(bodies[0], bodies[1]), (bodies[1], bodies[0])}
    return pairs


def MeasureOutcome(
    built: PickAndPlaceDiagram,
    tasks: Sequence[PickAndPlaceTask],
    logs: Sequence[TaskLog],
    poses_before: dict[str, RigidTransform],
    context,
) -> list[ObjectRecord]:
    """The records of `tasks` at the end of a run (`context`), given the objects' poses one
    second earlier (`poses_before`) and the controller's logs."""
    station = built.station
    plant = station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    library = LoadLibrary()
    assets = built.controller.assets
    contacts = _contacts(built, context)
    area_kinds = dict(station.scenario.area_kinds)
    placed_on: dict[str, str] = {}
    for task, log in zip(tasks, logs, strict=True):
        if log.placement_index >= 0:
            placed_on[task.object_name] = task.placements[log.placement_index].base

    def kind_of(base: str, depth: int = 0) -> str:
        if base in area_kinds:
            return area_kinds[base]
        if base in placed_on and depth < 20:
            return kind_of(placed_on[base], depth + 1)
        return ""

    records = []
    for task, log in zip(tasks, logs, strict=True):
        name = task.object_name
        asset = assets[name]
        model = plant.GetModelInstanceByName(name)
        body = plant.get_body(plant.GetBodyIndices(model)[0])
        X_final = body.EvalPoseInWorld(plant_context)
        X_before = poses_before[name]
        moved = float(np.linalg.norm(X_final.translation() - X_before.translation()))
        turned = _angle_deg(X_before.rotation().matrix(), X_final.rotation().matrix())
        still = moved < STILL_M and turned < STILL_DEG
        placement = task.placements[log.placement_index] if log.placement_index >= 0 else None
        base = placement.base if placement is not None else ""
        supported = False
        if base:
            base_model = plant.GetModelInstanceByName(base)
            base_bodies = {int(i) for i in plant.GetBodyIndices(base_model)}
            supported = any((int(body.index()), b) in contacts for b in base_bodies)
        placed = log.status == "placed"
        if placement is not None:
            X_planned = placement.X_WO
            error_m = float(np.linalg.norm(X_final.translation() - X_planned.translation()))
            error_deg = _angle_deg(X_planned.rotation().matrix(), X_final.rotation().matrix())
            z_planned = X_planned.rotation().matrix()[:, 2]
            z_final = X_final.rotation().matrix()[:, 2]
            tilt_deg = float(np.rad2deg(np.arccos(np.clip(z_planned @ z_final, -1.0, 1.0))))
            planned = X_planned.GetAsMatrix4().tolist()
        else:
            error_m, error_deg, tilt_deg, planned = float("inf"), float("inf"), float("inf"), None
        kind = kind_of(base)
        R = X_final.rotation().matrix()
        preferred = bool(placed and kind and asset.is_preferred(R, kind, PREFERRED_DEG))
        try:
            correct = bool(
                placed and kind and library.is_semantically_correct(asset.category, kind)
            )
        except KeyError:
            correct = False
        records.append(
            ObjectRecord(
                name=name,
                category=asset.category,
                base=base,
                area_kind=kind,
                status=log.status,
                placement_index=log.placement_index,
                grasp=log.grasp,
                planned_X_WO=planned,
                final_X_WO=X_final.GetAsMatrix4().tolist(),
                translation_error_m=error_m,
                rotation_error_deg=error_deg,
                tilt_error_deg=tilt_deg,
                moved_last_s_m=moved,
                turned_last_s_deg=turned,
                still=still,
                supported=supported,
                stable=bool(placed and still and supported),
                preferred=preferred,
                correct=correct,
                ik_failures=list(log.ik_failures),
                trajectory_failures=list(log.trajectory_failures),
                plan_wall_s=log.plan_wall_s,
                ik_solves=log.ik_solves,
                pick_and_place_s=(log.t_done - log.t_start) if log.t_done >= 0 else 0.0,
                t_released=log.t_released,
                grasp_offset_m=log.grasp_offset_m,
            )
        )
    return records


def ExecutePlacements(
    scenario_or_station: Scenario | Station,
    tasks: Sequence[PickAndPlaceTask],
    *,
    seed: int = 0,
    meshcat: Meshcat | None = None,
    settle_s: float = 2.0,
    max_time_per_task_s: float = 60.0,
    settings: MotionSettings = DEFAULT_MOTION_SETTINGS,
    ik_params: IkParams = DEFAULT_IK_PARAMS,
    times: ExecutionTimes | None = None,
) -> list[ObjectRecord]:
    """Builds the station and the controller, simulates `tasks` one after another (picking
    each object from where it is), lets everything settle for `settle_s` (s, at least 1) after
    the robot is done, and returns one ObjectRecord per task. With `meshcat` the run is recorded
    there (publish it with `meshcat.PublishRecording()`). `times` receives the simulated and
    wall-clock seconds."""
    scenario = (
        scenario_or_station.scenario
        if isinstance(scenario_or_station, Station)
        else scenario_or_station
    )
    built = MakePickAndPlaceDiagram(
        scenario, tasks, meshcat, seed=seed, settings=settings, ik_params=ik_params
    )
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    if meshcat is not None:
        meshcat.StartRecording(set_visualizations_while_recording=False)
    start = time.perf_counter()
    simulator.Initialize()
    controller_context = built.controller.GetMyContextFromRoot(context)
    deadline = max_time_per_task_s * max(1, len(tasks)) + 5.0
    while not built.controller.Finished(controller_context) and context.get_time() < deadline:
        simulator.AdvanceTo(context.get_time() + 0.5)
    settle_s = max(settle_s, 1.0)
    simulator.AdvanceTo(context.get_time() + settle_s - 1.0)
    plant = built.station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    poses_before = {
        task.object_name: plant.GetBodyByName(
            "body", plant.GetModelInstanceByName(task.object_name)
        ).EvalPoseInWorld(plant_context)
        for task in tasks
    }
    simulator.AdvanceTo(context.get_time() + 1.0)
    if meshcat is not None:
        meshcat.StopRecording()
    logs = built.diagram.GetOutputPort("task_logs").Eval(context)
    records = MeasureOutcome(built, tasks, logs, poses_before, context)
    if times is not None:
        times.simulated_s = context.get_time()
        times.wall_s = time.perf_counter() - start
    return records
