"""Listing the shipped scenarios with their counts."""

from __future__ import annotations

from drake_place.errors import UserError
from station.scenario import LoadScenario, ScenarioError, ScenarioPath, ShippedScenarioNames


def ListScenarios() -> list[dict]:
    """One row per shipped scenario: name, file, robot, areas, objects."""
    rows = []
    for name in ShippedScenarioNames():
        try:
            scenario = LoadScenario(name=name)
        except ScenarioError as e:
            raise UserError(str(e)) from e
        rows.append(
            {
                "name": name,
                "file": str(ScenarioPath(name)),
                "robot": scenario.robot.kind,
                "areas": len(scenario.area_kinds),
                "objects": len(scenario.objects),
            }
        )
    return rows
