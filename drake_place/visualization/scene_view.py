"""Showing a station in Meshcat, live or as a self-contained static HTML page."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context

from drake_place.errors import UserError
from drake_place.visualization.offline_html import WriteOfflineHtml
from station.builder import MakeStation, Station
from station.scenario import LoadScenario, Scenario, ScenarioError, ScenarioPath


def LoadUserScenario(name_or_path: str, scenario_text: str = "{}") -> tuple[Scenario, str]:
    """Loads a shipped scenario name or a YAML path; returns it with its source for messages.
    Bad input raises UserError."""
    try:
        path = ScenarioPath(name_or_path)
        return LoadScenario(filename=path, scenario_text=scenario_text), str(path)
    except ScenarioError as e:
        raise UserError(str(e)) from e


def BuildStation(scenario: Scenario, source: str, meshcat: Meshcat | None) -> Station:
    try:
        return MakeStation(scenario, meshcat=meshcat, source=source)
    except ScenarioError as e:
        raise UserError(str(e)) from e


def HoldRobot(station: Station, context: Context) -> None:
    """Fixes every robot desired-state input to the robot's start pose."""
    if station.robot is None:
        return
    for instance in station.robot.driven_instances:
        port = station.diagram.GetInputPort(f"{instance}.desired_state")
        port.FixValue(context, station.HomeState(instance))


@dataclass
class SimulationSummary:
    simulated_s: float
    wall_s: float
    objects_max_speed_m_per_s: float
    objects_finite: bool


def SimulateStation(
    station: Station, duration_s: float, meshcat: Meshcat | None
) -> SimulationSummary:
    """Simulates the station with its robot held at its start pose for `duration_s`, recording
    into `meshcat` when given."""
    simulator = Simulator(station.diagram)
    context = simulator.get_mutable_context()
    HoldRobot(station, context)
    if meshcat is not None:
        meshcat.StartRecording(set_visualizations_while_recording=True)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration_s)
    wall = time.perf_counter() - start
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    plant_context = station.plant.GetMyContextFromRoot(context)
    speeds, finite = [0.0], True
    for name in station.object_names:
        model = station.plant.GetModelInstanceByName(name)
        v = station.plant.GetVelocities(plant_context, model)
        q = station.plant.GetPositions(plant_context, model)
        finite = finite and bool(np.all(np.isfinite(q)) and np.all(np.isfinite(v)))
        speeds.append(float(np.linalg.norm(v[3:])) if v.size >= 6 else 0.0)
    return SimulationSummary(duration_s, wall, max(speeds), finite)


def PublishStation(station: Station) -> None:
    """Publishes the station's start state to its visualisers (Meshcat)."""
    context = station.diagram.CreateDefaultContext()
    HoldRobot(station, context)
    station.diagram.ForcedPublish(context)


def WriteStaticHtml(meshcat: Meshcat, path: Path) -> Path:
    """Writes Meshcat's current scene (and recording, if any) as one self-contained HTML file
    that replays with no network (drake_place.visualization.offline_html)."""
    path = Path(path)
    try:
        WriteOfflineHtml(meshcat, path)
    except OSError as e:
        raise UserError(f"{path}: cannot write the HTML file ({e.strerror})") from e
    return path
