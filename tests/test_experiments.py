"""The robot experiments (issue 10): trial scenes, grasp offsets, records and resuming, failure
classes, held-out (NENO) models, layout settling, the rubric, and `drake-place experiment`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drake_place.cli import main
from drake_place.evaluation.held_out_models import (
    CheckNeverSaw,
    CheckSaw,
    LearningScenarioError,
    TrainingTasks,
)
from drake_place.evaluation.robot_trials import (
    ClassifyFailure,
    FirstStableRank,
    RecordsError,
    Table3Rows,
    TrialKey,
    TrialRecords,
)
from drake_place.evaluation.scene_layouts import AreaOfPile, RubricScore
from station.scenes.trial_scenes import (
    TABLE3_CELLS,
    ParseCell,
    TrialCellError,
    TrialScenarioData,
    TrialScenarioText,
)

# ---- Trial scenes. ----


def _start(data: dict) -> list[float]:
    (obj,) = data["objects"]
    return obj["X_WO"]["translation"]


def test_trial_scenes_are_seeded_and_have_only_the_designated_area():
    from station.scenario import LoadScenario

    for cell in TABLE3_CELLS:
        data = TrialScenarioData(cell, seed=3)
        assert list(data["area_kinds"]) == [cell.area_name]
        assert [o["name"] for o in data["objects"]] == [cell.object_asset]
        assert TrialScenarioText(cell, 3) == TrialScenarioText(cell, 3)
        scenario = LoadScenario(scenario_text=TrialScenarioText(cell, 3))
        assert scenario.random_seed == 3 and scenario.robot.kind == "panda"
    glass = ParseCell("martini@stemware")
    starts = np.array([_start(TrialScenarioData(glass, s)) for s in range(6)])
    assert len({tuple(p) for p in starts.round(5)}) == 6  # Every seed starts elsewhere...
    assert np.ptp(starts[:, :2], axis=0).max() <= 0.04 + 1e-9  # ...within +-2 cm.
    plate = ParseCell("plate@rack1")
    assert _start(TrialScenarioData(plate, 0)) != _start(TrialScenarioData(plate, 1))


def test_a_bad_cell_names_the_cells():
    with pytest.raises(TrialCellError, match="plate@rack1"):
        ParseCell("plate@hook")


def test_grasp_offset_shifts_along_every_axis_but_the_closing_one():
    from pydrake.math import RigidTransform

    from station.control.controller import OffsetGrasp
    from station.control.grasps import GraspCandidates, HandKind
    from station.generators.library import LoadLibrary

    (grasp, *_) = GraspCandidates(LoadLibrary().objects["bowl_1"], HandKind("panda"))
    moved = OffsetGrasp(grasp, np.array([0.003, -0.004, 0.005]))
    X_GG = grasp.X_OG.inverse().multiply(moved.X_OG)
    expected = np.array([0.003, -0.004, 0.005])
    expected[grasp.closing_axis] = 0.0
    np.testing.assert_allclose(X_GG.translation(), expected, atol=1e-12)
    np.testing.assert_allclose(X_GG.rotation().matrix(), np.eye(3), atol=1e-12)
    assert isinstance(moved.X_OG, RigidTransform) and moved.name == grasp.name


# ---- Records, failures, R0, rows. ----


def test_trial_records_resume_and_tolerate_a_line_cut_short(tmp_path):
    path = tmp_path / "r.jsonl"
    records = TrialRecords(path)
    key = TrialKey("bowl@flat", "SESO", "raw", 0)
    assert key not in records
    records.Append({"id": key.Id(), "stable": True})
    with path.open("a") as f:
        f.write('{"id": "bowl@flat/SESO/raw/1", "sta')  # Interrupted mid-write.
    again = TrialRecords(path)
    assert key in again and TrialKey("bowl@flat", "SESO", "raw", 1) not in again
    again.Append({"id": "bowl@flat/SESO/raw/1", "stable": False})
    assert len(TrialRecords(path).records) == 2
    path.write_text('not json\n{"id": "x"}\n')
    with pytest.raises(RecordsError, match="r.jsonl:1"):
        TrialRecords(path)


def test_records_made_with_other_settings_are_refused(tmp_path):
    records = TrialRecords(tmp_path / "r.jsonl")
    key = TrialKey("bowl@flat", "SESO", "raw", 0)
    records.Append({"id": key.Id(), "seed": 0, "grasp_offset_m": 0.005})
    records.CheckReusable(key.Id(), {"seed": 0, "grasp_offset_m": 0.005, "model_file": "m.npz"})
    with pytest.raises(RecordsError, match="recorded with seed 0, not 7"):
        records.CheckReusable(key.Id(), {"seed": 7})


def test_a_run_summary_lists_objects_never_perceived_as_unplaced():
    from types import SimpleNamespace

    from drake_place.pipeline.run import RunResult
    from optimization.plan import Plan

    pipeline = SimpleNamespace(station=SimpleNamespace(object_names=("cup_1", "box_2")))
    result = RunResult(Plan(unplaced=("box_2",)), [], pipeline=pipeline)
    summary = {o["name"]: o for o in result.Summary()["objects"]}
    assert set(summary) == {"cup_1", "box_2"}
    assert summary["cup_1"]["status"] == "unplaced"
    assert ClassifyFailure(summary["cup_1"], summary["cup_1"]["candidates"], []) == "perception"


@pytest.mark.parametrize(
    "outcome, candidates, verdicts, expected",
    [
        ({"stable": True, "status": "placed"}, {"perceived": True, "scored": 5}, [], None),
        ({"stable": False, "status": "unplaced"}, {}, [], "perception"),
        ({"stable": False, "status": "unplaced"}, {"perceived": True, "scored": 0}, [], "scoring"),
        (
            {"stable": False, "status": "unplaced"},
            {"perceived": True, "scored": 9, "verified": 0},
            [{"reachable": True, "stable": False}],
            "scoring",
        ),
        (
            {"stable": False, "status": "unplaced"},
            {"perceived": True, "scored": 9, "verified": 0},
            [{"reachable": False, "stable": None}],
            "ik",
        ),
        (
            {"stable": False, "status": "unplaced"},
            {"perceived": True, "scored": 9, "verified": 2},
            [],
            "program",
        ),
        (
            {"status": "unreachable", "ik_failures": ["x"]},
            {"perceived": True, "scored": 1},
            [],
            "ik",
        ),
        (
            {"status": "unreachable", "trajectory_failures": ["x"]},
            {"perceived": True, "scored": 1},
            [],
            "trajectory",
        ),
        ({"status": "dropped"}, {"perceived": True, "scored": 1}, [], "grasp_slip"),
        ({"status": "placed", "stable": False}, {"perceived": True, "scored": 1}, [], "unstable"),
    ],
)
def test_failures_are_classified_by_the_first_stage_that_failed(
    outcome, candidates, verdicts, expected
):
    assert ClassifyFailure(outcome, candidates, verdicts) == expected


def test_r0_counts_the_tested_candidates_that_fell_before_the_first_that_stood():
    unreachable = {"reachable": False, "stable": None}
    fell = {"reachable": True, "stable": False}
    stood = {"reachable": True, "stable": True}
    assert FirstStableRank([stood, fell]) == 1.0
    assert FirstStableRank([fell, unreachable, fell, stood]) == 3.0
    assert FirstStableRank([fell, unreachable]) is None


def _record(cell, model, mode, trial, stable, preferred, r0=None, failure=None):
    return {
        "id": TrialKey(cell, model, mode, trial).Id(),
        "cell": cell,
        "model": model,
        "mode": mode,
        "stable": stable,
        "preferred": preferred,
        "R0": r0,
        "failure": failure,
    }


def test_table3_rows_are_computed_from_the_records_with_cell_mean_averages():
    from drake_place.evaluation.paper_figures import Table3Figure

    records = [
        _record("plate@rack1", "NENO", "known", 0, True, True, 1.0),
        _record("plate@rack1", "NENO", "known", 1, False, False, 3.0, "unstable"),
        _record("bowl@flat", "NENO", "known", 0, True, False, 2.0),
        _record("bowl@flat", "NENO", "raw", 0, False, False, None, "ik"),
    ]
    rows = Table3Rows(records, ["plate@rack1", "bowl@flat"], Table3Figure)
    by = {(r["method"], r["scene"]): r for r in rows}
    plate = by[("NENO known", "plate@rack1")]
    assert plate["stable"] == 50.0 and plate["preferred"] == 50.0 and plate["R0"] == 2.0
    assert plate["failures"] == {"unstable": 1}
    assert plate["paper"] == {"R0": 1.8, "stable": 100, "preferred": 100}
    average = by[("NENO known", "average")]
    assert average["stable"] == pytest.approx((50.0 + 100.0) / 2)
    assert average["R0"] == pytest.approx((2.0 + 2.0) / 2)
    raw = by[("NENO raw", "average")]
    assert raw["R0"] is None and raw["stable"] == 0.0 and raw["paper"]["stable"] == 82
    assert ("SESO known", "average") not in by  # No records, no rows.


# ---- Held-out models. ----


def test_the_shipped_model_saw_the_table3_objects_so_it_is_not_neno():
    from drake_place.learning import DefaultModelPath, LoadPlacementModel

    path = DefaultModelPath()
    model = LoadPlacementModel(path)
    tasks = TrainingTasks.OfModel(model)
    assert {"plate", "bowl", "martini_glass"} <= tasks.Categories()
    with pytest.raises(LearningScenarioError, match="category plate and dish_rack_spikes_1"):
        CheckNeverSaw(model, path, "plate_1", "dish_rack_spikes_1")
    assert CheckSaw(model, path, "plate_1", "dish_rack_spikes_1") is True
    assert CheckSaw(model, path, "martini_glass_1", "dish_rack_spikes_1") is False


def test_held_out_training_leaves_out_the_category_and_the_area(tmp_path):
    from drake_place.evaluation.held_out_models import HeldOutModel
    from drake_place.learning.training import ResolveDataset

    dataset = ResolveDataset("tiny", out_root=tmp_path, progress=False)
    with pytest.raises(ValueError, match="no rows left"):
        HeldOutModel(dataset, "box_2", "pen_holder_cup_1", tmp_path / "m", progress=False)
    model, path = HeldOutModel(
        dataset, "box_2", "dish_rack_spikes_1", tmp_path / "m", progress=False
    )
    assert TrainingTasks.OfModel(model).pairs == (("pen_1", "pen_holder_cup_1"),)
    assert list(model.metadata["options"]["held_out_categories"]) == ["box"]
    again, same = HeldOutModel(
        dataset, "box_2", "dish_rack_spikes_1", tmp_path / "m", progress=False
    )
    assert same == path and TrainingTasks.OfModel(again).pairs == ((("pen_1", "pen_holder_cup_1")),)
    with pytest.raises(LearningScenarioError, match="pen_holder_cup_1"):
        CheckNeverSaw(model, path, "spoon_1", "pen_holder_cup_1")
    from drake_place.learning.training import TrainingError, TrainingOptions, TrainPlacementModel

    with pytest.raises(TrainingError, match="without a semantic dataset"):
        TrainPlacementModel(dataset, dataset, TrainingOptions(held_out_areas=("x",)))


# ---- Layouts. ----


def _rest_pose(asset, xy, surface_z: float, lift: float = 0.0) -> np.ndarray:
    from pydrake.math import RollPitchYaw

    R = RollPitchYaw(np.deg2rad(asset.rest_rpy_deg)).ToRotationMatrix().matrix()
    corners = np.array(
        [
            [x, y, z]
            for x in (asset.bbox_min[0], asset.bbox_max[0])
            for y in (asset.bbox_min[1], asset.bbox_max[1])
            for z in (asset.bbox_min[2], asset.bbox_max[2])
        ]
    )
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = [xy[0], xy[1], surface_z - (corners @ R.T)[:, 2].min() + lift]
    return X


def test_settle_layout_keeps_a_resting_box_and_flags_a_dropped_cup_and_a_wrong_base():
    from station.generators.library import LoadLibrary
    from station.scenario import LoadScenario
    from station.scenes.layout_settling import SettleLayout

    scenario = LoadScenario(name="starter")
    objects = LoadLibrary().objects
    table_z = 0.741484  # flat_surface_table_1 at (0.45, 0.75).
    poses = {
        "box_2": _rest_pose(objects["box_2"], (0.6, 0.85), table_z),
        "cup_1": _rest_pose(objects["cup_1"], (0.85, 1.05), table_z, lift=0.15),
        "plate_1": _rest_pose(objects["plate_1"], (0.2, 1.0), table_z),
    }
    bases = {"box_2": "table", "cup_1": "table", "plate_1": "dish_rack"}
    settled = {s.name: s for s in SettleLayout(scenario, poses, bases)}
    assert settled["box_2"].stable and settled["box_2"].translation_m < 0.01
    assert not settled["cup_1"].stable and settled["cup_1"].drop_m > 0.1
    assert settled["plate_1"].still and not settled["plate_1"].supported
    assert not settled["plate_1"].stable


def test_rubric_scores_areas_and_scales_by_the_placed_fraction():
    def j(area, stable, correct, preferred, placed=True):
        return {"area": area, "placed": placed, "stable": stable, "correct": correct,
                "preferred": preferred}  # fmt: skip

    score, per_area = RubricScore([j("table", True, True, True), j("table", True, False, False)])
    assert per_area == {"table": pytest.approx(5 * (1.0 + 0.5) / 2)} and score == per_area["table"]
    score, per_area = RubricScore(
        [j("table", True, True, True), j("", False, False, False, placed=False)]
    )
    assert per_area == {"table": 5.0} and score == pytest.approx(2.5)
    assert AreaOfPile("book_2", {"book_2": "book_1", "book_1": "desk"}, {"desk": "flat"}) == "desk"
    assert AreaOfPile("a", {"a": "b", "b": "a"}, {"desk": "flat"}) == ""  # A cycle ends nowhere.


# ---- The command. ----


def test_experiment_table7_runs_resumes_and_keeps_the_contract(tmp_path, capsys):
    out, md, records = tmp_path / "t7.json", tmp_path / "t7.md", tmp_path / "t7.jsonl"
    argv = ["experiment", "table7", "--scenes", "office_2", "--max-objects", "3",
            "--methods", "vertical,ours", "--json", str(out), "--markdown", str(md),
            "--records", str(records), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    rows = json.loads(out.read_text())["rows"]
    assert {(r["scene"], r["method"]) for r in rows} == {
        ("office_2", "vertical"), ("office_2", "ours"), ("average", "vertical"),
        ("average", "ours"),
    }  # fmt: skip
    for r in rows:
        assert {"scene", "method", "stable", "correct", "score", "paper"} <= set(r)
        assert 0.0 <= r["stable"] <= 100.0 and 0.0 <= r["score"] <= 5.0
    ours = next(r for r in rows if r["method"] == "ours" and r["scene"] == "office_2")
    assert ours["paper"] == {"stable": 83, "correct": 88, "score": 4.9}
    lines = records.read_text().splitlines()
    assert len(lines) == 2 and all(json.loads(x)["num_objects"] == 3 for x in lines)
    assert "Sc (automatic rubric)" in md.read_text()
    assert main(argv) == 0  # Everything recorded: nothing runs again.
    assert records.read_text().splitlines() == lines
    assert json.loads(out.read_text())["rows"] == rows
    more = [a if a != "office_2" else "office_2,office_3" for a in argv] + ["--tabulate-only"]
    assert main(more) == 0  # office_3 is not recorded: left out, not run.
    assert records.read_text().splitlines() == lines
    assert json.loads(out.read_text())["rows"] == rows


def test_experiment_table3_one_raw_trial_is_recorded_and_classified(tmp_path):
    out, md, records = tmp_path / "t3.json", tmp_path / "t3.md", tmp_path / "t3.jsonl"
    argv = ["experiment", "table3", "--cells", "bowl@flat", "--trials", "1", "--models", "SESO",
            "--modes", "raw", "--json", str(out), "--markdown", str(md), "--records",
            str(records), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    (record,) = [json.loads(x) for x in records.read_text().splitlines()]
    assert record["id"] == "bowl@flat/SESO/raw/0" and record["seed"] == 0
    assert record["candidates"]["perceived"] and record["candidates"]["scored"] > 0
    assert record["stable"] == (record["failure"] is None)
    assert record["R0"] is None and record["seso_pair_in_training"] is True
    rows = json.loads(out.read_text())["rows"]
    assert [r["scene"] for r in rows] == ["bowl@flat", "average"]
    assert rows[0]["stable"] == (100.0 if record["stable"] else 0.0)
    assert "## Failures" in md.read_text()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["table3", "--cells", "plate@hook"], "--cells"),
        (["table3", "--modes", "known,psychic"], "--modes"),
        (["table7", "--methods", "random"], "--methods"),
        (["table7", "--execute"], "--execute"),
        (["table3", "--trials", "0"], "--trials"),
        (["table3", "--seed", "-1"], "--seed"),
        (["table3", "--grasp-offset", "-0.01"], "--grasp-offset"),
        (["loading", "--execute", "--methods", "vertical"], "--methods"),
        (["table7", "--scenes", "office_9"], "office_9"),
    ],
)
def test_experiment_bad_options_are_one_line_errors(extra, message, tmp_path, capsys):
    argv = ["experiment", *extra, "--json", str(tmp_path / "a.json"), "--markdown",
            str(tmp_path / "a.md"), "--records", str(tmp_path / "r.jsonl")]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_table3_ci_spec_leaves_training_pairs_for_every_ci_cell():
    from drake_place.labeling.dataset_spec import LoadDatasetSpec
    from station.generators.library import LoadLibrary

    spec = LoadDatasetSpec("table3_ci")
    objects = LoadLibrary().objects
    pairs = [(o, a) for group in spec.pairs for o in group.objects for a in group.areas]
    for name in ("plate@rack1", "martini@stemware", "bowl@flat"):
        cell = ParseCell(name)
        category = objects[cell.object_asset].category
        left = [p for p in pairs if objects[p[0]].category != category and p[1] != cell.area_asset]
        assert left, name


def test_run_takes_a_table3_trial_scene(tmp_path):
    out = tmp_path / "run.json"
    argv = ["run", "table3/bowl@flat", "--seed", "4", "--no-meshcat", "--json", str(out)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    (obj,) = data["objects"]
    assert obj["name"] == "bowl_1" and obj["candidates"]["perceived"]
    assert data["trials"][0]["seed"] == 4


@pytest.mark.slow
def test_experiment_loading_executed_by_the_arm_records_the_run(tmp_path):
    out, md, records = tmp_path / "l.json", tmp_path / "l.md", tmp_path / "l.jsonl"
    argv = ["experiment", "loading", "--scenes", "fridge", "--max-objects", "2", "--execute",
            "--json", str(out), "--markdown", str(md), "--records", str(records),
            "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    (record,) = [json.loads(x) for x in records.read_text().splitlines()]
    assert record["executed"] and record["id"] == "fridge[:2]/ours/executed/0"
    assert len(record["objects"]) == 2
    for o in record["objects"]:
        assert o["stable"] == (o["failure"] is None)


def test_jobs_run_in_workers_and_a_dying_worker_fails_only_its_own_job():
    import math
    import os

    from drake_place.evaluation.trial_workers import RunJobs

    done = {}
    jobs = [(math.sqrt, (4.0,)), (os._exit, (3,)), (math.sqrt, (-1.0,)), (math.sqrt, (9.0,))]
    RunJobs(jobs, 2, lambda i, status, value: done.__setitem__(i, (status, value)))
    assert done[0] == ("ok", 2.0) and done[3] == ("ok", 3.0)
    assert done[1] == ("error", "the worker died (exit code 3)")
    assert done[2][0] == "error" and "ValueError" in done[2][1]


def test_piles_group_each_object_with_what_it_stands_on():
    from station.scenes.layout_settling import Piles

    bases = {"b": "a", "a": "table", "c": "table", "d": "c", "e": "d"}
    piles = sorted(sorted(p) for p in Piles(["a", "b", "c", "d", "e"], bases))
    assert piles == [["a", "b"], ["c", "d", "e"]]
