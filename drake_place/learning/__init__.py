"""Learning to score placements (Sec. V-B, V-C, VII-C of the paper).

- `svm`: soft-margin SVMs, joint and independent (linear and quadratic kernels), and
  `MakeStabilityModel` (any stability model by name).
- `shared_sparsity`: the shared-sparsity SVM of Eq. 3 (its program is in
  `optimization.shared_sparsity_program`).
- `semantic`: the semantic-preference SVM of Eq. 11-13; `semantic_data`: the 801 semantic
  features of a semantic dataset's pairs (clouds cached on disk, vocabulary per training fold).
- `placement_model`: `PlacementModel` (stability AND preference), its versioned file,
  `LoadPlacementModel`, `DefaultModelPath`; `model_file`: the file format (no pickle).
- `forms`: the stored form of every model (linear / quadratic forms on standardised features).
- `training`: `TrainPlacementModel`, what `drake-place train` runs.

The placement-model names are imported on first use (they pull in the cloud features).
"""

import importlib

from drake_place.learning.shared_sparsity import SharedSparsitySvm
from drake_place.learning.svm import (
    KERNELS,
    MODELS,
    IndependentSvms,
    JointSvm,
    MakeStabilityModel,
    PlacementSvmBase,
)

_LAZY = {
    "PlacementModel": "drake_place.learning.placement_model",
    "LoadPlacementModel": "drake_place.learning.placement_model",
    "DefaultModelPath": "drake_place.learning.placement_model",
    "SemanticSvm": "drake_place.learning.semantic",
    "SemanticFeatures": "drake_place.learning.semantic_data",
    "ModelFileError": "drake_place.learning.model_file",
    "CloudSeed": "drake_place.learning.semantic_data",
    "ModelCloud": "drake_place.learning.semantic_data",
}

__all__ = [
    "KERNELS",
    "MODELS",
    "IndependentSvms",
    "JointSvm",
    "MakeStabilityModel",
    "PlacementSvmBase",
    "SharedSparsitySvm",
    *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'drake_place.learning' has no attribute '{name}'")
