"""ROC curves of an experiment as a PNG: one mean curve per method (matplotlib's Agg canvas, no
pyplot state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_place.evaluation.plotting import NewFigure, SaveFigure
from drake_place.evaluation.results import ExperimentResult


def SaveRocPlot(result: ExperimentResult, path: Path) -> Path:
    """Writes the experiment's mean ROC curves (one per method, AUC in the legend) to `path`."""
    from matplotlib import colormaps

    figure = NewFigure(7.0, 6.0, dpi=120)
    axes = figure.add_subplot(1, 1, 1)
    axes.plot([0, 1], [0, 1], color="0.7", linestyle=":", linewidth=1)
    colours = colormaps["tab20"]
    for i, (label, curve) in enumerate(result.curves.items()):
        if curve.n_cases == 0 or not np.all(np.isfinite(curve.tpr)):
            continue
        style = "--" if _is_baseline(result, label) else "-"
        axes.plot(
            curve.fpr,
            curve.tpr,
            style,
            color=colours(i % 20),
            linewidth=1.4,
            label=f"{label}: {curve.auc:.2f}",
        )
    axes.set_xlim(0, 1)
    axes.set_ylim(0, 1.01)
    axes.set_xlabel("false-positive rate")
    axes.set_ylabel("true-positive rate (mean over test cases)")
    axes.set_title(result.title, fontsize=9)
    axes.legend(
        loc="lower right", fontsize=6, title="method: mean AUC over test cases", title_fontsize=7
    )
    figure.tight_layout()
    return SaveFigure(figure, path)


def _is_baseline(result: ExperimentResult, label: str) -> bool:
    """Baselines are drawn dashed: their curve labels are their method names, or "baseline X"."""
    methods = {r["method"] for r in result.rows if r["scenario"] == "baseline"}
    return label in methods or label.removeprefix("baseline ") in methods
