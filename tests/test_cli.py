"""The command line: JSON listings, static HTML, one-line errors with exit code 2."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from drake_place.cli import main


def _embedded_commands(html: str) -> bytes:
    """The Meshcat commands a static page replays (base64 msgpack blobs), concatenated."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return b"".join(base64.b64decode(blob) for blob in blobs)


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "drake_place.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_scenarios_json_lists_counts(capsys):
    assert main(["scenarios", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    starter = next(r for r in rows if r["name"] == "starter")
    assert starter["areas"] == 2 and starter["objects"] == 4 and starter["robot"] == "panda"
    assert {r["name"] for r in rows} >= {"starter", "starter_polar"}


def test_show_writes_static_html(tmp_path, capsys):
    out = tmp_path / "scene.html"
    assert main(["show", "starter", "--html", str(out)]) == 0
    text = out.read_text()
    assert "<html" in text.lower()
    # The scene's own geometry is in the page's embedded Meshcat commands.
    commands = _embedded_commands(text)
    for path in (
        b"/drake/illustration/table",
        b"/drake/illustration/panda/",
        b"/drake/illustration/cup_1",
    ):
        assert path in commands, path


@pytest.mark.parametrize(
    "args, expected",
    [
        (["show", "no_such_scenario", "--html", "x.html"], "no_such_scenario: no such scenario"),
        (
            ["show", "starter", "--scenario-text", "{robot: {kind: roomba}}", "--html", "x.html"],
            "field 'robot.kind'",
        ),
        (["show", "missing.yaml", "--html", "x.html"], "missing.yaml: scenario file not found"),
        (["show", "starter", "--port", "99999"], "--port 99999"),
    ],
)
def test_user_errors_print_one_line_and_exit_2(args, expected, tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "drake_place.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("drake-place: error")]
    assert len(errors) == 1 and expected in errors[0], result.stderr
    assert "Traceback" not in result.stderr


def test_port_in_use_is_a_clear_error(meshcat, capsys):
    code = main(["show", "starter", "--port", str(meshcat.port()), "--seconds", "0"])
    assert code == 2
    assert "in use" in capsys.readouterr().err


def test_help_shows_an_example_for_each_command():
    for command in ("scenarios", "show", "demo"):
        result = _run(command, "--help")
        assert result.returncode == 0 and "example" in result.stdout


@pytest.mark.smoke
def test_demo_end_to_end_writes_recording_and_summary(tmp_path):
    """The demo on a reduced object count: perception -> scorer -> program -> execution, with a
    recording and the JSON summary; every record is consistent with how it was measured."""
    html, summary = tmp_path / "demo.html", tmp_path / "demo.json"
    result = _run(
        "demo", "--port", "0", "--objects", "mug_1,bowl_1", "--html", str(html),
        "--json", str(summary),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    data = json.loads(summary.read_text())
    assert data["scenario"] == "kitchen_corner"
    assert sorted(o["name"] for o in data["objects"]) == ["bowl_1", "mug_1"]
    for o in data["objects"]:
        assert {"name", "base", "stable", "preferred", "correct"} <= set(o)
        # Stable means placed, still and supported by its planned base.
        assert o["stable"] == (o["status"] == "placed" and o["still"] and o["supported"])
        assert not o["preferred"] or o["status"] == "placed"
        # Every object the arm put down stays where it was put (the CI check).
        assert o["status"] != "placed" or o["stable"], o
    assert any(o["status"] == "placed" for o in data["objects"])
    timings = data["timings"]
    for key in ("build_s", "perceive_score_plan_s", "program_s", "execute_wall_s", "total_s"):
        assert timings[key] >= 0
    assert timings["simulated_s"] > 0
    commands = _embedded_commands(html.read_text())
    assert b"set_animation" in commands  # The recording replays.
    assert b"/drake/illustration/mug_1" in commands


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="a known regression: with the perceived-view model shipped since a9eff94, the "
    "known-model plan puts the glass on the table and the bowl on the stemware holder (the "
    "model shipped before it, on the same code, hangs the glass); fails the suite once fixed",
)
def test_known_model_demo_hangs_the_martini_glass_on_the_stemware_holder(tmp_path):
    """With --known-models (the glass registered to its model, the holder's model, hanging
    placements sampled) the glass ends upside down on the holder's rails, stem between them:
    stable, preferred and semantically correct (about 75 s)."""
    summary = tmp_path / "demo.json"
    result = _run(
        "demo", "--no-meshcat", "--known-models", "--objects", "martini_glass_1,bowl_1",
        "--json", str(summary),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    glass = {o["name"]: o for o in json.loads(summary.read_text())["objects"]}["martini_glass_1"]
    assert glass["base"] == "stemware_holder"
    assert glass["stable"] and glass["preferred"] and glass["correct"]
    X = np.array(glass["final_X_WO"])
    assert X[2, 2] < -0.99  # Upside down.
    assert 0.741484 + 0.345966 < X[2, 3] < 0.741484 + 0.345966 + 0.01  # Foot on the rails.
