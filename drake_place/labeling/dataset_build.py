"""Building labelled datasets from a spec: incremental, resumable, local or on a dask cluster.

Layout of a dataset folder DIR (schema version SCHEMA_VERSION):
- `manifest.json`: the spec and its digest, the objects, areas and pairs, the shard tasks, the
  feature names; written before any shard.
- `pairs/pair_NNNNN.npz`: per pair, its clouds (object in its frame O, area in W) and its
  candidate placements (X_WO, configuration), computed once.
- `shards/shard_NNNNN.npz`: per task, one row per placement: `stable`, `preferred`, `correct`,
  `label` (stable AND preferred), `settled`, `supported`, `translation_m`, `rotation_rad`,
  `sim_time_s`, `reason` (why unstable), `features` (float32, n x D), `X_WO`, `X_WO_settled`
  (n x 4 x 4), `configuration`, `object_id`, `area_id` (into the manifest's lists), `pair_id`,
  `half` (0 train / 1 test), `candidate_index`, `seed`, `schema_version`.
  Semantic datasets instead have one row per pair: `grade`, `correct`, `object_id`, `area_id`.

Every file is written to a temporary name and renamed, so a build killed at any moment (even
kill -9) leaves only complete files; a restarted build skips the shards that load and does the
rest. The same spec and seed give the same labels (the arrays; zip timestamps aside).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import AddModel, AddWeld, ModelDirective
from tqdm import tqdm

from drake_place.cloud import Cloud
from drake_place.labeling.dataset_spec import DatasetSpec, DatasetSpecError
from drake_place.labeling.stability_test import StabilityTester, WeldedModel
from drake_place.perception.model_points import SampleModelSurface
from drake_place.pipeline.task_runner import SchedulerError, TaskRunner

SCHEMA_VERSION = 1


class DatasetError(ValueError):
    """A dataset folder that is not (or not yet) a complete dataset of its manifest."""


@dataclass(frozen=True)
class Pair:
    index: int
    object: str
    area: str


@dataclass(frozen=True)
class Task:
    """One shard: placements [start, stop) of pair `pair`."""

    index: int
    pair: int
    start: int
    stop: int

    @property
    def file(self) -> str:
        return f"shards/shard_{self.index:05d}.npz"


def _pair_seed(spec: DatasetSpec, pair: int) -> int:
    return int(np.random.SeedSequence([spec.seed, pair]).generate_state(1)[0])


def ResolvePairs(spec: DatasetSpec) -> list[Pair]:
    """Expands the spec's categories and kinds into (object, area) pairs, in a fixed order."""
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    pairs, seen = [], set()
    for i, group in enumerate(spec.pairs):
        objects = _expand(group.objects, library.objects, "category", f"pairs[{i}].objects")
        areas = _expand(group.areas, library.areas, "kind", f"pairs[{i}].areas")
        for o in objects:
            for a in areas:
                if (o, a) not in seen:
                    seen.add((o, a))
                    pairs.append(Pair(len(pairs), o, a))
    return pairs


def _expand(names: list[str], assets: dict, attribute: str, field_name: str) -> list[str]:
    out = []
    for name in names:
        if name in assets:
            out.append(name)
            continue
        matches = sorted(n for n, a in assets.items() if getattr(a, attribute) == name)
        if not matches:
            raise DatasetSpecError(
                f"field '{field_name}': '{name}' is no asset name or {attribute}"
            )
        out += matches
    return out


# ---- Writing files atomically. ----


def AtomicSavez(path: Path, **arrays) -> None:
    """Writes an .npz so that a reader never sees a partial file (temp file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=".npz")
    os.close(fd)
    try:
        np.savez(tmp, **arrays)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _atomic_write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def _loads(path: Path) -> bool:
    try:
        with np.load(path) as data:
            return int(data["schema_version"]) == SCHEMA_VERSION
    except Exception:
        return False


# ---- Clouds and candidates of a pair. ----


def _pair_clouds(spec: DatasetSpec, pair: Pair, seed: int) -> tuple[Cloud, Cloud]:
    """The object's cloud in its frame O and the area's cloud in W (area welded at W)."""
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    obj, area = library.objects[pair.object], library.areas[pair.area]
    if spec.cloud_source == "model":
        return (
            SampleModelSurface(obj.file, spec.cloud_spacing_m, seed),
            SampleModelSurface(area.file, spec.cloud_spacing_m, seed + 1),
        )
    return _perceived_clouds(obj, area, seed)


def _perceived_clouds(obj, area, seed: int) -> tuple[Cloud, Cloud]:
    """Simulated noisy Kinect clouds: the object fused from 5 views, the area from one view."""
    from pydrake.common.schema import Transform

    from drake_place.perception.perceive import PerceiveScenario
    from station.robots import KinectCameraConfig
    from station.scenario import ObjectInstance, Scenario
    from station.sensors import LookAtPose, WorldCameraConfig

    scenario = Scenario()
    scenario.random_seed = seed
    scenario.robot.kind = "none"

    scenario.directives = [
        ModelDirective(add_model=AddModel(name="area", file=area.file)),
        ModelDirective(add_weld=AddWeld(parent="world", child="area::base")),
    ]
    scenario.area_kinds = {"area": area.kind}
    X_WStart = RigidTransform([3.0, 3.0, 0.0])
    scenario.objects = [ObjectInstance(name="object", file=obj.file, X_WO=Transform(X_WStart))]
    centre = (np.asarray(area.bbox_min) + np.asarray(area.bbox_max)) / 2
    size = float(np.linalg.norm(np.subtract(area.bbox_max, area.bbox_min)))
    eye = centre + np.array([-1.0, -0.6, 1.0]) / np.sqrt(2.36) * max(1.4, 1.3 * size)
    camera = WorldCameraConfig(
        KinectCameraConfig("area_camera", "world"), "area_camera", LookAtPose(eye, centre)
    )
    scenario.cameras = {"area_camera": camera}
    perception = PerceiveScenario(scenario, seed=seed)
    clouds = {s.name: s.cloud for s in perception.segments}
    if "object" not in clouds or "area" not in clouds:
        raise DatasetError(f"perception missed {sorted(set(['object', 'area']) - set(clouds))}")
    return clouds["object"].transformed(X_WStart.inverse().GetAsMatrix4()), clouds["area"]


def PreparePair(spec: DatasetSpec, pair: Pair, out_dir: Path) -> int:
    """Writes (once) the pair file: clouds and a seeded random subset of the candidates.
    Returns how many candidates it holds."""
    from drake_place.candidates.sampling import SamplePlacements

    path = out_dir / f"pairs/pair_{pair.index:05d}.npz"
    if _loads(path):
        with np.load(path) as data:
            return len(data["configuration"])
    seed = _pair_seed(spec, pair.index)
    object_cloud, area_cloud = _pair_clouds(spec, pair, seed)
    candidates = SamplePlacements(
        object_cloud, area_cloud, seed=seed, spacing_m=spec.location_spacing_m, jitter=True
    )
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(candidates))[: spec.placements_per_pair]
    arrays = {
        "object_xyz": object_cloud.xyz,
        "area_xyz": area_cloud.xyz,
        "X_WO": candidates.X_WO[order],
        "configuration": candidates.configuration[order],
        "candidate_index": order,
        "n_sampled": candidates.n_sampled,
        "n_penetrating": candidates.n_penetrating,
        "schema_version": SCHEMA_VERSION,
    }
    for name, cloud in (("object", object_cloud), ("area", area_cloud)):
        if cloud.rgb is not None:
            arrays[f"{name}_rgb"] = cloud.rgb
        if cloud.normals is not None:
            arrays[f"{name}_normals"] = cloud.normals
    AtomicSavez(path, **arrays)
    return len(order)


def _load_pair_clouds(path: Path) -> tuple[Cloud, Cloud, dict]:
    with np.load(path) as data:
        d = {k: data[k] for k in data.files}
    object_cloud = Cloud(d["object_xyz"], d.get("object_rgb"), d.get("object_normals"))
    area_cloud = Cloud(d["area_xyz"], d.get("area_rgb"), d.get("area_normals"))
    return object_cloud, area_cloud, d


# ---- One shard. ----


def RunTask(spec: DatasetSpec, manifest: dict, task: Task, out_dir: Path) -> dict:
    """Labels one shard and writes it; returns a summary {tests, stable, seconds}."""
    from drake_place.features.stability_features import ComputeStabilityFeatures
    from drake_place.labeling.preference_labels import LabelPreference, PositiveLabel
    from station.generators.library import LoadLibrary

    start_time = time.perf_counter()
    path = out_dir / task.file
    pair = manifest["pairs"][task.pair]
    library = LoadLibrary()
    obj, area = library.objects[pair["object"]], library.areas[pair["area"]]
    object_cloud, area_cloud, d = _load_pair_clouds(out_dir / f"pairs/pair_{task.pair:05d}.npz")
    rows = slice(task.start, task.stop)
    X_WO = d["X_WO"][rows]
    params = spec.stability
    extent = float(np.linalg.norm(np.subtract(obj.bbox_max, obj.bbox_min)))
    tester = StabilityTester(obj.file, [WeldedModel(area.file, np.eye(4))], params, extent)
    seeds = [_pair_seed(spec, task.pair) + int(i) for i in range(task.start, task.stop)]
    results = [tester.Test(X, seed) for X, seed in zip(X_WO, seeds, strict=True)]
    preference = [
        LabelPreference(library, obj.name, area.kind, r.X_WO_settled[:3, :3])
        if r.stable
        else LabelPreference(library, obj.name, area.kind, X[:3, :3])
        for r, X in zip(results, X_WO, strict=True)
    ]
    features = ComputeStabilityFeatures(object_cloud, area_cloud, X_WO, kind=spec.feature_kind)
    n = len(results)
    AtomicSavez(
        path,
        stable=np.array([r.stable for r in results], dtype=bool),
        preferred=np.array([p.preferred for p in preference], dtype=bool),
        correct=np.array([p.correct for p in preference], dtype=bool),
        label=np.array(
            [PositiveLabel(r.stable, p) for r, p in zip(results, preference, strict=True)]
        ),
        settled=np.array([r.settled for r in results], dtype=bool),
        supported=np.array([r.supported for r in results], dtype=bool),
        translation_m=np.array([r.translation_m for r in results]),
        rotation_rad=np.array([r.rotation_rad for r in results]),
        sim_time_s=np.array([r.sim_time_s for r in results]),
        reason=np.array([r.reason for r in results], dtype=str),
        features=np.asarray(features, dtype=np.float32),
        X_WO=X_WO,
        X_WO_settled=np.array([r.X_WO_settled for r in results]),
        configuration=d["configuration"][rows],
        object_id=np.full(n, manifest["objects"].index(obj.name)),
        area_id=np.full(n, manifest["areas"].index(area.name)),
        pair_id=np.full(n, task.pair),
        half=(np.arange(task.start, task.stop) >= len(d["configuration"]) // 2).astype(np.int8),
        candidate_index=d["candidate_index"][rows],
        seed=np.array(seeds, dtype=np.int64),
        schema_version=SCHEMA_VERSION,
    )
    stable = int(sum(r.stable for r in results))
    return {"tests": n, "stable": stable, "seconds": time.perf_counter() - start_time}


def _write_semantic(spec: DatasetSpec, pairs: list[Pair], manifest: dict, out_dir: Path) -> None:
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    grades = [
        library.grade(library.objects[p.object].category, library.areas[p.area].kind) for p in pairs
    ]
    AtomicSavez(
        out_dir / "shards/shard_00000.npz",
        grade=np.array(grades, dtype=np.int8),
        correct=np.array(grades) >= 2,
        object_id=np.array([manifest["objects"].index(p.object) for p in pairs]),
        area_id=np.array([manifest["areas"].index(p.area) for p in pairs]),
        pair_id=np.arange(len(pairs)),
        schema_version=SCHEMA_VERSION,
    )


# ---- The build. ----


@dataclass
class BuildSummary:
    tests: int
    stable: int
    seconds: float  # The whole build.
    shards_done: int
    shards_skipped: int
    label_seconds: float = 0.0  # The labelling phase alone (after clouds and candidates).

    @property
    def tests_per_s(self) -> float:
        """Labelling throughput: stability tests (with features) per second."""
        seconds = self.label_seconds or self.seconds
        return self.tests / seconds if seconds > 0 else 0.0


def _manifest(spec: DatasetSpec, pairs: list[Pair], counts: list[int], limit: int | None) -> dict:
    from drake_place.features.stability_features import feature_names
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    objects = sorted({p.object for p in pairs})
    areas = sorted({p.area for p in pairs})
    per_pair = counts
    if limit is not None:
        per_pair = [min(c, math.ceil(limit / max(1, len(pairs)))) for c in counts]
    tasks = []
    if spec.kind == "stability":
        for pair, n in zip(pairs, per_pair, strict=True):
            for start in range(0, n, spec.shard_size):
                tasks.append(Task(len(tasks), pair.index, start, min(n, start + spec.shard_size)))
    else:
        tasks.append(Task(0, 0, 0, len(pairs)))
    return {
        "schema_version": SCHEMA_VERSION,
        "spec": dataclasses.asdict(spec),
        "spec_digest": spec.digest(),
        "limit": limit,
        "objects": objects,
        "categories": [library.objects[o].category for o in objects],
        "areas": areas,
        "area_kinds": [library.areas[a].kind for a in areas],
        "pairs": [
            {"object": p.object, "area": p.area, "candidates": c}
            for p, c in zip(pairs, counts, strict=True)
        ],
        "tasks": [dataclasses.asdict(t) | {"file": t.file} for t in tasks],
        "feature_names": feature_names(spec.feature_kind) if spec.kind == "stability" else [],
    }


def BuildDataset(
    spec: DatasetSpec,
    out_dir: Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    limit: int | None = None,
    progress: bool = True,
    on_task_done: Callable[[dict], None] | None = None,
) -> BuildSummary:
    """Builds (or resumes building) the dataset of `spec` in `out_dir`."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    pairs = ResolvePairs(spec)
    manifest_path = out_dir / "manifest.json"
    if manifest_path.exists():
        old = json.loads(manifest_path.read_text())
        if old.get("spec_digest") != spec.digest() or old.get("limit") != limit:
            raise DatasetError(
                f"{out_dir}: holds a dataset of another spec or --limit; use a new folder"
            )
    if limit is not None and spec.kind == "stability":
        pairs = pairs[: max(1, limit)]  # A small version: at most one pair per placement.
    run = _Runner(workers, scheduler)
    try:
        counts = [1] * len(pairs)
        if spec.kind == "stability":
            bar = tqdm(total=len(pairs), desc="clouds and candidates", disable=not progress)
            for i, count in run.map(PreparePair, [(spec, p, out_dir) for p in pairs]):
                counts[i] = count
                bar.update()
            bar.close()
        manifest = _manifest(spec, pairs, counts, limit)
        _atomic_write_text(manifest_path, json.dumps(manifest, indent=1))
        if spec.kind == "semantic":
            _write_semantic(spec, pairs, manifest, out_dir)
            return BuildSummary(len(pairs), 0, time.perf_counter() - start, 1, 0)
        tasks = [Task(t["index"], t["pair"], t["start"], t["stop"]) for t in manifest["tasks"]]
        todo = [t for t in tasks if not _loads(out_dir / t.file)]
        skipped = len(tasks) - len(todo)
        total = sum(t.stop - t.start for t in todo)
        tests = stable = 0
        label_start = time.perf_counter()
        bar = tqdm(total=total, unit="test", disable=not progress, desc=spec.name or "labels")
        for _, summary in run.map(RunTask, [(spec, manifest, t, out_dir) for t in todo]):
            tests += summary["tests"]
            stable += summary["stable"]
            bar.update(summary["tests"])
            if on_task_done is not None:
                on_task_done(summary)
        bar.close()
    finally:
        run.close()
    end = time.perf_counter()
    return BuildSummary(tests, stable, end - start, len(todo), skipped, end - label_start)


def _Runner(workers: int, scheduler: str | None):
    """A TaskRunner; an unreachable scheduler is a DatasetError."""
    try:
        return TaskRunner(workers, scheduler)
    except SchedulerError as e:
        raise DatasetError(str(e)) from e


# ---- Checking and loading. ----


def CheckDataset(out_dir: Path) -> dict:
    """Verifies a finished dataset; returns its summary, raises DatasetError listing problems."""
    out_dir = Path(out_dir)
    manifest_path = out_dir / "manifest.json"
    if not manifest_path.is_file():
        raise DatasetError(f"{out_dir}: no manifest.json (not a dataset folder)")
    manifest = json.loads(manifest_path.read_text())
    if manifest.get("schema_version") != SCHEMA_VERSION:
        raise DatasetError(
            f"{manifest_path}: schema version {manifest.get('schema_version')}, "
            f"this drake-place reads {SCHEMA_VERSION}"
        )
    problems, rows, stable, preferred, positive = [], 0, 0, 0, 0
    D = len(manifest["feature_names"])
    for t in manifest["tasks"]:
        path = out_dir / t["file"]
        if not _loads(path):
            problems.append(f"{t['file']}: missing or unreadable")
            continue
        with np.load(path) as data:
            n = len(data["pair_id"])
            if n != t["stop"] - t["start"]:
                problems.append(f"{t['file']}: {n} rows, expected {t['stop'] - t['start']}")
            if D:
                features = data["features"]
                if features.shape != (n, D) or not np.all(np.isfinite(features)):
                    problems.append(f"{t['file']}: features not finite of shape ({n}, {D})")
                stable += int(data["stable"].sum())
                preferred += int(data["preferred"].sum())
                positive += int(data["label"].sum())
        rows += n
    if problems:
        raise DatasetError(f"{out_dir}: " + "; ".join(problems[:10]))
    return {
        "rows": rows,
        "stable_fraction": stable / rows if rows and D else None,
        # Preferred orientation, and positive (the label: stable and preferred).
        "preferred_fraction": preferred / rows if rows and D else None,
        "positive_fraction": positive / rows if rows and D else None,
        "shards": len(manifest["tasks"]),
        "pairs": len(manifest["pairs"]),
    }


def LoadDataset(out_dir: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """The manifest and all shards concatenated (checked first)."""
    CheckDataset(out_dir)
    manifest = json.loads((Path(out_dir) / "manifest.json").read_text())
    parts: dict[str, list] = {}
    for t in manifest["tasks"]:
        with np.load(Path(out_dir) / t["file"]) as data:
            for key in data.files:
                if key != "schema_version":
                    parts.setdefault(key, []).append(data[key])
    return manifest, {k: np.concatenate(v) for k, v in parts.items()}
