"""What the shared-sparsity stability model learnt (Sec. V-C, Eq. 3), feature by feature.

Each task i (an object-area pair) has weights theta_i = S_i + B_i on the standardised
features. The shared component B is penalised by lambda_B sum_j max_i |B_i^j|, so a feature is
either used by (nearly) all tasks or by none: its magnitude is max_i |B_i^j|, and the shared
support is the features whose magnitude is nonzero (`SharedSparsitySvm.shared_support_`). The
self-owned S is sparse per task. `FeatureImportance` gathers both, per feature and per object
category; `SaveFeatureImportancePlot` draws them.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_place.evaluation.plotting import (
    GROUP_COLOURS,
    NewFigure,
    RelativeLink,
    ReportCommand,
    SaveFigure,
)
from drake_place.evaluation.results import WrittenOutputs
from drake_place.io.json_output import WriteJson
from drake_place.learning import LoadPlacementModel

# Name prefixes of the stability feature groups (Sec. V-A), as in `FeatureGroupColumns`.
GROUP_PREFIXES = {
    "contact": ("contact_", "object_fraction_"),
    "caging": ("caging_",),
    "histogram": ("histogram_",),
}
# A weight counts as nonzero above this fraction of the largest one (`shared_support_`'s rule).
RELATIVE_ZERO = 1e-6


class NotSharedSparsityError(ValueError):
    """The model has no shared weights (a joint or independent SVM)."""


@dataclass(frozen=True)
class FeatureImportance:
    """Per feature j: `shared_magnitude[j]` = max_i |B_i^j|, `in_support[j]`, and per object
    category c: `shared_used[c, j]`, `self_used[c, j]` = the fraction of c's tasks whose B_i^j
    (S_i^j) is nonzero. Tasks with no trained weights (one label only) are left out."""

    feature_names: list[str]
    groups: list[str]  # Each feature's group: contact, caging, histogram ("other" if none).
    shared_magnitude: np.ndarray  # (d,)
    in_support: np.ndarray  # bool (d,)
    categories: list[str]
    tasks_per_category: np.ndarray  # (n_categories,) int
    shared_used: np.ndarray  # (n_categories, d)
    self_used: np.ndarray  # (n_categories, d)
    lambda_s: float
    lambda_b: float

    def as_json(self) -> dict:
        return {
            "lambda_s": None if np.isnan(self.lambda_s) else self.lambda_s,
            "lambda_b": None if np.isnan(self.lambda_b) else self.lambda_b,
            "support_size": int(self.in_support.sum()),
            "categories": {
                c: int(n) for c, n in zip(self.categories, self.tasks_per_category, strict=True)
            },
            "features": [
                {
                    "name": name,
                    "group": self.groups[j],
                    "shared_magnitude": float(self.shared_magnitude[j]),
                    "in_support": bool(self.in_support[j]),
                    "shared_used": dict(
                        zip(self.categories, self.shared_used[:, j].tolist(), strict=True)
                    ),
                    "self_used": dict(
                        zip(self.categories, self.self_used[:, j].tolist(), strict=True)
                    ),
                }
                for j, name in enumerate(self.feature_names)
            ],
        }


def FeatureGroup(name: str) -> str:
    """The stability feature group a feature name belongs to ("other" if none)."""
    for group, prefixes in GROUP_PREFIXES.items():
        if name.startswith(prefixes):
            return group
    return "other"


def TaskCategory(task: str) -> str:
    """ "mug_2/hook_wall_board_1" -> "mug": the object's name without its instance number."""
    return re.sub(r"_\d+$", "", task.split("/")[0])


def FeatureImportanceOf(
    stability, feature_names: Sequence[str], task_names: Sequence[str] | None = None
) -> FeatureImportance:
    """The importance of a fitted `SharedSparsitySvm` (anything with `B_`, `S_`, `tasks_`).
    `task_names[t]` names task id t ("object/area"); without them every task is one category."""
    if not (hasattr(stability, "B_") and hasattr(stability, "S_")):
        raise NotSharedSparsityError(
            f"its stability model is a {type(stability).__name__}, not a shared-sparsity model "
            "(no shared weights B); train one with `drake-place train ... --model shared`"
        )
    B, S = np.abs(np.asarray(stability.B_)), np.abs(np.asarray(stability.S_))
    names = list(feature_names)
    if B.shape[1] != len(names):
        raise ValueError(f"{len(names)} feature names for {B.shape[1]} weights")
    magnitude = B.max(axis=0)
    in_support = magnitude > RELATIVE_ZERO * max(float(magnitude.max()), 1e-300)
    shared_nonzero = B > RELATIVE_ZERO * max(float(B.max()), 1e-300)
    self_nonzero = S > RELATIVE_ZERO * max(float(S.max()), 1e-300)
    trained = (B.max(axis=1) > 0) | (S.max(axis=1) > 0)
    if task_names is None:
        task_category = ["all tasks"] * len(B)
    else:
        task_category = [TaskCategory(task_names[int(t)]) for t in stability.tasks_]
    task_category = np.array(task_category, dtype=object)
    categories = list(dict.fromkeys(task_category[trained]))
    members = [(task_category == c) & trained for c in categories]
    return FeatureImportance(
        feature_names=names,
        groups=[FeatureGroup(n) for n in names],
        shared_magnitude=magnitude,
        in_support=in_support,
        categories=categories,
        tasks_per_category=np.array([m.sum() for m in members], dtype=int),
        shared_used=np.array([shared_nonzero[m].mean(axis=0) for m in members]),
        self_used=np.array([self_nonzero[m].mean(axis=0) for m in members]),
        lambda_s=float(getattr(stability, "lambda_s", np.nan)),
        lambda_b=float(getattr(stability, "lambda_b", np.nan)),
    )


def ModelFeatureImportance(model_path: Path) -> FeatureImportance:
    """`FeatureImportanceOf` the stability model of a placement-model file; its task names
    come from the file's metadata (`stability_dataset.tasks`) when it has them."""
    model = LoadPlacementModel(model_path)
    tasks = model.metadata.get("stability_dataset", {}).get("tasks")
    return FeatureImportanceOf(model.stability, model.stability_feature_names, tasks)


def FeatureImportancePlot(importance: FeatureImportance, title: str = ""):
    """Three panels over the features (x, in file order, grouped): the shared magnitude
    max_i |B_i^j| (bars coloured by group, the support marked beneath), then per object category
    the fraction of its tasks using feature j in B, and in S. Returns a matplotlib Figure."""
    from matplotlib.patches import Patch

    d = len(importance.feature_names)
    x = np.arange(d)
    n_c = len(importance.categories)
    figure = NewFigure(11.0, 3.0 + 0.36 * 2 * n_c)
    grid = figure.add_gridspec(
        3, 2, height_ratios=[2.2, 0.12 * n_c + 0.4, 0.12 * n_c + 0.4], width_ratios=[60, 1]
    )
    bars = figure.add_subplot(grid[0, 0])
    colours = [GROUP_COLOURS.get(g, "0.5") for g in importance.groups]
    bars.bar(x, importance.shared_magnitude, width=0.8, color=colours)
    top = float(importance.shared_magnitude.max()) or 1.0
    support = np.flatnonzero(importance.in_support)
    bars.plot(support, np.full(len(support), -0.05 * top), "|", color="black", markersize=5)
    bars.set_ylim(-0.1 * top, 1.08 * top)
    bars.set_xlim(-0.5, d - 0.5)
    bars.set_ylabel("max over tasks |B_ij|\n(standardised features)", fontsize=7)
    bars.tick_params(labelsize=7)
    bars.set_xticks([])
    handles = [Patch(color=c, label=g) for g, c in GROUP_COLOURS.items() if g in importance.groups]
    bars.legend(
        handles=handles, fontsize=7, loc="upper right", title="feature group", title_fontsize=7
    )
    bars.set_title(
        (f"{title}\n" if title else "")
        + f"shared component B: {len(support)} of {d} features in the shared support (ticks "
        f"below the axis); lambda_S = {importance.lambda_s:g}, lambda_B = {importance.lambda_b:g}",
        fontsize=8,
    )
    labels = [
        f"{c} ({n})"
        for c, n in zip(importance.categories, importance.tasks_per_category, strict=True)
    ]
    for row, (used, what) in enumerate(
        (
            (importance.shared_used, "shared B: fraction of the category's tasks with B_ij != 0"),
            (importance.self_used, "self-owned S: fraction of the category's tasks with S_ij != 0"),
        ),
        start=1,
    ):
        axes = figure.add_subplot(grid[row, 0])
        image = axes.imshow(
            used, aspect="auto", cmap="Greys", vmin=0.0, vmax=1.0, interpolation="nearest"
        )
        axes.set_yticks(np.arange(n_c), labels, fontsize=6)
        axes.set_title(what + "; category (tasks)", fontsize=7)
        axes.tick_params(labelsize=6)
        colour_bar = figure.colorbar(image, cax=figure.add_subplot(grid[row, 1]))
        colour_bar.ax.tick_params(labelsize=6)
        _GroupTicks(axes, importance.groups)
    figure.tight_layout()
    return figure


def SaveFeatureImportancePlot(importance: FeatureImportance, path: Path, title: str = "") -> Path:
    """Writes `FeatureImportancePlot` as a PNG at `path`."""
    return SaveFigure(FeatureImportancePlot(importance, title), path)


def RenderFeatureImportanceMarkdown(
    importance: FeatureImportance,
    model_path: Path,
    plot: str | None = None,
    top: int = 15,
    command: str | None = None,
) -> str:
    """A Markdown page: the support per group, the `top` largest shared weights, the plot;
    `command` is how it was made."""
    command = command or (
        f"drake-place evaluate features --model {model_path} --markdown FILE --plots DIR"
    )
    d = len(importance.feature_names)
    out = [
        "## What the shared-sparsity stability model learnt",
        "",
        f"Model `{model_path}`; regenerate with `{command}`. Weights are on standardised features.",
        "",
        "| group | features | in the shared support | tasks of a category with S != 0 (mean) |",
        "|---|---|---|---|",
    ]
    for group in dict.fromkeys(importance.groups):
        columns = np.array([g == group for g in importance.groups])
        out.append(
            f"| {group} | {columns.sum()} | {importance.in_support[columns].sum()} | "
            f"{importance.self_used[:, columns].mean():.2f} |"
        )
    out.append(f"| all | {d} | {importance.in_support.sum()} | {importance.self_used.mean():.2f} |")
    order = np.argsort(-importance.shared_magnitude)[:top]
    out += [
        "",
        f"The {len(order)} largest shared weights:",
        "",
        "| feature | group | max_i abs(B_ij) |",
    ]
    out.append("|---|---|---|")
    out += [
        f"| `{importance.feature_names[j]}` | {importance.groups[j]} | "
        f"{importance.shared_magnitude[j]:.3f} |"
        for j in order
    ]
    if plot is not None:
        out += ["", f"![shared and self-owned weights per feature]({plot})"]
    return "\n".join(out) + "\n"


def _GroupTicks(axes, groups: Sequence[str]) -> None:
    """x ticks at the middle of each feature group, with lines between groups."""
    starts = [j for j, g in enumerate(groups) if j == 0 or g != groups[j - 1]]
    ends = starts[1:] + [len(groups)]
    axes.set_xticks([(s + e - 1) / 2 for s, e in zip(starts, ends, strict=True)])
    axes.set_xticklabels([groups[s] for s in starts], fontsize=7)
    for s in starts[1:]:
        axes.axvline(s - 0.5, color="tab:red", linewidth=0.6)


def WriteFeatureImportanceReport(
    model_path: Path,
    json_path: Path | None = None,
    markdown_path: Path | None = None,
    plots_dir: Path | None = None,
) -> WrittenOutputs:
    """The importance of a model file's stability model as JSON, Markdown and
    `plots_dir/features_importance.png`; each only when asked."""
    importance = ModelFeatureImportance(model_path)
    if json_path is not None:
        WriteJson(json_path, importance.as_json() | {"model_file": str(model_path)})
    plot = None
    if plots_dir is not None:
        plot = SaveFeatureImportancePlot(
            importance, Path(plots_dir) / "features_importance.png", title=str(model_path)
        )
    if markdown_path is not None:
        markdown_path = Path(markdown_path)
        markdown_path.parent.mkdir(parents=True, exist_ok=True)
        link = None if plot is None else RelativeLink(plot, markdown_path)
        command = ReportCommand("features", json_path, markdown_path, plots_dir)
        command = command.replace("features", f"features --model {model_path}", 1)
        markdown_path.write_text(
            RenderFeatureImportanceMarkdown(importance, model_path, link, command=command)
        )
    return WrittenOutputs(json_path, markdown_path, plot)
