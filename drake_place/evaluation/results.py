"""What an experiment produces: rows shaped like the paper's table (ours beside the paper's
figure), and mean ROC curves, one per method."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from drake_place.evaluation.metrics import RocCurve, Summary
from drake_place.evaluation.paper_figures import NONE, Figure


def MakeRow(
    scenario: str,
    method: str,
    kernel: str | None,
    group_key: str,
    group: str,
    summary: Summary | None,
    paper: Figure | None,
) -> dict:
    """One JSON row: {"scenario", "method", "kernel", "object" or "area", "R0", "P@5", "AUC",
    "paper": {"R0", "P@5", "AUC"}}; None where a figure is undefined or not applicable."""
    if group_key not in ("object", "area"):
        raise ValueError(f"group_key {group_key!r}: expected 'object' or 'area'")
    ours = summary.as_dict() if summary is not None else dict(NONE)
    return {
        "scenario": scenario,
        "method": method,
        "kernel": kernel,
        group_key: group,
        **ours,
        "paper": dict(paper if paper is not None else NONE),
    }


@dataclass
class ExperimentResult:
    """An experiment's rows (the JSON's), its ROC curves and how to lay out its Markdown."""

    name: str  # "table1", ...
    title: str
    rows: list[dict]
    curves: dict[str, RocCurve] = field(default_factory=dict)  # By "scenario method (kernel)".
    notes: list[str] = field(default_factory=list)  # Protocol and caveats, printed under it.
    column_labels: dict[str, str] = field(default_factory=dict)  # Our group -> shown label.
    # What it ran on: the dataset (folder, spec name and digest), the seed, and the run (the
    # command line and commit, `json_output.RunRecord`); empty for a result re-read from rows.
    inputs: dict = field(default_factory=dict)

    def as_json(self) -> dict:
        return {"rows": self.rows, "inputs": self.inputs} if self.inputs else {"rows": self.rows}


@dataclass(frozen=True)
class WrittenOutputs:
    """What an evaluation wrote (None: not asked for)."""

    json: Path | None
    markdown: Path | None
    plot: Path | None  # The main plot (an experiment's ROC curves).
    bars: Path | None = None  # An experiment's averages beside the paper's, as bars.
