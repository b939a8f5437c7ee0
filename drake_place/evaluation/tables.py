"""Markdown rendering of an experiment, shaped like the paper's table: one line per method, one
column per (group, metric), every cell "ours (paper)"."""

from __future__ import annotations

from collections.abc import Sequence

from drake_place.evaluation.results import ExperimentResult

METRICS = ("R0", "P@5", "AUC")
_DIGITS = {"R0": 1, "P@5": 2, "AUC": 2}


def FormatValue(metric: str, value: float | None) -> str:
    """R0 with one decimal, P@5 and AUC with two; an en dash when undefined or absent."""
    if value is None:
        return "–"
    return f"{value:.{_DIGITS[metric]}f}"


def _cell(metric: str, ours: float | None, paper: float | None) -> str:
    text = FormatValue(metric, ours)
    return text if paper is None else f"{text} ({FormatValue(metric, paper)})"


def _listing(result: ExperimentResult, key: str, metrics: Sequence[str]) -> list[str]:
    rows = [r for r in result.rows if key in r]
    methods: list[tuple] = []
    groups: list[str] = []
    for r in rows:
        m = (r["scenario"], r["method"], r["kernel"])
        if m not in methods:
            methods.append(m)
        if r[key] not in groups:
            groups.append(r[key])
    if "average" in groups:
        groups = [g for g in groups if g != "average"] + ["average"]
    index = {((r["scenario"], r["method"], r["kernel"]), r[key]): r for r in rows}

    def heading(g: str) -> str:
        label = result.column_labels.get(g)
        return f"{g} ({label})" if label and label != g else g

    header = ["scenario", "method", "kernel"]
    for g in groups:
        header += [f"{heading(g)} {m}" if len(metrics) > 1 else heading(g) for m in metrics]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for m in methods:
        cells = [m[0], m[1], m[2] or ""]
        for g in groups:
            r = index.get((m, g))
            for metric in metrics:
                if r is None:
                    cells.append("")
                else:
                    cells.append(_cell(metric, r[metric], r["paper"].get(metric)))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def RenderMarkdown(result: ExperimentResult, metrics: Sequence[str] = METRICS) -> str:
    """The experiment as Markdown: a title, one table per listing (object-wise, area-wise), and
    its notes. Cells read "ours (paper)"; "–" where a figure is undefined or not applicable."""
    out = [f"## {result.title}", ""]
    keys = [k for k in ("object", "area") if any(k in r for r in result.rows)]
    for key in keys:
        if len(keys) > 1:
            out += [f"Listed {key}-wise.", ""]
        out += _listing(result, key, metrics)
        out.append("")
    out.append("Each cell: ours (the paper's). R0: rank of the first valid placement; P@5: valid")
    out.append("fraction of the top 5; AUC: area under the ROC curve (Sec. VI-D).")
    out.append("")
    out += [f"- {note}" for note in result.notes]
    return "\n".join(out).rstrip() + "\n"
