"""Running one of the paper's experiments by name and writing its JSON, Markdown and ROC plot."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from drake_place.evaluation.results import ExperimentResult
from drake_place.evaluation.stability_experiments import ModelFactory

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
    from drake_place.evaluation import semantic_experiments, stability_experiments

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
    return run(dataset_dir, seed=seed, make_model=make_model, progress=progress)


@dataclass(frozen=True)
class WrittenOutputs:
    json: Path | None
    markdown: Path | None
    plot: Path | None


def WriteOutputs(
    result: ExperimentResult,
    json_path: Path | None = None,
    markdown_path: Path | None = None,
    plots_dir: Path | None = None,
) -> WrittenOutputs:
    """Writes the rows as JSON, the table as Markdown, and the ROC curves as
    `plots_dir/<experiment>_roc.png`; each only when asked."""
    from drake_place.evaluation.roc_plots import SaveRocPlot
    from drake_place.evaluation.tables import RenderMarkdown
    from drake_place.json_output import WriteJson

    if json_path is not None:
        WriteJson(json_path, result.as_json())
    if markdown_path is not None:
        markdown_path = Path(markdown_path)
        markdown_path.parent.mkdir(parents=True, exist_ok=True)
        markdown_path.write_text(RenderMarkdown(result, _metrics(result)))
    plot = None
    if plots_dir is not None:
        plot = SaveRocPlot(result, Path(plots_dir) / f"{result.name}_roc.png")
    return WrittenOutputs(json_path, markdown_path, plot)


def _metrics(result: ExperimentResult) -> tuple[str, ...]:
    """Table VI reports AUC only, like the paper; the others R0, P@5 and AUC."""
    return ("AUC",) if result.name == "table6" else ("R0", "P@5", "AUC")


def Markdown(result: ExperimentResult) -> str:
    """The experiment's Markdown table (as `WriteOutputs` writes it)."""
    from drake_place.evaluation.tables import RenderMarkdown

    return RenderMarkdown(result, _metrics(result))
