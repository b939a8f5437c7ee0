"""drake-place: learning to place new objects in a scene (Jiang, Lim, Zheng and Saxena, IJRR
2012), on Drake.

The public API (docs/api.md) is what this package and its stage packages export in `__all__`:

- here, what a user composes: the `PlacementScorer`, `PlacementVerifier` and
  `PlacementPlanner` systems, `AddPerceptionSystem`, `PlaceObjects` (over clouds or model
  files), the model loader, `MakeStation`, `LoadScenario`, `PipelineConfig`, `BuildPipeline`
  and `RunScenario`;
- in `drake_place.perception`, `.candidates`, `.features`, `.scoring`, `.learning` and
  `.visualization`, each stage's building blocks; `station` and `optimization` export theirs.

Every name is imported on first use, so `import drake_place` stays quick.
"""

import importlib

# Public name -> (module, attribute) it comes from.
_EXPORTS = {
    "AddPerceptionSystem": ("drake_place.perception.perception_system", "AddPerceptionSystem"),
    "BuildPipeline": ("drake_place.pipeline.diagram", "BuildPipeline"),
    "CameraView": ("drake_place.perception.perception_system", "CameraView"),
    "CameraViewOfSensor": ("drake_place.perception.perception_system", "CameraViewOfSensor"),
    "LabelSegmentMap": ("drake_place.perception.segmentation", "LabelSegmentMap"),
    "DefaultModelPath": ("drake_place.learning.placement_model", "DefaultModelPath"),
    "LoadPipelineConfig": ("drake_place.pipeline.config", "LoadPipelineConfig"),
    "LoadPlacementModel": ("drake_place.learning.placement_model", "LoadPlacementModel"),
    "LoadScenario": ("station.scenario", "LoadScenario"),
    "MakeStation": ("station.builder", "MakeStation"),
    "PerceivedScene": ("drake_place.perception.perception_system", "PerceivedScene"),
    "PerceptionSystem": ("drake_place.perception.perception_system", "PerceptionSystem"),
    "PipelineConfig": ("drake_place.pipeline.config", "PipelineConfig"),
    "PlaceObjects": ("drake_place.pipeline.placing", "PlaceObjects"),
    "PlacementPlanner": ("optimization.placement_planner_system", "PlacementPlanner"),
    "PlacementScorer": ("drake_place.scoring.placement_scorer", "PlacementScorer"),
    "PlacementVerifier": ("drake_place.scoring.placement_verification", "PlacementVerifier"),
    "RunScenario": ("drake_place.pipeline.run", "RunScenario"),
    "ScorerConfig": ("drake_place.scoring.placement_scorer", "ScorerConfig"),
    "SegmentName": ("drake_place.perception.segmentation", "SegmentName"),
    "StationCameraView": ("drake_place.perception.perception_system", "StationCameraView"),
    "VerificationConfig": ("drake_place.scoring.placement_verification", "VerificationConfig"),
}

__all__ = sorted(_EXPORTS)


def LazyExports(package: str, exports: dict[str, tuple[str, str]]):
    """`(__getattr__, __dir__)` for a package whose public names (`exports`: name -> (module,
    attribute)) are imported on first use (PEP 562)."""

    def getattr_(name: str):
        if name in exports:
            module, attribute = exports[name]
            return getattr(importlib.import_module(module), attribute)
        raise AttributeError(f"module '{package}' has no attribute '{name}'")

    def dir_() -> list[str]:
        return sorted(exports)

    return getattr_, dir_


__getattr__, __dir__ = LazyExports(__name__, _EXPORTS)
