"""Dataset builds: incremental shards, resuming after kill -9, determinism, a dask cluster."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drake_place.labeling.dataset_build import BuildDataset, CheckDataset, DatasetError, LoadDataset
from drake_place.labeling.dataset_spec import DatasetSpecError, LoadDatasetSpec

LABEL_KEYS = ("stable", "preferred", "correct", "label", "X_WO", "X_WO_settled", "features")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny dataset built once, in this process."""
    out = tmp_path_factory.mktemp("reference")
    summary = BuildDataset(LoadDatasetSpec("tiny"), out, progress=False)
    return out, summary


def _arrays(folder: Path) -> dict[str, np.ndarray]:
    return LoadDataset(folder)[1]


def test_tiny_dataset_builds_and_checks(reference):
    out, summary = reference
    assert summary.tests == 40 and summary.shards_done == 8
    check = CheckDataset(out)
    assert check["rows"] == 40 and check["pairs"] == 2
    manifest, data = LoadDataset(out)
    assert data["features"].shape == (40, 145)
    assert len(manifest["feature_names"]) == 145
    assert set(np.unique(data["half"])) == {0, 1}
    # A label is stable AND preferred.
    np.testing.assert_array_equal(data["label"], data["stable"] & data["preferred"])
    assert check["stable_fraction"] == pytest.approx(data["stable"].mean())
    assert check["preferred_fraction"] == pytest.approx(data["preferred"].mean())
    assert check["positive_fraction"] == pytest.approx(data["label"].mean())
    assert all(r == "" for r, s in zip(data["reason"], data["stable"], strict=True) if s)


def test_rebuilding_resumes_and_gives_identical_labels(reference, tmp_path):
    out, _ = reference
    again = BuildDataset(LoadDatasetSpec("tiny"), out, progress=False)
    assert again.shards_done == 0 and again.shards_skipped == 8
    fresh = tmp_path / "fresh"
    BuildDataset(LoadDatasetSpec("tiny"), fresh, progress=False)
    a, b = _arrays(out), _arrays(fresh)
    for key in LABEL_KEYS:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_a_build_killed_with_sigkill_resumes_where_it_stopped(reference, tmp_path):
    out = tmp_path / "killed"
    command = [
        sys.executable,
        "-m",
        "drake_place.cli",
        "dataset",
        "build",
        "tiny",
        "--out",
        str(out),
    ]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and len(list((out / "shards").glob("shard_*.npz"))) < 2:
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    done_before = len(list((out / "shards").glob("shard_*.npz")))
    assert 2 <= done_before < 8, done_before
    with pytest.raises(DatasetError):
        CheckDataset(out)  # Incomplete.
    summary = BuildDataset(LoadDatasetSpec("tiny"), out, progress=False)
    assert summary.shards_skipped >= done_before
    a, b = _arrays(reference[0]), _arrays(out)
    for key in LABEL_KEYS:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_a_folder_of_another_spec_is_refused(reference, tmp_path):
    out, _ = reference
    with pytest.raises(DatasetError, match="another spec"):
        BuildDataset(LoadDatasetSpec("tiny"), out, limit=4, progress=False)


def test_bad_specs_name_the_file_and_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("kind: stability\npairs: [{objects: [no_such_object], areas: [floor]}]\n")
    from drake_place.labeling.dataset_build import ResolvePairs

    with pytest.raises(DatasetSpecError, match="pairs\\[0\\].objects"):
        ResolvePairs(LoadDatasetSpec(str(path)))
    path.write_text("kind: sometimes\npairs: [{objects: [pen], areas: [floor]}]\n")
    with pytest.raises(DatasetSpecError, match="bad.yaml: field 'kind'"):
        LoadDatasetSpec(str(path))


def _start(command: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(command, stdout=log.open("w"), stderr=subprocess.STDOUT)


def test_build_through_a_local_dask_cluster_gives_the_same_labels(reference, tmp_path):
    bin_dir = Path(sys.executable).parent
    scheduler_file = tmp_path / "scheduler.json"
    processes = [
        _start(
            [
                str(bin_dir / "dask"),
                "scheduler",
                "--scheduler-file",
                str(scheduler_file),
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--dashboard-address",
                "127.0.0.1:0",
            ],
            tmp_path / "scheduler.log",
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        for k in range(2):
            processes.append(
                _start(
                    [
                        str(bin_dir / "dask"),
                        "worker",
                        address,
                        "--nthreads",
                        "1",
                        "--nworkers",
                        "1",
                        "--no-dashboard",
                        "--host",
                        "127.0.0.1",
                    ],
                    tmp_path / f"worker{k}.log",
                )
            )
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        out = tmp_path / "dask"
        summary = BuildDataset(LoadDatasetSpec("tiny"), out, scheduler=address, progress=False)
        assert summary.tests == 40
        a, b = _arrays(reference[0]), _arrays(out)
        for key in LABEL_KEYS:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    finally:
        for process in processes[::-1]:
            process.terminate()
        for process in processes:
            process.wait(timeout=30)


def test_dataset_cli_builds_with_a_limit_and_checks(tmp_path):
    out = tmp_path / "cli"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_place.cli",
            "dataset",
            "build",
            "tiny",
            "--out",
            str(out),
            "--limit",
            "10",
            "--workers",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    assert "tests/s" in result.stdout
    check = subprocess.run(
        [sys.executable, "-m", "drake_place.cli", "dataset", "check", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert check.returncode == 0 and "complete" in check.stdout
    assert CheckDataset(out)["rows"] == 10


@pytest.mark.parametrize("name, limit, rows", [("single_object", 3, 3), ("raw_clouds", 1, 1)])
def test_the_papers_stability_datasets_build_a_small_version(tmp_path, name, limit, rows):
    out = tmp_path / name
    BuildDataset(LoadDatasetSpec(name), out, limit=limit, progress=False)
    check = CheckDataset(out)
    assert check["rows"] == rows
    manifest, data = LoadDataset(out)
    assert data["features"].shape == (rows, 145) and np.all(np.isfinite(data["features"]))


def test_the_semantic_dataset_grades_every_pair(tmp_path):
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    manifest, data = LoadDataset(_build(tmp_path, "semantic"))
    assert len(data["grade"]) == len(library.objects) * len(library.areas)
    for o, a, g in zip(
        data["object_id"][:50], data["area_id"][:50], data["grade"][:50], strict=True
    ):
        assert g == library.grade(manifest["categories"][o], manifest["area_kinds"][a])


def _build(tmp_path: Path, name: str) -> Path:
    out = tmp_path / name
    BuildDataset(LoadDatasetSpec(name), out, progress=False)
    return out


def test_perturbation_test_keeps_a_flat_box_stable():
    from drake_place.labeling.stability_test import (
        StabilityTester,
        StabilityTestParams,
        WeldedModel,
    )
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    table, box = library.areas["flat_surface_table_1"], library.objects["box_2"]
    tester = StabilityTester(
        box.file, [WeldedModel(table.file, np.eye(4))], StabilityTestParams(perturb=True), 0.15
    )
    X = np.eye(4)
    X[2, 3] = table.surface_height_m
    result = tester.Test(X, seed=1)
    assert result.stable, result.reason


def test_perceived_features_keep_the_labels_and_describe_kinect_clouds(reference, tmp_path):
    from drake_place.labeling.perceived_features import DerivePerceivedDataset

    src, _ = reference
    out = tmp_path / "perceived"
    summary = DerivePerceivedDataset(src, out, progress=False)
    exact = _arrays(src)
    manifest, both = LoadDataset(out)
    n = len(exact["label"])
    assert summary["rows"] == len(both["label"]) > n
    first, second = both["perceived"] == 0, both["perceived"] == 1
    assert first.sum() == n and second.sum() > 0
    np.testing.assert_array_equal(both["features"][first], exact["features"])
    # The same placements and labels; other features; each pose only moved vertically.
    rows = np.flatnonzero(np.isin(exact["pair_id"], np.unique(both["pair_id"][second])))
    for key in ("label", "stable", "X_WO", "pair_id"):
        np.testing.assert_array_equal(both[key][second], exact[key][rows])
    assert not np.allclose(both["features"][second], exact["features"][rows])
    moved = both["X_WO_perceived"][second] - exact["X_WO"][rows]
    assert np.abs(moved[:, :, :3]).max() == 0 and np.abs(moved[:, :2, 3]).max() == 0
    assert np.abs(moved[:, 2, 3]).max() <= 0.02  # Noise, not a different pose.
    assert np.abs(moved[:, 2, 3]).max() > 0
    # Resuming writes nothing new and gives the same dataset.
    again = DerivePerceivedDataset(src, out, progress=False)
    assert again["shards_written"] == 0
    np.testing.assert_array_equal(_arrays(out)["features"], both["features"])


def test_lowered_poses_touch_the_base_from_above():
    from drake_place.candidates.sampling import LowerPoses
    from drake_place.cloud import Cloud

    rng = np.random.default_rng(0)
    box = Cloud(rng.uniform(-0.05, 0.05, (400, 3)))
    floor_xy = rng.uniform(-0.3, 0.3, (4000, 2))
    floor = Cloud(np.column_stack([floor_xy, np.zeros(len(floor_xy))]))
    X = np.tile(np.eye(4), (2, 1, 1))
    X[:, 2, 3] = [0.3, -0.02]  # Above the floor, and sunk into it.
    lowered = LowerPoses(box, X, floor)
    np.testing.assert_allclose(lowered[:, 2, 3], -box.xyz[:, 2].min(), atol=1e-12)
    far = np.eye(4)
    far[:2, 3] = [5.0, 5.0]
    np.testing.assert_array_equal(LowerPoses(box, far, floor)[0], far)  # Nothing below: kept.
