"""Scoring candidate placements with the learnt model: the PlacementScorer system."""

from drake_place import LazyExports

# Public name -> (module, attribute), imported on first use.
_EXPORTS = {
    "AreaCloud": ("drake_place.scoring.scene_candidates", "AreaCloud"),
    "AreaOutline": ("drake_place.scoring.scene_candidates", "AreaOutline"),
    "LoadPlacementModelForUser": ("drake_place.scoring.model_loading", "LoadPlacementModelForUser"),
    "ObjectCloud": ("drake_place.scoring.scene_candidates", "ObjectCloud"),
    "ObjectFromModelCloud": ("drake_place.scoring.scene_candidates", "ObjectFromModelCloud"),
    "PlacementScorer": ("drake_place.scoring.placement_scorer", "PlacementScorer"),
    "PlacementVerifier": ("drake_place.scoring.placement_verification", "PlacementVerifier"),
    "SEMANTIC_CLIP": ("drake_place.scoring.potentials", "SEMANTIC_CLIP"),
    "ScorePlacements": ("drake_place.scoring.placement_scorer", "ScorePlacements"),
    "ScorerConfig": ("drake_place.scoring.placement_scorer", "ScorerConfig"),
    "ScoringReport": ("drake_place.scoring.placement_scorer", "ScoringReport"),
    "TopPlacements": ("drake_place.scoring.placement_scorer", "TopPlacements"),
    "VerificationConfig": ("drake_place.scoring.placement_verification", "VerificationConfig"),
    "VerificationReport": ("drake_place.scoring.placement_verification", "VerificationReport"),
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = LazyExports(__name__, _EXPORTS)
