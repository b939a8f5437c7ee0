"""Station benchmarks: build time and simulation speed of the shipped starter scenarios.

`station_realtime_rate` is simulated seconds per wall-clock second (baseline 1.0 = real time);
`station_build` is the time to build the whole diagram, against only parsing the same models into a
bare plant, measured in the same run (ratio: what finalising, cameras and ports add).
"""

from __future__ import annotations

import time

from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from drake_place.visualization.scene_view import HoldRobot
from station.builder import MakeStation
from station.parsing import MakeParser
from station.robots import MakeRobotAssembly
from station.scenario import LoadScenario


def bench_station_build() -> list[dict]:
    rows = []
    for name in ("starter", "starter_polar"):
        scenario = LoadScenario(name=name)
        start = time.perf_counter()
        MakeStation(scenario)
        build = time.perf_counter() - start
        # Baseline: only parsing the same models into a bare plant (no diagram, no cameras).
        start = time.perf_counter()
        plant = MultibodyPlant(0.001)
        parser = MakeParser(plant)
        parser.SetAutoRenaming(True)
        robot = MakeRobotAssembly(scenario.robot)
        directives = list(scenario.directives) + list(robot.directives if robot else [])
        ProcessModelDirectives(directives=ModelDirectives(directives=directives), parser=parser)
        for obj in scenario.objects:
            parser.AddModels(url=obj.file)
        parse = time.perf_counter() - start
        rows.append(
            {"name": f"station_build[{name}]", "value": build, "unit": "s", "baseline": parse}
        )
    return rows


def bench_station_realtime_rate() -> list[dict]:
    rows = []
    for name in ("starter", "starter_polar"):
        station = MakeStation(LoadScenario(name=name))
        simulator = Simulator(station.diagram)
        HoldRobot(station, simulator.get_mutable_context())
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(2.0)
        rate = 2.0 / (time.perf_counter() - start)
        rows.append(
            {"name": f"station_realtime_rate[{name}]", "value": rate, "unit": "x", "baseline": 1.0}
        )
    return rows


BENCHMARKS = [bench_station_build, bench_station_realtime_rate]
