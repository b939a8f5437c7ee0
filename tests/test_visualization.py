"""Meshcat stage views, stepping through stages, offline HTML pages and the port-in-use message.

What a view drew is read back from the Meshcat server with Drake's test accessors
(`HasPath`, `_GetPackedObject`, `_GetPackedTransform`, `_GetPackedProperty`: msgpack)."""

from __future__ import annotations

import base64
import os
import re
import socket
import threading
import time

import numpy as np
import pytest
from pydrake.math import RollPitchYaw

from drake_place.cli import main as cli_main
from drake_place.cloud import Cloud
from drake_place.errors import UserError
from drake_place.perception.segmentation import Segment
from drake_place.scoring.scene_candidates import ObjectCloud
from drake_place.visualization import (
    NEXT_STAGE,
    CandidateView,
    ClearStage,
    ClickButton,
    OfflineHtml,
    PaletteColour,
    RemoteReferences,
    ScoreColours,
    SetStageVisible,
    ShowCandidates,
    ShowPlan,
    ShowSegmentedClouds,
    ShowTrajectory,
    StepThrough,
)
from drake_place.visualization.meshcat_session import StartMeshcat
from drake_place.visualization.offline_html import (
    WEBXR_PROFILES_CDN,
    MakeOffline,
    OfflineHtmlError,
)
from drake_place.visualization.scene_view import WriteStaticHtml
from drake_place.visualization.step_through import _PackStrMap
from optimization.placement_problem import (
    DirectCandidate,
    PlacementObject,
    PlacementProblem,
    PlacingArea,
)
from optimization.plan import PlacedObject, Plan
from optimization.ranked_placements import RankedPlacements

msgpack = pytest.importorskip("msgpack")


# ---- reading Meshcat back ------------------------------------------------------------------
def _Unpack(packed: bytes) -> dict:
    assert packed, "nothing at that path"
    return msgpack.unpackb(packed, raw=False, strict_map_key=False)


def _Float32(ext) -> np.ndarray:
    return np.frombuffer(ext.data, dtype="<f4")


def _Matrix(meshcat, path: str) -> np.ndarray:
    """The 4x4 transform set at `path` (Meshcat sends it column-major)."""
    return np.array(_Unpack(meshcat._GetPackedTransform(path))["matrix"]).reshape(4, 4).T


def _Material(meshcat, path: str) -> dict:
    return _Unpack(meshcat._GetPackedObject(path))["object"]["materials"][0]


def _PointColours(meshcat, path: str) -> np.ndarray:
    geometry = _Unpack(meshcat._GetPackedObject(path))["object"]["geometries"][0]
    return _Float32(geometry["data"]["attributes"]["color"]["array"]).reshape(-1, 3)


@pytest.fixture
def clean_meshcat(meshcat):
    """The session's Meshcat with no stage views or controls left by other tests."""
    meshcat.Delete("/drake_place")
    meshcat.DeleteAddedControls()
    yield meshcat
    meshcat.Delete("/drake_place")
    meshcat.DeleteAddedControls()


# ---- small scenes ----------------------------------------------------------------------------
def _BoxCloud(size, n=400, seed=0) -> Cloud:
    """Random points on the surface of an axis-aligned box centred at the origin."""
    rng = np.random.default_rng(seed)
    half = np.asarray(size) / 2
    p = rng.uniform(-half, half, size=(n, 3))
    axis = rng.integers(0, 3, size=n)
    p[np.arange(n), axis] = np.where(rng.random(n) < 0.5, -1, 1) * half[axis]
    return Cloud(p)


def _Pose(xyz, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = RollPitchYaw(*rpy).ToRotationMatrix().matrix()
    X[:3, 3] = xyz
    return X


@pytest.fixture(scope="module")
def boxes():
    """Two objects and direct candidates on a table: 'small' has 6 (scores 0..5 at x = 0.1 k),
    'large' has 3; the model frame M of 'small' sits 1 cm below its cloud frame O."""
    X_OM = _Pose([0.0, 0.0, -0.01])
    objects = {
        "small": ObjectCloud("small", _BoxCloud((0.08, 0.06, 0.04)), X_OM=X_OM),
        "large": ObjectCloud("large", _BoxCloud((0.2, 0.16, 0.03), seed=1)),
    }
    scores = {"small": [3.0, 0.0, 5.0, 1.0, 4.0, 2.0], "large": [1.0, -2.0, 0.5]}
    records, poses = [], []
    for name, values in scores.items():
        for k, s in enumerate(values):
            records.append(DirectCandidate(name, 0, "table", k, stability=s, preference=0.0))
            poses.append(_Pose([0.1 * k, 0.5 if name == "large" else 0.0, 0.72], (0, 0, 0.3 * k)))
    problem = PlacementProblem.FromRecords(
        [PlacementObject("small"), PlacementObject("large")],
        [PlacingArea("table", tuple((0.1 * k, 0.0) for k in range(6)))],
        records,
    )
    ranked = RankedPlacements(problem, np.array(poses), X_OM={"small": X_OM})
    return objects, ranked


# ---- segments --------------------------------------------------------------------------------
def test_segments_view_draws_one_cloud_per_segment_in_distinct_colours(clean_meshcat):
    meshcat = clean_meshcat
    segments = [
        Segment("mug", "object", _BoxCloud((0.1, 0.1, 0.1)).transformed(_Pose([0.3, 0, 0.8]))),
        Segment("plate", "object", _BoxCloud((0.2, 0.2, 0.02), seed=2)),
        Segment("table", "area", _BoxCloud((0.6, 0.4, 0.01), seed=3)),
    ]
    colours = ShowSegmentedClouds(meshcat, segments)
    drawn = []
    for segment in segments:
        path = f"/drake_place/segments/{segment.kind}s/{segment.name}"
        assert meshcat.HasPath(path)
        rgb = _PointColours(meshcat, path)
        assert len(rgb) == len(segment.cloud)
        assert np.ptp(rgb, axis=0).max() == 0  # One colour per segment...
        np.testing.assert_allclose(rgb[0] * 255, colours[segment.name], atol=0.5)
        drawn.append(tuple(np.round(rgb[0] * 255).astype(int)))
    assert len(set(drawn)) == len(segments)  # ...and a different one for each.
    # Drawing again replaces the view: a segment that is gone is no longer drawn.
    ShowSegmentedClouds(meshcat, segments[:1])
    assert meshcat.HasPath("/drake_place/segments/objects/mug")
    assert not meshcat.HasPath("/drake_place/segments/objects/plate")
    assert ShowSegmentedClouds(meshcat, segments[:1]) == {"mug": colours["mug"]}


def test_palette_gives_every_segment_its_own_colour_deterministically():
    colours = [PaletteColour(k) for k in range(80)]
    assert len(set(colours)) == 80
    assert colours == [PaletteColour(k) for k in range(80)]
    assert all(0 <= c <= 255 for rgb in colours for c in rgb)


def test_score_colours_run_from_dark_purple_for_the_lowest_to_yellow_for_the_highest():
    rgb = ScoreColours(np.array([2.0, -1.0, 0.5]))
    lowest, highest = rgb[1], rgb[0]
    assert lowest[2] > lowest[1]  # Purple: more blue than green.
    assert highest[0] > 0.9 and highest[1] > 0.8 and highest[2] < 0.3  # Yellow.
    assert np.all(ScoreColours(np.array([1.0, 1.0])) == ScoreColours(np.array([7.0]))[0])
    assert ScoreColours(np.zeros(0)).shape == (0, 3)


# ---- candidates ----------------------------------------------------------------------------
def test_candidates_view_ghosts_the_best_n_at_their_poses_coloured_by_score(clean_meshcat, boxes):
    meshcat = clean_meshcat
    objects, ranked = boxes
    view = ShowCandidates(meshcat, ranked, objects, top_n=3, controls=False)
    assert view.object_name == "small"
    # Best first: scores 5, 4, 3 are rows 2, 4, 0.
    np.testing.assert_array_equal(view.shown_rows, [2, 4, 0])
    colours = []
    for rank, row in enumerate(view.shown_rows, start=1):
        path = f"/drake_place/candidates/small/{rank:02d}"
        np.testing.assert_allclose(_Matrix(meshcat, path), ranked.X_WO_direct[row], atol=1e-12)
        material = _Material(meshcat, f"{path}/hull")
        assert material["transparent"] and 0 < material["opacity"] < 1
        colours.append(material["color"])
    assert not meshcat.HasPath("/drake_place/candidates/small/04")
    assert len(set(colours)) == 3
    best = ScoreColours(np.array([0.0, 1.0]))[1]
    best_drawn = np.array([(colours[0] >> shift) & 0xFF for shift in (16, 8, 0)])
    np.testing.assert_allclose(best_drawn, 255 * best, atol=1.0)  # The best is yellow.


def test_candidates_view_follows_its_slider_and_object_buttons(clean_meshcat, boxes):
    meshcat = clean_meshcat
    objects, ranked = boxes
    view = CandidateView(meshcat, ranked, objects, top_n=4)
    assert CandidateView.SLIDER in meshcat.GetSliderNames()
    assert set(meshcat.GetButtonNames()) >= {"Candidates of small", "Candidates of large"}
    assert meshcat.HasPath("/drake_place/candidates/small/04")
    assert not view.Update()  # Nothing moved.
    # The user drags the slider to 2 (as the page's websocket message would say).
    meshcat._InjectWebsocketMessage(
        message=msgpack.packb({"type": "slider", "name": CandidateView.SLIDER, "value": 2.0})
    )
    assert view.Update()
    assert meshcat.HasPath("/drake_place/candidates/small/02")
    assert not meshcat.HasPath("/drake_place/candidates/small/03")
    # ...then asks for the other object.
    ClickButton(meshcat, "Candidates of large")
    assert view.Update()
    assert view.object_name == "large"
    assert not meshcat.HasPath("/drake_place/candidates/small")
    np.testing.assert_array_equal(view.shown_rows, [6, 8])  # Scores 1.0 and 0.5.
    view.Remove()
    assert not meshcat.HasPath("/drake_place/candidates")
    assert CandidateView.SLIDER not in meshcat.GetSliderNames()
    assert "Candidates of large" not in meshcat.GetButtonNames()


def test_candidates_view_names_an_object_without_candidates(clean_meshcat, boxes):
    objects, ranked = boxes
    with pytest.raises(ValueError, match="'mug' has no candidates"):
        ShowCandidates(clean_meshcat, ranked, objects, object_name="mug", controls=False)


# ---- plan and trajectory ---------------------------------------------------------------------
def _StackPlan(X_WM_large, X_WM_small) -> Plan:
    return Plan(
        placements=(
            PlacedObject("small", "large", "object", 0, 0, 0, 1.0, X_WO=X_WM_small),
            PlacedObject("large", "table", "area", 0, 0, 6, 1.0, X_WO=X_WM_large),
        )
    )


def test_plan_view_ghosts_every_object_at_its_planned_pose_with_stacks_drawn(clean_meshcat, boxes):
    meshcat = clean_meshcat
    objects, _ = boxes
    X_WM_large = _Pose([0.0, 0.5, 0.715])
    X_WM_small = _Pose([0.0, 0.5, 0.76], (0, 0, 0.4))
    X_WO = ShowPlan(meshcat, _StackPlan(X_WM_large, X_WM_small), objects)
    # The ghost is the cloud frame O: X_WO = X_WM X_MO.
    expected_small = X_WM_small @ np.linalg.inv(objects["small"].X_OM)
    np.testing.assert_allclose(X_WO["small"], expected_small, atol=1e-12)
    np.testing.assert_allclose(_Matrix(meshcat, "/drake_place/plan/small"), expected_small)
    np.testing.assert_allclose(_Matrix(meshcat, "/drake_place/plan/large"), X_WM_large)
    for name in ("small", "large"):
        assert _Material(meshcat, f"/drake_place/plan/{name}/hull")["transparent"]
        assert meshcat.HasPath(f"/drake_place/plan/{name}/points")
    line = _Unpack(meshcat._GetPackedObject("/drake_place/plan/stacks/small_on_large"))
    ends = _Float32(line["object"]["geometries"][0]["data"]["attributes"]["position"]["array"])
    np.testing.assert_allclose(
        ends.reshape(-1, 3), [X_WO["small"][:3, 3], X_WO["large"][:3, 3]], atol=1e-6
    )


def test_plan_view_takes_poses_from_the_ranked_placements_when_the_plan_has_none(
    clean_meshcat, boxes
):
    objects, ranked = boxes
    plan = Plan(placements=(PlacedObject("small", "table", "area", 0, 3, 3, 1.0),))
    X_WO = ShowPlan(clean_meshcat, plan, objects, ranked)
    np.testing.assert_allclose(X_WO["small"], ranked.X_WO_direct[3])
    with pytest.raises(ValueError, match="no pose for 'small'"):
        ShowPlan(clean_meshcat, plan, objects)


def test_trajectory_is_one_line_through_the_end_effector_points(clean_meshcat):
    meshcat = clean_meshcat
    s = np.linspace(0.0, 1.0, 20)
    p_WG = np.column_stack([0.4 * s, 0.2 * np.sin(np.pi * s), 0.9 - 0.1 * s])
    ShowTrajectory(meshcat, p_WG)
    line = _Unpack(meshcat._GetPackedObject("/drake_place/trajectory/gripper"))["object"]
    assert line["object"]["type"] == "Line"
    positions = _Float32(line["geometries"][0]["data"]["attributes"]["position"]["array"])
    np.testing.assert_allclose(positions.reshape(-1, 3), p_WG, atol=1e-6)
    with pytest.raises(ValueError, match="shape"):
        ShowTrajectory(meshcat, p_WG[:1])


def test_a_stage_can_be_hidden_and_cleared(clean_meshcat):
    meshcat = clean_meshcat
    ShowTrajectory(meshcat, np.array([[0.0, 0, 0], [1, 0, 0]]))
    SetStageVisible(meshcat, "trajectory", False)
    hidden = _Unpack(meshcat._GetPackedProperty("/drake_place/trajectory", "visible"))
    assert hidden["value"] is False
    ClearStage(meshcat, "trajectory")
    assert not meshcat.HasPath("/drake_place/trajectory/gripper")
    with pytest.raises(ValueError, match="unknown stage"):
        ClearStage(meshcat, "perception")


# ---- step-through ----------------------------------------------------------------------------
def test_click_message_is_what_msgpack_would_send():
    message = {"type": "button", "name": "Candidates of a_rather_long_object_name"}
    assert _PackStrMap(message) == msgpack.packb(message)


def _ClickFromABrowser(port: int, name: str) -> None:
    """Sends the click message the Meshcat page sends, over a websocket of our own (stdlib)."""
    with socket.create_connection(("localhost", port), timeout=5) as sock:
        key = base64.b64encode(os.urandom(16)).decode()
        request = (
            f"GET / HTTP/1.1\r\nHost: localhost:{port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
        )
        sock.sendall(f"{request}\r\n".encode())
        reply = b""
        while b"\r\n\r\n" not in reply:
            reply += sock.recv(4096)
        assert reply.startswith(b"HTTP/1.1 101"), reply[:80]
        payload = _PackStrMap({"type": "button", "name": name})
        mask = os.urandom(4)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        sock.sendall(bytes([0x82, 0x80 | len(payload)]) + mask + masked)  # One binary frame.
        time.sleep(0.2)  # Let the server read it before the connection closes.


def _FailAfter(start: float, seconds: float) -> float:
    """Fails a test whose Wait is still blocked `seconds` after `start` (instead of hanging)."""
    now = time.perf_counter()
    if now - start > seconds:
        raise AssertionError(f"still waiting after {seconds} s: the click never arrived")
    return now


def test_step_through_blocks_until_next_stage_is_clicked_in_the_browser(clean_meshcat):
    """Meshcat must be called from the thread that made it, so Wait runs here and the "browser"
    (a websocket client) clicks from another thread."""
    meshcat = clean_meshcat
    port = meshcat.port()
    said, polls = [], []
    paused = threading.Event()

    def out(text: str) -> None:
        said.append(text)
        paused.set()

    def browser() -> None:
        if paused.wait(10.0):
            time.sleep(0.3)
            _ClickFromABrowser(port, NEXT_STAGE)

    step = StepThrough(meshcat, enabled=True, poll_s=0.01, out=out)
    start = time.perf_counter()
    step.Watch(lambda: polls.append(_FailAfter(start, 20.0)))
    assert NEXT_STAGE in meshcat.GetButtonNames()
    ClickButton(meshcat)  # A click before the pause does not skip it.
    clicker = threading.Thread(target=browser, daemon=True)
    clicker.start()
    step.Wait("candidates")
    waited = time.perf_counter() - start
    clicker.join(5.0)
    assert waited >= 0.3, "Wait returned before the click"
    assert waited < 5.0
    assert len(polls) > 5, "views are not updated while waiting"
    assert "candidates" in said[0] and NEXT_STAGE in said[0] and meshcat.web_url() in said[0]
    assert step.stages == ["candidates"]
    step.Close()
    assert NEXT_STAGE not in meshcat.GetButtonNames()


def test_step_through_returns_on_the_poll_after_a_click(clean_meshcat):
    meshcat = clean_meshcat
    step = StepThrough(meshcat, enabled=True, poll_s=0.001, out=lambda text: None)
    polls = []
    start = time.perf_counter()

    def watch() -> None:
        polls.append(_FailAfter(start, 20.0))
        if len(polls) == 10:
            ClickButton(meshcat)

    step.Watch(watch)
    step.Wait("plan")
    assert len(polls) == 10  # Blocked for nine polls, released right after the click.
    step.Close()


def test_step_through_disabled_or_headless_returns_at_once(clean_meshcat):
    for step in (StepThrough(clean_meshcat, enabled=False), StepThrough(None, enabled=True)):
        start = time.perf_counter()
        step.Wait("segments")
        assert time.perf_counter() - start < 0.05
        assert step.stages == ["segments"]
    assert NEXT_STAGE not in clean_meshcat.GetButtonNames()


# ---- offline HTML ----------------------------------------------------------------------------
def _Commands(html: str) -> list[dict]:
    """The Meshcat commands a static page replays (msgpack in base64 `data:` URLs)."""
    payloads = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', html)
    return [_Unpack(base64.b64decode(p)) for p in payloads]


def test_offline_page_inlines_everything_and_carries_the_recording(clean_meshcat):
    from pydrake.geometry import Box, Rgba
    from pydrake.math import RigidTransform

    meshcat = clean_meshcat
    meshcat.SetObject("/drake_place/plan/box", Box(0.1, 0.1, 0.1), Rgba(1, 0, 0, 1))
    meshcat.StartRecording(frames_per_second=10.0)
    for k in range(11):
        meshcat.SetTransform(
            "/drake_place/plan/box",
            RigidTransform([0, 0, 1.0 - 0.09 * k]),
            time_in_recording=k / 10,
        )
    meshcat.StopRecording()
    meshcat.PublishRecording()
    try:
        html = OfflineHtml(meshcat)
    finally:
        meshcat.DeleteRecording()
    assert not re.search(r"<script[^>]*\bsrc=", html)  # meshcat.js is inline...
    assert "MeshCat.Viewer" in html and len(html) > 2_000_000
    assert RemoteReferences(html) == []  # ...and nothing else is fetched from the net.
    assert WEBXR_PROFILES_CDN not in html
    assert 'http-equiv="Content-Security-Policy"' in html and "default-src 'none'" in html
    commands = _Commands(html)
    animations = [c for c in commands if c["type"] == "set_animation"]
    assert len(animations) == 1
    assert any(c["type"] == "set_object" and c["path"] == "/drake_place/plan/box" for c in commands)


def test_offline_page_refuses_a_remote_script():
    page = '<html><head></head><body><script src="https://cdn.example.org/x.js"></script></html>'
    assert RemoteReferences(page) == ["https://cdn.example.org/x.js"]
    with pytest.raises(OfflineHtmlError, match="cdn.example.org"):
        MakeOffline(page)
    assert RemoteReferences('<a href="https://drake.mit.edu">docs</a>') == []  # A link is fine.


def test_write_static_html_writes_the_offline_page(clean_meshcat, tmp_path):
    path = WriteStaticHtml(clean_meshcat, tmp_path / "deep" / "scene.html")
    html = path.read_text()
    assert "Content-Security-Policy" in html and RemoteReferences(html) == []
    with pytest.raises(UserError, match="cannot write the HTML file"):
        WriteStaticHtml(clean_meshcat, tmp_path / "deep" / "scene.html" / "not_a_dir.html")


# ---- ports -----------------------------------------------------------------------------------
@pytest.fixture
def taken_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("", 0))
        s.listen()
        yield s.getsockname()[1]


def test_a_port_in_use_is_one_clear_line(taken_port):
    with pytest.raises(UserError) as error:
        StartMeshcat(taken_port)
    assert str(error.value) == f"port {taken_port} is in use; pass --port 0 for a free one"


def test_show_on_a_port_in_use_exits_2_with_that_line(taken_port, capsys):
    assert cli_main(["show", "starter", "--port", str(taken_port)]) == 2
    err = capsys.readouterr().err
    assert err == f"drake-place: error: port {taken_port} is in use; pass --port 0 for a free one\n"
