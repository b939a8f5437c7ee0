"""JSON-lines files: non-finite numbers written as null, NaN tokens refused by file and line."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from drake_place.evaluation.robot_trials import RecordsError, TrialRecords
from drake_place.io.json_lines import (
    AppendJsonLine,
    JsonLine,
    JsonLinesError,
    ReadJsonLines,
)


def _Strict(line: str):
    """json.loads refusing NaN, Infinity and -Infinity."""

    def refuse(token: str):
        raise AssertionError(f"{token} in {line}")

    return json.loads(line, parse_constant=refuse)


def test_non_finite_numbers_are_written_as_null():
    row = {
        "nan": float("nan"),
        "inf": np.float64("inf"),
        "minus_inf": -math.inf,
        "list": [1.5, np.nan, (np.float32(2.0), np.inf)],
        "array": np.array([1.0, np.nan]),
        "count": np.int64(3),
        "flag": np.bool_(True),
        "text": "NaN",
    }
    line = JsonLine(row)
    assert "\n" not in line
    assert _Strict(line) == {
        "nan": None,
        "inf": None,
        "minus_inf": None,
        "list": [1.5, None, [2.0, None]],
        "array": [1.0, None],
        "count": 3,
        "flag": True,
        "text": "NaN",
    }
    with pytest.raises(TypeError):  # Anything else not JSON is still refused.
        JsonLine({"set": {1, 2}})


def test_appended_lines_read_back(tmp_path):
    path = tmp_path / "sub" / "rows.jsonl"
    AppendJsonLine(path, {"b": 1, "a": math.nan}, sort_keys=True)
    AppendJsonLine(path, [1, 2])
    assert path.read_text() == '{"a": null, "b": 1}\n[1, 2]\n'
    path.write_text(path.read_text() + "\n   \n")  # Blank lines are skipped.
    assert ReadJsonLines(path) == [(1, {"a": None, "b": 1}), (2, [1, 2])]


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity"])
def test_the_reader_refuses_non_finite_tokens_naming_the_file_and_line(tmp_path, token):
    path = tmp_path / "bench.jsonl"
    path.write_text(f'{{"value": 1.0}}\n{{"name": "gap", "value": {token}}}\n')
    with pytest.raises(JsonLinesError) as error:
        ReadJsonLines(path)
    assert str(error.value).startswith(f"{path}:2: {token} is not JSON")


def test_the_reader_refuses_text_that_is_not_json(tmp_path):
    path = tmp_path / "rows.jsonl"
    path.write_text('{"a": 1}\n{"a": \n{"a": 2}\n')
    with pytest.raises(JsonLinesError, match=r"rows.jsonl:2: not a JSON line"):
        ReadJsonLines(path)
    # Only a last line without its newline is taken as an append cut short, and only on request.
    path.write_text('{"a": 1}\n{"a": 2')
    with pytest.raises(JsonLinesError, match=r"rows.jsonl:2: not a JSON line"):
        ReadJsonLines(path)
    assert ReadJsonLines(path, drop_cut_last_line=True) == [(1, {"a": 1})]
    assert path.read_text() == '{"a": 1}\n'
    path.write_text('{"a": 1}\n{"a": 2\n')
    with pytest.raises(JsonLinesError, match=r"rows.jsonl:2"):
        ReadJsonLines(path, drop_cut_last_line=True)


def test_trial_records_are_written_and_read_strictly(tmp_path):
    path = tmp_path / "r.jsonl"
    records = TrialRecords(path)
    records.Append({"id": "a", "translation_error_m": math.nan})
    assert _Strict(path.read_text()) == {"id": "a", "translation_error_m": None}
    path.write_text(path.read_text() + '{"id": "b", "R0": NaN}\n{"id": "c"}\n')
    with pytest.raises(RecordsError, match=r"r.jsonl:2: NaN is not JSON"):
        TrialRecords(path)


def test_the_benchmark_runner_writes_an_unmeasured_value_as_null(monkeypatch, capsys):
    from benchmarks import run

    def bench_fake():
        return [
            {"name": "fake_gap", "value": math.nan, "unit": "%", "baseline": 1.0},
            {"name": "fake_time", "value": 2.0, "unit": "s", "baseline": 4.0},
        ]

    module = SimpleNamespace(BENCHMARKS=[bench_fake])
    monkeypatch.setattr(run, "_modules", lambda: iter([module]))
    assert run.main([]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    rows = [_Strict(line) for line in lines]
    assert rows[0]["value"] is None and rows[0]["ratio"] is None
    assert rows[1]["value"] == 2.0 and rows[1]["ratio"] == 0.5


def test_the_scale_series_reads_null_as_not_measured(tmp_path):
    from drake_place.evaluation.ilp_scale import ReadScaleSeries

    path = tmp_path / "scale.jsonl"
    for n, gap in ((50, 1.5), (200, math.nan)):
        AppendJsonLine(path, {"name": f"placement_scale_gap[n={n}]", "value": gap})
    series = ReadScaleSeries(path)
    np.testing.assert_array_equal(series.n, [50, 200])
    assert series.measures["gap"][0] == 1.5 and math.isnan(series.measures["gap"][1])


def test_a_run_records_the_commit_read_when_it_started(monkeypatch):
    from drake_place.io import json_output

    json_output.CheckoutCommit.cache_clear()
    calls = []

    def fake_run(command, **kwargs):
        calls.append(command)
        out = "abc123\n" if "rev-parse" in command else ""
        return type("Done", (), {"stdout": out})()

    monkeypatch.setattr(json_output.subprocess, "run", fake_run)
    first = json_output.RunRecord()
    monkeypatch.setattr(json_output.subprocess, "run", lambda *a, **k: 1 / 0)  # Not read again.
    assert json_output.RunRecord()["commit"] == first["commit"] == "abc123"
    assert len(calls) == 2
    json_output.CheckoutCommit.cache_clear()
