"""Meshcat views of each pipeline stage, stepping through them, and offline HTML recordings."""

from drake_place.visualization.offline_html import (
    OfflineHtml,
    RemoteReferences,
    WriteOfflineHtml,
)
from drake_place.visualization.stage_views import (
    STAGES,
    CandidateView,
    ClearStage,
    PaletteColour,
    ScoreColours,
    SetStageVisible,
    ShowCandidates,
    ShowPlan,
    ShowSegmentedClouds,
    ShowTrajectory,
    StagePath,
)
from drake_place.visualization.step_through import NEXT_STAGE, ClickButton, StepThrough

__all__ = [
    "NEXT_STAGE",
    "STAGES",
    "CandidateView",
    "ClearStage",
    "ClickButton",
    "OfflineHtml",
    "PaletteColour",
    "RemoteReferences",
    "ScoreColours",
    "SetStageVisible",
    "ShowCandidates",
    "ShowPlan",
    "ShowSegmentedClouds",
    "ShowTrajectory",
    "StagePath",
    "StepThrough",
    "WriteOfflineHtml",
]

from drake_place import LazyExports  # noqa: E402

# Imported on first use: Meshcat sessions and the scene viewer pull in the station.
_LAZY = {
    "StartMeshcat": ("drake_place.visualization.meshcat_session", "StartMeshcat"),
    "LoadUserScenario": ("drake_place.visualization.scene_view", "LoadUserScenario"),
    "WriteStaticHtml": ("drake_place.visualization.scene_view", "WriteStaticHtml"),
}
__all__ += sorted(_LAZY)
__getattr__, _ = LazyExports(__name__, _LAZY)
