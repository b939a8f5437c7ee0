"""Running one of the paper's experiments by name and writing its JSON, Markdown and plots (ROC
curves, the averages beside the paper's); re-reading its JSON to re-render them."""

from __future__ import annotations

import json
import re
from pathlib import Path

from drake_place.evaluation import semantic_experiments, stability_experiments
from drake_place.evaluation.plotting import ImagesSection
from drake_place.evaluation.results import ExperimentResult, WrittenOutputs
from drake_place.evaluation.roc_plots import SaveRocPlot
from drake_place.evaluation.stability_experiments import ModelFactory
from drake_place.evaluation.table_plots import SaveTableBarChart
from drake_place.evaluation.tables import RenderMarkdown
from drake_place.io.json_output import RunRecord, WriteJson

# Experiment -> the dataset spec it runs on (`drake_place/labeling/specs/<spec>.yaml`).
DATASET_SPECS = {
    "table1": "single_object",
    "table2": "single_object",
    "table5": "raw_clouds",
    "table6": "semantic",
}


class MissingDatasetError(FileNotFoundError):
    """The experiment's dataset folder does not exist; the message says how to build it."""


def DefaultDatasetDir(experiment: str) -> Path:
    """`out/datasets/<spec name>` (relative to the working directory)."""
    return Path("out/datasets") / DATASET_SPECS[experiment]


def RunExperiment(
    experiment: str,
    dataset_dir: Path | None = None,
    seed: int = 0,
    make_model: ModelFactory | None = None,
    progress: bool = True,
) -> ExperimentResult:
    """Runs `table1`, `table2`, `table5` or `table6` on `dataset_dir` (default
    `DefaultDatasetDir`), deterministically given `seed`."""
    if experiment not in DATASET_SPECS:
        raise ValueError(f"experiment {experiment!r}: expected one of {sorted(DATASET_SPECS)}")
    dataset_dir = Path(dataset_dir) if dataset_dir is not None else DefaultDatasetDir(experiment)
    if not (dataset_dir / "manifest.json").is_file():
        spec = DATASET_SPECS[experiment]
        raise MissingDatasetError(
            f"{dataset_dir}: no dataset; build it with "
            f"`drake-place dataset build {spec} --out {dataset_dir}`"
        )
    run = {
        "table1": stability_experiments.RunTable1,
        "table2": stability_experiments.RunTable2,
        "table5": stability_experiments.RunTable5,
        "table6": semantic_experiments.RunTable6,
    }[experiment]
    result = run(dataset_dir, seed=seed, make_model=make_model, progress=progress)
    result.inputs = ExperimentInputs(dataset_dir, seed)
    return result


def ExperimentInputs(dataset_dir: Path, seed: int) -> dict:
    """The record of what an experiment ran on: the dataset's folder, spec name and digest, the
    seed, and the command line and commit."""
    manifest = json.loads((Path(dataset_dir) / "manifest.json").read_text())
    return {
        "dataset": str(dataset_dir),
        "spec": manifest.get("spec", {}).get("name"),
        "spec_digest": manifest.get("spec_digest"),
        "seed": seed,
        "run": RunRecord(),
    }


def WriteOutputs(
    result: ExperimentResult,
    json_path: Path | None = None,
    markdown_path: Path | None = None,
    plots_dir: Path | None = None,
) -> WrittenOutputs:
    """Writes the rows as JSON, the table as Markdown, and as PNGs the ROC curves
    (`plots_dir/<experiment>_roc.png`) and the averages beside the paper's
    (`plots_dir/<experiment>_bars.png`); each only when asked. The Markdown page embeds the
    PNGs. A result without curves (re-read from its JSON, `ReadExperimentJson`) leaves an
    existing ROC PNG as it is (embedded, but not returned as written)."""
    if json_path is not None:
        WriteJson(json_path, result.as_json())
    roc = bars = kept_roc = None
    if plots_dir is not None:
        roc_path = Path(plots_dir) / f"{result.name}_roc.png"
        if result.curves:
            roc = SaveRocPlot(result, roc_path)
        elif roc_path.is_file():
            kept_roc = roc_path
        bars = SaveTableBarChart(
            result.rows, _metrics(result), result.title, Path(plots_dir) / f"{result.name}_bars.png"
        )
    if markdown_path is not None:
        markdown_path = Path(markdown_path)
        markdown_path.parent.mkdir(parents=True, exist_ok=True)
        images = [
            ("Mean ROC curves, one per method (mean AUC in the legend)", roc or kept_roc),
            ("The averages, ours beside the paper's", bars),
        ]
        page = RenderMarkdown(result, _metrics(result))
        section = ImagesSection(markdown_path, images)
        markdown_path.write_text(page + ("\n" + section if section else ""))
    return WrittenOutputs(json_path, markdown_path, roc, bars)


def ReadExperimentJson(
    experiment: str, json_path: Path, page: Path | None = None
) -> ExperimentResult:
    """An experiment's result re-read from the JSON `WriteOutputs` wrote (its rows, without ROC
    curves), to re-render its Markdown and bar chart without re-running it. The JSON holds rows
    only, so the title, column labels and notes are read back from the Markdown page `page` when
    it exists (as `RenderMarkdown` wrote it)."""
    if experiment not in DATASET_SPECS:
        raise ValueError(f"experiment {experiment!r}: expected one of {sorted(DATASET_SPECS)}")
    json_path = Path(json_path)
    try:
        data = json.loads(json_path.read_text())
        rows = data["rows"]
    except OSError as e:
        raise MissingResultsError(f"{json_path}: cannot read it ({e.strerror})") from e
    except (ValueError, KeyError, TypeError) as e:
        raise MissingResultsError(f"{json_path}: not an experiment's JSON (no rows)") from e
    title, labels, notes = "", {}, []
    if page is not None and Path(page).is_file():
        title, labels, notes = _ReadPage(Path(page).read_text())
    return ExperimentResult(
        experiment,
        title or experiment,
        rows,
        notes=notes,
        column_labels=labels,
        inputs=data.get("inputs", {}) if isinstance(data, dict) else {},
    )


class MissingResultsError(ValueError):
    """An experiment's JSON that cannot be read back; the message names the file."""


def _ReadPage(text: str) -> tuple[str, dict[str, str], list[str]]:
    """(title, column labels, notes) of a page `RenderMarkdown` wrote: its first "## " line, the
    "group (label)" headings of its tables, and the "- " lines under its legend."""
    lines = text.splitlines()
    title = next((line[3:] for line in lines if line.startswith("## ")), "")
    labels: dict[str, str] = {}
    for line in lines:
        if not line.startswith("| scenario | method | kernel |"):
            continue
        for cell in line.strip("| ").split(" | ")[3:]:
            heading = re.sub(r" (R0|P@5|AUC)$", "", cell)
            match = re.fullmatch(r"(\S+) \((.+)\)", heading)
            if match:
                labels[match[1]] = match[2]
    notes, in_notes = [], False
    for line in lines:
        if line.startswith("Each cell: "):
            in_notes = True
        elif in_notes and line.startswith("## "):
            break
        elif in_notes and line.startswith("- "):
            notes.append(line[2:])
    return title, labels, notes


def _metrics(result: ExperimentResult) -> tuple[str, ...]:
    """Table VI reports AUC only, like the paper; the others R0, P@5 and AUC."""
    return ("AUC",) if result.name == "table6" else ("R0", "P@5", "AUC")


def Markdown(result: ExperimentResult) -> str:
    """The experiment's Markdown table (as `WriteOutputs` writes it)."""
    return RenderMarkdown(result, _metrics(result))
