"""What every evaluation plot shares: a matplotlib figure on the Agg canvas (no pyplot state, no
display needed), written as a PNG, and the colours of ours and the paper's figures."""

from __future__ import annotations

import os
from pathlib import Path

# Ours in blue, the paper's in grey, everywhere.
OURS_COLOUR = "tab:blue"
PAPER_COLOUR = "0.6"
# The stability feature groups of Sec. V-A, each with its colour.
GROUP_COLOURS = {"contact": "tab:orange", "caging": "tab:green", "histogram": "tab:purple"}


def NewFigure(width_in: float, height_in: float, dpi: int = 100):
    """A `matplotlib.figure.Figure` of the given size (inches) with an Agg canvas attached."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width_in, height_in), dpi=dpi)
    FigureCanvasAgg(figure)
    return figure


def SaveFigure(figure, path: Path) -> Path:
    """Writes `figure` as a PNG at `path` (creating its folder) and returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, format="png")
    return path


def RelativeLink(target: Path, page: Path) -> str:
    """`target`'s path as a Markdown link from the page `page` (POSIX separators)."""
    return Path(os.path.relpath(Path(target).resolve(), Path(page).resolve().parent)).as_posix()


def ImagesSection(page: Path, images: list[tuple[str, Path]]) -> str:
    """A "## Plots" section embedding each existing (caption, PNG path), linked from `page`;
    empty when there is none."""
    present = [(caption, path) for caption, path in images if path is not None and path.is_file()]
    if not present:
        return ""
    out = ["## Plots", ""]
    for caption, path in present:
        out += [f"{caption}:", "", f"![{caption}]({RelativeLink(path, page)})", ""]
    return "\n".join(out)


def ReportCommand(
    experiment: str, json_path: Path | None, markdown_path: Path | None, plots_dir: Path | None
) -> str:
    """The `drake-place evaluate` command line that writes these outputs (for a page to say how
    it was made)."""
    words = ["drake-place", "evaluate", experiment]
    for option, value in (
        ("--json", json_path),
        ("--markdown", markdown_path),
        ("--plots", plots_dir),
    ):
        if value is not None:
            words += [option, Path(value).as_posix()]
    return " ".join(words)
