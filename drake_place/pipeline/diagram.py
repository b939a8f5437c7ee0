"""The whole placing pipeline as one Drake diagram (issue 9, "One diagram"):

    station cameras -> PerceptionSystem -> PlacementScorer -> PlacementVerifier
        -> PlacementPlanner -> PlanToTasks -> TaskLatch -> PickAndPlaceController
        -> the station's arm, hand (and base) controllers -> plant

with Meshcat. Perception, scoring and planning run once, when the TaskLatch reads the tasks as
the simulator initialises (t = 0); the controller reads the latched tasks, so nothing asks the
pipeline again once the objects move.

Cameras: the scenario's own, survey Kinects of each area (perception.perceive.SurveyCameras) and
`scan_views` Kinects around each object's start pose (the paper's robot scanned the objects),
each contributing only to the segment it looks at.

The PlacementVerifier (scoring.placement_verification) keeps, per object and area, the best
candidates that the arm can reach and that stay put when simulated (the paper's known-model
mode); `verify=None` hands the scorer's candidates to the planner unchecked.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem

from drake_place.perception.known_models import KnownModelsOfStation
from drake_place.perception.perceive import (
    SCAN_ELEVATION_DEG,
    ScanDistance,
    SurveyCameras,
    SurveyedArea,
)
from drake_place.perception.perception_system import AddPerceptionSystem, StationCameraView
from drake_place.perception.preprocessing import PreprocessConfig
from drake_place.perception.segmentation import LabelSegmentMap
from drake_place.pipeline.config import PipelineConfig
from drake_place.scoring.placement_scorer import PlacementScorer, ScorerConfig
from drake_place.scoring.placement_verification import PlacementVerifier
from optimization.placement_planner_system import PlacementPlanner
from optimization.plan import Plan
from optimization.ranked_placements import RankedPlacements
from station.builder import MakeStation, SetSensorNoiseSeed, Station
from station.control.controller import PickAndPlaceController
from station.control.diagram import ConnectController
from station.control.tasks import PickAndPlaceTask, Placement
from station.robots import KinectCameraConfig
from station.scenario import Scenario
from station.sensors import ScanViewPoses, WorldCameraConfig


def _alternatives(ranked: RankedPlacements, name: str, first: np.ndarray, count: int):
    """Object `name`'s next-best direct placements (model frame poses, area names, grasp
    hints), best first, skipping ones within 2 cm and 10 degrees of `first` or of each other."""
    problem = ranked.problem
    i = problem.object_names.index(name)
    rows = np.flatnonzero(problem.direct.object_index == i)
    rows = rows[np.argsort(-problem.direct.weight[rows], kind="stable")]
    chosen: list[tuple[np.ndarray, str, str]] = []
    taken = [first]
    for c in rows:
        if len(chosen) == count:
            break
        X = ranked.ModelPose(name, ranked.X_WO_direct[c])
        if any(
            np.linalg.norm(X[:3, 3] - Y[:3, 3]) < 0.02
            and np.trace(X[:3, :3].T @ Y[:3, :3]) > 1 + 2 * np.cos(np.radians(10))
            for Y in taken
        ):
            continue
        taken.append(X)
        area = problem.areas[problem.direct.area_index[c]].name
        chosen.append((X, area, ranked.GraspHint(int(c))))
    return chosen


def PlanTasks(
    plan: Plan,
    ranked: RankedPlacements,
    alternatives: int = 3,
    start_heights_m: dict[str, float] | None = None,
) -> list:
    """Pick-and-place tasks for a plan: objects on areas first, then piles from the bottom up;
    among those, the objects that start highest first (the top of a starting pile is picked
    before what it lies on; `start_heights_m` gives each object's start z, m). Each task's
    placements are the planned one and then `alternatives` next-best direct ones, for piled
    objects too (the paper retried with the next-best placement when one was unreachable)."""
    placements = {p.object: p for p in plan.placements}
    heights = start_heights_m or {}

    def depth(name: str) -> int:
        p = placements[name]
        return 0 if p.base_kind == "area" else 1 + depth(p.base)

    order = sorted(
        placements,
        key=lambda n: (
            depth(n),
            -round(heights.get(n, 0.0), 3),
            plan.placements.index(placements[n]),
        ),
    )
    tasks = []
    for name in order:
        p = placements[name]
        X = np.asarray(p.X_WO)
        # Straight down first, then sideways (a glass slides into a stemware slot).
        hint = ranked.GraspHint(p.candidate) if p.base_kind == "area" else ""
        options = [Placement(RigidTransform(X), p.base, auto_approach=True, grasp_hint=hint)]
        # The next-best direct placements, also for the top of a pile (put on an area
        # instead when its planned base cannot be reached).
        options += [
            Placement(RigidTransform(Y), base, auto_approach=True, grasp_hint=grasp)
            for Y, base, grasp in _alternatives(ranked, name, X, alternatives)
        ]
        tasks.append(PickAndPlaceTask(name, tuple(options)))
    return tasks


class PlanToTasks(LeafSystem):
    """Turns the planner's plan into the motion system's pick-and-place tasks.

    Input ports:
      `plan` (abstract Plan, with X_WO): the placing strategy.
      `ranked_placements` (abstract RankedPlacements): for the next-best alternatives.
    Output port:
      `tasks` (abstract list[PickAndPlaceTask]), see PlanTasks.
    Constructor: `alternatives` per task, `start_heights_m` (object -> start z, m).
    """

    def __init__(self, alternatives: int = 3, start_heights_m: dict[str, float] | None = None):
        super().__init__()
        self._alternatives = alternatives
        self._heights = dict(start_heights_m or {})
        self._plan = self.DeclareAbstractInputPort(
            name="plan", model_value=AbstractValue.Make(Plan())
        )
        self._ranked = self.DeclareAbstractInputPort(
            name="ranked_placements", model_value=AbstractValue.Make(RankedPlacements())
        )
        self.DeclareAbstractOutputPort(
            name="tasks", alloc=lambda: AbstractValue.Make([]), calc=self._CalcTasks
        )

    def _CalcTasks(self, context, output) -> None:
        plan = self._plan.Eval(context)
        ranked = self._ranked.Eval(context)
        output.set_value(PlanTasks(plan, ranked, self._alternatives, self._heights))


class TaskLatch(LeafSystem):
    """Holds the tasks it reads at initialisation, so that the controller never asks the
    pipeline again: the cameras' images depend on the whole state, and once the simulation
    starts every state change would otherwise re-run perception, scoring and planning.

    Input port: `tasks` (abstract list[PickAndPlaceTask]). Output port: `latched_tasks`, the
    value read when the simulator was initialised (an empty list before that).
    """

    def __init__(self):
        super().__init__()
        self._input = self.DeclareAbstractInputPort(
            name="tasks", model_value=AbstractValue.Make([])
        )
        self._state = self.DeclareAbstractState(AbstractValue.Make([]))
        self.DeclareStateOutputPort("latched_tasks", self._state)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._Latch)

    def _Latch(self, context, state) -> None:
        state.get_mutable_abstract_state(self._state).set_value(list(self._input.Eval(context)))


def ObjectScanCameras(scenario: Scenario, num_views: int) -> dict[str, tuple[str, object]]:
    """`num_views` Kinects looking at each object's start pose from around and above it:
    camera name -> (object name, CameraConfig)."""
    cameras = {}
    for obj in scenario.objects:
        p_WT = obj.X_WO.GetDeterministicValue().translation() + [0.0, 0.0, 0.05]
        distance = ScanDistance(0.15)
        for k, X_WC in enumerate(ScanViewPoses(p_WT, distance, num_views, SCAN_ELEVATION_DEG)):
            name = f"scan_{obj.name}_{k}"
            cameras[name] = (
                obj.name,
                WorldCameraConfig(KinectCameraConfig(name, "world"), name, X_WC),
            )
    return cameras


# Margin (m) kept inside a fixed-base arm's published reach for the placements it is given.
REACH_MARGIN_M = 0.06


def RobotScorerConfig(
    scenario: Scenario, robot, seed: int = 0, base: ScorerConfig | None = None
) -> ScorerConfig:
    """The scorer settings for `robot` (`base`, else the defaults, with `seed`): a fixed-base
    arm (PANDA) only gets placements within its reach (a sphere about its shoulder) unless
    `base` sets a workspace; a mobile one (POLAR) gets every placement."""
    config = dataclasses.replace(base or ScorerConfig(), seed=seed)
    if robot is None or robot.base is not None or config.workspace_centre_W is not None:
        return config
    p_WB = scenario.robot.X_WB.GetDeterministicValue().translation()
    shoulder = np.asarray(p_WB) + [0.0, 0.0, robot.arm.dh[0].d]
    return dataclasses.replace(
        config,
        workspace_centre_W=[float(v) for v in shoulder],
        workspace_radius_m=robot.arm.published_reach_m - REACH_MARGIN_M,
    )


@dataclass
class PipelineDiagram:
    """The built pipeline and handles into it."""

    diagram: Diagram
    station: Station
    scorer: PlacementScorer
    verifier: PlacementVerifier | None
    planner: PlacementPlanner
    controller: object  # station.control.controller.PickAndPlaceController
    config: PipelineConfig = field(default_factory=PipelineConfig)
    seconds: dict[str, float] = field(default_factory=dict)

    def SetSeed(self, root_context: Context, seed: int) -> None:
        """Sets, in `root_context` (a Context of `diagram`), the seed of every stage that draws
        random numbers: the cameras' depth noise (as if the scenario's `random_seed` were
        `seed`), the sampling, the verification and the motion. Other Contexts of the same
        diagram keep theirs."""
        SetSensorNoiseSeed(self.station, root_context, seed)
        for system in (self.scorer, self.verifier, self.controller):
            if system is not None:
                system.SetSeed(system.GetMyMutableContextFromRoot(root_context), seed)


def BuildPipeline(
    scenario: Scenario,
    model,
    config: PipelineConfig | None = None,
    *,
    meshcat: Meshcat | None = None,
    source: str = "scenario",
    package_xmls: Sequence = (),
) -> PipelineDiagram:
    """Builds the one-diagram pipeline for `scenario` (not modified) with the settings of
    `config` (PipelineConfig; its `verification` None skips the PlacementVerifier, its
    `known_models` scores the station's models registered to what was perceived instead of
    the perceived clouds). `source` names the scenario in errors."""
    config = config or PipelineConfig()
    seconds = {}
    start = time.perf_counter()
    scenario = copy.deepcopy(scenario)
    survey = SurveyCameras(scenario, package_xmls=package_xmls, source=source)
    scans = ObjectScanCameras(scenario, config.scan_views)
    scenario.cameras = (
        dict(scenario.cameras) | survey | {name: camera for name, (_, camera) in scans.items()}
    )
    builder = DiagramBuilder()
    station = MakeStation(scenario, meshcat=meshcat, package_xmls=package_xmls, source=source)
    builder.AddSystem(station.diagram)
    robot = station.robot
    if robot is None:
        raise ValueError(f"{source}: running a scenario needs a robot (robot.kind panda or polar)")
    area_of_survey = {c: SurveyedArea(c, station.area_names) for c in survey}
    views = []
    for camera in station.camera_names:
        if camera in area_of_survey:
            segments = (area_of_survey[camera],)
        elif camera in scans:
            segments = (scans[camera][0],)
        else:
            segments = station.area_names  # The robot's own Kinect: areas only.
        views.append(StationCameraView(station.diagram, camera, segments))
    segment_of_label = LabelSegmentMap(station.plant, station.object_names, station.area_names)
    perception = AddPerceptionSystem(
        builder, station.diagram, views, segment_of_label, PreprocessConfig()
    )
    X_WM = {o.name: o.X_WO.GetDeterministicValue().GetAsMatrix4() for o in scenario.objects}
    scorer_config = RobotScorerConfig(scenario, robot, config.seed, config.scorer)
    known = None
    if config.known_models:
        known = KnownModelsOfStation(station)
    scorer = builder.AddSystem(
        PlacementScorer(
            model, scorer_config, X_WM, voxel_m=config.object_voxel_m, known_models=known
        )
    )
    scorer.set_name("placement_scorer")
    planner = builder.AddSystem(
        PlacementPlanner(
            solver=config.solver, top_k=config.top_k, allow_unplaced=config.allow_unplaced
        )
    )
    planner.set_name("placement_planner")
    verifier = None
    if config.verification is not None:
        verifier = builder.AddSystem(
            PlacementVerifier(scenario, config.verification, seed=config.seed)
        )
        verifier.set_name("placement_verifier")
    heights = {name: float(X[2, 3]) for name, X in X_WM.items()}
    to_tasks = builder.AddSystem(PlanToTasks(config.alternatives, heights))
    to_tasks.set_name("plan_to_tasks")
    controller = builder.AddSystem(
        PickAndPlaceController(scenario, [], seed=config.seed, settings=config.motion)
    )
    controller.set_name("pick_and_place_controller")
    segments = perception.GetOutputPort("segments")
    builder.Connect(segments, scorer.GetInputPort("object_clouds"))
    builder.Connect(segments, scorer.GetInputPort("area_clouds"))
    ranked = scorer.GetOutputPort("ranked_placements")
    if verifier is not None:
        builder.Connect(ranked, verifier.GetInputPort("ranked_placements"))
        ranked = verifier.GetOutputPort("verified_placements")
    builder.Connect(ranked, planner.GetInputPort("ranked_placements"))
    builder.Connect(planner.GetOutputPort("plan"), to_tasks.GetInputPort("plan"))
    builder.Connect(ranked, to_tasks.GetInputPort("ranked_placements"))
    latch = builder.AddSystem(TaskLatch())
    latch.set_name("task_latch")
    builder.Connect(to_tasks.GetOutputPort("tasks"), latch.GetInputPort("tasks"))
    builder.Connect(latch.GetOutputPort("latched_tasks"), controller.GetInputPort("tasks"))
    ConnectController(builder, station, controller)
    for i in range(station.diagram.num_output_ports()):
        port = station.diagram.get_output_port(i)
        builder.ExportOutput(port, port.get_name())
    exported = {
        "plan": planner.GetOutputPort("plan"),
        "ranked_placements": scorer.GetOutputPort("ranked_placements"),
        "scoring_report": scorer.GetOutputPort("scoring_report"),
        "verified_placements": ranked,
        "tasks": to_tasks.GetOutputPort("tasks"),
        "task_logs": controller.GetOutputPort("task_logs"),
        "segments": perception.GetOutputPort("segments"),
    }
    if verifier is not None:
        exported["verification_report"] = verifier.GetOutputPort("verification_report")
    for port_name, port in exported.items():
        builder.ExportOutput(port, port_name)
    diagram = builder.Build()
    diagram.set_name("drake_place_pipeline")
    seconds["build"] = time.perf_counter() - start
    return PipelineDiagram(diagram, station, scorer, verifier, planner, controller, config, seconds)
