"""The models of the robot trials' learning scenarios (Table III, Sec. VI-F).

- SESO: a model whose training data held the tested object and area (the shipped model is
  trained on every pair of the single-object dataset).
- NENO: "for each task (of an object-area pair), the algorithm is trained without either the
  object or the placing area in the training set". `HeldOutModel` trains a shared-sparsity
  stability model on the dataset's pairs whose object is of another category and whose area is
  another area model (as `splits.NenoSplits` does for Table II), caches it, and
  `CheckNeverSaw` refuses any model whose recorded training tasks hold the category or the
  area. The designated area is the only placing area of a trial, so the semantic model cannot
  change the ranking there and NENO models are stability models only.

A model's training tasks are read from its header (`metadata.stability_dataset.tasks`, written
by `learning.training`), the categories of their objects from the asset library.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from drake_place.learning import LoadPlacementModel
from drake_place.learning.training import TrainingOptions, TrainPlacementModel
from station.generators.library import LoadLibrary


class LearningScenarioError(ValueError):
    """A model that does not fit the learning scenario it is used for; names file and task."""


@dataclass(frozen=True)
class TrainingTasks:
    """What a model was trained on: (object, area model) pairs."""

    pairs: tuple[tuple[str, str], ...]

    @staticmethod
    def OfModel(model) -> TrainingTasks:
        tasks = model.metadata.get("stability_dataset", {}).get("tasks")
        if tasks is None:
            return TrainingTasks(())
        return TrainingTasks(tuple(tuple(t.split("/", 1)) for t in tasks))

    def Categories(self) -> set[str]:
        objects = LoadLibrary().objects
        return {objects[o].category for o, _ in self.pairs if o in objects}

    def Areas(self) -> set[str]:
        return {a for _, a in self.pairs}

    def Saw(self, object_asset: str, area_asset: str) -> tuple[bool, bool, bool]:
        """(saw the object's category, saw the area, saw the very pair)."""
        category = LoadLibrary().objects[object_asset].category
        return (
            category in self.Categories(),
            area_asset in self.Areas(),
            (object_asset, area_asset) in self.pairs,
        )


def _RecordedTasks(model, path, scenario: str, object_asset: str, area_asset: str):
    tasks = TrainingTasks.OfModel(model)
    if not tasks.pairs:
        raise LearningScenarioError(
            f"{path}: records no training tasks, so it cannot be shown to be {scenario} for "
            f"{object_asset} on {area_asset}"
        )
    return tasks


def CheckNeverSaw(model, path: Path | str, object_asset: str, area_asset: str) -> None:
    """Raises LearningScenarioError unless `model` (from `path`) was trained without the
    object's category and without the area (and says what it was trained on)."""
    tasks = _RecordedTasks(model, path, "NENO", object_asset, area_asset)
    saw_category, saw_area, _ = tasks.Saw(object_asset, area_asset)
    if saw_category or saw_area:
        category = LoadLibrary().objects[object_asset].category
        what = " and ".join(
            w
            for w, seen in ((f"category {category}", saw_category), (area_asset, saw_area))
            if seen
        )
        raise LearningScenarioError(
            f"{path}: trained on {what}; a NENO model for {object_asset} on {area_asset} must "
            "have seen neither"
        )


def CheckSaw(model, path: Path | str, object_asset: str, area_asset: str) -> bool:
    """Raises LearningScenarioError unless `model` saw the object's category and the area
    (SESO); returns whether it saw the very pair."""
    tasks = _RecordedTasks(model, path, "SESO", object_asset, area_asset)
    saw_category, saw_area, saw_pair = tasks.Saw(object_asset, area_asset)
    if not (saw_category and saw_area):
        raise LearningScenarioError(
            f"{path}: never trained on {object_asset}'s category or on {area_asset}; a SESO "
            "model must have seen both"
        )
    return saw_pair


def DatasetDigest(dataset_dir: Path) -> str:
    """The spec digest of a built dataset (which spec, which size, which seed)."""
    return str(json.loads((Path(dataset_dir) / "manifest.json").read_text())["spec_digest"])


def HeldOutModelPath(
    out_dir: Path, category: str, area_asset: str, seed: int, digest: str = ""
) -> Path:
    """Where the NENO model of (category, area) trained on the dataset of `digest` is cached."""
    suffix = f"_{digest}" if digest else ""
    return Path(out_dir) / f"neno_{category}_{area_asset}{suffix}_seed{seed}.npz"


def HeldOutModel(
    dataset_dir: Path,
    object_asset: str,
    area_asset: str,
    out_dir: Path,
    *,
    seed: int = 0,
    progress: bool = True,
):
    """(model, path): the NENO stability model of (object, area) trained on `dataset_dir`
    (a built stability dataset), loaded from `out_dir` when already trained there."""
    category = LoadLibrary().objects[object_asset].category
    path = HeldOutModelPath(out_dir, category, area_asset, seed, DatasetDigest(dataset_dir))
    if path.is_file():
        model = LoadPlacementModel(path)
    else:
        options = TrainingOptions(
            model="shared",
            kernel="linear",
            seed=seed,
            C=1.0,
            lambda_s=1.0,
            lambda_b=10.0,
            held_out_categories=(category,),
            held_out_areas=(area_asset,),
        )
        model, _ = TrainPlacementModel(Path(dataset_dir), None, options, progress=progress)
        model.Save(path)
    CheckNeverSaw(model, path, object_asset, area_asset)
    return model, path
