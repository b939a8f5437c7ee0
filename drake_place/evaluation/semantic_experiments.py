"""The paper's semantic experiment, Table VI (Sec. VIII-C): given one object and the placing
areas, rank the areas; AUC per object category, leave-one-object-out.

Protocol. Every (object, area) pair of the semantic dataset is graded by the preference table; an
area is valid for an object when its grade is at least "good" (2), the library's "semantically
correct". A test case is one object's areas; for each object, an SVM trained on every pair of the
*other* objects scores its areas ("we exhaustively labeled every pair of object and area, and
used leave-one-out method for training and test"; siblings of the same category stay in the
training set, as they did in the paper's 98 objects of 16 categories). Figures are averaged per
object category and the `average` is the mean over categories (the paper's: poly-all 0.90 is the
mean of its 16 columns). The paper reports AUC only; we list R0 and P@5 as well.

Rows: chance, table, size (baselines); each semantic feature group alone with a linear kernel
(BOW, colour, curvature, shape = the paper's "Eigen", Zernike) and all 801 features together;
BOW and all with the quadratic polynomial kernel. A single group holds its object, base, product
and minimum features (4 x its size); the base's height above the ground is in `all` only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from drake_place.evaluation import baselines, paper_figures
from drake_place.evaluation.metrics import (
    EvaluateCases,
    MeanOfSummaries,
    MeanRocCurve,
    Summarise,
)
from drake_place.evaluation.results import ExperimentResult, MakeRow
from drake_place.evaluation.splits import LeaveOneObjectOut
from drake_place.evaluation.stability_experiments import (
    KERNEL_PREFIX,
    LearningModelFactory,
    ModelFactory,
)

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
SemanticLoader = Callable[[Path, int], tuple]


def DefaultSemanticLoader(dataset_dir: Path, seed: int) -> tuple:
    """`drake_place.learning.semantic_data.SemanticFeatures(dataset_dir, seed=seed)`: (X, grade,
    object_id, area_id, manifest, feature_names)."""
    from drake_place.learning.semantic_data import SemanticFeatures

    return SemanticFeatures(dataset_dir, seed=seed)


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


def _extents(lo: Sequence[float], hi: Sequence[float]) -> np.ndarray:
    return np.subtract(hi, lo)


def RunTable6(
    dataset_dir: Path,
    seed: int = 0,
    make_model: ModelFactory | None = None,
    load: SemanticLoader | None = None,
    models: Sequence[tuple[str, str]] = TABLE6_MODELS,
    progress: bool = True,
) -> ExperimentResult:
    """Table VI: area selection per object category (AUC), leave-one-object-out."""
    from tqdm import tqdm

    from station.library import LoadLibrary

    make_model = make_model or LearningModelFactory()
    load = load or DefaultSemanticLoader
    X, grade, object_id, area_id, manifest, feature_names = load(Path(dataset_dir), seed)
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

    def add(method: str, kernel: str | None, scores: np.ndarray) -> None:
        cases = EvaluateCases(scores, valid, object_id)
        per_category = {}
        for c in categories:
            members = [m for o, m in cases.items() if categories_of_object[o] == c]
            per_category[c] = Summarise(members)
        per_category["average"] = MeanOfSummaries(
            [s for s in per_category.values() if s.n_cases > s.n_without_valid]
        )
        paper_method = method if kernel is None else f"{KERNEL_PREFIX[kernel]}-{method}"
        scenario = "baseline" if kernel is None else "leave-one-object-out"
        for c, summary in per_category.items():
            paper = paper_figures.Lookup(paper_figures.TABLE6, paper_method, c)
            rows.append(MakeRow(scenario, method, kernel, "object", c, summary, paper))
        curves[paper_method] = MeanRocCurve(scores, valid, object_id)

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

    # Learned, leave-one-object-out.
    splits = LeaveOneObjectOut(object_id, manifest["objects"])
    y = valid.astype(int)
    for group, kernel in models:
        scores = np.zeros(len(valid))
        for split in tqdm(
            splits, desc=f"table6 {group} {kernel}", disable=not progress, leave=False
        ):
            if len(np.unique(y[split.train])) < 2:
                continue
            estimator = make_model("joint", kernel, seed)
            estimator.fit(X[split.train][:, columns[group]], y[split.train], tasks=None)
            scores[split.test] = estimator.decision_function(
                X[split.test][:, columns[group]], tasks=None
            )
        add(group, kernel, scores)
    return ExperimentResult(
        "table6",
        "Table VI: choosing semantically preferred placing areas (AUC)",
        rows,
        curves,
        notes=[
            f"{len(np.unique(object_id))} objects of {len(categories)} categories on "
            f"{len(np.unique(area_id))} areas; an area is valid when its preference grade is at "
            "least good (2).",
            "Leave-one-object-out; `average` is the mean over categories. The paper's 16 "
            "categories are not ours (its headers are illegible in our copy), so only its "
            "averages stand beside ours.",
            "The bag-of-words vocabulary comes from `SemanticFeatures` (seeded k-means).",
        ],
    )
