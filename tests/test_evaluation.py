"""Evaluation: the paper's metrics on hand-made rankings, the learning scenarios' splits, the
heuristic baselines on constructed cases, and the experiments and `drake-place evaluate` on a
small synthetic dataset (no built dataset needed)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from drake_place.evaluation import baselines, paper_figures
from drake_place.evaluation.metrics import (
    Auc,
    CaseMetricsOf,
    EvaluateCases,
    FirstValidRank,
    MeanRocCurve,
    PrecisionAtK,
    Summarise,
)
from drake_place.evaluation.splits import (
    CheckDisjoint,
    LeaveOneObjectOut,
    NenoSplits,
    NesoSplits,
    SenoSplits,
    SesoSplits,
)

# ---- Metrics on hand-made rankings. ----


def test_first_valid_rank_of_a_strict_ranking():
    assert FirstValidRank([0.9, 0.8, 0.7, 0.1], [False, True, False, True]) == 2.0
    assert FirstValidRank([0.1, 0.9, 0.5], [True, False, False]) == 3.0
    assert FirstValidRank([3, 2, 1], [True, True, True]) == 1.0


def test_first_valid_rank_is_nan_without_valid_candidates():
    assert np.isnan(FirstValidRank([1.0, 2.0], [False, False]))
    case = CaseMetricsOf([1.0, 2.0], [False, False])
    assert case.n_valid == 0 and np.isnan(case.R0) and np.isnan(case.AUC)


def test_ties_count_as_a_random_order_in_expectation():
    # All tied: the first of v valid among n is at (n + 1) / (v + 1); P@5 = v / n.
    assert FirstValidRank(np.zeros(9), [True] + [False] * 8) == 5.0
    assert FirstValidRank(np.zeros(5), [True, True] + [False] * 3) == 2.0
    assert PrecisionAtK(np.zeros(10), [True, True] + [False] * 8) == pytest.approx(0.2)
    # A tie group after a strict winner: [invalid best] then 3 tied with 1 valid.
    assert FirstValidRank([5, 1, 1, 1], [False, True, False, False]) == 1 + 2.0
    assert Auc(np.zeros(4), [True, False, True, False]) == 0.5


def test_expectations_match_every_order_of_the_ties():
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(2, 7))
        scores = rng.integers(0, 3, n).astype(float)
        valid = rng.random(n) < 0.4
        if not valid.any():
            valid[0] = True
        r0, p5 = [], []
        for order in itertools.permutations(range(n)):
            # Ties broken by `order`: a strict ranking with the same score groups.
            strict = scores + 1e-3 * (n - np.argsort(order)) / n
            r0.append(FirstValidRank(strict, valid))
            p5.append(PrecisionAtK(strict, valid, k=3))
        assert FirstValidRank(scores, valid) == pytest.approx(np.mean(r0))
        assert PrecisionAtK(scores, valid, k=3) == pytest.approx(np.mean(p5))


def test_precision_at_5_and_fewer_candidates():
    scores = np.arange(10, 0, -1)  # Candidate i has rank i + 1.
    valid = np.array([1, 0, 1, 1, 0, 1, 1, 1, 1, 1], bool)
    assert PrecisionAtK(scores, valid) == pytest.approx(3 / 5)
    assert PrecisionAtK([2.0, 1.0, 0.0], [True, False, True]) == pytest.approx(2 / 3)


def test_auc_is_sklearns_and_undefined_for_one_class():
    from sklearn.metrics import roc_auc_score

    rng = np.random.default_rng(0)
    s, y = rng.random(50), rng.random(50) < 0.3
    assert Auc(s, y) == pytest.approx(roc_auc_score(y, s))
    assert np.isnan(Auc([1.0, 2.0], [True, True]))


def test_summaries_exclude_cases_without_valid_placements():
    scores = np.array([3, 2, 1, 3, 2, 1, 2, 1], float)
    valid = np.array([0, 1, 0, 0, 0, 0, 1, 1], bool)
    cases = EvaluateCases(scores, valid, np.array([0, 0, 0, 1, 1, 1, 2, 2]))
    assert cases[0].R0 == 2.0 and cases[1].n_valid == 0 and cases[2].R0 == 1.0
    summary = Summarise(cases.values())
    assert summary.n_cases == 3 and summary.n_without_valid == 1
    assert summary.R0 == pytest.approx(1.5)
    assert summary.P5 == pytest.approx((1 / 3 + 1.0) / 2)
    assert summary.AUC == pytest.approx(0.5)  # Case 2 (all valid) has no AUC.
    assert summary.as_dict() == {"R0": 1.5, "P@5": pytest.approx(2 / 3), "AUC": 0.5}


def test_mean_roc_curve_of_a_perfect_ranking():
    curve = MeanRocCurve(np.array([3, 2, 1, 0.0]), np.array([1, 1, 0, 0], bool), np.zeros(4))
    assert curve.auc == 1.0 and curve.tpr[1] == 1.0 and curve.n_cases == 1


# ---- A synthetic stability dataset on real library assets. ----

OBJECTS = ["mug_1", "plate_1", "plate_2"]
AREAS = ["dish_rack_spikes_1", "flat_surface_table_1"]
PER_PAIR = 40


def _write_stability_dataset(out: Path, seed: int = 0) -> Path:
    """A dataset folder as `dataset_build` writes it: 6 pairs x 40 placements, cube-group
    orientations, labels 'upright on the table, on edge in the rack' with 10 % noise, and
    features that carry the label in every group."""
    from drake_place.candidates.sampling import CubeRotations
    from drake_place.features.stability_features import feature_names
    from drake_place.labeling.dataset_build import SCHEMA_VERSION
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    rng = np.random.default_rng(seed)
    names = feature_names("single")
    groups = {
        "contact": [i for i, n in enumerate(names) if n.startswith(("contact_", "object_"))],
        "caging": [i for i, n in enumerate(names) if n.startswith("caging_")],
        "histogram": [i for i, n in enumerate(names) if n.startswith("histogram_")],
    }
    rotations = CubeRotations()
    pairs, tasks = [], []
    (out / "shards").mkdir(parents=True)
    (out / "pairs").mkdir()
    for o in OBJECTS:
        for a in AREAS:
            p = len(pairs)
            pairs.append({"object": o, "area": a, "candidates": PER_PAIR})
            R = rotations[rng.integers(0, 24, PER_PAIR)]
            R[[0, PER_PAIR // 2]] = rotations[0]  # Each half holds an upright candidate...
            R[[1, PER_PAIR // 2 + 1]] = rotations[[r[2, 2] == 0 for r in rotations].index(True)]
            X = np.tile(np.eye(4), (PER_PAIR, 1, 1))
            X[:, :3, :3] = R
            X[:, :3, 3] = rng.uniform([-0.1, -0.1, 0.1], [0.1, 0.1, 0.8], (PER_PAIR, 3))
            up = R[:, 2, 2]
            label = up > 0.9 if a.startswith("flat") else np.abs(up) < 0.1
            noise = rng.random(PER_PAIR) < 0.1
            noise[[0, 1, PER_PAIR // 2, PER_PAIR // 2 + 1]] = False
            label ^= noise
            features = rng.normal(0, 1, (PER_PAIR, len(names))).astype(np.float32)
            for cols in groups.values():
                features[:, cols[0]] = 2.0 * label + rng.normal(0, 0.5, PER_PAIR)
            lo, hi = library.objects[o].bbox_min, library.objects[o].bbox_max
            xyz = rng.uniform(lo, hi, (300, 3))
            np.savez(
                out / f"pairs/pair_{p:05d}.npz",
                object_xyz=xyz,
                area_xyz=rng.uniform(-0.2, 0.2, (100, 3)),
                schema_version=SCHEMA_VERSION,
            )
            task = {"index": p, "pair": p, "start": 0, "stop": PER_PAIR}
            task["file"] = f"shards/shard_{p:05d}.npz"
            tasks.append(task)
            np.savez(
                out / task["file"],
                stable=label.copy(),
                preferred=label.copy(),
                correct=np.ones(PER_PAIR, bool),
                label=label,
                features=features,
                X_WO=X,
                configuration=np.zeros(PER_PAIR, int),
                object_id=np.full(PER_PAIR, OBJECTS.index(o)),
                area_id=np.full(PER_PAIR, AREAS.index(a)),
                pair_id=np.full(PER_PAIR, p),
                half=(np.arange(PER_PAIR) >= PER_PAIR // 2).astype(np.int8),
                schema_version=SCHEMA_VERSION,
            )
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "spec": {"name": "synthetic"},
        "spec_digest": "synthetic",
        "limit": None,
        "objects": OBJECTS,
        "categories": [library.objects[o].category for o in OBJECTS],
        "areas": AREAS,
        "area_kinds": [library.areas[a].kind for a in AREAS],
        "pairs": pairs,
        "tasks": tasks,
        "feature_names": names,
    }
    (out / "manifest.json").write_text(json.dumps(manifest))
    return out


@pytest.fixture(scope="module")
def stability_dir(tmp_path_factory) -> Path:
    return _write_stability_dataset(tmp_path_factory.mktemp("synthetic") / "dataset")


@pytest.fixture(scope="module")
def stability_data(stability_dir):
    from drake_place.evaluation.stability_experiments import StabilityData

    return StabilityData.Load(stability_dir)


class StandInModel:
    """A stand-in for `drake_place.learning`'s models: scaled features into an sklearn SVC."""

    def __init__(self, model: str, kernel: str, seed: int):
        self.model, self.kernel, self.seed = model, kernel, seed

    def fit(self, X, y, tasks=None):
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from sklearn.svm import SVC

        svc = SVC(kernel=self.kernel, degree=2, C=1.0, random_state=self.seed)
        self.pipeline_ = make_pipeline(StandardScaler(), svc).fit(X, y)
        return self

    def decision_function(self, X, tasks=None):
        return self.pipeline_.decision_function(X)


# ---- Splits. ----


def test_seso_trains_on_the_first_half_of_the_tested_pair(stability_data):
    a = stability_data.arrays
    splits = SesoSplits(a, stability_data.manifest)
    assert len(splits) == len(OBJECTS) * len(AREAS)
    for s in splits:
        assert len(np.unique(a["pair_id"][np.concatenate([s.train, s.test])])) == 1
        assert np.all(a["half"][s.train] == 0) and np.all(a["half"][s.test] == 1)


def test_neno_never_trains_on_the_test_object_or_area(stability_data):
    a, manifest = stability_data.arrays, stability_data.manifest
    splits = NenoSplits(a, manifest)
    tested = np.concatenate([s.test for s in splits])
    assert sorted(tested) == sorted(np.flatnonzero(a["half"] == 1))  # Every test row once.
    for s in splits:
        CheckDisjoint(s, a, manifest)  # Neither category nor area shared.
        CheckDisjoint(s, a, manifest, object_key="instance")
        assert len(s.train) > 0 and np.all(a["half"][s.train] == 0)
    # plate_2 is no new object for plate_1: it never trains a plate fold.
    plate = [s for s in splits if "plate" in s.name]
    for s in plate:
        assert not set(a["object_id"][s.train]) & {
            OBJECTS.index("plate_1"),
            OBJECTS.index("plate_2"),
        }


def test_seno_and_neso_keep_the_area_or_the_object(stability_data):
    a, manifest = stability_data.arrays, stability_data.manifest
    for s in SenoSplits(a, manifest):
        assert set(a["area_id"][s.train]) == set(a["area_id"][s.test])
        assert not set(a["object_id"][s.train]) & set(a["object_id"][s.test])
    for s in NesoSplits(a, manifest):
        assert set(a["object_id"][s.train]) == set(a["object_id"][s.test])
        assert not set(a["area_id"][s.train]) & set(a["area_id"][s.test])


def test_leave_one_object_out_covers_each_object_once():
    ids = np.array([0, 0, 1, 2, 2, 2])
    splits = LeaveOneObjectOut(ids)
    assert len(splits) == 3
    for s in splits:
        assert len(set(ids[s.test])) == 1 and not set(ids[s.train]) & set(ids[s.test])
    assert sorted(np.concatenate([s.test for s in splits])) == list(range(6))


# ---- Baselines on constructed cases. ----


def _rotation(axis: str, degrees: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler(axis, degrees, degrees=True).as_matrix()


def _disc_points(radius=0.12, height=0.02, n=400, seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r, t = radius * np.sqrt(rng.random(n)), rng.uniform(0, 2 * np.pi, n)
    return np.c_[r * np.cos(t), r * np.sin(t), rng.uniform(0, height, n)]


def test_flat_surface_upright_ranks_an_upright_plate_first():
    R = np.array([_rotation("x", 90), np.eye(3), _rotation("x", 180), _rotation("y", 90)])
    valid = np.array([False, True, False, False])
    scores = baselines.FlatSurfaceUprightScores(R, np.array([0, 0, 1.0]), area_is_flat=True)
    assert np.argmax(scores) == 1 and FirstValidRank(scores, valid) == 1.0
    # No flat surface: a random placement, i.e. every candidate alike.
    chance = baselines.FlatSurfaceUprightScores(R, np.array([0, 0, 1.0]), area_is_flat=False)
    assert np.all(chance == chance[0]) and FirstValidRank(chance, valid) == 2.5


def test_upright_axis_of_a_spoon_lying_on_the_table():
    # A spoon's model stands along z; resting on a table is roll 90 deg: its y axis points up.
    assert np.allclose(baselines.UprightAxis_O([90, 0, 0]), [0, 1, 0], atol=1e-12)


def test_lowest_point_prefers_the_lower_placement():
    points = _disc_points()
    X = np.tile(np.eye(4), (3, 1, 1))
    X[:, 2, 3] = [0.30, 0.05, 0.12]
    X[2, :3, :3] = _rotation("x", 90)  # Standing on edge: its lowest point is at z - 0.12.
    scores = baselines.LowestPointScores(X, points)
    assert list(np.argsort(-scores)) == [2, 1, 0]


def test_vertical_and_horizontal_plates():
    points = _disc_points()
    R = np.array([np.eye(3), _rotation("x", 90), _rotation("y", 90)])
    assert list(baselines.IsVertical(R, points)) == [False, True, True]
    assert list(baselines.HorizontalScores(R, points)) == [1.0, 0.0, 0.0]
    pen = np.random.default_rng(1).uniform([-0.005, -0.005, 0], [0.005, 0.005, 0.14], (300, 3))
    assert list(baselines.IsVertical(R, pen)) == [True, False, False]


def test_trimesh_stable_poses_rank_a_box_on_its_largest_face_first():
    rng = np.random.default_rng(0)
    box = rng.uniform([-0.15, -0.10, -0.02], [0.15, 0.10, 0.02], (2000, 3))
    box = np.vstack(
        [box, np.array(list(itertools.product(*[(-0.15, 0.15), (-0.1, 0.1), (-0.02, 0.02)])))]
    )
    transforms, probabilities = baselines.TrimeshStablePoses(box)
    assert probabilities.max() > 0.3
    R = np.array([np.eye(3), _rotation("x", 90), _rotation("y", 90)])
    scores = baselines.StablePoseScores(R, transforms, probabilities)
    assert np.argmax(scores) == 0 and scores[0] > scores[1] > scores[2]


def test_table_and_size_heuristics():
    assert list(baselines.TableScores(["dish_rack", "flat_surface", "floor"])) == [0, 1, 0]
    pen = [0.01, 0.01, 0.14]
    plate = [0.25, 0.25, 0.02]
    areas = np.array([[0.09, 0.09], [0.45, 0.23], [1.2, 1.0]])
    assert list(baselines.SizeScores(pen, areas)) == [1, 1, 1]
    assert list(baselines.SizeScores(plate, areas)) == [0, 1, 1]


def test_chance_baseline_on_a_dataset_is_the_expected_random_rank(stability_data):
    from drake_place.evaluation.stability_experiments import BaselineScores, Cases

    test = np.flatnonzero(stability_data.arrays["half"] == 1)
    cases = Cases(stability_data, BaselineScores(stability_data, "chance", test), test)
    for pair, case in cases.items():
        v = int(stability_data.valid[test][stability_data.arrays["pair_id"][test] == pair].sum())
        assert case.R0 == pytest.approx((PER_PAIR // 2 + 1) / (v + 1))
        assert case.AUC == 0.5


# ---- The paper's figures. ----


def test_paper_table2_averages_are_the_task_weighted_means():
    # 4 tasks per rack, 8 on flat, 4 in the pen holder, 2 on the hook, 1 in the stemware holder.
    weights = {"rack1": 4, "rack2": 4, "rack3": 4, "flat": 8, "pen holder": 4, "hook": 2}
    weights["stemware holder"] = 1
    for row in paper_figures.TABLE2_AREA.values():
        for metric, tolerance in (("R0", 0.06), ("P@5", 0.006)):
            mean = sum(w * row[c][metric] for c, w in weights.items()) / 27
            assert mean == pytest.approx(row["average"][metric], abs=tolerance)


def test_paper_table5_and_table6_averages():
    for row in paper_figures.TABLE5.values():
        for metric in ("P@5", "AUC"):
            mean = np.mean([row[c][metric] for c in paper_figures.TABLE5_COLUMNS])
            assert mean == pytest.approx(row["average"][metric], abs=0.011)
    assert paper_figures.TABLE6["poly-all"]["average"]["AUC"] == 0.90
    assert len(paper_figures.TABLE6["lin-bow"]) == 17


# ---- Experiments and the command line. ----

ROW_KEYS = {"scenario", "method", "kernel", "R0", "P@5", "AUC", "paper"}


def _check_rows(rows: list[dict]) -> None:
    assert rows
    for r in rows:
        assert set(r) - ROW_KEYS in ({"object"}, {"area"})
        assert set(r["paper"]) == {"R0", "P@5", "AUC"}
        for m in ("R0", "P@5", "AUC"):
            assert r[m] is None or isinstance(r[m], float)


def test_table2_on_the_synthetic_dataset(stability_dir, stability_data):
    from drake_place.evaluation.stability_experiments import RunTable2

    result = RunTable2(
        stability_dir, seed=0, make_model=StandInModel, progress=False, data=stability_data
    )
    _check_rows(result.rows)
    rows = {
        (r["scenario"], r["method"], r["kernel"], r.get("object", r.get("area"))): r
        for r in result.rows
    }
    assert rows[("SESO", "svm", "linear", "average")]["AUC"] > 0.9
    assert rows[("NENO", "shared", "poly", "average")]["paper"]["R0"] == 2.1
    # trimesh's stable poses apply to the table only.
    assert rows[("baseline", "trimesh-stable", None, "dish_rack_spikes_1")]["AUC"] is None
    assert rows[("baseline", "trimesh-stable", None, "flat_surface_table_1")]["AUC"] is not None
    flat_up = rows[("baseline", "flat-up", None, "flat_surface_table_1")]
    assert flat_up["R0"] < 1.5 and flat_up["paper"] == {"R0": 1.0, "P@5": 0.98, "AUC": 0.91}
    again = RunTable2(
        stability_dir, seed=0, make_model=StandInModel, progress=False, data=stability_data
    )
    assert again.rows == result.rows  # Deterministic.
    assert {"baseline chance", "NENO shared (linear)"} <= set(result.curves)


def test_table1_and_table5_on_the_synthetic_dataset(stability_dir, stability_data, tmp_path):
    from drake_place.evaluation.experiments import Markdown, WriteOutputs
    from drake_place.evaluation.stability_experiments import RunTable1, RunTable5

    table1 = RunTable1(
        stability_dir,
        make_model=StandInModel,
        kernels=("linear",),
        progress=False,
        data=stability_data,
    )
    _check_rows(table1.rows)
    assert [r["method"] for r in table1.rows] == ["chance", "contact", "caging", "histogram", "all"]
    table5 = RunTable5(
        stability_dir,
        make_model=StandInModel,
        kernels=("poly",),
        progress=False,
        data=stability_data,
    )
    _check_rows(table5.rows)
    assert {r["area"] for r in table5.rows} == {"dish-racks", "flat_surface", "average"}
    written = WriteOutputs(table5, tmp_path / "t5.json", tmp_path / "t5.md", tmp_path / "plots")
    assert json.loads(written.json.read_text()) == {"rows": table5.rows}
    assert written.plot.read_bytes()[:4] == b"\x89PNG"
    assert "poly-all" not in Markdown(table5) and "(0.96)" in Markdown(table5)


def test_table6_with_synthetic_semantic_features(tmp_path):
    from drake_place.evaluation.semantic_experiments import RunTable6
    from drake_place.features.semantic_features import feature_names
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    objects = ["mug_1", "mug_2", "pen_1", "pen_2", "plate_1", "plate_2"]
    areas = ["dish_rack_spikes_1", "flat_surface_table_1", "hook_wall_board_1", "pen_holder_cup_1"]
    manifest = {
        "objects": objects,
        "categories": [library.objects[o].category for o in objects],
        "areas": areas,
        "area_kinds": [library.areas[a].kind for a in areas],
    }
    names = feature_names()
    rng = np.random.default_rng(0)
    object_id, area_id = np.divmod(np.arange(len(objects) * len(areas)), len(areas))
    grade = np.array(
        [
            library.grade(manifest["categories"][o], manifest["area_kinds"][a])
            for o, a in zip(object_id, area_id, strict=True)
        ]
    )
    X = rng.normal(0, 1, (len(grade), len(names)))
    signal = [i for i, n in enumerate(names) if n.endswith("_product")][::4]
    X[:, signal] += 2.0 * (grade >= 2)[:, None]

    folds, area_folds = [], []

    def load(dataset_dir, seed, train_objects, train_areas=None):
        if train_areas is None:
            folds.append(train_objects)
        else:
            assert train_objects is None
            area_folds.append(train_areas)
        return X, grade, object_id, area_id, manifest, names

    result = RunTable6(Path("unused"), make_model=StandInModel, load=load, progress=False)
    # One vocabulary per held-out category (mug, pen, plate), without its objects.
    assert folds[0] is None and len(folds) == 4
    assert [len(f) for f in folds[1:]] == [4, 4, 4]
    assert not {"mug_1", "mug_2"} & set(folds[1])
    # And one per held-out area (LOAO), without its cloud.
    assert [set(areas) - set(f) for f in area_folds] == [{a} for a in areas]
    RunTable6(Path("unused"), make_model=StandInModel, load=load, vocabulary="object")
    assert len(folds) == 4 + 1 + len(objects) + 3  # Per object, and per category (LOCO).
    _check_rows(result.rows)
    rows = {
        (r["method"], r["kernel"], r["object"]): r
        for r in result.rows
        if r["scenario"] not in ("leave-one-category-out", "leave-one-area-out")
    }
    loao = [r for r in result.rows if r["scenario"] == "leave-one-area-out"]
    assert {(r["method"], r["kernel"]) for r in loao} == {("all", "poly")}
    assert all(r["paper"]["AUC"] is None for r in loao)
    assert rows[("chance", None, "average")]["AUC"] == 0.5
    assert rows[("all", "poly", "average")]["paper"]["AUC"] == 0.90
    assert rows[("bow", "linear", "average")]["AUC"] > 0.7
    loco = [r for r in result.rows if r["scenario"] == "leave-one-category-out"]
    assert {(r["method"], r["kernel"]) for r in loco} == {("all", "linear"), ("all", "poly")}
    assert all(r["paper"]["AUC"] is None for r in loco)

    # Resumable: with a fold cache, a second run fits nothing and gives the same rows.
    cache = tmp_path / "folds"
    first = RunTable6(Path("unused"), make_model=StandInModel, load=load, fold_cache=cache)
    assert len(list(cache.glob("*.npz"))) == len(objects) + 3 + len(areas)  # One per fold.

    def refuse(*args):
        raise AssertionError("a cached fold was fitted again")

    again = RunTable6(Path("unused"), make_model=refuse, load=load, fold_cache=cache)
    assert again.rows == first.rows


def test_evaluate_without_a_dataset_says_how_to_build_it(tmp_path, capsys):
    from drake_place.cli import main

    missing = tmp_path / "nothing"
    assert main(["evaluate", "table2", "--dataset", str(missing)]) == 2
    err = capsys.readouterr().err
    assert "drake-place dataset build single_object" in err and str(missing) in err
    assert err.count("\n") == 1


def test_evaluate_command_writes_the_json_rows(stability_dir, tmp_path):
    pytest.importorskip("drake_place.learning")
    from drake_place.cli import main

    out = tmp_path / "t1.json"
    argv = ["evaluate", "table1", "--dataset", str(stability_dir), "--json", str(out)]
    argv += ["--markdown", str(tmp_path / "t1.md"), "--plots", str(tmp_path), "--seed", "1"]
    assert main(argv) == 0
    written = json.loads(out.read_text())
    _check_rows(written["rows"])
    assert (tmp_path / "table1_roc.png").is_file() and (tmp_path / "t1.md").is_file()
    # What it ran on: the dataset's digest, the seed, the command and the commit.
    manifest = json.loads((stability_dir / "manifest.json").read_text())
    inputs = written["inputs"]
    assert inputs["spec_digest"] == manifest["spec_digest"] and inputs["seed"] == 1
    assert inputs["run"]["command"]
    assert inputs["run"]["commit"]


def test_plan_grades_judge_a_pile_by_the_area_it_stands_on(panda_scenario):
    from types import SimpleNamespace

    from drake_place.evaluation.scene_layouts import PlanGrades
    from station.control.motion_model import ObjectAssets
    from station.generators.library import LoadLibrary

    assets = ObjectAssets(panda_scenario)
    names = [o.name for o in panda_scenario.objects]
    area = next(iter(panda_scenario.area_kinds))
    bottom, top = names[0], names[1]
    Placement = SimpleNamespace
    placements = [Placement(object=bottom, base=area), Placement(object=top, base=bottom)]
    plan = SimpleNamespace(placements=placements)
    grades = PlanGrades(panda_scenario, plan)
    library = LoadLibrary()
    expected = library.grade(assets[top].category, panda_scenario.area_kinds[area])
    assert grades["per_object"][top] == {"area": area, "grade": expected}
    assert grades["objects"] == len(names)
    assert grades["correct"] == sum(g["grade"] >= 2 for g in grades["per_object"].values())
