"""The main job on the embedded default scenario (`kitchen_corner`): PANDA perceives plates, a
martini glass, a mug and a bowl with the simulated Kinect, scores every placement with the
default model, solves the placement program, and carries the plan out, with Meshcat live and a
self-contained HTML recording written at the end."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from drake_place.errors import UserError
from drake_place.pipeline.run import RunScenario
from drake_place.scoring.model_loading import LoadPlacementModelForUser
from drake_place.visualization import StepThrough
from drake_place.visualization.meshcat_session import StartMeshcat
from drake_place.visualization.scene_view import LoadUserScenario, WriteStaticHtml

DEFAULT_SCENARIO = "kitchen_corner"


@dataclass
class DemoResult:
    scenario: str
    robot: str
    objects: list[dict] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    meshcat_url: str | None = None
    html: str | None = None

    def to_json(self) -> dict:
        return {
            "scenario": self.scenario,
            "robot": self.robot,
            "objects": self.objects,
            "timings": self.timings,
            "meshcat_url": self.meshcat_url,
            "html": self.html,
        }


def RunDemo(
    scenario_name: str = DEFAULT_SCENARIO,
    scenario_text: str = "{}",
    use_meshcat: bool = True,
    port: int | None = None,
    html_path: Path | None = Path("out/demo.html"),
    on_meshcat_ready=None,
    model_path: Path | None = None,
    max_objects: int | None = None,
    only_objects: list[str] | None = None,
    config=None,
    step: bool = False,
) -> DemoResult:
    """Runs the demo with the settings of `config` (a PipelineConfig; default: its defaults);
    `on_meshcat_ready(url)` is called as soon as Meshcat listens. `max_objects` keeps the
    scenario's first objects only (a quick run)."""
    start = time.perf_counter()
    scenario, source = LoadUserScenario(scenario_name, scenario_text)
    if only_objects is not None:
        names = [o.name for o in scenario.objects]
        unknown = sorted(set(only_objects) - set(names))
        if unknown:
            raise UserError(f"--objects: {unknown} are not objects of {scenario_name} ({names})")
        scenario.objects = [o for o in scenario.objects if o.name in only_objects]
    if max_objects is not None:
        scenario.objects = scenario.objects[:max_objects]
    model = LoadPlacementModelForUser(model_path)
    meshcat = StartMeshcat(port) if use_meshcat else None
    if meshcat is not None and on_meshcat_ready is not None:
        on_meshcat_ready(meshcat.web_url())
    stepper = StepThrough(meshcat, enabled=step)
    result = RunScenario(scenario, model, config, meshcat=meshcat, source=source, step=stepper)
    timings = dict(result.timings)
    demo = DemoResult(scenario=scenario_name, robot=scenario.robot.kind, timings=timings)
    demo.objects = result.Summary()["objects"]
    if meshcat is not None:
        demo.meshcat_url = meshcat.web_url()
        if html_path is not None:
            demo.html = str(WriteStaticHtml(meshcat, html_path))
    timings["total_s"] = time.perf_counter() - start
    return demo
