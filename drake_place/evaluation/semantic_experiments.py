"""The paper's semantic experiment, Table VI (Sec. VIII-C): given one object and the placing
areas, rank the areas; AUC per object category, leave-one-object-out.

Protocol. Every (object, area) pair of the semantic dataset is graded by the preference table; an
area is valid for an object when its grade is at least "good" (2), the library's "semantically
correct". A test case is one object's areas; for each object, an SVM (the project's
`SemanticSvm`, balanced class weights) trained on every pair of the *other* objects scores its
areas ("we exhaustively labeled every pair of object and area, and used leave-one-out method for
training and test"; siblings of the same category stay in the training set, as they did in the
paper's 98 objects of 16 categories). Figures are averaged per
object category and the `average` is the mean over categories (the paper's: poly-all 0.90 is the
mean of its 16 columns). The paper reports AUC only; we list R0 and P@5 as well.

Rows: chance, table, size (baselines); each semantic feature group alone with a linear kernel
(BOW, colour, curvature, shape = the paper's "Eigen", Zernike) and all 801 features together;
BOW and all with the quadratic polynomial kernel. A single group holds its object, base, product
and minimum features (4 x its size); the base's height above the ground is in `all` only.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

from drake_place.evaluation import baselines, paper_figures
from drake_place.evaluation.metrics import (
    EvaluateCases,
    MeanOfSummaries,
    MeanRocCurve,
    Summarise,
)
from drake_place.evaluation.results import ExperimentResult, MakeRow
from drake_place.evaluation.splits import LeaveOneObjectOut, Split
from drake_place.evaluation.stability_experiments import KERNEL_PREFIX, ModelFactory
from drake_place.labeling.dataset_build import AtomicSavez
from drake_place.learning.placement_model import SoftSaturate
from drake_place.learning.semantic import SemanticSvm
from drake_place.learning.semantic_data import SemanticFeatures
from station.generators.library import LoadLibrary

SEMANTIC_GROUPS = ("zernike", "bow", "colour", "curvature", "shape")
# (method, kernel) rows of Table VI after the baselines, in the paper's order.
TABLE6_MODELS = (
    ("bow", "linear"),
    ("colour", "linear"),
    ("curvature", "linear"),
    ("shape", "linear"),
    ("zernike", "linear"),
    ("all", "linear"),
    ("bow", "poly"),
    ("all", "poly"),
)
# (dataset_dir, seed, train_objects, train_areas=None) -> (X, grade, object_id, area_id,
# manifest, feature_names).
SemanticLoader = Callable[..., tuple]


def DefaultSemanticLoader(
    dataset_dir: Path,
    seed: int,
    train_objects: Sequence[str] | None = None,
    train_areas: Sequence[str] | None = None,
) -> tuple:
    """`drake_place.learning.semantic_data.SemanticFeatures`: the features with the bag-of-words
    vocabulary learnt on the clouds of `train_objects` and `train_areas` (None: all of them)."""
    return SemanticFeatures(
        dataset_dir, seed=seed, train_objects=train_objects, train_areas=train_areas
    )


def SemanticModelFactory(C: float = 1.0, class_weight: str | None = "balanced") -> ModelFactory:
    """The project's semantic model, `drake_place.learning.semantic.SemanticSvm` (a soft-margin
    SVM on the semantic features, Eq. 13), with balanced class weights as `drake-place train`
    fits it (few areas are correct for an object). The factory's `model` argument is unused."""

    def make(model: str, kernel: str, seed: int):
        return SemanticSvm(kernel=kernel, C=C, class_weight=class_weight, random_state=seed)

    return make


def SemanticGroupColumns(feature_names: Sequence[str]) -> dict[str, np.ndarray]:
    """Column indices of each semantic feature group (by name prefix) and of all features."""
    names = list(feature_names)
    groups = {
        g: np.array([i for i, n in enumerate(names) if n.startswith(f"{g}_")], dtype=int)
        for g in SEMANTIC_GROUPS
    }
    if any(len(v) == 0 for v in groups.values()):
        raise ValueError(f"semantic feature names lack a group of {SEMANTIC_GROUPS}")
    groups["all"] = np.arange(len(names))
    return groups


def BoundedDecisions(estimator, X_train: np.ndarray, X_test: np.ndarray) -> np.ndarray:
    """The fitted estimator's decision values on X_test, softly saturated to their range on
    X_train (as `PlacementModel.SemanticLogPotential`): a pair unlike any in training gets
    little more than the best training score, not an extrapolation, and keeps its order."""
    train = estimator.decision_function(X_train, tasks=None)
    test = estimator.decision_function(X_test, tasks=None)
    return SoftSaturate(test, float(train.min()), float(train.max()))


# Bumped when a fold's scores would change for the same inputs (the model, the bounding, the
# features): the fold cache of an older version is not read.
FOLD_CACHE_VERSION = 2


def DefaultFoldCache(dataset_dir: Path, seed: int, vocabulary: str, *model_lists) -> Path:
    """The folder of Table VI's fold scores for these inputs, beside the dataset:
    `DATASET/experiment_cache/table6_<digest of the spec, seed, vocabulary, models, version>`."""
    manifest = json.loads((Path(dataset_dir) / "manifest.json").read_text())
    key = json.dumps(
        [manifest.get("spec_digest"), seed, vocabulary, [list(m) for m in model_lists]]
        + [FOLD_CACHE_VERSION]
    )
    digest = hashlib.sha256(key.encode()).hexdigest()[:12]
    return Path(dataset_dir) / "experiment_cache" / f"table6_{digest}"


def _FoldFile(cache: Path, scenario: str, split_name: str) -> Path:
    return cache / (re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{scenario}__{split_name}") + ".npz")


def _ReadFold(cache, scenario, split_name, fold_models, n_test) -> dict | None:
    """The cached test scores of one fold per model, or None when not (all) cached."""
    if cache is None:
        return None
    path = _FoldFile(cache, scenario, split_name)
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            out = {(g, k): np.asarray(data[f"{g}__{k}"]) for g, k in fold_models}
    except (OSError, KeyError, ValueError):
        return None
    return out if all(len(v) == n_test for v in out.values()) else None


def _WriteFold(cache, scenario, split_name, fold_models, scores, test) -> None:
    if cache is None:
        return
    arrays = {f"{g}__{k}": scores[(scenario, (g, k))][test] for g, k in fold_models}
    AtomicSavez(_FoldFile(cache, scenario, split_name), **arrays)


def _extents(lo: Sequence[float], hi: Sequence[float]) -> np.ndarray:
    return np.subtract(hi, lo)


def RunTable6(
    dataset_dir: Path,
    seed: int = 0,
    make_model: ModelFactory | None = None,
    load: SemanticLoader | None = None,
    models: Sequence[tuple[str, str]] = TABLE6_MODELS,
    category_models: Sequence[tuple[str, str]] = (("all", "linear"), ("all", "poly")),
    vocabulary: str = "category",
    progress: bool = True,
    area_models: Sequence[tuple[str, str]] = (("all", "poly"),),
    fold_cache: Path | None = None,
) -> ExperimentResult:
    """Table VI: area selection per object category (AUC), leave-one-object-out.

    The bag-of-words vocabulary ("100 cluster centers from FPFH of every point in our training
    set") of a fold is learnt on the areas' clouds and those of the training objects, less
    (`vocabulary`) "object": the test object; "category": every object of the test object's
    category (one k-means per category instead of one per object, a few minutes each, and a
    vocabulary that has seen neither the test object nor its siblings; the SVMs still train on
    the siblings); "all": none (every cloud, the test object's too; unsupervised, but a leak).
    `category_models` are also run leave-one-category-out (every object of the test object's
    category out of training: a new kind of object), and `area_models` leave-one-area-out (every
    pair of the test area out of training, and its cloud out of the vocabulary: an area the
    model has never seen, as every scene's areas are to a deployed model); rows without the
    paper's figures. Every learnt score is bounded to the range of the fold's decision values
    on its training pairs (`BoundedDecisions`), as the scorer bounds the shipped model's.

    Resumable: each fold's test scores are saved in `fold_cache` (default, with the project's
    own model and loader: `DefaultFoldCache`, beside the dataset) as it ends, and a later run
    with the same inputs reads them instead of running the fold again."""
    X, grade, object_id, area_id, manifest, feature_names = (load or DefaultSemanticLoader)(
        Path(dataset_dir), seed, None
    )
    X = np.asarray(X, dtype=float)
    object_id, area_id = np.asarray(object_id), np.asarray(area_id)
    valid = np.asarray(grade) >= 2
    categories_of_object = np.asarray(manifest["categories"])
    row_category = categories_of_object[object_id]
    categories = list(dict.fromkeys(row_category.tolist()))
    columns = SemanticGroupColumns(feature_names)
    library = LoadLibrary()
    kinds = np.asarray(manifest["area_kinds"])[area_id]
    rows: list[dict] = []
    curves = {}

    def add(method: str, kernel: str | None, scores: np.ndarray, scenario: str = "baseline"):
        cases = EvaluateCases(scores, valid, object_id)
        per_category = {}
        for c in categories:
            members = [m for o, m in cases.items() if categories_of_object[o] == c]
            per_category[c] = Summarise(members)
        per_category["average"] = MeanOfSummaries(
            [s for s in per_category.values() if s.n_cases > s.n_without_valid]
        )
        paper_method = method if kernel is None else f"{KERNEL_PREFIX[kernel]}-{method}"
        # The paper's figures stand beside its protocol's rows only.
        paper_table = (
            paper_figures.TABLE6
            if scenario == "baseline" or scenario == ("leave-one-object-out")
            else {}
        )
        for c, summary in per_category.items():
            paper = paper_figures.Lookup(paper_table, paper_method, c)
            rows.append(MakeRow(scenario, method, kernel, "object", c, summary, paper))
        short = {"leave-one-category-out": " (LOCO)", "leave-one-area-out": " (LOAO)"}
        label = paper_method + short.get(scenario, "")
        curves[label] = MeanRocCurve(scores, valid, object_id)

    # Baselines.
    add("chance", None, baselines.ChanceScores(len(valid)))
    add("table", None, baselines.TableScores(kinds))
    size = np.empty(len(valid))
    for i, (o, a) in enumerate(zip(object_id, area_id, strict=True)):
        obj = library.objects[manifest["objects"][o]]
        area = library.areas[manifest["areas"][a]]
        size[i] = baselines.SizeScores(
            _extents(obj.bbox_min, obj.bbox_max), [_extents(area.bbox_min, area.bbox_max)[:2]]
        )[0]
    add("size", None, size)

    # Learned: leave-one-object-out (the paper's), and leave-one-category-out (stricter: no
    # sibling of the test object in training). Each fold's vocabulary without the test clouds.
    y = valid.astype(int)
    features: dict[str, np.ndarray] = {}  # By the vocabulary's held-out key.

    def fold_features(key: str, held_out: np.ndarray) -> np.ndarray:
        if key not in features:
            others = sorted({manifest["objects"][o] for o in object_id[~held_out]})
            features[key] = X if not held_out.any() else load(Path(dataset_dir), seed, others)[0]
        return np.asarray(features[key], dtype=float)

    def area_fold_features(area: int) -> np.ndarray:
        others = [a for i, a in enumerate(manifest["areas"]) if i != area]
        return np.asarray(load(Path(dataset_dir), seed, None, others)[0], dtype=float)

    def vocabulary_fold(test_object: int) -> tuple[str, np.ndarray]:
        if vocabulary == "object":
            return f"object {test_object}", object_id == test_object
        if vocabulary == "category":
            c = str(categories_of_object[test_object])
            return f"category {c}", row_category == c
        if vocabulary == "all":
            return "", np.zeros(len(valid), bool)
        raise ValueError(f"vocabulary {vocabulary!r}: expected object, category or all")

    folds = [("leave-one-object-out", s, models) for s in LeaveOneObjectOut(object_id)]
    for c in categories:
        test = np.flatnonzero(row_category == c)
        split = Split(f"leave out {c}", np.flatnonzero(row_category != c), test)
        folds.append(("leave-one-category-out", split, category_models))
    if area_models:
        for a in np.unique(area_id):
            test = np.flatnonzero(area_id == a)
            split = Split(f"leave out {manifest['areas'][a]}", np.flatnonzero(area_id != a), test)
            folds.append(("leave-one-area-out", split, area_models))
    scores = {(scenario, m): np.zeros(len(valid)) for scenario, _, ms in folds for m in ms}
    if fold_cache is None and make_model is None and load is None:
        fold_cache = DefaultFoldCache(
            Path(dataset_dir), seed, vocabulary, models, category_models, area_models
        )
    make_model = make_model or SemanticModelFactory()
    load = load or DefaultSemanticLoader
    for scenario, split, fold_models in tqdm(folds, desc="table6 folds", disable=not progress):
        if not fold_models or len(np.unique(y[split.train])) < 2:
            continue
        cached = _ReadFold(fold_cache, scenario, split.name, fold_models, len(split.test))
        if cached is not None:
            for model_key, values in cached.items():
                scores[(scenario, model_key)][split.test] = values
            continue
        if scenario == "leave-one-object-out":
            X_fold = fold_features(*vocabulary_fold(int(object_id[split.test][0])))
        elif scenario == "leave-one-category-out":
            c = str(row_category[split.test][0])
            X_fold = fold_features(f"category {c}", row_category == c)
        else:
            X_fold = area_fold_features(int(area_id[split.test][0]))
        for group, kernel in fold_models:
            estimator = make_model("joint", kernel, seed)
            train = X_fold[split.train][:, columns[group]]
            estimator.fit(train, y[split.train], tasks=None)
            scores[(scenario, (group, kernel))][split.test] = BoundedDecisions(
                estimator, train, X_fold[split.test][:, columns[group]]
            )
        _WriteFold(fold_cache, scenario, split.name, fold_models, scores, split.test)
    for (scenario, (group, kernel)), s in scores.items():
        add(group, kernel, s, scenario)
    return ExperimentResult(
        "table6",
        "Table VI: choosing semantically preferred placing areas (AUC)",
        rows,
        curves,
        notes=[
            f"{len(np.unique(object_id))} objects of {len(categories)} categories on "
            f"{len(np.unique(area_id))} areas; an area is valid when its preference grade is at "
            "least good (2).",
            "Leave-one-object-out (the paper's protocol; siblings of the test object stay in "
            "training); leave-one-category-out rows (ours) hold out its whole category; "
            "leave-one-area-out rows (ours) hold out one area (its pairs and its cloud), so each "
            "area is scored by a model that has never seen it. A test pair's features are "
            "clipped into the box of the fold's training features, and its score saturates "
            "softly to the range of the fold's training scores, as the shipped model's do. "
            "`average` is the mean over categories. The paper's 16 "
            "categories are not ours (its headers are illegible in our copy), so only its "
            "averages stand beside ours.",
            "Bag-of-words vocabulary: seeded k-means on the FPFH signatures of the areas and "
            + {
                "object": "the training objects (all but the test object).",
                "category": "the objects of the other categories (so it has seen neither the "
                "test object nor its siblings; the SVMs still train on the siblings).",
                "all": "every object, the test object included.",
            }[vocabulary],
        ],
    )
