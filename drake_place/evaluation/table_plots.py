"""Bar charts of an experiment's table: one bar group per method row (its `average` column, the
figure the paper's tables lead with), our figure beside the paper's, one panel per metric."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_place.evaluation.plotting import OURS_COLOUR, PAPER_COLOUR, NewFigure, SaveFigure
from drake_place.evaluation.tables import FormatValue

# How each metric reads: R0 spans 1 to hundreds (log axis), P@5 and AUC lie in [0, 1].
_AXIS = {
    "R0": ("R0: rank of the first valid placement (lower is better)", True),
    "P@5": ("P@5: valid fraction of the top 5 (higher is better)", False),
    "AUC": ("AUC (higher is better)", False),
}


@dataclass(frozen=True)
class BarRows:
    """The table's method rows as the chart draws them: `labels[i]` is row i's method, and
    `ours[metric][i]`, `paper[metric][i]` its figures (NaN where undefined or absent)."""

    labels: list[str]
    ours: dict[str, np.ndarray]
    paper: dict[str, np.ndarray]


def RowLabel(row: dict) -> str:
    """ "scenario method (kernel)", or the method alone for a baseline (as the ROC legend)."""
    name = row["method"] if row["scenario"] == "baseline" else f"{row['scenario']} {row['method']}"
    return name if row["kernel"] is None else f"{name} ({row['kernel']})"


def AverageRows(rows: Sequence[dict], metrics: Sequence[str]) -> BarRows:
    """One entry per (scenario, method, kernel), in table order: its first `average` row
    (object-wise and area-wise averages are the same cases)."""
    chosen: dict[tuple, dict] = {}
    for row in rows:
        key = (row["scenario"], row["method"], row["kernel"])
        if row.get("object", row.get("area")) == "average" and key not in chosen:
            chosen[key] = row
    if not chosen:
        raise ValueError("AverageRows: the table has no `average` rows")

    def figures(get) -> dict[str, np.ndarray]:
        return {
            m: np.array([np.nan if get(r, m) is None else get(r, m) for r in chosen.values()])
            for m in metrics
        }

    return BarRows(
        labels=[RowLabel(r) for r in chosen.values()],
        ours=figures(lambda r, m: r[m]),
        paper=figures(lambda r, m: r["paper"].get(m)),
    )


def TableBarChart(rows: Sequence[dict], metrics: Sequence[str], title: str):
    """The figure: one horizontal panel per metric, one bar group (ours, the paper's) per method
    row; an absent paper figure leaves its bar out. Returns a matplotlib Figure."""
    from matplotlib.ticker import FuncFormatter

    bars = AverageRows(rows, metrics)
    n = len(bars.labels)
    figure = NewFigure(3.2 * len(metrics) + 2.4, 1.0 + 0.28 * n)
    axes_list = figure.subplots(1, len(metrics), sharey=True, squeeze=False)[0]
    y = np.arange(n)
    height = 0.4
    for axes, metric in zip(axes_list, metrics, strict=True):
        label, log = _AXIS[metric]
        ours, paper = bars.ours[metric], bars.paper[metric]
        for offset, values, colour, name in (
            (-height / 2, ours, OURS_COLOUR, "ours"),
            (height / 2, paper, PAPER_COLOUR, "the paper's"),
        ):
            drawn = axes.barh(y + offset, _drawable(values), height, color=colour, label=name)
            text = [FormatValue(metric, v) if np.isfinite(v) else "" for v in values]
            axes.bar_label(drawn, text, padding=1.5, fontsize=5.5, color="0.25")
        if log:
            axes.set_xscale("log")
            axes.set_xlim(0.8, 3.0 * np.nanmax(np.concatenate([ours, paper, [1.0]])))
            axes.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        else:
            axes.set_xlim(0, 1.12)
        axes.set_xlabel(label, fontsize=7)
        axes.tick_params(labelsize=7)
        axes.grid(axis="x", color="0.9", linewidth=0.6)
        axes.set_axisbelow(True)
    axes_list[0].set_yticks(y, bars.labels)
    axes_list[0].invert_yaxis()  # The table's first row on top.
    handles, names = axes_list[0].get_legend_handles_labels()
    figure.legend(handles, names, loc="upper right", fontsize=7, ncol=2, frameon=False)
    figure.suptitle(
        f"{title}\naverages; no grey bar: the paper has no (legible) figure",
        fontsize=8,
        x=0.02,
        horizontalalignment="left",
    )
    figure.tight_layout()
    return figure


def SaveTableBarChart(rows: Sequence[dict], metrics: Sequence[str], title: str, path: Path) -> Path:
    """Writes `TableBarChart` as a PNG at `path`."""
    return SaveFigure(TableBarChart(rows, metrics, title), path)


def _drawable(values: np.ndarray) -> np.ndarray:
    """NaN (no figure) as a zero-length bar; on a log axis a zero bar is not drawn either."""
    return np.where(np.isfinite(values), values, 0.0)
