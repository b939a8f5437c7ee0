"""Running a scenario end to end in simulation: the one-diagram pipeline
(drake_place.pipeline.diagram) simulated until the arm is done and the objects have settled,
then every object's outcome measured (station.control.placement_outcome: stable, preferred,
correct; planned vs final pose).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from drake_place.perception.segmentation import OBJECT
from drake_place.pipeline.config import PipelineConfig
from drake_place.pipeline.diagram import BuildPipeline, PipelineDiagram
from optimization.plan import Plan
from station.builder import StopPerceptionRendering
from station.control.placement_outcome import MeasureOutcome


@dataclass
class RunResult:
    """What a run did: the plan, one record per object, timings (s)."""

    plan: Plan
    records: list  # station.control.placement_outcome.ObjectRecord
    timings: dict[str, float] = field(default_factory=dict)
    unplaced: tuple[str, ...] = ()
    pipeline: PipelineDiagram | None = None
    # Per object: perceived (a segment of its own), its scored direct candidates, and those
    # left after verification (what failure classification needs).
    candidates: dict[str, dict] = field(default_factory=dict)
    # The PlacementVerifier's report (scoring.placement_verification), None without one.
    verification: object | None = None

    def Summary(self) -> dict:
        """The JSON summary: objects (name, base, stable, preferred, correct, ...), timings."""
        objects = []
        for r in self.records:
            row = r.to_dict()
            objects.append(
                {
                    "name": r.name,
                    "base": r.base,
                    "stable": r.stable,
                    "preferred": r.preferred,
                    "correct": r.correct,
                }
                | {k: v for k, v in row.items() if k not in ("name", "base")}
                | {"candidates": self.candidates.get(r.name, {})}
            )
        # Unplaced: left out by the program, or never perceived (so never in the problem).
        named = {o["name"] for o in objects}
        rest = list(self.unplaced)
        if self.pipeline is not None:
            rest += [n for n in self.pipeline.station.object_names if n not in self.unplaced]
        for name in dict.fromkeys(n for n in rest if n not in named):
            candidates = self.candidates.get(name, {"perceived": False, "scored": 0})
            objects.append(
                {"name": name, "base": "", "stable": False, "preferred": False, "correct": False}
                | {"status": "unplaced", "candidates": candidates}
            )
        return {"objects": objects, "timings": self.timings}


def RunScenario(
    scenario,
    model,
    config: PipelineConfig | None = None,
    *,
    meshcat: Meshcat | None = None,
    source: str = "scenario",
    diagram_file: Path | None = None,
    step=None,
) -> RunResult:
    """Perceives, scores, plans and executes `scenario` with the settings of `config`
    (PipelineConfig: solver, seed, known-model mode, verification, motion, ...); returns the
    plan and the records. With `meshcat` the execution is recorded there. `diagram_file`
    receives the diagram's Graphviz. `step` (visualization.StepThrough or None) pauses after
    each stage. Timings come from the pipeline's `scoring_report` and `verification_report`
    output ports."""
    config = config or PipelineConfig()
    timings: dict[str, float] = {}
    start = time.perf_counter()
    pipeline = BuildPipeline(scenario, model, config, meshcat=meshcat, source=source)
    timings["build_s"] = time.perf_counter() - start
    if diagram_file is not None:
        Path(diagram_file).parent.mkdir(parents=True, exist_ok=True)
        Path(diagram_file).write_text(pipeline.diagram.GetGraphvizString(max_depth=2))
    diagram = pipeline.diagram
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    # Perception, scoring and planning: evaluated once, as the controller initialises.
    start = time.perf_counter()
    plan = diagram.GetOutputPort("plan").Eval(context)
    diagram.GetOutputPort("tasks").Eval(context)  # Cached for the TaskLatch's initialisation.
    timings["perceive_score_plan_s"] = time.perf_counter() - start
    candidates = CandidateCounts(diagram, context)
    scoring = diagram.GetOutputPort("scoring_report").Eval(context)
    timings.update({f"scoring_{k}_s": v for k, v in scoring.seconds.items()})
    verification = VerificationReportOf(diagram, context)
    if verification is not None:
        timings["verify_s"] = verification.seconds.get("total", 0.0)
    timings["program_s"] = plan.build_seconds + plan.solve_seconds
    if step is not None:
        step.Wait("plan")
    if meshcat is not None:
        meshcat.StartRecording(set_visualizations_while_recording=False)
    start = time.perf_counter()
    simulator.Initialize()
    # The TaskLatch holds the tasks now: nothing looks through the cameras again.
    StopPerceptionRendering(pipeline.station, context)
    controller_context = pipeline.controller.GetMyContextFromRoot(context)
    # The plan's size bounds the run; the tasks themselves are read from the controller (the
    # ones it took), so that nothing re-evaluates perception once the objects have moved.
    deadline = config.max_time_per_task_s * max(1, len(plan.placements)) + 5.0
    while not pipeline.controller.Finished(controller_context) and context.get_time() < deadline:
        simulator.AdvanceTo(context.get_time() + 0.5)
    settle_s = max(config.settle_s, 1.0)
    simulator.AdvanceTo(context.get_time() + settle_s - 1.0)
    tasks = pipeline.controller.Tasks(controller_context)
    plant = pipeline.station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    poses_before = {
        t.object_name: plant.get_body(
            plant.GetBodyIndices(plant.GetModelInstanceByName(t.object_name))[0]
        ).EvalPoseInWorld(plant_context)
        for t in tasks
    }
    simulator.AdvanceTo(context.get_time() + 1.0)
    timings["execute_wall_s"] = time.perf_counter() - start
    timings["simulated_s"] = context.get_time()
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    logs = diagram.GetOutputPort("task_logs").Eval(context)
    records = MeasureOutcome(pipeline, tasks, logs, poses_before, context)
    return RunResult(
        plan, records, timings, tuple(plan.unplaced), pipeline, candidates, verification
    )


def VerificationReportOf(diagram, context):
    """The pipeline's `verification_report` in `context` (None without a verifier)."""
    if not diagram.HasOutputPort("verification_report"):
        return None
    return diagram.GetOutputPort("verification_report").Eval(context)


def CandidateCounts(diagram, context) -> dict[str, dict]:
    """Per object of the scenario's segments: {perceived, scored, verified} (direct
    candidates of the scorer and of the verifier)."""
    segments = diagram.GetOutputPort("segments").Eval(context).segments
    perceived = {s.name for s in segments if s.kind == OBJECT}
    counts: dict[str, dict] = {}
    for port, key in (("ranked_placements", "scored"), ("verified_placements", "verified")):
        problem = diagram.GetOutputPort(port).Eval(context).problem
        names = [o.name for o in problem.objects]
        rows = problem.direct.object_index
        for i, name in enumerate(names):
            counts.setdefault(name, {"perceived": name in perceived})[key] = int((rows == i).sum())
    return counts
