"""Written HTML recordings, opened in a real (headless) Chromium with no network.

Skipped when Chromium is not installed (`make browser-deps` installs Debian's `chromium`). The
screenshots are kept in out/artifacts/."""

from __future__ import annotations

import io
import time
from pathlib import Path

import numpy as np
import pytest

from drake_place.visualization.headless_browser import (
    BrowserError,
    FindChromium,
    HeadlessChromium,
)
from drake_place.visualization.scene_view import WriteStaticHtml

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        FindChromium() is None, reason="chromium is not installed (make browser-deps)"
    ),
]

ARTIFACTS = Path(__file__).resolve().parents[1] / "out" / "artifacts"
PREFIX = "browser_test"  # The falling box's MeshcatVisualizer prefix: /drake/browser_test.
LOCAL_SCHEMES = {"file", "data", "blob", "about"}
BOX_HALF_HEIGHT_M = 0.1
DROP_HEIGHT_M = 0.8


def _RecordFallingBox(meshcat, duration_s: float = 1.0) -> None:
    """A 20 cm red box dropped from 0.8 m onto a brown table top (z = 0), recorded."""
    from pydrake.geometry import Box, MeshcatVisualizer, MeshcatVisualizerParams
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    friction = CoulombFriction(static_friction=0.8, dynamic_friction=0.6)
    X_WT = RigidTransform([0.0, 0.0, -0.05])
    top = Box(1.0, 1.0, 0.1)
    world = plant.world_body()
    plant.RegisterVisualGeometry(world, X_WT, top, "table", np.array([0.6, 0.4, 0.2, 1.0]))
    plant.RegisterCollisionGeometry(world, X_WT, top, "table", friction)
    size = 2 * BOX_HALF_HEIGHT_M
    box = plant.AddRigidBody("box", SpatialInertia.SolidBoxWithMass(0.5, size, size, size))
    shape = Box(size, size, size)
    plant.RegisterVisualGeometry(box, RigidTransform(), shape, "box", np.array([0.9, 0.1, 0.1, 1]))
    plant.RegisterCollisionGeometry(box, RigidTransform(), shape, "box", friction)
    plant.Finalize()
    MeshcatVisualizer.AddToBuilder(
        builder=builder,
        scene_graph=scene_graph,
        meshcat=meshcat,
        params=MeshcatVisualizerParams(prefix=PREFIX),
    )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetFreeBodyPose(
        plant.GetMyContextFromRoot(context), box, RigidTransform([0, 0, DROP_HEIGHT_M])
    )
    meshcat.StartRecording()
    simulator.AdvanceTo(duration_s)
    meshcat.StopRecording()
    meshcat.PublishRecording()


def _Pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _RedRows(pixels: np.ndarray) -> np.ndarray:
    """Row indices of the box's pixels (strongly red)."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return np.nonzero((r > 120) & (g < 80) & (b < 80) & (r - g > 80))[0]


def _AtTime(browser: HeadlessChromium, t: float) -> float:
    """Pauses the replay at `t` s, waits for two frames, returns the box's height (m): its z
    in its parent /drake/PREFIX, whose pose is the identity (the page's three.js world is y-up)."""
    return browser.Evaluate(
        "new Promise(done => {"
        f" viewer.animator.pause(); viewer.animator.seek({t});"
        f" const box = viewer.scene_tree.find(['drake', '{PREFIX}', 'box']).object;"
        " requestAnimationFrame(() => requestAnimationFrame(() => done(box.position.z)));"
        "})"
    )


def _AssertNothingLeftTheFile(browser: HeadlessChromium) -> None:
    remote = [u for u in browser.requests if u.split(":", 1)[0] not in LOCAL_SCHEMES]
    assert remote == [], f"the page asked the network for {remote}"
    blocked = [c for c in browser.console if "Content Security Policy" in c or "Refused" in c]
    assert blocked == [], blocked


def test_the_browser_records_requests_console_and_errors(tmp_path):
    """What `_AssertNothingLeftTheFile` relies on: a remote request is recorded (and goes
    nowhere: offline, no host name resolves), and so are a Content Security Policy refusal,
    console messages and uncaught exceptions. `.invalid` names never resolve anywhere."""
    page = tmp_path / "probe.html"
    page.write_text(
        "<html><head><meta http-equiv='Content-Security-Policy' content=\"img-src 'self'\">"
        "</head><body><img src='http://cdn.example.invalid/blocked.png'><script>"
        "console.log('hello', 1);"
        "window.fetched = fetch('http://api.example.invalid/x').then(() => 'ok', () => 'failed');"
        "setTimeout(() => { throw new Error('boom'); }, 0);"
        "</script></body></html>"
    )
    with HeadlessChromium(window_size=(320, 200), offline=True) as browser:
        browser.Open(page.as_uri())
        assert browser.Evaluate("window.fetched") == "failed"  # Promises are awaited.
        assert browser.WaitFor("document.readyState === 'complete' && 42") == 42
        browser.WaitFor("new Promise(d => setTimeout(() => d(true), 50))")
        png = browser.Screenshot()
        with pytest.raises(BrowserError, match="nonexistent is not defined"):
            browser.Evaluate("nonexistent.property")
        with pytest.raises(BrowserError, match="still falsy"):
            browser.WaitFor("false", timeout_s=0.2)
        with pytest.raises(BrowserError, match="missing.html"):
            browser.Open((tmp_path / "missing.html").as_uri())
        requests, console = list(browser.requests), list(browser.console)
    assert png.startswith(b"\x89PNG") and _Pixels(png).shape == (200, 320, 3)
    assert requests[0] == page.as_uri()
    assert "http://api.example.invalid/x" in requests
    assert any("Content Security Policy" in c and "blocked.png" in c for c in console), console
    assert "console.log: hello 1" in console
    assert any(c.startswith("exception:") and "boom" in c for c in console), console


@pytest.fixture
def falling_box_page(meshcat, tmp_path):
    meshcat.Delete(f"/drake/{PREFIX}")
    meshcat.Delete("/drake_place")
    meshcat.SetCameraPose(camera_in_world=[1.5, -1.5, 1.0], target_in_world=[0.0, 0.0, 0.3])
    _RecordFallingBox(meshcat)
    try:
        yield WriteStaticHtml(meshcat, tmp_path / "falling_box.html")
    finally:
        meshcat.DeleteRecording()
        meshcat.Delete(f"/drake/{PREFIX}")


def test_recording_replays_offline_in_chromium(falling_box_page):
    start = time.perf_counter()
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with HeadlessChromium(window_size=(640, 480), offline=True) as browser:
        browser.Open(falling_box_page.as_uri())
        # The scene is loaded once the recording is: the animation knows its length.
        duration = browser.WaitFor("window.viewer && viewer.animator.duration", timeout_s=30)
        assert duration == pytest.approx(1.0, abs=0.05)
        assert browser.Evaluate("viewer.animator.playing || viewer.animator.time > 0")  # Autoplay.
        # Replayed from the start, the page's animation clock advances.
        times = browser.Evaluate(
            "new Promise(done => {"
            " viewer.animator.reset(); viewer.animator.play(); const t = [];"
            " const tick = () => { t.push(viewer.animator.time);"
            "   if (t.length < 4) setTimeout(tick, 150); else done(t); };"
            " tick(); })"
        )
        assert all(b >= a for a, b in zip(times, times[1:], strict=False)), times
        assert times[-1] > times[0] + 0.1, times
        # The first frame has the box in the air; the last has it resting on the table.
        z_start = _AtTime(browser, 0.0)
        shot_start = browser.Screenshot()
        z_end = _AtTime(browser, duration)
        shot_end = browser.Screenshot()
        _AssertNothingLeftTheFile(browser)
    (ARTIFACTS / "browser_falling_box_start.png").write_bytes(shot_start)
    (ARTIFACTS / "browser_falling_box_end.png").write_bytes(shot_end)
    seconds = time.perf_counter() - start
    print(f"browser: {seconds:.1f} s; screenshots in {ARTIFACTS}")

    assert z_start == pytest.approx(DROP_HEIGHT_M, abs=1e-3)
    assert z_end == pytest.approx(BOX_HALF_HEIGHT_M, abs=0.01)
    first, last = _Pixels(shot_start), _Pixels(shot_end)
    assert first.shape == (480, 640, 3)
    for pixels in (first, last):
        assert pixels.std() > 10.0, "the canvas is blank"
        assert len(_RedRows(pixels)) > 300, "the box is not drawn"
    changed = np.abs(first - last).max(axis=2) > 30
    assert changed.mean() > 0.002, "the replay does not move anything"
    assert _RedRows(last).mean() > _RedRows(first).mean() + 10, "the box does not fall"


def test_station_recording_draws_its_meshes_offline(meshcat, tmp_path):
    """The demo's page: the robot's and objects' meshes load under the offline policy."""
    from drake_place.visualization.scene_view import BuildStation, LoadUserScenario, SimulateStation

    meshcat.Delete("/drake")
    scenario, source = LoadUserScenario("starter", "{simulation_duration: 0.2}")
    meshcat.SetCameraPose(camera_in_world=[2.2, -2.2, 1.8], target_in_world=[0.4, 0.0, 0.7])
    station = BuildStation(scenario, source, meshcat)
    SimulateStation(station, scenario.simulation_duration, meshcat)
    try:
        page = WriteStaticHtml(meshcat, tmp_path / "starter.html")
    finally:
        meshcat.DeleteRecording()
        meshcat.Delete("/drake")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with HeadlessChromium(window_size=(800, 600), offline=True) as browser:
        browser.Open(page.as_uri())
        browser.WaitFor("window.viewer && viewer.animator.duration", timeout_s=30)
        count_meshes = (
            "(() => { let n = 0; viewer.scene.traverse(o => { if (o.isMesh) n++; }); return n; })()"
        )
        meshes = browser.WaitFor(f"{count_meshes} > 20 && {count_meshes}", timeout_s=30)
        browser.Evaluate("new Promise(d => requestAnimationFrame(() => requestAnimationFrame(d)))")
        shot = browser.Screenshot()
        _AssertNothingLeftTheFile(browser)
    (ARTIFACTS / "browser_starter.png").write_bytes(shot)
    assert meshes > 20
    assert _Pixels(shot).std() > 10.0


def _StageViewsScene(meshcat) -> None:
    """Every stage view of a small box on a 60 cm x 40 cm table at the origin."""
    from drake_place.cloud import Cloud
    from drake_place.perception.segmentation import Segment
    from drake_place.scoring.scene_candidates import ObjectCloud
    from drake_place.visualization import (
        ShowCandidates,
        ShowPlan,
        ShowSegmentedClouds,
        ShowTrajectory,
    )
    from optimization.placement_problem import (
        DirectCandidate,
        PlacementObject,
        PlacementProblem,
        PlacingArea,
    )
    from optimization.plan import PlacedObject, Plan
    from optimization.ranked_placements import RankedPlacements

    rng = np.random.default_rng(0)
    box = Cloud(rng.uniform(-0.05, 0.05, size=(300, 3)))
    x, y = np.meshgrid(np.linspace(-0.3, 0.3, 40), np.linspace(-0.2, 0.2, 30))
    table = Cloud(np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)]))
    ShowSegmentedClouds(meshcat, [Segment("box", "object", box), Segment("table", "area", table)])
    poses = np.tile(np.eye(4), (6, 1, 1))
    poses[:, 0, 3] = np.linspace(-0.25, 0.25, 6)
    poses[:, 2, 3] = 0.05
    records = [DirectCandidate("box", 0, "table", k, stability=float(k)) for k in range(6)]
    problem = PlacementProblem.FromRecords(
        [PlacementObject("box")], [PlacingArea("table", ((0.0, 0.0),) * 6)], records
    )
    ranked = RankedPlacements(problem, poses)
    objects = {"box": ObjectCloud("box", box)}
    ShowCandidates(meshcat, ranked, objects, top_n=6, controls=False)
    X_WM = np.eye(4)
    X_WM[:3, 3] = [0.0, 0.1, 0.05]
    plan = Plan(placements=(PlacedObject("box", "table", "area", 0, 5, 5, 5.0, X_WO=X_WM),))
    ShowPlan(meshcat, plan, objects)
    s = np.linspace(0, 1, 30)[:, None]
    ShowTrajectory(meshcat, (1 - s) * [0.3, -0.3, 0.5] + s * [0.0, 0.1, 0.15])


def test_stage_views_render_in_chromium(meshcat, tmp_path):
    meshcat.Delete("/drake_place")
    meshcat.SetCameraPose(camera_in_world=[0.5, -0.7, 0.5], target_in_world=[0.0, 0.0, 0.05])
    _StageViewsScene(meshcat)
    try:
        page = WriteStaticHtml(meshcat, tmp_path / "stages.html")
    finally:
        meshcat.Delete("/drake_place")
    hide = "viewer.handle_command({type: 'set_property', path: '/drake_place', "
    frames = "new Promise(d => requestAnimationFrame(() => requestAnimationFrame(d)))"
    with HeadlessChromium(window_size=(640, 480), offline=True) as browser:
        browser.Open(page.as_uri())
        browser.WaitFor(
            "window.viewer && viewer.scene_tree.find(['drake_place', 'plan', 'box', 'hull'])"
            ".object.children.length > 0",
            timeout_s=30,
        )
        browser.Evaluate(frames)
        shown = browser.Screenshot()
        browser.Evaluate(hide + "property: 'visible', value: false})")
        browser.Evaluate(frames)
        hidden = browser.Screenshot()
        _AssertNothingLeftTheFile(browser)
    (ARTIFACTS / "browser_stage_views.png").write_bytes(shown)
    with_views, without = _Pixels(shown), _Pixels(hidden)
    assert with_views.std() > 10.0
    changed = np.abs(with_views - without).max(axis=2) > 30
    assert changed.mean() > 0.01, "the stage views draw nothing visible"
