"""`drake-place evaluate EXPERIMENT`: one of the paper's tables on our datasets, beside the
paper's figures, as JSON, Markdown and plots (ROC curves, bar charts); or what a model learnt
(`features`), or the placement ILP's scale series (`ilp-scale`)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

NAME = "evaluate"
HELP = (
    "reproduce the paper's Table I, II, V or VI (JSON rows, a Markdown page, ROC curves and bar "
    "charts), plot a model's learnt feature weights, or plot the ILP's scale series"
)
EXAMPLE = (
    "drake-place evaluate features --json out/features.json --markdown out/features.md --plots out"
)
TABLES = ("table1", "table2", "table5", "table6")

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "experiment",
        metavar="EXPERIMENT",
        choices=(*TABLES, "features", "ilp-scale", "semantic-audit", "pose-accuracy"),
        help="table1 (feature ablation, SESO), table2 (baselines, SESO, NENO), table5 (raw "
        "clouds), table6 (semantic area selection); features (the shared-sparsity stability "
        "model's weights per feature, of --model); ilp-scale (solve time and gap against the "
        "number of objects, from --bench-json); semantic-audit (a model's semantic scores of "
        "every (object, area) pair of --scenes on perceived and on exact clouds, beside the "
        "preference grades); pose-accuracy (the vertical error of the top placement on the "
        "simulated Kinect's clouds, against the exact models, for every pair of --spec)",
    )
    parser.add_argument("--json", type=Path, default=None, help="write the rows as JSON here")
    parser.add_argument("--markdown", type=Path, default=None, help="write the page here")
    parser.add_argument(
        "--plots",
        type=Path,
        default=None,
        metavar="DIR",
        help="write the PNGs into DIR: <table>_roc.png and <table>_bars.png, "
        "features_importance.png, ilp_scale.png (the Markdown page embeds them)",
    )
    tables = parser.add_argument_group("tables")
    tables.add_argument(
        "--dataset",
        type=Path,
        default=None,
        help="dataset folder (default out/datasets/<spec>: single_object for tables 1 and 2, "
        "raw_clouds for 5, semantic for 6)",
    )
    tables.add_argument("--seed", type=int, default=0, help="seed of every model (default 0)")
    tables.add_argument(
        "--from-json",
        type=Path,
        default=None,
        metavar="FILE",
        help="re-render the page and bar chart from a table's JSON instead of running it (the "
        "title, labels and notes come from the existing --markdown page; its ROC PNG is kept)",
    )
    features = parser.add_argument_group("features")
    features.add_argument(
        "--model",
        type=Path,
        default=None,
        metavar="FILE",
        help="placement-model file (default: the shipped drake_place/models/default_model.npz)",
    )
    audit = parser.add_argument_group("semantic-audit")
    audit.add_argument(
        "--scenes",
        default=None,
        help="comma-separated scene names or YAML files (default: the five Table VII scenes); "
        "the exact clouds come from the semantic dataset (--dataset, default "
        "out/datasets/semantic), the model from --model",
    )
    audit.add_argument(
        "--compare-model",
        type=Path,
        default=None,
        metavar="FILE",
        help="a second model scored on the same perceived clouds (labelled 'compare')",
    )
    poses = parser.add_argument_group("pose-accuracy")
    poses.add_argument(
        "--spec",
        default=None,
        help="the dataset spec whose (object, area) pairs are measured (default single_object); "
        "the model from --model, the seed from --seed",
    )
    scale = parser.add_argument_group("ilp-scale")
    scale.add_argument(
        "--bench-json",
        type=Path,
        default=None,
        metavar="FILE",
        help="JSON lines of `python -m benchmarks.run --only scale_n` (e.g. "
        "reports/ilp_scale_bench.jsonl)",
    )


def run(args: argparse.Namespace) -> int:
    from drake_place.io.json_output import CheckWritable, CheckWritableFolder

    _check_options(args)
    CheckWritable(args.json)
    CheckWritable(args.markdown, "--markdown")
    CheckWritableFolder(args.plots, "--plots", "the PNGs")
    if args.experiment == "features":
        written = _features(args)
    elif args.experiment == "ilp-scale":
        written = _ilp_scale(args)
    elif args.experiment == "semantic-audit":
        written = _semantic_audit(args)
    elif args.experiment == "pose-accuracy":
        written = _pose_accuracy(args)
    else:
        written = _table(args)
    for path in (written.json, written.markdown, written.plot, written.bars):
        if path is not None:
            print(f"wrote {path}")
    return 0


def _check_options(args: argparse.Namespace) -> None:
    from drake_place.errors import UserError

    given = {
        "--dataset": args.dataset is not None,
        "--seed": args.seed != 0,
        "--from-json": args.from_json is not None,
        "--model": args.model is not None,
        "--bench-json": args.bench_json is not None,
        "--scenes": args.scenes is not None,
        "--compare-model": args.compare_model is not None,
        "--spec": args.spec is not None,
    }
    allowed = {
        "features": {"--model"},
        "ilp-scale": {"--bench-json"},
        "semantic-audit": {"--model", "--dataset", "--seed", "--scenes", "--compare-model"},
        "pose-accuracy": {"--model", "--seed", "--spec"},
    }.get(args.experiment, {"--dataset", "--seed", "--from-json"})
    for option, present in given.items():
        if present and option not in allowed:
            raise UserError(f"{option}: does not apply to `evaluate {args.experiment}`")
    if args.from_json is not None and args.dataset is not None:
        raise UserError("--from-json re-renders without running: drop --dataset")
    if args.experiment == "ilp-scale" and args.bench_json is None:
        raise UserError("ilp-scale: give the benchmark's JSON lines with --bench-json FILE")
    nothing = args.json is None and args.markdown is None and args.plots is None
    if args.experiment in ("features", "ilp-scale", "semantic-audit", "pose-accuracy") and nothing:
        raise UserError(f"{args.experiment}: nothing to write; give --json, --markdown or --plots")


def _table(args: argparse.Namespace):
    from drake_place.errors import UserError
    from drake_place.evaluation.experiments import (
        Markdown,
        MissingDatasetError,
        MissingResultsError,
        ReadExperimentJson,
        RunExperiment,
        WriteOutputs,
    )
    from drake_place.labeling.dataset_build import DatasetError

    try:
        if args.from_json is not None:
            result = ReadExperimentJson(args.experiment, args.from_json, page=args.markdown)
        else:
            _LOG.info(
                "%s on %s, seed %d",
                args.experiment,
                args.dataset or "its default dataset",
                args.seed,
            )
            result = RunExperiment(args.experiment, args.dataset, seed=args.seed)
    except (MissingDatasetError, MissingResultsError, DatasetError) as e:
        raise UserError(str(e)) from e
    json_path = None if args.json == args.from_json else args.json
    written = WriteOutputs(result, json_path, args.markdown, args.plots)
    print(Markdown(result))
    return written


def _features(args: argparse.Namespace):
    from drake_place.errors import UserError
    from drake_place.evaluation.feature_importance import (
        NotSharedSparsityError,
        WriteFeatureImportanceReport,
    )
    from drake_place.learning import DefaultModelPath
    from drake_place.learning.model_file import ModelFileError

    model = args.model if args.model is not None else DefaultModelPath()
    _LOG.info("feature weights of %s", model)
    try:
        return WriteFeatureImportanceReport(model, args.json, args.markdown, args.plots)
    except ModelFileError as e:
        raise UserError(str(e)) from e
    except NotSharedSparsityError as e:
        raise UserError(f"{model}: {e}") from e


def _ilp_scale(args: argparse.Namespace):
    from drake_place.errors import UserError
    from drake_place.evaluation.ilp_scale import BenchFileError, WriteScaleReport

    try:
        return WriteScaleReport(args.bench_json, args.json, args.markdown, args.plots)
    except BenchFileError as e:
        raise UserError(str(e)) from e


def _semantic_audit(args: argparse.Namespace):
    from drake_place.errors import UserError
    from drake_place.evaluation.results import WrittenOutputs
    from drake_place.evaluation.scene_experiments import TABLE7_SCENES
    from drake_place.evaluation.semantic_audit import AuditMarkdown, RunSemanticAudit
    from drake_place.io.json_output import WriteJson
    from drake_place.labeling.dataset_build import DatasetError

    scenes = [s for s in (args.scenes or ",".join(TABLE7_SCENES)).split(",") if s]
    dataset = args.dataset if args.dataset is not None else Path("out/datasets/semantic")
    try:
        models = {"model": args.model}
        if args.compare_model is not None:
            models["compare"] = args.compare_model
        result = RunSemanticAudit(scenes, models, dataset, seed=args.seed)
    except DatasetError as e:
        raise UserError(f"--dataset {dataset}: {e}") from e
    page = AuditMarkdown(result)
    if args.json is not None:
        WriteJson(args.json, result)
    if args.markdown is not None:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(page)
    print(page)
    return WrittenOutputs(args.json, args.markdown, None, None)


def _pose_accuracy(args: argparse.Namespace):
    from drake_place.errors import UserError
    from drake_place.evaluation.pose_accuracy import PoseAccuracyConfig, RunPoseAccuracy
    from drake_place.evaluation.results import WrittenOutputs
    from drake_place.io.json_output import WriteJson
    from drake_place.labeling.dataset_build import ResolvePairs
    from drake_place.labeling.dataset_spec import DatasetSpecError, LoadDatasetSpec
    from drake_place.scoring.model_loading import LoadPlacementModelForUser
    from station.generators.library import LoadLibrary

    try:
        spec = LoadDatasetSpec(args.spec or "single_object")
    except DatasetSpecError as e:
        raise UserError(str(e)) from e
    library = LoadLibrary()
    pairs = [(p.object, p.area) for p in ResolvePairs(spec)]
    model = LoadPlacementModelForUser(args.model)
    result = RunPoseAccuracy(pairs, model, library, PoseAccuracyConfig(seed=args.seed))
    result["spec"] = {"name": spec.name, "digest": spec.digest()}
    summary = result["summary"]
    page = (
        f"pose accuracy on {summary['measured']} of {summary['pairs']} pairs of {spec.name}: "
        f"{summary['within_bounds']} within +5 / -2 mm; error quantiles (mm) "
        f"{summary['quantiles_mm']}\n"
    )
    if args.json is not None:
        WriteJson(args.json, result)
    if args.markdown is not None:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(page)
    print(page, end="")
    return WrittenOutputs(args.json, args.markdown, None, None)
