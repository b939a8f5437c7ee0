"""The evaluation plots: bar charts of the tables, the shared-sparsity model's feature weights,
the placement ILP's scale series, and the report pages that embed them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest


def _Pixels(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"), dtype=np.float64)


def _AssertDrawnPng(path: Path) -> None:
    """A PNG with content: a plot, not a blank canvas (plain white has zero variance)."""
    assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = _Pixels(path)
    assert pixels.shape[0] > 100 and pixels.shape[1] > 100
    assert pixels.std() > 10.0
    assert (pixels < 200).any(axis=2).mean() > 0.01  # More than a frame: marks and text.


def _Row(scenario, method, kernel, group, ours, paper, key="area") -> dict:
    from drake_place.evaluation.results import MakeRow

    class _Summary:
        def as_dict(self):
            return dict(zip(("R0", "P@5", "AUC"), ours, strict=True))

    figure = None if paper is None else dict(zip(("R0", "P@5", "AUC"), paper, strict=True))
    return MakeRow(scenario, method, kernel, key, group, _Summary(), figure)


@pytest.fixture
def table_rows() -> list[dict]:
    """Three method rows: a baseline, a model with the paper's figures, one without; each with an
    `average` and a per-area row (only the averages are charted)."""
    rows = []
    for group in ("rack", "average"):
        rows.append(_Row("baseline", "chance", None, group, (20.0, 0.1, 0.5), (29.4, 0.1, 0.54)))
        rows.append(_Row("SESO", "svm", "linear", group, (2.1, 0.78, 0.97), (1.0, 0.95, 0.95)))
        rows.append(_Row("NESO", "shared", "linear", group, (27.3, 0.29, 0.67), None))
    return rows


def test_bar_chart_has_one_bar_group_per_method_row(table_rows):
    from drake_place.evaluation.table_plots import AverageRows, TableBarChart

    metrics = ("R0", "P@5", "AUC")
    figure = TableBarChart(table_rows, metrics, "Table X")
    panels = [a for a in figure.axes if a.containers]
    assert len(panels) == len(metrics)
    labels = ["chance", "SESO svm (linear)", "NESO shared (linear)"]
    assert [t.get_text() for t in panels[0].get_yticklabels()] == labels
    for axes, metric in zip(panels, metrics, strict=True):
        ours, paper = axes.containers  # One bar each per row: ours, then the paper's.
        assert len(ours) == len(paper) == len(labels)
        assert [bar.get_width() for bar in ours] == pytest.approx(
            [r[metric] for r in table_rows if r["area"] == "average"]
        )
        # No paper figure for NESO: its bar is empty.
        assert paper[2].get_width() == 0.0 and paper[1].get_width() > 0.0
    bars = AverageRows(table_rows, metrics)
    assert np.isnan(bars.paper["AUC"][2]) and bars.paper["AUC"][0] == 0.54


def test_bar_chart_of_every_stored_report_is_drawn(tmp_path):
    """Each shipped table's JSON charts with one group per method (its distinct averages)."""
    from drake_place.evaluation.table_plots import AverageRows, SaveTableBarChart

    reports = Path(__file__).resolve().parents[1] / "reports"
    for name, metrics in (("table1", ("R0", "P@5", "AUC")), ("table6", ("AUC",))):
        rows = json.loads((reports / f"{name}.json").read_text())["rows"]
        methods = {(r["scenario"], r["method"], r["kernel"]) for r in rows}
        assert len(AverageRows(rows, metrics).labels) == len(methods)
        _AssertDrawnPng(SaveTableBarChart(rows, metrics, name, tmp_path / f"{name}.png"))


def test_table_without_averages_is_refused(table_rows):
    from drake_place.evaluation.table_plots import AverageRows

    with pytest.raises(ValueError, match="average"):
        AverageRows([r for r in table_rows if r["area"] != "average"], ("AUC",))


class _FakeShared:
    """The learnt attributes `FeatureImportanceOf` reads from a `SharedSparsitySvm`."""

    lambda_s, lambda_b = 1.0, 10.0

    def __init__(self, B, S):
        self.B_, self.S_ = np.asarray(B, float), np.asarray(S, float)
        self.tasks_ = np.arange(len(self.B_))


def test_importance_support_is_the_nonzero_shared_weights():
    from drake_place.evaluation.feature_importance import FeatureImportanceOf

    names = ["contact_a", "object_fraction_b", "caging_c", "histogram_d", "histogram_e"]
    B = [[0.5, 0, 0.2, 0, 1e-12], [-0.4, 0, 0.1, 0, 0], [0.3, 0, 0, 0, 0], [0, 0, 0, 0, 0]]
    S = [[0, 0.1, 0, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0.3, 0], [0, 0, 0, 0, 0]]
    tasks = ["mug_1/rack", "mug_2/table", "plate_1/rack", "pen_1/cup"]
    importance = FeatureImportanceOf(_FakeShared(B, S), names, tasks)
    assert importance.in_support.tolist() == [True, False, True, False, False]
    assert importance.shared_magnitude.tolist() == pytest.approx([0.5, 0, 0.2, 0, 1e-12])
    assert importance.groups == ["contact", "contact", "caging", "histogram", "histogram"]
    # pen_1's task has no weights at all (one label only): left out.
    assert importance.categories == ["mug", "plate"]
    assert importance.tasks_per_category.tolist() == [2, 1]
    assert importance.shared_used[0].tolist() == [1.0, 0.0, 1.0, 0.0, 0.0]
    assert importance.self_used[:, 3].tolist() == [0.0, 1.0]


def test_importance_of_the_shipped_model_matches_its_shared_support(tmp_path):
    from drake_place.evaluation.feature_importance import (
        FeatureImportancePlot,
        ModelFeatureImportance,
    )
    from drake_place.evaluation.plotting import SaveFigure
    from drake_place.learning import DefaultModelPath, LoadPlacementModel

    model = LoadPlacementModel(DefaultModelPath())
    importance = ModelFeatureImportance(DefaultModelPath())
    B = np.abs(model.stability.B_)
    assert np.array_equal(importance.in_support, model.stability.shared_support_)
    assert np.array_equal(importance.in_support, B.max(axis=0) > 1e-6 * B.max())
    assert 0 < importance.in_support.sum() < len(importance.feature_names)
    assert importance.tasks_per_category.sum() <= len(model.stability.tasks_)
    figure = FeatureImportancePlot(importance)
    # The bars are the per-feature magnitudes, in feature order.
    bars = figure.axes[0].containers[0]
    assert len(bars) == len(importance.feature_names)
    assert [b.get_height() for b in bars] == pytest.approx(importance.shared_magnitude.tolist())
    _AssertDrawnPng(SaveFigure(figure, tmp_path / "features.png"))


def test_importance_refuses_a_model_without_shared_weights():
    from drake_place.evaluation.feature_importance import (
        FeatureImportanceOf,
        NotSharedSparsityError,
    )

    with pytest.raises(NotSharedSparsityError, match="shared"):
        FeatureImportanceOf(object(), ["contact_a"])


def _BenchLine(measure: str, n: int, value: float | None) -> str:
    return json.dumps({"name": f"placement_scale_{measure}[n={n}]", "value": value, "unit": "s"})


def test_scale_series_from_bench_lines(tmp_path):
    from drake_place.evaluation.ilp_scale import BenchFileError, ReadScaleSeries, SaveScalePlot

    lines = [json.dumps({"name": "placement_build[apt_1]", "value": 1.0}), ""]
    for n, lp, exact, optimal in ((50, 1.0, 15.0, 1.0), (10, 0.05, 0.5, 1.0), (100, 5, 400, 0)):
        lines += [
            _BenchLine("lp_build_solve", n, lp),
            _BenchLine("rounding", n, lp / 2),
            _BenchLine("exact_highs", n, exact),
            _BenchLine("exact_optimal", n, optimal),
            _BenchLine("gap", n, None if n == 100 else 0.1),
            _BenchLine("gap_to_bound", n, 0.2),
        ]
    run = {"command": "run.py --only scale_n", "commit": "abc"}
    lines.append(
        json.dumps(
            {
                "name": "placement_scale_lp_solve[n=10]",
                "value": 0.02,
                "baseline": 0.3,
                "inputs": {"n_objects": 10, "seed": 10},
                "run": run,
            }
        )
    )
    lines.append(_BenchLine("build", 10, 0.01))
    path = tmp_path / "bench.jsonl"
    path.write_text("\n".join(lines) + "\n")
    series = ReadScaleSeries(path)
    assert series.n.tolist() == [10, 50, 100]
    assert series.measures["exact_highs"].tolist() == [0.5, 15.0, 400.0]
    assert np.isnan(series.measures["gap"][2]) and np.isnan(series.measures["variables"]).all()
    assert series.as_json()["gap"] == [0.1, 0.1, None]
    assert series.measures["lp_solve_whole_clp"][0] == 0.3  # the row's baseline
    # No lp_method row: build + solve + rounding.
    np.testing.assert_allclose(series.LpMethodSeconds(), [0.075, 1.5, 7.5])
    assert series.as_json()["inputs"] == [{"n_objects": 10, "seed": 10}, None, None]
    assert series.runs == [run]
    _AssertDrawnPng(SaveScalePlot(series, tmp_path / "scale.png"))
    other = tmp_path / "other.jsonl"
    other.write_text(lines[0] + "\n")
    with pytest.raises(BenchFileError, match="no placement_scale"):
        ReadScaleSeries(other)
    nan = tmp_path / "nan.jsonl"
    nan.write_text(lines[0] + "\n" + '{"name": "x", "value": NaN}\n')
    with pytest.raises(BenchFileError, match=r"nan.jsonl:2: NaN is not JSON"):
        ReadScaleSeries(nan)


def test_experiment_page_embeds_its_plots_and_rerenders_from_its_json(table_rows, tmp_path):
    from drake_place.evaluation.experiments import ReadExperimentJson, WriteOutputs
    from drake_place.evaluation.metrics import RocCurve
    from drake_place.evaluation.results import ExperimentResult

    fpr = np.linspace(0, 1, 11)
    result = ExperimentResult(
        "table1",
        "Table I: a test",
        table_rows,
        {
            "chance": RocCurve(fpr, fpr, 0.5, 3),
            "SESO svm (linear)": RocCurve(fpr, fpr**0.3, 0.8, 3),
        },
        notes=["A note.", "Another note."],
        column_labels={"rack": "rack1"},
    )
    plots, page = tmp_path / "plots", tmp_path / "pages" / "table1.md"
    written = WriteOutputs(result, tmp_path / "table1.json", page, plots)
    _AssertDrawnPng(written.plot)
    _AssertDrawnPng(written.bars)
    text = page.read_text()
    assert "![" in text and "(../plots/table1_roc.png)" in text
    assert "(../plots/table1_bars.png)" in text and "rack (rack1)" in text
    roc_bytes = written.plot.read_bytes()

    again = ReadExperimentJson("table1", written.json, page=page)
    assert again.title == result.title and again.notes == result.notes
    assert again.column_labels == result.column_labels and not again.curves
    rewritten = WriteOutputs(again, None, page, plots)
    assert rewritten.plot is None  # Not redrawn (no curves in the JSON), but still embedded.
    assert page.read_text() == text
    assert (plots / "table1_roc.png").read_bytes() == roc_bytes


def test_evaluate_command_options(tmp_path, capsys):
    from drake_place.cli import main

    bench = tmp_path / "bench.jsonl"
    bench.write_text(_BenchLine("lp_build_solve", 10, 0.1) + "\n" + _BenchLine("gap", 10, 0.0))
    assert (
        main(["evaluate", "ilp-scale", "--bench-json", str(bench), "--plots", str(tmp_path)]) == 0
    )
    _AssertDrawnPng(tmp_path / "ilp_scale.png")
    assert main(["evaluate", "features", "--seed", "1", "--plots", str(tmp_path)]) == 2
    assert main(["evaluate", "table1", "--bench-json", str(bench)]) == 2
    assert main(["evaluate", "ilp-scale", "--plots", str(tmp_path)]) == 2
    assert "--bench-json" in capsys.readouterr().err
