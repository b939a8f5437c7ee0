"""The placement ILP's scale series (Sec. VII-D) as a plot: objects against the LP method's and
the exact solve's times, and the LP method's gap, from the JSON lines the placement-program
benchmark prints (`python -m benchmarks.run --only scale_n`: rows
`placement_scale_<measure>[n=N]`)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_place.evaluation.plotting import NewFigure, RelativeLink, ReportCommand, SaveFigure
from drake_place.evaluation.results import WrittenOutputs
from drake_place.io.json_lines import JsonLinesError, ParseJsonLine
from drake_place.io.json_output import RunRecord, WriteJson

_ROW = re.compile(r"^placement_scale_(?P<measure>\w+)\[n=(?P<n>\d+)\]$")
MEASURES = (
    "variables",
    "constraints",
    "build",
    "lp_solve",
    "lp_build_solve",
    "rounding",
    "polish",
    "lp_method",
    "lp_method_cpu",
    "exact_highs",
    "exact_optimal",
    "gap",
    "gap_unpolished",
    "gap_to_bound",
    "lp_bound",
    "lp_objective",
    "exact_objective",
    "exact_bound",
)
# Baselines the benchmark measured in the same run, read as measures of their own: row measure ->
# name. The LP solve's and LP bound's baselines are Clp on the whole relaxed program.
BASELINES = {"lp_solve": "lp_solve_whole_clp", "lp_bound": "lp_bound_whole_clp"}


class BenchFileError(ValueError):
    """A benchmark file without a usable scale series; the message names the file."""


@dataclass(frozen=True)
class ScaleSeries:
    """One entry per object count `n` (ascending); NaN where the benchmark did not measure it.
    Times in seconds, gaps in percent of the exact objective (or of HiGHS' bound), objectives in
    log-potential. `inputs`: each n's problem inputs (seed, sizes, caps) as the rows gave them;
    `runs`: the distinct run records (command line, commit) of the rows."""

    n: np.ndarray
    measures: dict[str, np.ndarray]  # By `MEASURES` (and `BASELINES`) name.
    inputs: dict[int, dict] = field(default_factory=dict)
    runs: list[dict] = field(default_factory=list)

    def as_json(self) -> dict:
        return {
            "n_objects": self.n.tolist(),
            **{
                k: [None if math.isnan(v) else v for v in a.tolist()]
                for k, a in self.measures.items()
            },
            "inputs": [self.inputs.get(int(k)) for k in self.n],
            "runs": self.runs,
        }

    def LpMethodSeconds(self) -> np.ndarray:
        """The LP method's time: its own row, else LP build + solve + rounding and polish."""
        m = self.measures
        return np.where(
            np.isnan(m["lp_method"]), m["lp_build_solve"] + m["rounding"], m["lp_method"]
        )


def ReadScaleSeries(path: Path) -> ScaleSeries:
    """The scale series in a file of benchmark JSON lines (other benchmarks' lines and blank
    lines are skipped; a later line for the same row wins)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise BenchFileError(f"{path}: cannot read the benchmark results ({e.strerror})") from e
    values: dict[int, dict[str, float]] = {}
    inputs: dict[int, dict] = {}
    runs: list[dict] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = ParseJsonLine(line, path, number)
        except JsonLinesError as e:
            raise BenchFileError(str(e)) from e
        match = _ROW.match(str(row.get("name", "")))
        if match and match["measure"] in MEASURES:
            n, measure = int(match["n"]), match["measure"]
            values.setdefault(n, {})[measure] = _float(row.get("value"))
            if measure in BASELINES:
                values[n][BASELINES[measure]] = _float(row.get("baseline"))
            if isinstance(row.get("inputs"), dict):
                inputs[n] = row["inputs"]
            if isinstance(row.get("run"), dict) and row["run"] not in runs:
                runs.append(row["run"])
    if not values:
        raise BenchFileError(
            f"{path}: no placement_scale_* rows; make them with "
            "`python -m benchmarks.run --only scale_n > FILE`"
        )
    n = np.array(sorted(values))
    names = (*MEASURES, *BASELINES.values())
    return ScaleSeries(
        n=n,
        measures={m: np.array([values[k].get(m, math.nan) for k in n]) for m in names},
        inputs=inputs,
        runs=runs,
    )


def _float(value) -> float:
    return math.nan if value is None else float(value)


def ScalePlot(series: ScaleSeries, exact_limit_s: float | None = None):
    """Two panels against the number of objects: solve times (log scale; an exact solve that
    hit its time limit is drawn hollow) and the LP method's gap in percent. Returns a Figure."""
    figure = NewFigure(10.0, 4.0)
    times, gaps = figure.subplots(1, 2)
    m, n = series.measures, series.n
    times.plot(
        n, m["lp_build_solve"], "o-", color="tab:blue", label="LP relaxation: build + Clp solve"
    )
    times.plot(
        n, series.LpMethodSeconds(), "s-", color="tab:green", label="LP method: + rounding, polish"
    )
    if not np.all(np.isnan(m["lp_solve_whole_clp"])):
        times.plot(
            n,
            m["build"] + m["lp_solve_whole_clp"],
            "x--",
            color="0.5",
            label="LP relaxation, Clp on the whole program (before)",
        )
    times.axhline(5.0, color="tab:green", linestyle=":", linewidth=0.8, label="target: 5 s")
    optimal = m["exact_optimal"] == 1.0
    times.plot(n, m["exact_highs"], "-", color="tab:red")
    times.plot(
        n[optimal], m["exact_highs"][optimal], "o", color="tab:red", label="exact (HiGHS), optimal"
    )
    times.plot(
        n[~optimal],
        m["exact_highs"][~optimal],
        "o",
        markerfacecolor="white",
        color="tab:red",
        label="exact (HiGHS), stopped at its time limit",
    )
    if exact_limit_s is not None:
        times.axhline(exact_limit_s, color="tab:red", linestyle=":", linewidth=0.8)
    times.set_yscale("log")
    times.set_xlabel("objects")
    times.set_ylabel("seconds (one core)")
    times.set_title("solve time", fontsize=9)
    times.legend(fontsize=7)
    gaps.axhline(0.0, color="0.6", linewidth=0.8)
    gaps.axhline(1.0, color="0.3", linestyle=":", linewidth=0.8, label="target: 1 %")
    gaps.plot(n, m["gap"], "o-", color="tab:blue", label="LP method vs exact incumbent")
    gaps.plot(n, m["gap_unpolished"], "^--", color="tab:cyan", label="rounding alone (no polish)")
    gaps.plot(n, m["gap_to_bound"], "s-", color="tab:purple", label="LP method vs HiGHS' bound")
    gaps.set_xlabel("objects")
    gaps.set_ylabel("gap, % (below 0: better than HiGHS found)")
    gaps.yaxis.label.set_size(8)
    gaps.set_title("optimality gap of the LP method", fontsize=9)
    gaps.legend(fontsize=7)
    for axes in (times, gaps):
        axes.set_xscale("log")
        axes.set_xticks(n, [str(k) for k in n])
        axes.minorticks_off()
        axes.grid(color="0.92", linewidth=0.6)
        axes.tick_params(labelsize=8)
    figure.tight_layout()
    return figure


def SaveScalePlot(series: ScaleSeries, path: Path, exact_limit_s: float | None = None) -> Path:
    """Writes `ScalePlot` as a PNG at `path`."""
    return SaveFigure(ScalePlot(series, exact_limit_s), path)


def RenderScaleMarkdown(
    series: ScaleSeries, bench_json: Path, plot: str | None = None, command: str | None = None
) -> str:
    """A Markdown page: the series as a table, and the plot; `command` is how it was made."""
    command = command or (
        f"drake-place evaluate ilp-scale --bench-json {bench_json} --markdown FILE --plots DIR"
    )
    m = series.measures
    lp_method = series.LpMethodSeconds()
    out = [
        "## The placement ILP at scale",
        "",
        f"From `{bench_json}` (measured by `python -m benchmarks.run --only scale_n`, one core, "
        "synthetic problems of `optimization.synthetic` with round(13 n / 51) areas); "
        f"regenerate with `{command}`.",
        "",
        "| objects | variables | constraints | build (s) | LP solve (s) | LP solve, whole-program "
        "Clp (s) | rounding + polish (s) | LP method (s) | LP method, CPU (s) | exact HiGHS (s) | "
        "exact optimal | gap (%) | gap to bound (%) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i, k in enumerate(series.n):
        optimal = m["exact_optimal"][i]
        out.append(
            f"| {k} | {_fmt(m['variables'][i], '.0f')} | {_fmt(m['constraints'][i], '.0f')} | "
            f"{_fmt(m['build'][i], '.3g')} | {_fmt(m['lp_solve'][i], '.3g')} | "
            f"{_fmt(m['lp_solve_whole_clp'][i], '.3g')} | {_fmt(m['rounding'][i], '.3g')} | "
            f"{_fmt(lp_method[i], '.3g')} | {_fmt(m['lp_method_cpu'][i], '.3g')} | "
            f"{_fmt(m['exact_highs'][i], '.3g')} | "
            f"{'–' if math.isnan(optimal) else ('yes' if optimal == 1.0 else 'no (time limit)')} | "
            f"{_fmt(m['gap'][i], '.2f')} | {_fmt(m['gap_to_bound'][i], '.2f')} |"
        )
    out += [
        "",
        "LP solve: the LP relaxation with Clp (Drake's ClpSolver) by column generation over a "
        "working set of columns, pair rows separated on the way (`optimization.column_generation`"
        "); beside it, in the same run, Clp on the whole relaxed program once per separation round "
        "(how it was solved before; the same LP bound). LP method: build + LP solve + rounding + "
        "polish, wall clock; the target is 5 s at n = 200. LP method, CPU: the process CPU time of "
        "the same, what the wall clock would be with the core to itself (the machine is shared).",
        "",
        "Gap: (exact - LP method) / |exact| of the log-potential objective; against HiGHS' "
        "incumbent when it stopped at its time limit (negative: the LP method found better), "
        "and against its proven bound (an upper bound on the true gap).",
    ]
    if series.runs:
        records = "; ".join(f"`{r.get('command')}` at {r.get('commit')}" for r in series.runs)
        out += ["", f"Measured by {records}."]
    if plot is not None:
        out += ["", f"![solve time and gap against the number of objects]({plot})"]
    return "\n".join(out) + "\n"


def _fmt(value: float, spec: str) -> str:
    return "–" if math.isnan(value) else format(value, spec)


def WriteScaleReport(
    bench_json: Path,
    json_path: Path | None = None,
    markdown_path: Path | None = None,
    plots_dir: Path | None = None,
) -> WrittenOutputs:
    """The scale series of a benchmark file as JSON, Markdown and `plots_dir/ilp_scale.png`;
    each only when asked."""
    series = ReadScaleSeries(bench_json)
    if json_path is not None:
        WriteJson(json_path, series.as_json() | {"bench_json": str(bench_json), "run": RunRecord()})
    plot = None
    if plots_dir is not None:
        plot = SaveScalePlot(series, Path(plots_dir) / "ilp_scale.png")
    if markdown_path is not None:
        markdown_path = Path(markdown_path)
        markdown_path.parent.mkdir(parents=True, exist_ok=True)
        link = None if plot is None else RelativeLink(plot, markdown_path)
        command = ReportCommand("ilp-scale", json_path, markdown_path, plots_dir)
        command = command.replace("ilp-scale", f"ilp-scale --bench-json {bench_json}", 1)
        markdown_path.write_text(RenderScaleMarkdown(series, bench_json, link, command))
    return WrittenOutputs(json_path, markdown_path, plot)
