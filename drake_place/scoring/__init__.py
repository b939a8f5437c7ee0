"""Scoring candidate placements with the learnt model: the PlacementScorer system."""
