"""Features of candidate placements: stability (per candidate) and semantic (per object and base).

- `stability_features`: the paper's 145 single-object and 178 multi-object stability features,
  vectorised over many candidates of one object (`ComputeStabilityFeatures`).
- `stability_definitions`: the parts of their definitions the fast path and the reference share.
- `naive_stability_features`: a direct per-candidate k-d-tree reference of the same definitions.
- `zernike`: 3D Zernike descriptors (Novotni and Klein 2003) of a point cloud, in NumPy.
- `semantic_features`: the 801 semantic features and the FPFH bag-of-words vocabulary.
"""

from drake_place import LazyExports

# Public name -> (module, attribute), imported on first use.
_EXPORTS = {
    "ComputeStabilityFeatures": (
        "drake_place.features.stability_features",
        "ComputeStabilityFeatures",
    ),
    "GroupSizes": ("drake_place.features.semantic_features", "GroupSizes"),
    "SemanticFeatureExtractor": (
        "drake_place.features.semantic_features",
        "SemanticFeatureExtractor",
    ),
    "SemanticFeatureNames": ("drake_place.features.semantic_features", "feature_names"),
    "StabilityFeatureNames": ("drake_place.features.stability_features", "feature_names"),
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = LazyExports(__name__, _EXPORTS)
