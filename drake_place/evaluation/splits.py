"""Training/test splits of the paper's learning scenarios (Sec. VI-B), over a stability dataset's
rows (`object_id`, `area_id`, `pair_id`, `half`).

- SESO (same environment, same object): for every (object, area) pair, train on its first half
  of placements (`half` 0) and test on its second half (`half` 1). "The training data only
  contains the object and the placing environment to be tested."
- NENO (new environment, new object): for every test pair, train on the first halves of all the
  pairs whose object *and* area both differ from the test pair's, test on the test pair's second
  half. "For each task (of an object-area pair), the algorithm is trained without either the
  object or the placing area in the training set." The paper's 8 objects were 8 categories, so a
  new object also meant a new category; our library has several instances per category
  (plate_1, plate_2), so by default the test object's whole *category* leaves the training set
  (`object_key="category"`), which keeps the paper's information set; areas are left out one
  at a time (the paper kept the other two racks when testing on one). Pairs with the same
  (category, area) share a training set, so they form one fold.
- SENO (same environment, new object) and NESO (new environment, same object), from Jiang et al.
  (2012b): train on the first halves of the pairs with the same area and another category, or
  with the same object and another area.
- Leave-one-object-out (Table V, Sec. VIII-B; Table VI, Sec. VIII-C): train on every row of the
  other objects, test on every row of the object ("so that the testing object is always new").

Every split's test rows are the test half of whole pairs, so the test cases of SESO, NENO, SENO
and NESO are the same placements and their figures compare directly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Split:
    """One fold: row indices to train on and to test on."""

    name: str  # E.g. "NENO plate @ dish_rack_spikes_1".
    train: np.ndarray  # Row indices.
    test: np.ndarray  # Row indices.


def _object_keys(object_id: np.ndarray, manifest: dict, object_key: str) -> np.ndarray:
    if object_key == "instance":
        return np.asarray(object_id)
    if object_key == "category":
        return np.asarray(manifest["categories"])[np.asarray(object_id)]
    raise ValueError(f"object_key {object_key!r}: expected 'instance' or 'category'")


def SesoSplits(arrays: dict[str, np.ndarray], manifest: dict) -> list[Split]:
    """One fold per pair: its half 0 for training, its half 1 for testing."""
    pair, half = arrays["pair_id"], arrays["half"]
    splits = []
    for p in np.unique(pair):
        name = f"SESO {manifest['pairs'][p]['object']} @ {manifest['pairs'][p]['area']}"
        train = np.flatnonzero((pair == p) & (half == 0))
        test = np.flatnonzero((pair == p) & (half == 1))
        splits.append(Split(name, train, test))
    return splits


def _pair_keys(arrays: dict[str, np.ndarray], manifest: dict, object_key: str):
    pair = arrays["pair_id"]
    pairs = np.unique(pair)
    first = np.array([np.flatnonzero(pair == p)[0] for p in pairs])
    objects = _object_keys(arrays["object_id"][first], manifest, object_key)
    areas = arrays["area_id"][first]
    return pairs, objects, areas, np.asarray(arrays["object_id"])[first]


def _grouped(
    name: str,
    arrays: dict[str, np.ndarray],
    manifest: dict,
    object_key: str,
    train_pairs_of: Callable[[int, np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    group_by_instance: bool = False,
) -> list[Split]:
    """Folds of pairs with the same (object key, area); `train_pairs_of(i, object keys, areas,
    object ids)` is the mask of the pairs to train on for pair i."""
    pair, half = arrays["pair_id"], arrays["half"]
    pairs, objects, areas, instances = _pair_keys(arrays, manifest, object_key)
    folds: dict[tuple, list[int]] = {}
    for i in range(len(pairs)):
        key = (instances[i] if group_by_instance else objects[i], areas[i])
        folds.setdefault(key, []).append(i)
    splits = []
    for members in folds.values():
        i = members[0]
        train_pairs = pairs[train_pairs_of(i, objects, areas, instances)]
        test_pairs = pairs[members]
        label = objects[i] if object_key == "category" else manifest["objects"][instances[i]]
        splits.append(
            Split(
                f"{name} {label} @ {manifest['areas'][areas[i]]}",
                np.flatnonzero(np.isin(pair, train_pairs) & (half == 0)),
                np.flatnonzero(np.isin(pair, test_pairs) & (half == 1)),
            )
        )
    return splits


def NenoSplits(
    arrays: dict[str, np.ndarray], manifest: dict, object_key: str = "category"
) -> list[Split]:
    """Folds whose training pairs share neither the object (by `object_key`) nor the area."""
    return _grouped(
        "NENO",
        arrays,
        manifest,
        object_key,
        lambda i, objects, areas, _: (objects != objects[i]) & (areas != areas[i]),
    )


def SenoSplits(
    arrays: dict[str, np.ndarray], manifest: dict, object_key: str = "category"
) -> list[Split]:
    """Folds trained on the same area with other objects (by `object_key`)."""
    return _grouped(
        "SENO",
        arrays,
        manifest,
        object_key,
        lambda i, objects, areas, _: (objects != objects[i]) & (areas == areas[i]),
    )


def NesoSplits(arrays: dict[str, np.ndarray], manifest: dict) -> list[Split]:
    """Folds trained on the same object instance in the other areas."""
    return _grouped(
        "NESO",
        arrays,
        manifest,
        "instance",
        lambda i, _, areas, ids: (ids == ids[i]) & (areas != areas[i]),
        group_by_instance=True,
    )


def LeaveOneObjectOut(object_id: np.ndarray, names: list[str] | None = None) -> list[Split]:
    """One fold per object: train on all rows of the others, test on all of its rows."""
    object_id = np.asarray(object_id)
    splits = []
    for o in np.unique(object_id):
        label = names[o] if names is not None else str(o)
        splits.append(
            Split(
                f"leave out {label}",
                np.flatnonzero(object_id != o),
                np.flatnonzero(object_id == o),
            )
        )
    return splits


def CheckDisjoint(
    split: Split, arrays: dict[str, np.ndarray], manifest: dict, object_key: str = "category"
) -> None:
    """Raises AssertionError unless no training row shares the object or area of a test row."""
    objects = _object_keys(arrays["object_id"], manifest, object_key)
    areas = arrays["area_id"]
    shared_objects = set(objects[split.train]) & set(objects[split.test])
    shared_areas = set(areas[split.train]) & set(areas[split.test])
    if shared_objects or shared_areas:
        raise AssertionError(
            f"{split.name}: training shares objects {shared_objects} / areas {shared_areas}"
        )
