"""`drake-place train`: fit a placement model (stability + semantic preference) and save it."""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import logging
from pathlib import Path

NAME = "train"
HELP = "train a placement model (stability SVM + semantic SVM) from datasets or specs"
EXAMPLE = (
    "drake-place train tiny --model shared --kernel linear --no-semantic "
    "--out out/tiny_model.npz --json out/tiny_model.json"
)

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from drake_place.learning import training

    parser.add_argument(
        "dataset",
        metavar="SPEC_OR_DATASET",
        help="a built stability dataset folder, or a spec name/YAML (built into "
        "out/datasets/<name> first, resumably)",
    )
    parser.add_argument(
        "--model",
        choices=("joint", "independent", "shared"),
        default="shared",
        help="stability model: one SVM, one per (object, area) task, or shared sparsity "
        "(Eq. 3; the default)",
    )
    parser.add_argument(
        "--kernel",
        choices=("linear", "poly"),
        default="linear",
        help="stability SVM kernel (poly: quadratic; shared is linear only)",
    )
    parser.add_argument("--out", type=Path, required=True, help="model file to write (.npz)")
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of every random choice of training (a spec built first uses its own seed)",
    )
    parser.add_argument(
        "--semantic",
        default="semantic",
        metavar="SPEC_OR_DATASET",
        help="semantic dataset folder or spec for the semantic model (default: semantic)",
    )
    parser.add_argument(
        "--no-semantic", action="store_true", help="stability model only (no semantic model)"
    )
    parser.add_argument(
        "--semantic-kernel",
        choices=("linear", "poly"),
        default=training.DEFAULT_SEMANTIC_KERNEL,
        help=f"semantic SVM kernel (default {training.DEFAULT_SEMANTIC_KERNEL})",
    )
    parser.add_argument(
        "--semantic-perceived-views",
        type=int,
        default=0,
        help="the semantic model also learns from this many views of every object and area "
        "as a scene's cameras see them (simulated Kinect; cached beside the dataset; default 0)",
    )
    parser.add_argument("--C", type=float, default=training.DEFAULT_C, help="stability slack C")
    parser.add_argument(
        "--semantic-C", type=float, default=training.DEFAULT_SEMANTIC_C, help="semantic slack C"
    )
    parser.add_argument(
        "--lambda-s",
        type=float,
        default=training.DEFAULT_LAMBDA_S,
        help="shared: weight of ||S||_{1,1}",
    )
    parser.add_argument(
        "--lambda-b",
        type=float,
        default=training.DEFAULT_LAMBDA_B,
        help="shared: weight of ||B||_{1,inf}",
    )
    parser.add_argument(
        "--class-weight",
        choices=("none", "balanced"),
        default="none",
        help="stability SVM class weights",
    )
    parser.add_argument(
        "--max-rows-per-task",
        type=int,
        default=None,
        help="shared: at most this many training rows per task (seeded sample)",
    )
    parser.add_argument(
        "--rows",
        choices=("all", "train"),
        default="all",
        help="stability rows to train on: all, or the first half of each pair (train)",
    )
    parser.add_argument(
        "--placements-per-pair",
        type=int,
        default=None,
        help="when building a stability spec: override its placements_per_pair",
    )
    parser.add_argument(
        "--calibrate",
        action="store_true",
        help="Platt-scale both models into log-probabilities on held-out decision values "
        "(unseen pairs for stability, unseen areas for the semantic model), so that their sum "
        "is one scale (costs 5 extra fits of each)",
    )
    parser.add_argument("--workers", type=int, default=1, help="workers when building a spec")
    parser.add_argument("--json", type=Path, default=None, help="write the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.io.json_output import CheckWritable, RunRecord, WriteJson
    from drake_place.learning.model_file import ModelFileError
    from drake_place.learning.training import (
        ResolveDataset,
        TrainingError,
        TrainingOptions,
        TrainPlacementModel,
    )
    from drake_place.perception.asset_views import VIEW_AZIMUTHS_DEG

    if args.model == "shared" and args.kernel != "linear":
        raise UserError("--kernel poly: the shared-sparsity model is linear only")
    if args.workers < 1:
        raise UserError(f"--workers {args.workers}: expected at least 1")
    if args.max_rows_per_task is not None and args.max_rows_per_task < 2:
        raise UserError(f"--max-rows-per-task {args.max_rows_per_task}: expected at least 2")
    if not 0 <= args.semantic_perceived_views <= len(VIEW_AZIMUTHS_DEG):
        raise UserError(
            f"--semantic-perceived-views {args.semantic_perceived_views}: expected 0.."
            f"{len(VIEW_AZIMUTHS_DEG)}"
        )
    CheckWritable(args.out, "--out")
    CheckWritable(args.json)
    options = TrainingOptions(
        model=args.model,
        kernel=args.kernel,
        seed=args.seed,
        C=args.C,
        lambda_s=args.lambda_s,
        lambda_b=args.lambda_b,
        class_weight=None if args.class_weight == "none" else args.class_weight,
        max_rows_per_task=args.max_rows_per_task,
        rows=args.rows,
        semantic_kernel=args.semantic_kernel,
        semantic_C=args.semantic_C,
        calibrate=args.calibrate,
        semantic_perceived_views=args.semantic_perceived_views,
    )
    try:
        stability_dir = ResolveDataset(
            args.dataset, placements_per_pair=args.placements_per_pair, workers=args.workers
        )
        _LOG.info("stability dataset: %s", stability_dir)
        semantic_dir = None
        if not args.no_semantic:
            semantic_dir = ResolveDataset(args.semantic, workers=args.workers)
            _LOG.info("semantic dataset: %s", semantic_dir)
        model, summary = TrainPlacementModel(stability_dir, semantic_dir, options)
        path = model.Save(args.out)
    except (TrainingError, ModelFileError) as e:
        raise UserError(str(e)) from e
    except OSError as e:
        raise UserError(f"{args.out}: cannot write the model ({e.strerror})") from e
    print(
        f"{path}: {args.model} {args.kernel} stability model on {summary.stability_rows} rows "
        f"({summary.stability_tasks} tasks) in {summary.stability_seconds:.1f} s, train accuracy "
        f"{summary.stability_train_accuracy:.3f}"
        + (
            f"; semantic model on {summary.semantic_rows} pairs, train accuracy "
            f"{summary.semantic_train_accuracy:.3f}"
            if semantic_dir is not None
            else ""
        )
    )
    if args.json:
        result = dataclasses.asdict(summary) | {
            "model_file": str(path),
            "stability_dataset": str(stability_dir),
            "semantic_dataset": None if semantic_dir is None else str(semantic_dir),
            "model_digest": hashlib.sha256(path.read_bytes()).hexdigest()[:16],
            "run": RunRecord(),
        }
        WriteJson(args.json, result)
    return 0
