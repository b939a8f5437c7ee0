"""Simulated stations: the runtime station (`builder.MakeStation`, `scenario`, `sensors`,
`robots`, `control/`), the model generators (`generators/`) and the experiment scenes
(`scenes/`). Knows nothing of drake_place.

The public names below are imported on first use.
"""

import importlib

_EXPORTS = {
    "LoadLibrary": ("station.generators.library", "LoadLibrary"),
    "LoadScenario": ("station.scenario", "LoadScenario"),
    "MakeStation": ("station.builder", "MakeStation"),
    "Scenario": ("station.scenario", "Scenario"),
    "ScenarioError": ("station.scenario", "ScenarioError"),
    "Station": ("station.builder", "Station"),
    "generate_object": ("station.generators.object_models", "generate_object"),
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        module, attribute = _EXPORTS[name]
        return getattr(importlib.import_module(module), attribute)
    raise AttributeError(f"module 'station' has no attribute '{name}'")


def __dir__() -> list[str]:
    return __all__
