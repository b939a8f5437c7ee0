"""`PlacementModel`: what a placement scorer loads: stability AND semantic preference.

The stability model (any of `svm` / `shared_sparsity`, with its scaler) scores a candidate's
stability features: log psi_s = its decision value (voting over the training tasks, as for a
new object and area). The semantic model (`SemanticSvm` with its FPFH vocabulary) scores the
(object, base) pair's semantic features: log psi_p, softly bounded to the range of its values
on the training pairs (`SoftSaturate`). Each may be calibrated (Platt scaling,
`calibration.py`) into a log-probability. A placement must be stable and preferred,
so the total log-potential is their sum (Eq. 6-9). Saved to one versioned `.npz` (see
`model_file`; no pickle). `DefaultModelPath()` is the shipped model (`drake_place/models/`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drake_place.cloud import Cloud
from drake_place.features.semantic_features import FPFH_SIZE, FpfhVocabulary
from drake_place.learning.calibration import CalibratedLogPotential
from drake_place.learning.model_file import ModelFileError, ReadModelFile, WriteModelFile
from drake_place.learning.semantic import SemanticSvm
from drake_place.learning.semantic_data import SemanticParams
from drake_place.learning.shared_sparsity import SharedSparsitySvm
from drake_place.learning.svm import IndependentSvms, JointSvm, PlacementSvmBase

FORMAT = "drake-place-placement-model"
VERSION = 1

_CLASSES: dict[str, type[PlacementSvmBase]] = {
    cls.__name__: cls for cls in (JointSvm, IndependentSvms, SharedSparsitySvm, SemanticSvm)
}


# Beyond [low, high], a value approaches the bound + this fraction of (high - low).
SATURATION_MARGIN = 0.1


def SoftSaturate(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """`values` inside [low, high] unchanged; beyond, bounded within a margin m
    (SATURATION_MARGIN of the range) of it by high + m x / (1 + x), x = (value - high) / m (and
    symmetrically below low). Strictly increasing (a hard clip ties every value beyond the
    bound, so their order is lost) and continuous with slope 1 at the bounds."""
    values = np.asarray(values, dtype=np.float64)
    margin = max(SATURATION_MARGIN * (high - low), 1e-9)
    above = np.maximum(values - high, 0.0) / margin
    below = np.maximum(low - values, 0.0) / margin
    inside = np.clip(values, low, high)
    return inside + margin * (above / (1.0 + above) - below / (1.0 + below))


def DefaultModelPath() -> Path:
    """The shipped default model (made by `make default-model`; see drake_place/models)."""
    return Path(__file__).resolve().parent.parent / "models" / "default_model.npz"


@dataclass
class PlacementModel:
    """A fitted stability model and (optionally) a fitted semantic model with its vocabulary.

    Without a semantic model the semantic log-potential is 0 (stability alone)."""

    stability: PlacementSvmBase
    stability_feature_names: list[str]
    stability_feature_kind: str = "single"  # "single" (145) or "multi" (178).
    semantic: SemanticSvm | None = None
    vocabulary: FpfhVocabulary | None = None
    semantic_params: SemanticParams = field(default_factory=SemanticParams)
    semantic_feature_names: list[str] = field(default_factory=list)
    metadata: dict[str, Any] = field(default_factory=dict)  # How it was trained (JSON).
    # [min, max] of the semantic decision values on the training pairs: log psi_p is softly
    # saturated to it (`SoftSaturate`), so an (object, base) pair unlike any in training gets
    # little more than the best score seen, not an extrapolation of the kernel, while pairs
    # beyond the range keep their order (None: unbounded, as files before issue 21).
    semantic_range: tuple[float, float] | None = None
    # Platt scaling (a, b) of each model's decision values f (`calibration`): log psi =
    # log sigma(a f + b), a log-probability; None: the raw decision value (the paper's sum).
    stability_calibration: tuple[float, float] | None = None
    semantic_calibration: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        n = self.stability.n_features_in_
        if len(self.stability_feature_names) != n:
            raise ValueError(
                f"PlacementModel: {len(self.stability_feature_names)} stability feature names "
                f"for a model of {n} features"
            )
        if (self.semantic is None) != (self.vocabulary is None):
            raise ValueError("PlacementModel: a semantic model needs its vocabulary, and back")

    # ---- Scoring. ----

    def StabilityLogPotential(self, stability_features: np.ndarray) -> np.ndarray:
        """log psi_s (n,) of candidates' stability features (n, D) or (D,)."""
        X = np.atleast_2d(np.asarray(stability_features, dtype=np.float64))
        values = self.stability.decision_function(X)
        if self.stability_calibration is not None:
            values = CalibratedLogPotential(values, self.stability_calibration)
        return values

    def SemanticLogPotential(self, semantic_features: np.ndarray) -> np.ndarray:
        """log psi_p (n,) of (object, base) semantic features (n, 801) or (801,); 0 without a
        semantic model."""
        X = np.atleast_2d(np.asarray(semantic_features, dtype=np.float64))
        if self.semantic is None:
            return np.zeros(len(X))
        values = self.semantic.decision_function(X)
        if self.semantic_range is not None:
            values = SoftSaturate(values, *self.semantic_range)
        if self.semantic_calibration is not None:
            values = CalibratedLogPotential(values, self.semantic_calibration)
        return values

    @property
    def calibrated(self) -> bool:
        return self.stability_calibration is not None or self.semantic_calibration is not None

    def Uncalibrated(self) -> PlacementModel:
        """This model with raw decision values as log-potentials (the paper's sum)."""
        return dataclasses.replace(self, stability_calibration=None, semantic_calibration=None)

    def Score(
        self, stability_features: np.ndarray, semantic_features: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(log psi_s, log psi_p, total = their sum), each (n,), of n candidates. The semantic
        features are one row (801,) for candidates of one (object, base) pair, or one per
        candidate (n, 801); None (or no semantic model) gives log psi_p = 0."""
        stability = self.StabilityLogPotential(stability_features)
        if semantic_features is None:
            semantic = np.zeros_like(stability)
        else:
            semantic = self.SemanticLogPotential(semantic_features)
            if len(semantic) == 1:
                semantic = np.full_like(stability, semantic[0])
            elif len(semantic) != len(stability):
                raise ValueError(
                    f"Score: {len(semantic)} semantic rows for {len(stability)} candidates"
                )
        return stability, semantic, stability + semantic

    def SemanticFeatures(
        self, object_cloud: Cloud, base_cloud: Cloud, *, base_is_area: bool = True
    ) -> np.ndarray:
        """The semantic features (801,) of an object cloud (any frame) on a base cloud (in W)
        with this model's vocabulary."""
        if self.vocabulary is None:
            raise ValueError("PlacementModel: no semantic model (trained without --semantic)")
        extractor = self.semantic_params.Extractor(self.vocabulary)
        return extractor.Compute(object_cloud, base_cloud, base_is_area=base_is_area)

    # ---- Files. ----

    def Save(self, path: Path) -> Path:
        """Writes the model to `path` (.npz, format FORMAT version VERSION)."""
        stability_header, arrays = self.stability.ExportArrays("stability/")
        header: dict[str, Any] = {
            "format": FORMAT,
            "version": VERSION,
            "stability": stability_header,
            "stability_feature_kind": self.stability_feature_kind,
            "stability_feature_names": list(self.stability_feature_names),
            "semantic": None,
            "semantic_params": dataclasses.asdict(self.semantic_params),
            "semantic_feature_names": list(self.semantic_feature_names),
            "metadata": self.metadata,
            "semantic_range": _Pair(self.semantic_range),
            "stability_calibration": _Pair(self.stability_calibration),
            "semantic_calibration": _Pair(self.semantic_calibration),
        }
        if self.semantic is not None:
            semantic_header, semantic_arrays = self.semantic.ExportArrays("semantic/")
            header["semantic"] = semantic_header
            header["vocabulary"] = self.vocabulary.get_params()
            arrays |= semantic_arrays
            arrays["vocabulary/cluster_centers"] = self.vocabulary.cluster_centers_
        return WriteModelFile(path, header, arrays)


def _Pair(values: tuple[float, float] | None) -> list[float] | None:
    return None if values is None else [float(v) for v in values]


def _ReadPair(values) -> tuple[float, float] | None:
    return None if values is None else (float(values[0]), float(values[1]))


def _Import(header: dict[str, Any], arrays: dict, prefix: str, path: Path) -> PlacementSvmBase:
    cls = _CLASSES.get(header.get("class"))
    if cls is None:
        raise ModelFileError(f"{path}: unknown model class '{header.get('class')}'")
    return cls.ImportArrays(header, arrays, prefix)


def LoadPlacementModel(path: Path) -> PlacementModel:
    """The model saved at `path`; ModelFileError (naming the file, the version found and the
    one expected) for a file of another format or version."""
    path = Path(path)
    header, arrays = ReadModelFile(path, FORMAT, VERSION)
    try:
        stability = _Import(header["stability"], arrays, "stability/", path)
        semantic = vocabulary = None
        if header.get("semantic") is not None:
            semantic = _Import(header["semantic"], arrays, "semantic/", path)
            vocabulary = FpfhVocabulary(**header["vocabulary"])
            vocabulary.cluster_centers_ = np.asarray(arrays["vocabulary/cluster_centers"])
            vocabulary.n_features_in_ = FPFH_SIZE
        return PlacementModel(
            stability=stability,
            stability_feature_names=header["stability_feature_names"],
            stability_feature_kind=header["stability_feature_kind"],
            semantic=semantic,
            vocabulary=vocabulary,
            semantic_params=SemanticParams(**header["semantic_params"]),
            semantic_feature_names=header["semantic_feature_names"],
            metadata=header.get("metadata", {}),
            semantic_range=_ReadPair(header.get("semantic_range")),
            stability_calibration=_ReadPair(header.get("stability_calibration")),
            semantic_calibration=_ReadPair(header.get("semantic_calibration")),
        )
    except (KeyError, TypeError) as e:
        raise ModelFileError(f"{path}: incomplete {FORMAT} version {VERSION} ({e})") from e
