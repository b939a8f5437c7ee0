"""The notebooks (notebooks/*.ipynb) run top to bottom in a fresh kernel of this interpreter, and
what they compute holds up.

Each notebook is executed with nbclient in a kernel whose spec (written to a temporary
JUPYTER_PATH) runs `sys.executable`, so no globally installed kernel spec is needed or used. The
executed copies go to a temporary directory, never over the sources; files a notebook writes go
to DRAKE_PLACE_NOTEBOOK_OUT, set to a temporary directory too. After the notebook's own cells, the
test runs one cell of its own that prints a JSON line of values read from the notebook's
namespace, and asserts on them. Each notebook's wall time is printed (and recorded as the
`wall_s` property of the test)."""

from __future__ import annotations

import base64
import json
import os
import re
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS_DIR = Path(__file__).resolve().parent.parent / "notebooks"
KERNEL_NAME = "drake-place-test-python"
CELL_TIMEOUT_S = 600
MARKER = "NOTEBOOK_CHECKS "


def _NeedsDefaultModel():
    from drake_place.learning import DefaultModelPath

    return pytest.mark.skipif(
        not DefaultModelPath().is_file(), reason="no shipped default model (make default-model)"
    )


@pytest.fixture(scope="module")
def kernel_env(tmp_path_factory):
    """A kernel spec running this interpreter, found through JUPYTER_PATH, and a directory for
    what the notebooks write; the environment is restored afterwards."""
    root = tmp_path_factory.mktemp("jupyter")
    spec_dir = root / "kernels" / KERNEL_NAME
    spec_dir.mkdir(parents=True)
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "drake-place tests",
        "language": "python",
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    out_dir = tmp_path_factory.mktemp("notebook_out")
    env = {
        "JUPYTER_PATH": str(root),
        "JUPYTER_RUNTIME_DIR": str(root / "runtime"),
        "DRAKE_PLACE_NOTEBOOK_OUT": str(out_dir),
    }
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    yield out_dir
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def _Run(name: str, checks_code: str, executed_dir: Path, capsys, record_property) -> dict:
    """Executes notebook `name` and then `checks_code` (which must define `checks`, a dict) in
    its kernel; writes the executed notebook to `executed_dir`; returns `checks`."""
    source = NOTEBOOKS_DIR / name
    nb = nbformat.read(source, as_version=4)
    checks_cell = nbformat.v4.new_code_cell(
        f"import json as _json\n{checks_code}\nprint({MARKER!r} + _json.dumps(checks))"
    )
    nb.cells.append(checks_cell)
    client = nbclient.NotebookClient(
        nb,
        kernel_name=KERNEL_NAME,
        timeout=CELL_TIMEOUT_S,
        resources={"metadata": {"path": str(NOTEBOOKS_DIR)}},
    )
    start = time.perf_counter()
    try:
        client.execute()
    finally:
        wall_s = time.perf_counter() - start
        executed_dir.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, executed_dir / name)
        record_property("wall_s", round(wall_s, 1))
        with capsys.disabled():
            print(f"\n{name}: {wall_s:.1f} s (executed copy: {executed_dir / name})")
    text = "".join(
        output.get("text", "") for output in nb.cells[-1].outputs if output.output_type == "stream"
    )
    lines = [line for line in text.splitlines() if line.startswith(MARKER)]
    assert lines, f"{name}: the checks cell printed no {MARKER.strip()} line: {text!r}"
    return json.loads(lines[-1][len(MARKER) :])


def test_notebooks_are_committed_without_outputs():
    names = sorted(p.name for p in NOTEBOOKS_DIR.glob("*.ipynb"))
    assert names == [
        "01_single_object.ipynb",
        "02_semantic_areas.ipynb",
        "03_multi_object_ilp.ipynb",
        "04_full_station.ipynb",
    ]
    for name in names:
        nb = nbformat.read(NOTEBOOKS_DIR / name, as_version=4)
        nbformat.validate(nb)
        assert nb.cells[0].cell_type == "markdown", f"{name} starts with its explanation"
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, (
                    f"{name}: commit it with outputs cleared"
                )


@_NeedsDefaultModel()
def test_single_object_notebook_scores_and_shows_candidates(
    kernel_env, tmp_path, capsys, record_property
):
    checks = _Run(
        "01_single_object.ipynb",
        """checks = {
    "n": len(candidates),
    "features": list(F.shape),
    "n_names": len(names),
    "sorted": bool(np.all(np.diff(score[order]) <= 0)),
    "max_difference": max_score_difference,
    "shown": len(view.shown_rows),
    "ghost": meshcat.HasPath(f"/drake_place/candidates/{OBJECT}/01"),
    "lowest_z_m": float(obj.cloud_O.transformed(candidates.X_WO[order[0]]).xyz[:, 2].min()),
    "area_top_z_m": float(area.cloud_W.xyz[:, 2].max()),
}""",
        tmp_path,
        capsys,
        record_property,
    )
    assert checks["n"] > 100
    assert checks["features"] == [checks["n"], checks["n_names"]]
    assert checks["sorted"]
    # The scorer and the step-by-step computation agree on every candidate.
    assert checks["max_difference"] < 1e-9
    assert checks["shown"] == 10 and checks["ghost"]
    # The best candidate rests on the area: its lowest point is at or below the area's top.
    assert checks["lowest_z_m"] <= checks["area_top_z_m"] + 1e-3


@_NeedsDefaultModel()
def test_semantic_notebook_agrees_with_the_preference_table(
    kernel_env, tmp_path, capsys, record_property
):
    checks = _Run(
        "02_semantic_areas.ipynb",
        """checks = {
    "shape": list(scores.shape),
    "expected_shape": [len(CATEGORIES), len(AREAS)],
    "features": int(pairs.shape[1]),
    "agreement": agreement,
    "rho": rho,
    "best_area_grades": best_area_grades,
    "new": [name not in library.objects for name in object_names],
}""",
        tmp_path,
        capsys,
        record_property,
    )
    assert checks["shape"] == checks["expected_shape"]
    assert checks["features"] == 801
    assert all(checks["new"])
    # The semantic model, on objects it never saw, mostly agrees with the table.
    assert checks["agreement"] >= 0.8
    assert checks["rho"] >= 0.5
    assert all(g >= 2 for g in checks["best_area_grades"])


def test_ilp_notebook_bounds_and_piles(kernel_env, tmp_path, capsys, record_property):
    checks = _Run(
        "03_multi_object_ilp.ipynb",
        """checks = {
    "sweep": sweep,
    "small": [small_lp.objective, small_exact.objective, small_exact.lp_bound],
    "lp": [lp_plan.objective, lp_plan.lp_bound],
    "exact": [exact_plan.objective, exact_plan.lp_bound],
    "feasible": CheckPlan(synthetic, lp_plan) == [] and CheckPlan(synthetic, exact_plan) == [],
    "pile": sorted(p.base_kind for p in pile_plan.placements),
    "pile_lp": sorted(p.base_kind for p in pile_lp_plan.placements),
    "pile_bases": len({p.base for p in pile_plan.placements if p.base_kind == "object"}),
    "pile_objective": pile_plan.objective,
    "side": [p.base_kind for p in side_plan.placements],
}""",
        tmp_path,
        capsys,
        record_property,
    )
    tolerance = 1e-6
    rows = checks["sweep"] + [
        {
            "lp_bound": checks["exact"][1],
            "rounded": checks["lp"][0],
            "lp_method": checks["lp"][0],
            "exact": checks["exact"][0],
            "feasible": checks["feasible"],
        }
    ]
    assert len(rows) == 9
    for row in rows:
        assert row["feasible"]
        # The LP relaxation bounds the exact optimum, which bounds the LP method's plan.
        assert row["lp_bound"] >= row["exact"] - tolerance
        assert row["exact"] >= row["lp_method"] - tolerance
        assert row["lp_method"] >= row["rounded"] - tolerance
    lp_small, exact_small, bound_small = checks["small"]
    assert bound_small >= exact_small - tolerance >= lp_small - 2 * tolerance
    assert checks["lp"][1] >= checks["exact"][0] - tolerance
    # Room for one plate: a chain of three; room for three: side by side.
    assert checks["pile"] == checks["pile_lp"] == ["area", "object", "object"]
    assert checks["pile_bases"] == 2
    assert abs(checks["pile_objective"] - 2.0) < tolerance
    assert checks["side"] == ["area"] * 3


@_NeedsDefaultModel()
def test_full_station_notebook_runs_the_pipeline_and_writes_the_recording(
    kernel_env, tmp_path, capsys, record_property
):
    checks = _Run(
        "04_full_station.ipynb",
        """checks = {
    "objects": OBJECTS,
    "summary": [
        {k: o[k] for k in ("name", "stable", "preferred", "correct", "status", "still",
                           "supported") if k in o}
        for o in summary["objects"]
    ],
    "planned": sorted(p.object for p in plan.placements),
    "unplaced": list(plan.unplaced),
    "timings": summary["timings"],
    "html": str(html_path),
    "out_dir": str(OUT_DIR),
    "segments": sorted((s.kind, s.name) for s in segments),
    "ghosts": [meshcat.HasPath(f"/drake_place/plan/{name}") for name in planned_X_WO],
}""",
        tmp_path,
        capsys,
        record_property,
    )
    assert Path(checks["out_dir"]) == kernel_env  # Nothing written into the repository.
    names = checks["objects"]
    assert sorted(o["name"] for o in checks["summary"]) == sorted(names)
    assert sorted(checks["planned"] + checks["unplaced"]) == sorted(names)
    for o in checks["summary"]:
        # Stable means placed, still and supported by its planned base.
        if o["status"] != "unplaced":
            assert o["stable"] == (o["status"] == "placed" and o["still"] and o["supported"])
        assert not o["preferred"] or o["status"] == "placed"
    assert {("object", name) for name in names} <= {tuple(s) for s in checks["segments"]}
    assert checks["ghosts"] and all(checks["ghosts"])
    timings = checks["timings"]
    for key in ("build_s", "perceive_score_plan_s", "program_s", "execute_wall_s"):
        assert timings[key] >= 0
    assert timings["simulated_s"] > 0
    from drake_place.visualization import RemoteReferences

    html = Path(checks["html"]).read_text()
    assert RemoteReferences(html) == []  # Replays with no network.
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    commands = b"".join(base64.b64decode(blob) for blob in blobs)
    assert b"set_animation" in commands  # The recording replays...
    for name in names:
        assert f"/drake/illustration/{name}".encode() in commands  # ...with the objects...
        assert f"/drake_place/plan/{name}".encode() in commands  # ...and their plan ghosts.
