"""The command line's contract (issue 11): one entry point whose every subcommand's `--help`
shows a working example; `--json FILE` wherever a result is produced; `--seed` wherever
randomness enters, passed through; `--verbose` logs our packages; errors a user can cause print
one line naming the thing and exit 2 (internal errors keep their traceback); long steps show a
progress bar on stderr."""

from __future__ import annotations

import hashlib
import importlib
import json
import re
import shlex
import socket
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import trimesh

from drake_place import cli
from drake_place.cli import main
from drake_place.errors import UserError

REPO = Path(__file__).resolve().parents[1]
MODULES = [importlib.import_module(name) for name in cli.COMMANDS]
AREAS = REPO / "station/models/areas"
OBJECTS = REPO / "station/models/objects"
PEN_CUP = str(AREAS / "pen_holder_cup_1.sdf")
# Commands that produce a result, and their options that must exist.
RESULT_COMMANDS = ["scenarios", "scenes", "assets", "perceive", "train", "evaluate", "place",
                   "solve", "demo", "run", "experiment"]  # fmt: skip
RANDOM_COMMANDS = ["scenes", "perceive", "train", "evaluate", "place", "solve", "demo", "run",
                   "experiment"]  # fmt: skip


def _drake_place(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "drake_place.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
    )


def _subparser(name: str):
    parser = cli._parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    return sub.choices[name]


def _options(name: str) -> set[str]:
    return set(_subparser(name)._option_string_actions)


def _work_dir(path: Path) -> Path:
    """A working folder where the examples' repository-relative inputs resolve (station/ and
    reports/ linked read-only) and their out/ stays inside."""
    for name in ("station", "reports"):
        (path / name).symlink_to(REPO / name)
    return path


# One entry point; --help of every subcommand shows a real example.


def test_one_console_script_runs_the_cli():
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"drake-place": "drake_place.cli:main"}


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.NAME)
def test_help_of_every_subcommand_shows_its_example(module, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([module.NAME, "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "example:" in out and module.EXAMPLE in out


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.NAME)
def test_every_example_parses_reads_what_exists_and_writes_under_out(module):
    from station.scenario import ScenarioPath

    argv = shlex.split(module.EXAMPLE)
    assert argv[:2] == ["drake-place", module.NAME]
    args = cli._parser().parse_args(argv[1:])  # SystemExit (a failure) on a bad option.
    assert args.func is module.run
    for key in ("scenario", "input"):
        if isinstance(getattr(args, key, None), str):
            ScenarioPath(getattr(args, key))  # Raises ScenarioError for no such scenario.
    for token in argv[2:]:
        if "/" in token and not token.startswith("out/"):
            assert (REPO / token).exists(), f"{module.NAME} example: {token} does not exist"
    for key in ("json", "out", "markdown", "plots", "html", "diagram"):
        value = getattr(args, key, None)
        if isinstance(value, (str, Path)):
            assert str(value).startswith("out"), f"{module.NAME} example writes {value}"


@pytest.mark.parametrize("name", ["scenarios", "scenes", "assets", "show", "evaluate", "place"])
def test_quick_examples_run_as_written(name, tmp_path, monkeypatch):
    (module,) = [m for m in MODULES if m.NAME == name]
    monkeypatch.chdir(_work_dir(tmp_path))
    assert main(shlex.split(module.EXAMPLE)[1:]) == 0
    assert list((tmp_path / "out").iterdir())


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """The train example, run as written (it builds the tiny spec first): its folder and run."""
    (module,) = [m for m in MODULES if m.NAME == "train"]
    work = _work_dir(tmp_path_factory.mktemp("train"))
    return work, _drake_place(*shlex.split(module.EXAMPLE)[1:], cwd=work)


def test_train_example_runs_as_written(trained):
    work, result = trained
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((work / "out/tiny_model.json").read_text())
    assert summary["options"]["model"] == "shared" and summary["model_file"] == (
        "out/tiny_model.npz"
    )
    assert (work / "out/tiny_model.npz").is_file()


# --json FILE wherever a result is produced.


@pytest.mark.parametrize("name", RESULT_COMMANDS)
def test_every_result_command_takes_json_file(name):
    assert "--json" in _options(name)


@pytest.mark.parametrize("name", ["scenarios", "assets"])
def test_listing_json_goes_to_a_file_or_to_stdout_alike(name, tmp_path, capsys):
    assert main([name, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    out = tmp_path / "listing.json"
    assert main([name, "--json", str(out)]) == 0
    assert json.loads(out.read_text()) == printed
    assert f"wrote {out}" in capsys.readouterr().out


@pytest.fixture(scope="module")
def perceived(tmp_path_factory):
    work = tmp_path_factory.mktemp("perceive")
    result = _drake_place(
        "perceive", "starter", "--views", "1", "--no-noise", "--out", "clouds",
        "--json", "perceive.json", cwd=work,
    )  # fmt: skip
    return work, result


def test_perceive_json_summarises_the_run(perceived):
    work, result = perceived
    assert result.returncode == 0, result.stderr[-2000:]
    data = json.loads((work / "perceive.json").read_text())
    assert set(data) == {"input", "out", "segments", "missing", "seconds", "html"}
    assert data["segments"] == json.loads((work / "clouds/segments.json").read_text())
    assert {s["name"] for s in data["segments"]} >= {"table", "cup_1"}
    assert all(t >= 0 for t in data["seconds"].values())


def test_a_bad_output_path_fails_before_the_work(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("a file, not a folder\n")
    bad = str(tmp_path / "notes.txt" / "plan.json")
    assert main(["solve", "starter", "--json", bad]) == 2
    assert "notes.txt is a file, not a folder" in capsys.readouterr().err
    assert main(["scenarios", "--json", str(tmp_path)]) == 2
    assert "is a folder; expected a file name" in capsys.readouterr().err


# An output path that cannot be written fails before any work, whatever the command. As root,
# os.access says /proc is writable; the kernel refuses every new file there.
UNWRITABLE = "/proc/drake_place_test/out"
# The work each command does after checking its outputs; a stand-in raises _StopError.
WORK = [
    "drake_place.pipeline.scenario_listing.ListScenarios",
    "station.generators.library.LoadLibrary",
    "drake_place.visualization.scene_view.LoadUserScenario",
    "drake_place.labeling.dataset_build.BuildDataset",
    "drake_place.labeling.dataset_build.CheckDataset",
    "drake_place.labeling.perceived_features.DerivePerceivedDataset",
    "drake_place.pipeline.demo.RunDemo",
    "drake_place.perception.perceive.PerceiveScenario",
    "drake_place.perception.perceive.PerceiveCloudFile",
    "drake_place.learning.training.ResolveDataset",
    "drake_place.learning.training.TrainPlacementModel",
    "drake_place.evaluation.experiments.RunExperiment",
    "drake_place.evaluation.table3_experiment.RunTable3",
    "drake_place.scoring.model_loading.LoadPlacementModelForUser",
    "station.generators.mesh_models.MakeMeshModel",
    "drake_place.pipeline.planning.PlanScenario",
]
X = "{x}"  # The unwritable path, in each case below.
OUTPUT_OPTIONS = {
    "scenarios --json": ["scenarios", "--json", X],
    "assets --json": ["assets", "--json", X],
    "scenes --out": ["scenes", "generate", "--kind", "office", "--out", X + ".yaml"],
    "scenes --json": ["scenes", "generate", "--kind", "office", "--out", "s.yaml", "--json", X],
    "show --html": ["show", "starter", "--html", X],
    "dataset build --out": ["dataset", "build", "tiny", "--out", X],
    "dataset build --json": ["dataset", "build", "tiny", "--out", "d", "--json", X],
    "dataset check --json": ["dataset", "check", "d", "--json", X],
    "dataset perceive-features --out": ["dataset", "perceive-features", "d", "--out", X],
    "dataset perceive-features --json": ["dataset", "perceive-features", "d", "--out", "e",
                                         "--json", X],
    "demo --json": ["demo", "--no-meshcat", "--json", X],
    "demo --html": ["demo", "--html", X],
    "perceive --out": ["perceive", "starter", "--out", X],
    "perceive --json": ["perceive", "starter", "--out", "c", "--json", X],
    "perceive --html": ["perceive", "starter", "--out", "c", "--html", X],
    "train --out": ["train", "tiny", "--out", X],
    "train --json": ["train", "tiny", "--out", "m.npz", "--json", X],
    "evaluate --json": ["evaluate", "table2", "--json", X],
    "evaluate --markdown": ["evaluate", "table2", "--markdown", X],
    "evaluate --plots": ["evaluate", "table2", "--plots", X],
    "place --json": ["place", "--area", PEN_CUP, "--object", "x.obj", "--json", X],
    "place --cache": ["place", "--area", PEN_CUP, "--object", "x.obj", "--json", "o.json",
                      "--cache", X],
    "solve --json": ["solve", "starter", "--json", X],
    "run --json": ["run", "starter", "--json", X],
    "run --html": ["run", "starter", "--json", "o.json", "--html", X],
    "run --diagram": ["run", "starter", "--json", "o.json", "--diagram", X],
    "experiment --json": ["experiment", "table3", "--json", X, "--markdown", "t.md"],
    "experiment --markdown": ["experiment", "table3", "--json", "t.json", "--markdown", X],
    "experiment --records": ["experiment", "table3", "--json", "t.json", "--markdown", "t.md",
                             "--records", X],
    "experiment --models-dir": ["experiment", "table3", "--json", "t.json", "--markdown", "t.md",
                                "--models", "NENO", "--models-dir", X],
}  # fmt: skip


@pytest.fixture
def no_work(monkeypatch) -> list:
    """Replaces every command's work (WORK) by a stand-in that records the call and stops."""
    calls: list = []
    # Every module first, so that none is first imported while another's names are patched
    # (a module importing a patched name at its top would keep the stand-in for good).
    for target in WORK:
        importlib.import_module(target.rsplit(".", 1)[0])
    for target in WORK:
        monkeypatch.setattr(target, _recorder(calls))
    return calls


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux's /proc")
def test_perceive_refuses_an_unwritable_out_before_perceiving(no_work, tmp_path, monkeypatch,
                                                               capsys):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert main(["perceive", "starter", "--out", "/proc/x"]) == 2
    assert no_work == []  # Neither the scenario loaded nor a camera rendered.
    err = capsys.readouterr().err
    assert err == "drake-place: error: --out /proc/x: folder /proc is not writable\n"


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux's /proc")
@pytest.mark.parametrize("case", OUTPUT_OPTIONS, ids=str)
def test_every_output_option_is_checked_before_the_work(case, no_work, tmp_path, monkeypatch,
                                                          capsys):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d").mkdir()
    argv = [a.replace(X, UNWRITABLE) for a in OUTPUT_OPTIONS[case]]
    assert main(argv) == 2
    assert no_work == []
    (err,) = capsys.readouterr().err.splitlines()
    option = case.split()[-1]
    assert err.startswith(f"drake-place: error: {option} {UNWRITABLE}"), err
    assert err.endswith("folder /proc is not writable"), err


def test_output_folders_that_are_files_are_refused_by_name(no_work, tmp_path, monkeypatch,
                                                            capsys):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("")
    for argv in (
        ["perceive", "starter", "--out", "a_file"],
        ["dataset", "build", "tiny", "--out", "a_file"],
        ["evaluate", "table2", "--plots", "a_file"],
        ["place", "--area", PEN_CUP, "--object", "x.obj", "--json", "o.json", "--cache", "a_file"],
    ):
        assert main(argv) == 2
        option = argv[argv.index("a_file") - 1]
        err = capsys.readouterr().err
        assert err.startswith(f"drake-place: error: {option} a_file: is a file; expected a folder")
    assert no_work == []


# --seed wherever randomness enters, passed through.


@pytest.mark.parametrize("name", RANDOM_COMMANDS)
def test_every_random_command_takes_seed(name):
    assert "--seed" in _options(name)


class _StopError(Exception):
    """Raised by a stand-in once it has recorded what it was called with."""


def _recorder(calls: list, result=None):
    def record(*args, **kwargs):
        calls.append((args, kwargs))
        if result is None:
            raise _StopError
        return result

    return record


def test_solve_passes_its_seed_or_the_scenarios(monkeypatch, tmp_path):
    calls: list = []
    monkeypatch.setattr("drake_place.pipeline.planning.PlanScenario", _recorder(calls))
    with pytest.raises(_StopError):
        main(["solve", "starter", "--seed", "5", "--json", str(tmp_path / "o.json")])
    with pytest.raises(_StopError):
        main(["solve", "starter", "--scenario-text", "{random_seed: 7}",
              "--json", str(tmp_path / "o.json")])  # fmt: skip
    assert [args[2].seed for args, _ in calls] == [5, 7]


def test_solve_takes_a_pipeline_config_file_and_text_then_its_flags(monkeypatch, tmp_path):
    calls: list = []
    monkeypatch.setattr("drake_place.pipeline.planning.PlanScenario", _recorder(calls))
    config = tmp_path / "config.yaml"
    config.write_text("solver: exact\ntop_k: 4\nseed: 9\nscorer: {location_spacing_m: 0.05}\n")
    out = str(tmp_path / "o.json")
    with pytest.raises(_StopError):
        main(["solve", "starter", "--config", str(config), "--json", out])
    with pytest.raises(_StopError):
        main(["solve", "starter", "--config", str(config), "--config-text", "{top_k: 2}",
              "--seed", "3", "--json", out])  # fmt: skip
    first, second = (args[2] for args, _ in calls)
    assert (first.solver, first.top_k, first.seed) == ("exact", 4, 9)
    assert first.scorer.location_spacing_m == 0.05
    assert (second.solver, second.top_k, second.seed) == ("exact", 2, 3)
    assert not first.allow_unplaced  # solve's own default: whole plans unless asked.


@pytest.mark.parametrize(
    "text, message",
    [
        ("{solvr: lp}", "--config-text: not a PipelineConfig: The fields ['solvr'] were unknown"),
        ("{solver: magic}", "--config-text: solver: 'magic': expected one of lp, exact, bnb"),
        ("{top_k: 0}", "--config-text: top_k: 0: expected at least 1"),
    ],
)
def test_a_bad_pipeline_config_is_one_line_and_exit_2(tmp_path, capsys, text, message):
    out = str(tmp_path / "o.json")
    assert main(["solve", "starter", "--config-text", text, "--json", out]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_a_missing_pipeline_config_file_is_named(tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    code = main(["run", "starter", "--config", str(missing), "--json", str(tmp_path / "o.json")])
    assert code == 2
    assert f"--config {missing}: no such file" in capsys.readouterr().err


def test_place_passes_its_seed_to_clouds_and_sampling(monkeypatch, tmp_path):
    calls: list = []

    def clouds(objects, areas, X_WA, seed, package_xmls):
        calls.append(("clouds", seed))
        xyz = np.random.default_rng(0).uniform(-0.05, 0.05, (50, 3))
        cloud = type("C", (), {"xyz": xyz})
        return (
            [type("O", (), {"name": objects[0].name, "cloud_O": cloud})],
            [type("A", (), {"name": areas[0].name, "cloud_W": cloud})],
        )

    monkeypatch.setattr("drake_place.pipeline.placing.PerfectClouds", clouds)
    monkeypatch.setattr("drake_place.pipeline.placing.PlaceClouds", _recorder(calls))
    with pytest.raises(_StopError):
        main(["place", "--area", str(AREAS / "pen_holder_cup_1.sdf"),
              "--object", str(OBJECTS / "pen_1.sdf"), "--perfect-clouds", "--seed", "11",
              "--json", str(tmp_path / "o.json")])  # fmt: skip
    assert calls[0] == ("clouds", 11) and calls[1][1]["seed"] == 11


def test_perceive_passes_its_seed(monkeypatch, tmp_path):
    calls: list = []
    monkeypatch.setattr("drake_place.perception.perceive.PerceiveScenario", _recorder(calls))
    monkeypatch.setattr("drake_place.perception.perceive.PerceiveCloudFile", _recorder(calls))
    with pytest.raises(_StopError):
        main(["perceive", "starter", "--seed", "3", "--out", str(tmp_path)])
    cloud = tmp_path / "cloud.npz"
    np.savez(cloud, xyz=np.zeros((10, 3)))
    with pytest.raises(_StopError):
        main(["perceive", str(cloud), "--seed", "4", "--out", str(tmp_path)])
    assert [kwargs["seed"] for _, kwargs in calls] == [3, 4]


def test_train_and_evaluate_pass_their_seed(monkeypatch, tmp_path):
    calls: list = []
    monkeypatch.setattr("drake_place.learning.training.ResolveDataset", lambda *a, **k: tmp_path)
    monkeypatch.setattr("drake_place.learning.training.TrainPlacementModel", _recorder(calls))
    monkeypatch.setattr("drake_place.evaluation.experiments.RunExperiment", _recorder(calls))
    with pytest.raises(_StopError):
        main(["train", "tiny", "--no-semantic", "--seed", "9", "--out", str(tmp_path / "m.npz")])
    with pytest.raises(_StopError):
        main(["evaluate", "table2", "--dataset", str(tmp_path), "--seed", "8"])
    assert calls[0][0][2].seed == 9 and calls[1][1]["seed"] == 8


# --verbose: our packages' INFO logs, not the libraries' underneath.


def test_verbose_before_or_after_the_command_logs_something_useful(tmp_path):
    quiet = _drake_place("scenarios", cwd=tmp_path)
    assert quiet.returncode == 0 and "INFO" not in quiet.stderr
    for argv in (["--verbose", "scenarios"], ["scenarios", "--verbose"]):
        loud = _drake_place(*argv, cwd=tmp_path)
        assert loud.returncode == 0 and loud.stdout == quiet.stdout
        info = [line for line in loud.stderr.splitlines() if line.startswith("INFO")]
        assert any(re.search(r"loaded \d+ shipped scenarios from", line) for line in info), (
            loud.stderr
        )
        assert len(info) <= 3  # Useful, not spam.


def test_verbose_enables_our_loggers_only():
    import logging

    try:
        cli.ConfigureLogging(verbose=True)
        for name in (
            "drake_place.pipeline.placing",
            "station.generators.mesh_models",
            "optimization.plan",
        ):
            assert logging.getLogger(name).isEnabledFor(logging.INFO), name
        for name in ("trimesh", "matplotlib", "PIL"):
            assert not logging.getLogger(name).isEnabledFor(logging.INFO), name
    finally:
        cli.ConfigureLogging(verbose=False)
    assert not logging.getLogger("drake_place.pipeline.placing").isEnabledFor(logging.INFO)


# Errors a user can cause: one line naming the thing, exit code 2, no traceback.


def _open_triangle(path: Path) -> str:
    path.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    return path.name


def _huge_box(path: Path) -> str:
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    box.apply_translation([0.0, 0.0, 0.5])
    box.export(path)
    return path.name


PLACE_ON_PEN_CUP = ["place", "--area", PEN_CUP, "--json", "o.json", "--object"]
USER_ERRORS = {
    "missing_file": (
        ["place", "--area", "nonexistent.sdf", "--object", "x.sdf", "--json", "o.json"],
        None,
        ["--area nonexistent.sdf", "file not found"],
    ),
    "malformed_scenario_field": (
        ["solve", "starter", "--scenario-text", "{robot: {kind: banana}}", "--json", "o.json"],
        None,
        ["field 'robot.kind'", "expected 'panda', 'polar' or 'none'", "banana"],
    ),
    "scenario_field_of_the_wrong_type": (
        ["solve", "starter", "--scenario-text", "{simulation_duration: abc}", "--json", "o.json"],
        None,
        ["--scenario-text", "field 'simulation_duration'"],
    ),
    "single_triangle_mesh": (
        ["place", "--area", PEN_CUP, "--object", "{file}", "--json", "o.json"],
        ("triangle.obj", _open_triangle),
        ["--object triangle.obj", "the mesh has no volume", "flat sheet"],
    ),
    "object_that_fits_no_area": (
        ["place", "--area", PEN_CUP, "--object", "{file}", "--perfect-clouds", "--json", "o.json"],
        ("huge_box.obj", _huge_box),
        ["--object huge_box.obj", "fits on none of the areas"],
    ),
    "no_workers": (
        ["solve", "starter", "--workers", "0", "--json", "o.json"],
        None,
        ["--workers 0", "expected at least 1"],
    ),
    "bad_port_number": (["show", "starter", "--port", "99999"], None, ["--port 99999"]),
    "negative_density": (
        ["place", "--area", PEN_CUP, "--object", "x.obj", "--density", "-1", "--json", "o.json"],
        None,
        ["--density -1.0", "positive"],
    ),
    "mass_not_positive": (
        ["place", "--area", PEN_CUP, "--object", "x.obj", "--mass", "0", "--json", "o.json"],
        None,
        ["--mass 0.0", "expected a positive mass (kg)"],
    ),
    "mass_not_finite": (
        ["place", "--area", PEN_CUP, "--object", "x.obj", "--mass", "inf", "--json", "o.json"],
        None,
        ["--mass inf", "expected a positive mass (kg)"],
    ),
    "more_masses_than_objects": (
        [*PLACE_ON_PEN_CUP, "x.obj", "--mass", "1", "--mass", "2"],
        None,
        ["2 --mass for 1 --object"],
    ),
    "mass_of_a_model_file": (
        [*PLACE_ON_PEN_CUP, str(OBJECTS / "pen_1.sdf"), "--mass", "0.1"],
        None,
        ["--mass 0.1", "pen_1.sdf is not a mesh"],
    ),
}


def _assert_one_line_error(result: subprocess.CompletedProcess, expected: list[str]) -> None:
    assert result.returncode == 2, result.stderr[-2000:]
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    errors = [line for line in result.stderr.splitlines() if line.startswith("drake-place:")]
    assert len(errors) == 1, result.stderr[-2000:]
    assert errors[0] == result.stderr.strip().splitlines()[-1]  # Nothing after it.
    for text in expected:
        assert text in errors[0], errors[0]


@pytest.mark.parametrize("case", USER_ERRORS, ids=str)
def test_user_errors_print_one_line_naming_the_thing_and_exit_2(case, tmp_path, monkeypatch,
                                                                  capfd):  # fmt: skip
    """In-process (an internal error would raise here); capfd also catches what Drake's C++
    prints."""
    argv, make_file, expected = USER_ERRORS[case]
    monkeypatch.chdir(tmp_path)
    if make_file is not None:
        name, make = make_file
        argv = [a.replace("{file}", make(tmp_path / name)) for a in argv]
    code = main(argv)
    out, err = capfd.readouterr()
    _assert_one_line_error(subprocess.CompletedProcess(argv, code, out, err), expected)


def test_a_user_error_exits_2_from_the_console_script(tmp_path):
    argv, _, expected = USER_ERRORS["missing_file"]
    _assert_one_line_error(_drake_place(*argv, cwd=tmp_path), expected)


def test_show_on_a_port_in_use_is_one_line_exit_2(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = _drake_place(
            "show", "starter", "--port", str(port), "--seconds", "0", cwd=tmp_path
        )
    _assert_one_line_error(result, [f"port {port} is in use", "--port 0"])


def test_a_multi_line_user_error_still_prints_one_line(monkeypatch, capsys):
    def fail():
        raise UserError("thing.yaml: expected\n  a mapping")

    monkeypatch.setattr("drake_place.pipeline.scenario_listing.ListScenarios", fail)
    assert main(["scenarios"]) == 2
    assert capsys.readouterr().err == "drake-place: error: thing.yaml: expected a mapping\n"


def test_internal_errors_keep_their_traceback(monkeypatch):
    def fail():
        raise RuntimeError("a bug of ours")

    monkeypatch.setattr("drake_place.pipeline.scenario_listing.ListScenarios", fail)
    with pytest.raises(RuntimeError, match="a bug of ours"):
        main(["scenarios"])


# Progress bars on stderr for the long loops.


def test_place_shows_progress_on_stderr(tmp_path):
    result = _drake_place(
        "place", "--area", PEN_CUP, "--object", str(OBJECTS / "pen_1.sdf"), "--perfect-clouds",
        "--json", "o.json", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    assert "scoring on areas" in result.stderr and "100%" in result.stderr
    assert "scoring" not in result.stdout


def test_train_shows_progress_on_stderr(trained):
    _, result = trained
    assert "train: 100%" in result.stderr and "tiny: 100%" in result.stderr


def test_evaluate_shows_progress_on_stderr(trained):
    work, _ = trained
    result = _drake_place(
        "evaluate", "table2", "--dataset", "out/datasets/tiny", "--json", "out/t2.json", cwd=work
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert re.search(r"table2 \w+ \w+ \w+: +\d+%", result.stderr), result.stderr[-2000:]
    assert json.loads((work / "out/t2.json").read_text())["rows"]


def test_solve_shows_progress_on_stderr(tmp_path):
    one_object = (
        "{objects: [{name: cup_1, file: 'package://drake_place/models/objects/cup_1.sdf', "
        "X_WO: {translation: [0.24996, -0.87713, 0.75224]}}]}"
    )
    result = _drake_place(
        "solve", "starter", "--no-noise", "--scenario-text", one_object, "--json", "plan.json",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    assert "scoring on areas" in result.stderr
    data = json.loads((tmp_path / "plan.json").read_text())
    assert [p["object"] for p in data["plan"]] == ["cup_1"]
    assert data["seed"] == 0 and data["not_perceived"] == []
    # Scoring's steps and size.
    assert data["candidates_scored"] > 0
    assert set(data["scoring_seconds"]) == {"sample", "features", "score", "semantic", "pricing"}
    assert data["pairs_scored"] >= 1 and data["pricing_rounds"] >= 1
    # The model it used, by file and digest (the shipped default here).
    from drake_place.learning import DefaultModelPath

    shipped = DefaultModelPath().read_bytes()
    assert data["model"] == {
        "file": str(DefaultModelPath()),
        "digest": hashlib.sha256(shipped).hexdigest()[:16],
    }


def test_perceive_shows_progress_on_stderr(perceived):
    _, result = perceived
    assert "%|" in result.stderr


def test_place_perceives_a_shipped_area_with_the_kinect(tmp_path):
    result = _drake_place(
        "place", "--area", PEN_CUP, "--object", str(OBJECTS / "pen_1.sdf"), "--json", "o.json",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
