"""`drake-place evaluate EXPERIMENT`: one of the paper's tables on our datasets, beside the
paper's figures, as JSON, Markdown and ROC curves."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "evaluate"
HELP = "reproduce the paper's Table I, II, V or VI: JSON rows, a Markdown table, ROC curves"
EXAMPLE = (
    "drake-place evaluate table2 --json reports/table2.json --markdown reports/table2.md "
    "--plots reports"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "experiment",
        metavar="EXPERIMENT",
        choices=("table1", "table2", "table5", "table6"),
        help="table1 (feature ablation, SESO), table2 (baselines, SESO, NENO), table5 (raw "
        "clouds), table6 (semantic area selection)",
    )
    parser.add_argument("--json", type=Path, default=None, help="write the rows as JSON here")
    parser.add_argument("--markdown", type=Path, default=None, help="write the table here")
    parser.add_argument(
        "--dataset",
        type=Path,
        default=None,
        help="dataset folder (default out/datasets/<spec>: single_object for tables 1 and 2, "
        "raw_clouds for 5, semantic for 6)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of every model (default 0)")
    parser.add_argument(
        "--plots", type=Path, default=None, help="write the ROC curves as DIR/<experiment>_roc.png"
    )


def run(args: argparse.Namespace) -> int:
    from drake_place.errors import UserError
    from drake_place.evaluation.experiments import (
        Markdown,
        MissingDatasetError,
        RunExperiment,
        WriteOutputs,
    )
    from drake_place.labeling.dataset_build import DatasetError

    try:
        result = RunExperiment(args.experiment, args.dataset, seed=args.seed)
    except (MissingDatasetError, DatasetError) as e:
        raise UserError(str(e)) from e
    written = WriteOutputs(result, args.json, args.markdown, args.plots)
    print(Markdown(result))
    for path in (written.json, written.markdown, written.plot):
        if path is not None:
            print(f"wrote {path}")
    return 0
