"""Training a `PlacementModel` from built datasets (what `drake-place train` calls).

`ResolveDataset` turns a dataset folder, or a spec name / YAML (built first, resumably, into
`out/datasets/<name>`), into a dataset folder. `TrainPlacementModel` fits the stability model on
a stability dataset (tasks = its (object, area) pairs) and the semantic model on a semantic
dataset (labels: semantically correct, grade >= 2), and returns the model and a summary.
Everything random is seeded by `seed`: the same datasets and seed give the same model file.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from drake_place.labeling.dataset_build import BuildDataset, DatasetError, LoadDataset
from drake_place.labeling.dataset_spec import DatasetSpecError, LoadDatasetSpec
from drake_place.learning.calibration import HeldOutDecisions, PlattScaling
from drake_place.learning.placement_model import PlacementModel
from drake_place.learning.semantic import SemanticSvm
from drake_place.learning.semantic_data import LoadSemanticData
from drake_place.learning.svm import MakeStabilityModel

# The hyper-parameters `drake-place train` uses unless told otherwise (see drake_place/models).
DEFAULT_C = 1.0
DEFAULT_LAMBDA_S = 1.0
DEFAULT_LAMBDA_B = 10.0
DEFAULT_SEMANTIC_C = 1.0
DEFAULT_SEMANTIC_KERNEL = "poly"


class TrainingError(ValueError):
    """Training input that cannot be used; the message names it."""


@dataclass
class TrainingOptions:
    model: str = "shared"  # "joint", "independent" or "shared".
    kernel: str = "linear"  # "linear" or "poly" (quadratic).
    seed: int = 0  # Seeds every random choice.
    C: float = DEFAULT_C  # Slack penalty of the stability SVM.
    lambda_s: float = DEFAULT_LAMBDA_S  # Shared-sparsity: weight of ||S||_{1,1}.
    lambda_b: float = DEFAULT_LAMBDA_B  # Shared-sparsity: weight of ||B||_{1,inf}.
    class_weight: str | None = None  # None or "balanced" (stability model).
    max_rows_per_task: int | None = None  # Shared-sparsity: rows per task (None: all).
    rows: str = "all"  # Training rows of the stability dataset: "all", or "train" (half 0).
    semantic_kernel: str = DEFAULT_SEMANTIC_KERNEL  # Kernel of the semantic SVM.
    semantic_C: float = DEFAULT_SEMANTIC_C  # Slack penalty of the semantic SVM.
    semantic_class_weight: str | None = "balanced"  # Few pairs are correct: balance them.
    # Held out of the stability training (NENO): every pair whose object is of one of these
    # categories, or whose area is one of these area models.
    held_out_categories: tuple[str, ...] = ()
    held_out_areas: tuple[str, ...] = ()
    # Platt-scale both models into log-probabilities (`calibration.py`) on held-out decision
    # values: the stability model's of unseen (object, area) pairs, the semantic model's of
    # unseen areas, `calibration_folds` GroupKFold folds each.
    calibrate: bool = False
    calibration_folds: int = 5
    # The semantic model also learns from this many perceived views of every pair (each
    # object and area as a scene's cameras see it; semantic_data, perception.asset_views).
    semantic_perceived_views: int = 0


@dataclass
class TrainingSummary:
    stability_rows: int
    stability_positive: int
    stability_tasks: int
    stability_seconds: float
    stability_train_accuracy: float
    semantic_rows: int = 0
    semantic_positive: int = 0
    semantic_seconds: float = 0.0  # Fitting only.
    semantic_features_seconds: float = 0.0  # Clouds (cached after the first run) + features.
    semantic_train_accuracy: float | None = None
    options: dict[str, Any] = field(default_factory=dict)


def ResolveDataset(
    spec_or_dataset: str | Path,
    *,
    out_root: Path = Path("out"),
    placements_per_pair: int | None = None,
    workers: int = 1,
    progress: bool = True,
) -> Path:
    """A built dataset folder: `spec_or_dataset` itself when it is one, else the spec of that
    name or YAML built (or resumed) into out_root/datasets/<name>[_<placements_per_pair>]."""
    path = Path(spec_or_dataset)
    if path.is_dir():
        if not (path / "manifest.json").is_file():
            raise TrainingError(f"{path}: a folder without manifest.json (not a dataset)")
        return path
    try:
        spec = LoadDatasetSpec(str(spec_or_dataset))
    except DatasetSpecError as e:
        raise TrainingError(f"{e} (and no dataset folder of that name)") from e
    name = spec.name or Path(str(spec_or_dataset)).stem
    if placements_per_pair is not None and spec.kind == "stability":
        if placements_per_pair < 2:
            raise TrainingError(f"--placements-per-pair {placements_per_pair}: expected >= 2")
        spec = dataclasses.replace(spec, placements_per_pair=placements_per_pair)
        name = f"{name}_{placements_per_pair}"
    out = Path(out_root) / "datasets" / name
    try:
        BuildDataset(spec, out, workers=workers, progress=progress)
    except DatasetError as e:
        raise TrainingError(str(e)) from e
    return out


def _Pairs(manifest: dict, pair_ids=None) -> list[str]:
    pairs = manifest["pairs"]
    ids = range(len(pairs)) if pair_ids is None else sorted(int(i) for i in pair_ids)
    return [f"{pairs[i]['object']}/{pairs[i]['area']}" for i in ids]


def HeldOutRows(arrays: dict, manifest: dict, options: TrainingOptions) -> np.ndarray:
    """The rows whose pair has neither a held-out category nor a held-out area."""
    category_of = dict(zip(manifest["objects"], manifest["categories"], strict=True))
    held_out_pairs = [
        i
        for i, p in enumerate(manifest["pairs"])
        if category_of[p["object"]] in options.held_out_categories
        or p["area"] in options.held_out_areas
    ]
    return ~np.isin(arrays["pair_id"], held_out_pairs)


def TrainPlacementModel(
    stability_dir: Path,
    semantic_dir: Path | None,
    options: TrainingOptions | None = None,
    *,
    progress: bool = True,
) -> tuple[PlacementModel, TrainingSummary]:
    """Fits the stability model (and the semantic one when `semantic_dir` is given)."""
    options = options or TrainingOptions()
    if semantic_dir is not None and (options.held_out_categories or options.held_out_areas):
        raise TrainingError(
            "held-out categories or areas apply to the stability rows only: train a held-out "
            "(NENO) model without a semantic dataset"
        )
    if options.rows not in ("all", "train"):
        raise TrainingError(f"rows '{options.rows}': expected all or train")
    steps = tqdm(total=4 if semantic_dir is not None else 2, desc="train", disable=not progress)
    # Load the stability dataset.
    try:
        manifest, arrays = LoadDataset(stability_dir)
    except DatasetError as e:
        raise TrainingError(str(e)) from e
    if manifest["spec"]["kind"] != "stability":
        raise TrainingError(
            f"{stability_dir}: a {manifest['spec']['kind']} dataset, expected a "
            "stability dataset (with placements and features)"
        )
    rows = np.ones(len(arrays["label"]), dtype=bool)
    if options.rows == "train":
        rows = arrays["half"] == 0
    rows &= HeldOutRows(arrays, manifest, options)
    if not rows.any():
        raise TrainingError(f"{stability_dir}: no rows left once the held-out pairs are removed")
    X, y, tasks = arrays["features"][rows], arrays["label"][rows], arrays["pair_id"][rows]
    steps.update()
    # Fit the stability model.
    params: dict[str, Any] = {"C": options.C, "class_weight": options.class_weight}
    if options.model == "shared":
        params |= {
            "lambda_s": options.lambda_s,
            "lambda_b": options.lambda_b,
            "max_rows_per_task": options.max_rows_per_task,
        }
    try:
        stability = MakeStabilityModel(
            options.model, options.kernel, random_state=options.seed, **params
        )
        start = time.perf_counter()
        stability.fit(X, y, tasks=tasks)
        stability_seconds = time.perf_counter() - start
    except ValueError as e:
        raise TrainingError(f"{stability_dir}: {e}") from e
    steps.update()
    summary = TrainingSummary(
        stability_rows=int(len(y)),
        stability_positive=int(y.sum()),
        stability_tasks=int(len(np.unique(tasks))),
        stability_seconds=stability_seconds,
        stability_train_accuracy=float(stability.score(X, y, tasks=tasks)),
        options=dataclasses.asdict(options),
    )
    stability_calibration = None
    if options.calibrate:
        stability_calibration = _CalibrateStability(options, params, X, y, tasks, stability_dir)
    metadata: dict[str, Any] = {
        "options": dataclasses.asdict(options),
        "stability_dataset": {
            "name": manifest["spec"]["name"],
            "spec_digest": manifest["spec_digest"],
            "rows": int(len(y)),
            "tasks": _Pairs(manifest, np.unique(tasks)),
        },
    }
    model = PlacementModel(
        stability=stability,
        stability_feature_names=list(manifest["feature_names"]),
        stability_feature_kind=manifest["spec"]["feature_kind"],
        metadata=metadata,
        stability_calibration=stability_calibration,
    )
    if semantic_dir is None:
        steps.close()
        return model, summary
    # Semantic features of the semantic dataset's pairs (clouds cached next to it).
    start = time.perf_counter()
    try:
        data = LoadSemanticData(
            semantic_dir,
            seed=options.seed,
            progress=progress,
            perceived_views=options.semantic_perceived_views,
        )
    except (DatasetError, ValueError) as e:
        raise TrainingError(f"{semantic_dir}: {e}") from e
    summary.semantic_features_seconds = time.perf_counter() - start
    steps.update()
    # Fit the semantic model.
    semantic = SemanticSvm(
        kernel=options.semantic_kernel,
        C=options.semantic_C,
        class_weight=options.semantic_class_weight,
        random_state=options.seed,
    )
    start = time.perf_counter()
    try:
        semantic.fit(data.X, data.correct)
    except ValueError as e:
        raise TrainingError(f"{semantic_dir}: {e}") from e
    summary.semantic_seconds = time.perf_counter() - start
    summary.semantic_rows = int(len(data.X))
    summary.semantic_positive = int(data.correct.sum())
    summary.semantic_train_accuracy = float(semantic.score(data.X, data.correct))
    steps.update()
    steps.close()
    metadata["semantic_dataset"] = {
        "name": data.manifest["spec"]["name"],
        "spec_digest": data.manifest["spec_digest"],
        "rows": int(len(data.X)),
        "perceived_views": options.semantic_perceived_views,
    }
    model.semantic = semantic
    training_scores = semantic.decision_function(data.X)
    model.semantic_range = (float(training_scores.min()), float(training_scores.max()))
    if options.calibrate:
        model.semantic_calibration = _CalibrateSemantic(options, data, semantic_dir)
    model.vocabulary = data.vocabulary
    model.semantic_params = data.params
    model.semantic_feature_names = list(data.feature_names)
    return model, summary


def _CalibrateStability(options, params, X, y, tasks, stability_dir) -> tuple[float, float]:
    """Platt scaling of the stability model on the decision values of (object, area) pairs it
    did not see (scored by the training tasks' vote, as a scene's pairs are)."""

    def fit_and_decide(train, test):
        fold = MakeStabilityModel(
            options.model, options.kernel, random_state=options.seed, **params
        )
        fold.fit(X[train], y[train], tasks=tasks[train])
        return fold.decision_function(X[test], tasks=None)

    try:
        held_out = HeldOutDecisions(fit_and_decide, tasks, options.calibration_folds)
        return PlattScaling(held_out, y)
    except ValueError as e:
        raise TrainingError(f"{stability_dir}: calibration: {e}") from e


def _CalibrateSemantic(options, data, semantic_dir) -> tuple[float, float]:
    """Platt scaling of the semantic model on the decision values of areas it did not see,
    each bounded to its fold's training range (as the shipped model bounds them)."""

    def fit_and_decide(train, test):
        fold = SemanticSvm(
            kernel=options.semantic_kernel,
            C=options.semantic_C,
            class_weight=options.semantic_class_weight,
            random_state=options.seed,
        ).fit(data.X[train], data.correct[train])
        seen = fold.decision_function(data.X[train])
        return np.clip(fold.decision_function(data.X[test]), seen.min(), seen.max())

    try:
        held_out = HeldOutDecisions(fit_and_decide, data.area_id, options.calibration_folds)
        return PlattScaling(held_out, data.correct)
    except ValueError as e:
        raise TrainingError(f"{semantic_dir}: calibration: {e}") from e
