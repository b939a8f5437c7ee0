"""The paper's stability experiments on our simulation-labelled datasets: Table I (feature
ablation, SESO), Table II (baselines, SESO, NENO with joint, independent and shared-sparsity
SVMs; object-wise and area-wise) and Table V (raw noisy clouds, leave-one-object-out).

Valid placements. A candidate is valid when its `label` is positive: stable in the rigid-body
test AND preferred (settled within 15 degrees of one of the object's preferred orientations for
the area's kind). This is the paper's ground truth for Tables I and II ("we manually labeled all
the stable (as verified by the simulation) but non-preferred placements as negative examples",
Sec. VI-A) and, as the scenes of Table V each have one kind of area and the paper's heuristics
there judge orientation (vertical plates in racks, pens upright in pen holders), for Table V too.
Models are trained on the same label.

A test case is one (object, area) pair's test placements; object-wise figures average the cases
of an object category over its areas, area-wise figures the cases of an area over its objects,
and `average` is the mean over all cases (the paper's: 27 tasks, e.g. chance R0 29.4), except in
Table V, whose `average` is the mean of its four scenes (as the paper's: chance R0 1.9).

Models come from a factory `make_model(model, kernel, seed)` returning an unfitted estimator with
`fit(X, y, tasks=...)` and `decision_function(X, tasks=None)` (`drake_place.learning`'s
`MakeStabilityModel` by default); tasks are the training rows' pair ids, and at test time the
models of unseen tasks vote (`tasks=None`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from tqdm import tqdm

from drake_place.evaluation import baselines, paper_figures
from drake_place.evaluation.metrics import (
    CaseMetrics,
    EvaluateCases,
    MeanOfSummaries,
    MeanRocCurve,
    Summarise,
    Summary,
)
from drake_place.evaluation.results import ExperimentResult, MakeRow
from drake_place.evaluation.splits import (
    LeaveOneObjectOut,
    NenoSplits,
    NesoSplits,
    SenoSplits,
    SesoSplits,
    Split,
)
from drake_place.labeling.dataset_build import LoadDataset
from drake_place.learning import MakeStabilityModel
from station.generators.library import LoadLibrary
from station.parsing import MakeParser

log = logging.getLogger(__name__)

ModelFactory = Callable[[str, str, int], Any]
FEATURE_GROUPS = ("contact", "caging", "histogram", "all")
KERNELS = ("linear", "poly")
KERNEL_PREFIX = {"linear": "lin", "poly": "poly"}  # The paper's row names: lin-all, poly-all.
_GROUP_PREFIXES = {
    "contact": ("contact_", "object_fraction_"),
    "caging": ("caging_",),
    "histogram": ("histogram_",),
}


def LearningModelFactory(C: float | None = None) -> ModelFactory:
    """`drake_place.learning.MakeStabilityModel(model, kernel=..., random_state=seed)`."""

    def make(model: str, kernel: str, seed: int):
        kwargs = {} if C is None else {"C": C}
        return MakeStabilityModel(model, kernel=kernel, random_state=seed, **kwargs)

    return make


def FeatureGroupColumns(feature_names: Sequence[str]) -> dict[str, np.ndarray]:
    """Column indices of the stability feature groups (Sec. V-A): supporting contacts (12),
    caging (37), histograms (96), and all of them."""
    names = list(feature_names)
    groups = {
        g: np.array([i for i, n in enumerate(names) if n.startswith(p)], dtype=int)
        for g, p in _GROUP_PREFIXES.items()
    }
    covered = np.sort(np.concatenate(list(groups.values())))
    if len(covered) != len(names) or np.any(np.diff(covered) == 0):
        raise ValueError("feature names do not split into contact, caging and histogram groups")
    groups["all"] = np.arange(len(names))
    return groups


@dataclass
class StabilityData:
    """A loaded stability dataset, with the per-pair object clouds the baselines need."""

    dataset_dir: Path
    manifest: dict
    arrays: dict[str, np.ndarray]
    _points: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    @classmethod
    def Load(cls, dataset_dir: Path) -> StabilityData:
        manifest, arrays = LoadDataset(Path(dataset_dir))
        if not manifest["feature_names"]:
            raise ValueError(f"{dataset_dir}: not a stability dataset (no features)")
        return cls(Path(dataset_dir), manifest, arrays)

    @property
    def valid(self) -> np.ndarray:
        return np.asarray(self.arrays["label"], dtype=bool)

    @property
    def n(self) -> int:
        return len(self.arrays["pair_id"])

    def category(self, object_id: int) -> str:
        return self.manifest["categories"][int(object_id)]

    def object_points(self, pair: int) -> np.ndarray:
        """The object's cloud in its frame O, as the pair was labelled."""
        if pair not in self._points:
            with np.load(self.dataset_dir / f"pairs/pair_{int(pair):05d}.npz") as d:
                self._points[pair] = np.asarray(d["object_xyz"], dtype=float)
        return self._points[pair]

    def pair_rows(self, pair: int) -> np.ndarray:
        return np.flatnonzero(self.arrays["pair_id"] == pair)


# ---- Scores. ----


def _centre_of_mass(url: str) -> np.ndarray:
    """The object's centre of mass in its frame O, from its model."""
    plant = MultibodyPlant(0.0)
    (model,) = MakeParser(plant).AddModels(url=url)
    plant.Finalize()
    body = plant.GetBodyByName("body", model)
    return np.asarray(body.CalcCenterOfMassInBodyFrame(plant.CreateDefaultContext()))


def BaselineScores(data: StabilityData, method: str, rows: np.ndarray) -> np.ndarray:
    """Scores of baseline `method` on `rows` (all rows of whole pairs): NaN where it does not
    apply (`trimesh-stable` off flat surfaces)."""
    library = LoadLibrary()
    a = data.arrays
    scores = np.full(data.n, np.nan)
    for pair in np.unique(a["pair_id"][rows]):
        pair_rows = np.intersect1d(data.pair_rows(pair), rows)
        entry = data.manifest["pairs"][int(pair)]
        obj, area = library.objects[entry["object"]], library.areas[entry["area"]]
        X_WO = a["X_WO"][pair_rows]
        R_WO = X_WO[:, :3, :3]
        is_flat = area.surface_height_m is not None
        if method == "chance":
            s = baselines.ChanceScores(len(pair_rows))
        elif method == "flat-up":
            axis = baselines.UprightAxis_O(obj.rest_rpy_deg)
            s = baselines.FlatSurfaceUprightScores(R_WO, axis, is_flat)
        elif method == "lowest":
            s = baselines.LowestPointScores(X_WO, data.object_points(pair))
        elif method == "vertical":
            s = baselines.VerticalScores(R_WO, data.object_points(pair))
        elif method == "horizontal":
            s = baselines.HorizontalScores(R_WO, data.object_points(pair))
        elif method == "trimesh-stable":
            if not is_flat:
                continue
            transforms, probabilities = baselines.TrimeshStablePoses(
                data.object_points(pair), _centre_of_mass(obj.file)
            )
            s = baselines.StablePoseScores(R_WO, transforms, probabilities)
        else:
            raise ValueError(f"unknown baseline {method!r}")
        scores[pair_rows] = s
    return scores


def LearnedScores(
    data: StabilityData,
    splits: Sequence[Split],
    columns: np.ndarray,
    model: str,
    kernel: str,
    seed: int,
    make_model: ModelFactory,
    progress: bool = True,
    desc: str = "",
) -> np.ndarray:
    """Per split, fits a model on its training rows and scores its test rows (NaN elsewhere). A
    split whose training rows hold a single class scores its test rows alike (chance)."""
    X = np.asarray(data.arrays["features"], dtype=float)[:, columns]
    y = data.valid.astype(int)
    tasks = data.arrays["pair_id"]
    scores = np.full(data.n, np.nan)
    for split in tqdm(splits, desc=desc or f"{model} {kernel}", disable=not progress, leave=False):
        if len(split.test) == 0:
            continue
        if len(split.train) == 0 or len(np.unique(y[split.train])) < 2:
            log.warning("%s: training rows hold one class; scoring at chance", split.name)
            scores[split.test] = 0.0
            continue
        estimator = make_model(model, kernel, seed)
        estimator.fit(X[split.train], y[split.train], tasks=tasks[split.train])
        scores[split.test] = np.asarray(estimator.decision_function(X[split.test], tasks=None))
    return scores


# ---- Aggregation. ----


def Cases(data: StabilityData, scores: np.ndarray, rows: np.ndarray) -> dict[int, CaseMetrics]:
    """The metrics of each pair's candidates among `rows` (rows with NaN scores left out)."""
    rows = rows[np.isfinite(scores[rows])]
    if len(rows) == 0:
        return {}
    return EvaluateCases(scores[rows], data.valid[rows], data.arrays["pair_id"][rows])


def _pair_groups(data: StabilityData, by: str) -> dict[int, str]:
    out = {}
    for i, entry in enumerate(data.manifest["pairs"]):
        if by == "object":
            out[i] = data.category(data.manifest["objects"].index(entry["object"]))
        elif by == "area":
            out[i] = entry["area"]
        elif by == "scene":
            kind = data.manifest["area_kinds"][data.manifest["areas"].index(entry["area"])]
            out[i] = paper_figures.SCENE_OF_AREA_KIND.get(kind, kind)
        else:
            raise ValueError(by)
    return out


def Listing(
    data: StabilityData, cases: dict[int, CaseMetrics], by: str, groups: Sequence[str]
) -> dict[str, Summary | None]:
    """Summaries per group (`by` object category, area or scene) and `average` over all cases
    (None for a group without cases)."""
    of_pair = _pair_groups(data, by)
    out: dict[str, Summary | None] = {}
    for g in groups:
        members = [c for p, c in cases.items() if of_pair[p] == g]
        out[g] = Summarise(members) if members else None
    out["average"] = Summarise(list(cases.values())) if cases else None
    return out


def _ordered_groups(data: StabilityData, by: str, rows: np.ndarray) -> list[str]:
    of_pair = _pair_groups(data, by)
    seen: list[str] = []
    for p in np.unique(data.arrays["pair_id"][rows]):
        if of_pair[int(p)] not in seen:
            seen.append(of_pair[int(p)])
    return seen


def _area_label(data: StabilityData, area: str) -> str | None:
    asset = LoadLibrary().areas[area]
    return paper_figures.PaperAreaColumn(asset.kind, asset.design)


# ---- Table I. ----


def RunTable1(
    dataset_dir: Path,
    seed: int = 0,
    make_model: ModelFactory | None = None,
    kernels: Sequence[str] = KERNELS,
    progress: bool = True,
    data: StabilityData | None = None,
) -> ExperimentResult:
    """Table I: SESO with each feature group (contact, caging, histogram) and all, against chance;
    one `average` row per (feature group, kernel)."""
    make_model = make_model or LearningModelFactory()
    data = data or StabilityData.Load(dataset_dir)
    splits = SesoSplits(data.arrays, data.manifest)
    test = np.concatenate([s.test for s in splits])
    columns = FeatureGroupColumns(data.manifest["feature_names"])
    rows, curves = [], {}
    pair_id = data.arrays["pair_id"]

    def add(method: str, kernel: str | None, scores: np.ndarray, paper_key: str) -> None:
        cases = Cases(data, scores, test)
        summary = Summarise(list(cases.values()))
        scenario = "baseline" if kernel is None else "SESO"
        paper = paper_figures.TABLE1[paper_key]
        rows.append(MakeRow(scenario, method, kernel, "area", "average", summary, paper))
        label = method if kernel is None else f"{method} ({kernel})"
        finite = test[np.isfinite(scores[test])]
        curves[label] = MeanRocCurve(scores[finite], data.valid[finite], pair_id[finite])

    add("chance", None, BaselineScores(data, "chance", test), "chance")
    for kernel in kernels:
        for group in FEATURE_GROUPS:
            scores = LearnedScores(
                data,
                splits,
                columns[group],
                "joint",
                kernel,
                seed,
                make_model,
                progress,
                desc=f"table1 {group} {kernel}",
            )
            add(group, kernel, scores, group)
    return ExperimentResult(
        "table1",
        "Table I: SESO with each group of stability features",
        rows,
        curves,
        notes=[
            "SESO: per (object, area) pair, an SVM trained on the pair's first half of "
            "placements and tested on its second half; valid = stable AND preferred.",
            "The paper does not say which kernel Table I used; we list both.",
            "The paper's chance AUC in Table I is 0.54 (0.49 in Table II for the same method).",
        ],
    )


# ---- Table II. ----

TABLE2_BASELINES = ("chance", "flat-up", "lowest", "trimesh-stable")
TABLE2_MODELS = ("joint", "independent", "shared")


def RunTable2(
    dataset_dir: Path,
    seed: int = 0,
    make_model: ModelFactory | None = None,
    kernels: Sequence[str] = KERNELS,
    models: Sequence[str] = TABLE2_MODELS,
    scenarios: Sequence[str] = ("SESO", "NENO", "SENO", "NESO"),
    progress: bool = True,
    data: StabilityData | None = None,
) -> ExperimentResult:
    """Table II: the baselines, SESO, and NENO (plus SENO, NESO) with the joint, independent and
    shared-sparsity SVMs; listed object-wise (by category) and area-wise, with averages."""
    make_model = make_model or LearningModelFactory()
    data = data or StabilityData.Load(dataset_dir)
    columns = FeatureGroupColumns(data.manifest["feature_names"])["all"]
    seso = SesoSplits(data.arrays, data.manifest)
    test = np.concatenate([s.test for s in seso])
    split_makers = {
        "NENO": lambda: NenoSplits(data.arrays, data.manifest),
        "SENO": lambda: SenoSplits(data.arrays, data.manifest),
        "NESO": lambda: NesoSplits(data.arrays, data.manifest),
    }
    objects = _ordered_groups(data, "object", test)
    areas = _ordered_groups(data, "area", test)
    rows: list[dict] = []
    curves = {}
    notes = [
        "Valid = stable AND preferred. Test cases: the second half of each (object, area) "
        "pair's placements, the same in every scenario; `average` is over all cases.",
        "NENO: for each test pair, trained on the first halves of the pairs sharing neither its "
        "object category nor its area (the paper's 8 objects were 8 categories). SENO: same area, "
        "other categories. NESO: same object, other areas (Jiang et al. 2012b).",
        "Baselines use no training data; trimesh-stable (trimesh.poses.compute_stable_poses) "
        "applies to flat surfaces only (N/A elsewhere; its object-wise figures average the "
        "object's flat-surface cases).",
    ]

    def add(scenario: str, method: str, kernel: str | None, scores: np.ndarray) -> None:
        cases = Cases(data, scores, test)
        paper_row = (scenario, method)
        by_object = Listing(data, cases, "object", objects)
        for g, summary in by_object.items():
            paper_column = (
                "average" if g == "average" else paper_figures.OBJECT_CATEGORY_TO_PAPER.get(g)
            )
            paper = paper_figures.Lookup(paper_figures.TABLE2_OBJECT, paper_row, paper_column)
            rows.append(MakeRow(scenario, method, kernel, "object", g, summary, paper))
        by_area = Listing(data, cases, "area", areas)
        for g, summary in by_area.items():
            paper_column = "average" if g == "average" else _area_label(data, g)
            paper = paper_figures.Lookup(paper_figures.TABLE2_AREA, paper_row, paper_column)
            rows.append(MakeRow(scenario, method, kernel, "area", g, summary, paper))
        finite = test[np.isfinite(scores[test])]
        label = f"{scenario} {method}" + ("" if kernel is None else f" ({kernel})")
        if len(finite):
            curves[label] = MeanRocCurve(
                scores[finite], data.valid[finite], data.arrays["pair_id"][finite]
            )

    for method in TABLE2_BASELINES:
        add("baseline", method, None, BaselineScores(data, method, test))
    for scenario in scenarios:
        if scenario == "SESO":
            for kernel in kernels:
                scores = LearnedScores(
                    data,
                    seso,
                    columns,
                    "joint",
                    kernel,
                    seed,
                    make_model,
                    progress,
                    desc=f"table2 SESO {kernel}",
                )
                add("SESO", "svm", kernel, scores)
            continue
        splits = split_makers[scenario]()
        for model in models:
            for kernel in kernels:
                try:
                    scores = LearnedScores(
                        data,
                        splits,
                        columns,
                        model,
                        kernel,
                        seed,
                        make_model,
                        progress,
                        desc=f"table2 {scenario} {model} {kernel}",
                    )
                except (NotImplementedError, ValueError) as e:
                    if model != "shared" or kernel == "linear":
                        raise
                    notes.append(f"{scenario} shared ({kernel}) skipped: {e}")
                    continue
                add(scenario, model, kernel, scores)
    labels = {g: paper_figures.OBJECT_CATEGORY_TO_PAPER.get(g, "") for g in objects}
    labels.update({g: _area_label(data, g) or "" for g in areas})
    return ExperimentResult(
        "table2",
        "Table II: baselines, SESO, and NENO with joint, independent and shared-sparsity SVMs",
        rows,
        curves,
        notes,
        labels,
    )


# ---- Table V. ----

TABLE5_BASELINES = ("chance", "vertical", "horizontal")


def RunTable5(
    dataset_dir: Path,
    seed: int = 0,
    make_model: ModelFactory | None = None,
    kernels: Sequence[str] = KERNELS,
    progress: bool = True,
    data: StabilityData | None = None,
) -> ExperimentResult:
    """Table V: the raw-cloud scenes (dish racks, stemware holder, closet, pen holder) with the
    vertical and horizontal heuristics and SVMs on each feature group, leave-one-object-out."""
    make_model = make_model or LearningModelFactory()
    data = data or StabilityData.Load(dataset_dir)
    feature_columns = FeatureGroupColumns(data.manifest["feature_names"])
    splits = LeaveOneObjectOut(data.arrays["object_id"], data.manifest["objects"])
    everything = np.arange(data.n)
    present_scenes = _ordered_groups(data, "scene", everything)
    scenes = [s for s in paper_figures.TABLE5_COLUMNS if s in present_scenes]
    scenes += [s for s in present_scenes if s not in scenes]
    rows: list[dict] = []
    curves = {}

    def add(method: str, kernel: str | None, scores: np.ndarray) -> None:
        cases = Cases(data, scores, everything)
        by_scene = Listing(data, cases, "scene", scenes)
        present = [by_scene[s] for s in scenes if by_scene[s] is not None]
        by_scene["average"] = MeanOfSummaries(present) if present else None
        paper_method = method if kernel is None else f"{KERNEL_PREFIX[kernel]}-{method}"
        scenario = "baseline" if kernel is None else "leave-one-object-out"
        for g, summary in by_scene.items():
            paper = paper_figures.Lookup(paper_figures.TABLE5, paper_method, g)
            rows.append(MakeRow(scenario, method, kernel, "area", g, summary, paper))
        curves[paper_method] = MeanRocCurve(scores, data.valid, data.arrays["pair_id"])

    for method in TABLE5_BASELINES:
        add(method, None, BaselineScores(data, method, everything))
    for kernel in kernels:
        for group in FEATURE_GROUPS:
            scores = LearnedScores(
                data,
                splits,
                feature_columns[group],
                "joint",
                kernel,
                seed,
                make_model,
                progress,
                desc=f"table5 {group} {kernel}",
            )
            add(group, kernel, scores)
    return ExperimentResult(
        "table5",
        "Table V: placing new objects from raw (simulated Kinect) clouds",
        rows,
        curves,
        notes=[
            "Leave-one-object-out: each object's placements are scored by an SVM trained on every "
            "placement of all the other objects (all scenes); valid = stable AND preferred.",
            "`average` is the mean of the scenes, as in the paper.",
            "The paper labelled 620 placements by hand with random negatives; ours are every "
            "sampled candidate, labelled by simulation, so chance's figures differ.",
        ],
    )
