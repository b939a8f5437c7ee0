"""A labelled dataset's placements described again as the robot would see them.

A stability dataset built from model clouds (`cloud_source: model`) has labels from simulating
the object's model at each placement X_WO, and features from exact surface samples. At run time
the scorer sees the simulated Kinect's clouds instead: partial, noisy objects fused from a few
views, areas with millimetres of depth noise. Features of the same placement then differ (the
height histograms and the contact features are sensitive to a few millimetres), and a model
learnt on exact clouds misjudges them.

`DerivePerceivedDataset` keeps every label (the physics does not change) and adds, per pair,
the same placements with features from simulated Kinect clouds of the same object and area (the
object fused from 5 views, the area from one; `dataset_build._perceived_clouds`, seeded per
pair). As at run time, each placement is first lowered onto the perceived area until the
perceived object touches it (`sampling.LowerPoses`, by at most MAX_SHIFT_M). The derived
dataset holds both versions: its manifest lists the source's shards (copied) and the perceived
ones (`perceived_*.npz`), and every shard has a `perceived` column (0 exact, 1 perceived).
Pairs whose object the Kinect does not see (fewer than 30 points) keep only their exact rows
(`perceived_missing` in the manifest). Resumable: finished shards are kept.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from drake_place.candidates.sampling import LowerPoses
from drake_place.cloud import Cloud
from drake_place.features.stability_features import ComputeStabilityFeatures
from drake_place.labeling.dataset_build import (
    SCHEMA_VERSION,
    AtomicSavez,
    CheckDataset,
    DatasetError,
    _atomic_write_text,
    _loads,
    _perceived_clouds,
    _Runner,
)
from station.generators.library import LoadLibrary

# A placement is lowered onto the perceived area by at most this much (m); farther, the Kinect
# did not see what holds it up, and it keeps its true height.
MAX_SHIFT_M = 0.02
PERCEIVED_SEED_OFFSET = 7919  # Seeds the perceived clouds apart from the source's seeds.


def _PerceivePair(manifest: dict, pair_index: int, src: Path, out: Path) -> int:
    """Writes the perceived shards of one pair; returns how many it wrote."""
    tasks = [t for t in manifest["tasks"] if t["pair"] == pair_index]
    todo = [t for t in tasks if not _loads(out / _PerceivedFile(t))]
    if not todo:
        return 0
    library = LoadLibrary()
    pair = manifest["pairs"][pair_index]
    obj, area = library.objects[pair["object"]], library.areas[pair["area"]]
    seed = int(
        np.random.SeedSequence(
            [manifest["spec"]["seed"], pair_index, PERCEIVED_SEED_OFFSET]
        ).generate_state(1)[0]
    )
    pair_path = out / f"pairs/perceived_{pair_index:05d}.npz"
    if _loads(pair_path):
        with np.load(pair_path) as d:
            object_cloud = Cloud(d["object_xyz"], None, d["object_normals"])
            area_cloud = Cloud(d["area_xyz"], None, d["area_normals"])
    else:
        try:
            object_cloud, area_cloud = _perceived_clouds(obj, area, seed)
        except DatasetError:
            return -1  # The simulated Kinect does not see it (a tuning fork's prongs).
        AtomicSavez(
            pair_path,
            object_xyz=object_cloud.xyz,
            object_normals=object_cloud.normals,
            area_xyz=area_cloud.xyz,
            area_normals=area_cloud.normals,
        )
    for t in todo:
        with np.load(src / t["file"]) as data:
            arrays = {k: data[k] for k in data.files}
        X_WO = LowerPoses(object_cloud, arrays["X_WO"], area_cloud, max_shift_m=MAX_SHIFT_M)
        arrays["features"] = np.asarray(
            ComputeStabilityFeatures(
                object_cloud, area_cloud, X_WO, kind=manifest["spec"]["feature_kind"]
            ),
            dtype=np.float32,
        )
        arrays["X_WO_perceived"] = X_WO
        arrays["perceived"] = np.ones(len(X_WO), dtype=np.int8)
        AtomicSavez(out / _PerceivedFile(t), **arrays)
    return len(todo)


def _PerceivedFile(task: dict) -> str:
    return f"shards/perceived_{task['index']:05d}.npz"


def DerivePerceivedDataset(
    src: Path, out: Path, *, workers: int = 1, progress: bool = True
) -> dict:
    """Writes (or resumes writing) the derived dataset of `src` into `out`; returns a summary
    {pairs, shards, rows, seconds}."""
    src, out = Path(src), Path(out)
    CheckDataset(src)
    manifest = json.loads((src / "manifest.json").read_text())
    if manifest["spec"]["kind"] != "stability":
        raise DatasetError(f"{src}: a {manifest['spec']['kind']} dataset, expected stability")
    if manifest.get("derived_from"):
        raise DatasetError(f"{src}: already a derived dataset (of {manifest['derived_from']})")
    start = time.perf_counter()
    (out / "shards").mkdir(parents=True, exist_ok=True)
    (out / "pairs").mkdir(parents=True, exist_ok=True)
    derived = dict(manifest)
    derived["derived_from"] = {"dataset": str(src), "spec_digest": manifest["spec_digest"]}
    derived["spec"] = dict(manifest["spec"]) | {"name": manifest["spec"]["name"] + "_perceived"}
    old_path = out / "manifest.json"
    if old_path.exists():
        old = json.loads(old_path.read_text())
        if old.get("derived_from", {}).get("spec_digest") != manifest["spec_digest"]:
            raise DatasetError(f"{out}: holds another dataset; use a new folder")
    # The exact shards, copied with their `perceived` column.
    tasks = []
    for t in manifest["tasks"]:
        target = out / t["file"]
        if not _loads(target):
            with np.load(src / t["file"]) as data:
                arrays = {k: data[k] for k in data.files}
            arrays["perceived"] = np.zeros(len(arrays["pair_id"]), dtype=np.int8)
            arrays["X_WO_perceived"] = arrays["X_WO"]  # The pose the features describe.
            AtomicSavez(target, **arrays)
        tasks.append(dict(t))
    for path in (src / "pairs").glob("pair_*.npz"):
        if not (out / "pairs" / path.name).exists():
            shutil.copyfile(path, out / "pairs" / path.name)
    pairs = sorted({t["pair"] for t in manifest["tasks"]})
    run = _Runner(workers, None)
    written, missing = 0, []
    try:
        bar = tqdm(total=len(pairs), desc="perceived features", disable=not progress)
        for i, n in run.map(_PerceivePair, [(manifest, p, src, out) for p in pairs]):
            if n < 0:
                missing.append(pairs[i])
            written += max(n, 0)
            bar.update()
        bar.close()
    finally:
        run.close()
    # The manifest lists the perceived shards of the pairs the Kinect saw.
    for t in manifest["tasks"]:
        if t["pair"] not in missing:
            tasks.append(dict(t) | {"index": len(tasks), "file": _PerceivedFile(t)})
    derived["tasks"] = tasks
    derived["perceived_missing"] = [manifest["pairs"][p] for p in sorted(missing)]
    derived["schema_version"] = SCHEMA_VERSION
    _atomic_write_text(old_path, json.dumps(derived, indent=1))
    check = CheckDataset(out)
    return {
        "pairs": len(pairs),
        "pairs_not_seen": len(missing),
        "shards_written": written,
        "rows": check["rows"],
        "seconds": time.perf_counter() - start,
    }
