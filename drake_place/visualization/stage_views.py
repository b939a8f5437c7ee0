"""One Meshcat view per pipeline stage, each under its own path so it can be hidden or removed.

    /drake_place/segments     ShowSegmentedClouds: each segment's cloud, one colour per segment
    /drake_place/candidates   ShowCandidates: one object's top-N candidate poses as ghosts
    /drake_place/plan         ShowPlan: every object ghosted at its planned pose
    /drake_place/trajectory   ShowTrajectory: the end-effector path as a line

Execution is drawn by the station's own MeshcatVisualizer (under /drake). Meshcat's scene tree (the
"Open Controls" panel) toggles any of these paths; `SetStageVisible` and `ClearStage` do it from
Python.

A ghost is an object's cloud frame O drawn at a pose X_WO: the convex hull of its cloud as a
translucent mesh (the cloud's points when it has no hull, e.g. a perfectly flat plate).
"""

from __future__ import annotations

import colorsys
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import Meshcat, Rgba
from pydrake.math import RigidTransform
from pydrake.perception import BaseField, Fields, PointCloud
from scipy.spatial import QhullError

if TYPE_CHECKING:
    from drake_place.cloud import Cloud
    from drake_place.perception.segmentation import Segment
    from drake_place.scoring.scene_candidates import ObjectCloud
    from optimization.plan import Plan
    from optimization.ranked_placements import RankedPlacements

_LOG = logging.getLogger(__name__)

ROOT = "/drake_place"
STAGES = ("segments", "candidates", "plan", "trajectory")

# Distinguishable colours (Sasha Trubetskoy's list of 20), in the order segments take them.
PALETTE_RGB = (
    (230, 25, 75),
    (60, 180, 75),
    (0, 130, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 240, 240),
    (240, 50, 230),
    (210, 245, 60),
    (250, 190, 212),
    (0, 128, 128),
    (220, 190, 255),
    (170, 110, 40),
    (255, 225, 25),
    (128, 0, 0),
    (170, 255, 195),
    (128, 128, 0),
    (255, 215, 180),
    (0, 0, 128),
    (128, 128, 128),
    (0, 0, 0),
)

# Viridis at five stops, low score to high: dark purple, blue, teal, green, yellow.
_VIRIDIS = np.array(
    [
        [0.267, 0.005, 0.329],
        [0.229, 0.322, 0.546],
        [0.128, 0.567, 0.551],
        [0.369, 0.789, 0.383],
        [0.993, 0.906, 0.144],
    ]
)


def StagePath(stage: str) -> str:
    """The Meshcat path a stage draws under, e.g. /drake_place/plan."""
    if stage not in STAGES:
        raise ValueError(f"unknown stage '{stage}': expected one of {', '.join(STAGES)}")
    return f"{ROOT}/{stage}"


def ClearStage(meshcat: Meshcat, stage: str) -> None:
    """Removes everything a stage drew."""
    meshcat.Delete(StagePath(stage))


def SetStageVisible(meshcat: Meshcat, stage: str, visible: bool) -> None:
    """Shows or hides a stage's drawing (it stays in the scene tree)."""
    meshcat.SetProperty(StagePath(stage), "visible", visible)


def PaletteColour(index: int) -> tuple[int, int, int]:
    """The `index`-th distinguishable colour (0-255 RGB): the 20-colour palette, then hues at the
    golden angle, so every index gets its own colour deterministically."""
    if index < len(PALETTE_RGB):
        return PALETTE_RGB[index]
    k = index - len(PALETTE_RGB)
    hue = (0.618033988749895 * k) % 1.0
    value = (1.0, 0.75, 0.55)[(k // 7) % 3]
    r, g, b = colorsys.hsv_to_rgb(hue, 0.85, value)
    return int(round(255 * r)), int(round(255 * g)), int(round(255 * b))


def ScoreColours(scores: np.ndarray) -> np.ndarray:
    """(n, 3) RGB in [0, 1]: viridis over the scores' range, lowest dark purple, highest yellow
    (all yellow when the scores are equal)."""
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    if scores.size == 0:
        return np.zeros((0, 3))
    span = scores.max() - scores.min()
    t = (scores - scores.min()) / span if span > 0 else np.ones_like(scores)
    stops = np.linspace(0.0, 1.0, len(_VIRIDIS))
    return np.column_stack([np.interp(t, stops, _VIRIDIS[:, c]) for c in range(3)])


def _SetPoints(
    meshcat: Meshcat, path: str, xyz: np.ndarray, rgb: tuple[int, int, int], point_size_m: float
) -> None:
    pc = PointCloud(len(xyz), Fields(BaseField.kXYZs | BaseField.kRGBs))
    pc.mutable_xyzs()[:] = np.asarray(xyz, dtype=np.float32).T
    pc.mutable_rgbs()[:] = np.tile(np.asarray(rgb, dtype=np.uint8)[:, None], len(xyz))
    meshcat.SetObject(path, pc, point_size=point_size_m, rgba=Rgba(*(c / 255 for c in rgb), 1.0))


def ShowSegmentedClouds(
    meshcat: Meshcat, segments: Sequence[Segment], point_size_m: float = 0.004
) -> dict[str, tuple[int, int, int]]:
    """Draws each segment's cloud (in W) at /drake_place/segments/KINDs/NAME, segment k in
    `PaletteColour(k)`; replaces any earlier segments view. Returns each segment's colour."""
    ClearStage(meshcat, "segments")
    colours = {}
    for k, segment in enumerate(segments):
        colour = PaletteColour(k)
        colours[segment.name] = colour
        if len(segment.cloud) == 0:
            continue
        path = f"{StagePath('segments')}/{segment.kind}s/{segment.name}"
        _SetPoints(meshcat, path, segment.cloud.xyz, colour, point_size_m)
    return colours


@dataclass(frozen=True)
class _Ghost:
    """An object's cloud in O and its convex hull (None when the cloud has no volume)."""

    xyz_O: np.ndarray
    vertices_O: np.ndarray | None
    faces: np.ndarray | None

    @staticmethod
    def Of(cloud_O: Cloud) -> _Ghost:
        import trimesh

        xyz = cloud_O.xyz
        try:
            hull = trimesh.convex.convex_hull(xyz)
            if hull.volume <= 0 or len(hull.faces) < 4:
                raise ValueError("flat hull")
            return _Ghost(xyz, np.asarray(hull.vertices), np.asarray(hull.faces, dtype=np.int32))
        except (QhullError, ValueError, IndexError):
            return _Ghost(xyz, None, None)

    def Draw(
        self, meshcat: Meshcat, path: str, rgb: np.ndarray, alpha: float, X_WO: np.ndarray
    ) -> None:
        """Sets the ghost at `path` (its hull at path/hull, or points at path/points) and poses
        `path` at X_WO."""
        rgb = np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0)
        if self.vertices_O is not None:
            meshcat.SetTriangleMesh(
                f"{path}/hull",
                np.asfortranarray(self.vertices_O.T),
                np.asfortranarray(self.faces.T),
                Rgba(*rgb, alpha),
            )
        else:
            _SetPoints(
                meshcat, f"{path}/points", self.xyz_O, tuple(int(255 * c) for c in rgb), 0.004
            )
        meshcat.SetTransform(path, RigidTransform(np.asarray(X_WO, dtype=np.float64)))


def _Ghosts(objects: Mapping[str, ObjectCloud]) -> dict[str, _Ghost]:
    return {name: _Ghost.Of(obj.cloud_O) for name, obj in objects.items()}


def _TopRows(ranked: RankedPlacements, object_index: int, n: int) -> np.ndarray:
    """Rows of `ranked.problem.direct` of one object, best first (as TopPlacements orders them)."""
    direct = ranked.problem.direct
    rows = np.flatnonzero(direct.object_index == object_index)
    return rows[np.argsort(-direct.weight[rows], kind="stable")][:n]


class CandidateView:
    """The top-N direct candidates of one object, as ghosts at /drake_place/candidates/NAME/RANK
    (rank 1 is the best), coloured by score with `ScoreColours` over the shown candidates.

    With `controls`, Meshcat gets a slider "Candidates shown" (N) and one button per object
    ("Candidates of NAME"; Meshcat has no drop-down, and a button shows the object's name where a
    slider over indices could not). Controls only report to Python: call `Update()` from your loop
    (StepThrough.Wait does it while paused) and the view is redrawn when they changed."""

    SLIDER = "Candidates shown"
    MAX_SHOWN = 50

    def __init__(
        self,
        meshcat: Meshcat,
        ranked: RankedPlacements,
        objects: Mapping[str, ObjectCloud],
        top_n: int = 10,
        object_name: str | None = None,
        controls: bool = True,
        alpha: float = 0.35,
    ) -> None:
        self._meshcat = meshcat
        self._ranked = ranked
        self._alpha = alpha
        names = ranked.problem.object_names
        missing = [n for n in names if n not in objects]
        if missing:
            raise ValueError(f"no ObjectCloud for object(s) {', '.join(missing)}")
        self._ghosts = _Ghosts({n: objects[n] for n in names})
        counts = np.bincount(ranked.problem.direct.object_index, minlength=len(names))
        # Objects with at least one candidate, in problem order.
        self.object_names = [n for n, c in zip(names, counts, strict=True) if c > 0]
        if not self.object_names:
            raise ValueError("no object has a direct candidate to show")
        if object_name is not None and object_name not in self.object_names:
            raise ValueError(
                f"object '{object_name}' has no candidates: expected one of "
                f"{', '.join(self.object_names)}"
            )
        self.object_name = object_name or self.object_names[0]
        self.top_n = max(1, int(top_n))
        self._buttons: dict[str, tuple[str, int]] = {}  # object -> (button name, clicks seen)
        self._controls = controls
        if controls:
            high = int(min(max(counts.max(), 1), self.MAX_SHOWN))
            self.top_n = min(self.top_n, high)
            meshcat.AddSlider(self.SLIDER, 1, max(high, 2), 1, self.top_n)
            for name in self.object_names:
                button = f"Candidates of {name}"
                meshcat.AddButton(button)
                self._buttons[name] = (button, meshcat.GetButtonClicks(button))
        self.shown_rows: np.ndarray = np.zeros(0, dtype=np.int64)
        self.Show()

    def Show(self, object_name: str | None = None, top_n: int | None = None) -> np.ndarray:
        """Redraws the view for `object_name` and `top_n` (the current ones when None); returns
        the direct-candidate rows drawn, best first."""
        if object_name is not None:
            if object_name not in self.object_names:
                raise ValueError(f"object '{object_name}' has no candidates")
            self.object_name = object_name
        if top_n is not None:
            self.top_n = max(1, int(top_n))
        problem = self._ranked.problem
        rows = _TopRows(self._ranked, problem.object_names.index(self.object_name), self.top_n)
        colours = ScoreColours(problem.direct.weight[rows])
        ClearStage(self._meshcat, "candidates")
        ghost = self._ghosts[self.object_name]
        for rank, (c, rgb) in enumerate(zip(rows, colours, strict=True), start=1):
            path = f"{StagePath('candidates')}/{self.object_name}/{rank:02d}"
            ghost.Draw(self._meshcat, path, rgb, self._alpha, self._ranked.X_WO_direct[c])
        self.shown_rows = rows
        return rows

    def Update(self) -> bool:
        """Reads the slider and the object buttons; redraws and returns True when they changed."""
        if not self._controls:
            return False
        object_name = self.object_name
        for name, (button, seen) in self._buttons.items():
            clicks = self._meshcat.GetButtonClicks(button)
            if clicks != seen:
                self._buttons[name] = (button, clicks)
                object_name = name
        top_n = int(round(self._meshcat.GetSliderValue(self.SLIDER)))
        if object_name == self.object_name and top_n == self.top_n:
            return False
        self.Show(object_name, top_n)
        return True

    def Remove(self) -> None:
        """Deletes the ghosts and the controls."""
        ClearStage(self._meshcat, "candidates")
        if self._controls:
            self._meshcat.DeleteSlider(self.SLIDER, strict=False)
            for button, _ in self._buttons.values():
                self._meshcat.DeleteButton(button, strict=False)
            self._controls = False


def ShowCandidates(
    meshcat: Meshcat,
    ranked: RankedPlacements,
    objects: Mapping[str, ObjectCloud],
    top_n: int = 10,
    object_name: str | None = None,
    controls: bool = True,
) -> CandidateView:
    """Draws the `top_n` best candidates of `object_name` (the first object with candidates when
    None) as translucent ghosts coloured by score; see CandidateView for the controls."""
    return CandidateView(meshcat, ranked, objects, top_n, object_name, controls)


def ShowPlan(
    meshcat: Meshcat,
    plan: Plan,
    objects: Mapping[str, ObjectCloud],
    ranked: RankedPlacements | None = None,
    alpha: float = 0.5,
    point_size_m: float = 0.003,
) -> dict[str, np.ndarray]:
    """Ghosts every placed object at its planned pose at /drake_place/plan/NAME (hull and points,
    object k of the plan in `PaletteColour(k)`), and draws a line from each stacked object down to
    its base at /drake_place/plan/stacks/NAME_on_BASE. Poses come from each placement's X_WO (the
    model frame M), or from `ranked.PlannedPoses` when the plan carries none. Returns X_WO of each
    object's cloud frame O."""
    ClearStage(meshcat, "plan")
    missing = [p.object for p in plan.placements if p.object not in objects]
    if missing:
        raise ValueError(f"no ObjectCloud for planned object(s) {', '.join(missing)}")
    planned = None
    X_WO: dict[str, np.ndarray] = {}
    for p in plan.placements:
        obj = objects[p.object]
        if p.X_WO is not None:
            X_WO[p.object] = np.asarray(p.X_WO) @ np.linalg.inv(obj.X_OM)
        elif ranked is not None:
            planned = planned if planned is not None else ranked.PlannedPoses(plan)
            X_WO[p.object] = planned[p.object]
        else:
            raise ValueError(
                f"plan gives no pose for '{p.object}': pass the RankedPlacements it came from"
            )
    root = StagePath("plan")
    for k, p in enumerate(plan.placements):
        rgb = np.asarray(PaletteColour(k)) / 255.0
        ghost = _Ghost.Of(objects[p.object].cloud_O)
        ghost.Draw(meshcat, f"{root}/{p.object}", rgb, alpha, X_WO[p.object])
        if ghost.vertices_O is not None:
            _SetPoints(
                meshcat, f"{root}/{p.object}/points", ghost.xyz_O, PaletteColour(k), point_size_m
            )
    for p in plan.placements:
        if p.base_kind == "object" and p.base in X_WO:
            centres = np.column_stack([X_WO[p.object][:3, 3], X_WO[p.base][:3, 3]])
            meshcat.SetLine(f"{root}/stacks/{p.object}_on_{p.base}", centres, 2.0, Rgba(0, 0, 0, 1))
    if plan.unplaced:
        _LOG.info("plan leaves unplaced: %s", ", ".join(plan.unplaced))
    return X_WO


def ShowTrajectory(
    meshcat: Meshcat,
    p_WG: np.ndarray,
    rgba: Rgba | None = None,
    line_width: float = 3.0,
    name: str = "gripper",
) -> None:
    """Draws the end-effector path `p_WG` ((n, 3) points in W, m, n >= 2) as a line at
    /drake_place/trajectory/NAME; other names keep their lines (e.g. one per arm)."""
    p = np.asarray(p_WG, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise ValueError(f"p_WG must have shape (n, 3) with n >= 2, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("p_WG has NaN or infinite points")
    rgba = rgba if rgba is not None else Rgba(1.0, 0.5, 0.0, 1.0)
    meshcat.SetLine(f"{StagePath('trajectory')}/{name}", np.asfortranarray(p.T), line_width, rgba)
