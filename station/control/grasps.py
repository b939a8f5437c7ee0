"""Grasps defined in advance per object category, as the paper did: candidate grasp frames X_OG
relative to the object, derived from the object's metadata (category, bounding box), and the
hand's closing command.

Frames: O is the object's body frame (the centre of its underside in its upright pose, z up;
long thin objects stand along z), G is the hand's `grasp` frame with z_G the approach direction
(out of the palm, along the fingers).

- PANDA's parallel gripper: the fingers close along y_G; the pads span 0.07 m along z_G, from
  0.045 m beyond the palm face to 0.025 m beyond G; the opening is 0 to 0.11 m.
- POLAR's three-fingered hand: fingers 1 and 2 stand at +x_G, finger 3 at -x_G, and they close
  along x_G; open (straight) fingers leave a 0.028 m gap, so this hand pinches thin parts: rims,
  walls, stems and handles. The palm face is 0.06 m behind G and the straight fingers reach
  0.066 m beyond it.

Candidates come ordered best first; the planner tries them in order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from station.generators.library import ObjectAsset
from station.generators.object_models import (
    PLATE_RIM_INNER_FRACTION,
    PLATE_RIM_PANELS,
    PLATE_RIM_WALL_M,
)

PARALLEL = "parallel"
THREE_FINGER = "three_finger"

# PANDA's parallel gripper (station/generators/robot_models.py).
PARALLEL_MAX_OPENING_M = 0.11
PARALLEL_PAD_LENGTH_M = 0.07
PARALLEL_TIP_BEYOND_G_M = 0.025
PARALLEL_PALM_BEHIND_G_M = 0.045
PARALLEL_PAD_WIDTH_M = 0.02
# POLAR's three-fingered hand.
THREE_FINGER_GAP_M = 0.028
THREE_FINGER_KNUCKLE_X_M = 0.025
THREE_FINGER_RADIUS_M = 0.011
THREE_FINGER_TIP_BEYOND_G_M = 0.066
THREE_FINGER_PALM_BEHIND_G_M = 0.06

_ROUND = ("cup", "can", "bottle", "fruit", "bowl")  # Round about their z axis.
_CLEARANCE_M = 0.012  # Free space left between the fingertips and the table (m).
_FIT_M = 0.004  # Free space left beside each open finger (m).


@dataclass(frozen=True)
class HandCommand:
    """How the hand closes on a grasp: the joint positions (m or rad) where the fingers are
    expected to touch the object, the squeeze to hold it with (N for prismatic fingers, N m for
    revolute ones), and a margin (m or rad). The controller puts the fingers' PD set-point
    `squeeze / K_p + margin` beyond the expected contact, so the hand is force-controlled through
    its set-point: the margin keeps a part thinner than expected squeezed, and the actuators'
    effort limits cap the force."""

    contact_positions: tuple[float, ...]
    squeeze: float
    open_positions: tuple[float, ...]
    margin: float = 0.0
    # The squeeze once a pivot has tipped the object up, before it is lifted off its support
    # (N or N m); None keeps `squeeze`.
    lift_squeeze: float | None = None

    def closed_set_point(
        self, stiffness: np.ndarray, lower: np.ndarray, squeeze: float | None = None
    ) -> np.ndarray:
        """The PD set-point (the fingers close towards their `lower` limits) for `squeeze`
        (default: this command's)."""
        squeeze = self.squeeze if squeeze is None else squeeze
        contact = np.asarray(self.contact_positions, dtype=float)
        open_ = np.asarray(self.open_positions, dtype=float)
        direction = np.sign(np.asarray(lower, dtype=float) - open_)
        beyond = squeeze / np.asarray(stiffness, dtype=float) + self.margin
        return contact + direction * beyond


@dataclass(frozen=True)
class Pivot:
    """Tipping the object up about its far edge while the hand lifts the near one (plates): a
    pinch cannot hold a flat plate's weight at arm's length (it resists little torque), but
    tipping it about the edge that stays on the support needs only a force at the hand. The hand
    keeps its orientation and moves with the grasped point; the object turns in the pinch, which
    acts as a hinge, until it hangs below the hand, pinched across its thickness. The object
    turns about `axis_O` (in O) by each stage's angle (rad) about the stage's point p_O (in O, the
    edge it rolls on: the foot ring, then the rim)."""

    axis_O: tuple[float, float, float]
    stages: tuple[tuple[tuple[float, float, float], float], ...]

    @property
    def angle_rad(self) -> float:
        return float(sum(angle for _, angle in self.stages))


def PivotedPose(X_WO: RigidTransform, pivot: Pivot, fraction: float) -> RigidTransform:
    """The object's pose after tipping it from X_WO by `fraction` (0 to 1) of the pivot."""
    remaining = float(np.clip(fraction, 0.0, 1.0)) * pivot.angle_rad
    X = X_WO
    axis = np.asarray(pivot.axis_O, dtype=float)
    for p_O, angle in pivot.stages:
        turn = min(angle, remaining)
        if turn <= 0.0:
            break
        R = RotationMatrix(AngleAxis(turn, axis / np.linalg.norm(axis)))
        p = np.asarray(p_O, dtype=float)
        X = X @ RigidTransform(p) @ RigidTransform(R) @ RigidTransform(-p)
        remaining -= turn
    return X


def PivotGripperPoses(
    X_WO: RigidTransform, X_OG: RigidTransform, pivot: Pivot, fractions: Sequence[float]
) -> list[RigidTransform]:
    """Gripper poses along a pivot from X_WO (fraction 0) to tipped up (1): the orientation of
    X_WO @ X_OG kept, the position following the object's grasped point."""
    R_WG = (X_WO @ X_OG).rotation()
    p_OG = X_OG.translation()
    return [RigidTransform(R_WG, PivotedPose(X_WO, pivot, f) @ p_OG) for f in fractions]


@dataclass(frozen=True)
class Grasp:
    """One candidate grasp of an object: where the gripper frame G goes in the object frame O, how
    far back along -z_G the pre-grasp stands (m), and how the hand closes."""

    name: str
    X_OG: RigidTransform
    command: HandCommand
    pre_grasp_m: float = 0.08
    width_m: float = 0.0  # What the fingers span at the grasp (m): a diameter, a wall, a stem.
    closing_axis: int = 1  # The axis of G the fingers close along: 1 (y_G) or 0 (x_G).
    pivot: Pivot | None = None  # Tip the object up before lifting it (and down to place it).

    def X_GO_held(self) -> RigidTransform:
        """The object's pose in the gripper once lifted: X_OG^-1, or after the pivot."""
        if self.pivot is None:
            return self.X_OG.inverse()
        X_OO = PivotedPose(RigidTransform(), self.pivot, 1.0)  # Tipped, in the start frame.
        X_OG_tipped = RigidTransform(self.X_OG.rotation(), X_OO @ self.X_OG.translation())
        return X_OG_tipped.inverse() @ X_OO


def _frame(
    z_G: np.ndarray, closing: np.ndarray, p_OG: np.ndarray, closing_axis: int
) -> RigidTransform:
    """X_OG with z_G along `z_G` and the hand's closing axis (0 = x_G, 1 = y_G) along `closing`."""
    z = np.asarray(z_G, dtype=float)
    z = z / np.linalg.norm(z)
    c = np.asarray(closing, dtype=float)
    c = c - (c @ z) * z
    c = c / np.linalg.norm(c)
    if closing_axis == 1:
        y, x = c, np.cross(c, z)
    else:
        x, y = c, np.cross(z, c)
    R = RotationMatrix(np.column_stack([x, y, z]))
    return RigidTransform(R, np.asarray(p_OG, dtype=float))


def _horizontal(angle: float) -> np.ndarray:
    return np.array([np.cos(angle), np.sin(angle), 0.0])


DOWN = np.array([0.0, 0.0, -1.0])


def _parallel_command(
    width: float, squeeze_N: float, margin: float = 0.003, lift_squeeze_N: float | None = None
) -> HandCommand:
    half = max(width / 2.0, 0.0)
    return HandCommand((half, half), squeeze_N, (0.05, 0.05), margin, lift_squeeze_N)


def _three_finger_command(thickness: float, depth: float, squeeze_Nm: float) -> HandCommand:
    """Proximal angles at which straight fingers reach a part `thickness` thick centred between
    them, `depth` (m) beyond their knuckles; distal joints follow at a third."""
    reach = THREE_FINGER_KNUCKLE_X_M - THREE_FINGER_RADIUS_M - thickness / 2
    theta = float(np.arcsin(np.clip(reach / max(depth, 0.02), 0.0, 1.0)))
    contact = []
    for _ in range(3):
        contact += [theta, theta / 3]
    # Finger 1 and 2 close towards -x_G, finger 3 towards +x_G: all three by positive angles.
    return HandCommand(tuple(contact), squeeze_Nm, (0.0,) * 6, margin=0.3)


def _body_grasps(
    asset: ObjectAsset,
    yaws: list[float],
    squeeze: float,
    pitches_deg: tuple[float, ...] = (0.0, 45.0, 90.0),
    aligned: bool = False,
) -> list[Grasp]:
    """The parallel gripper across an upright object's body: from above (pitch 0), leaning
    (45 degrees) or from the side (90), approaching along each horizontal direction `yaws` (rad
    in O), the fingers closing horizontally. With `aligned` (boxes), the closing direction is
    the yaw itself for the top-down grasps and the approach is one of the two across it."""
    lo, hi = np.asarray(asset.bbox_min), np.asarray(asset.bbox_max)
    top = float(hi[2])
    centre_xy = 0.5 * (lo[:2] + hi[:2])
    if asset.category == "mug":
        centre_xy = np.zeros(2)  # The body's axis, not the handle's.
    grasps = []
    for pitch_deg in pitches_deg:
        pitch = np.deg2rad(pitch_deg)
        for yaw in yaws:
            a_h = _horizontal(yaw)
            closing = np.cross([0.0, 0.0, 1.0], a_h)
            if pitch_deg == 0.0 and aligned:
                closing = a_h
            approach = np.cos(pitch) * DOWN + np.sin(pitch) * a_h
            half = 0.5 * float(np.abs(closing[:2]) @ (hi[:2] - lo[:2]))
            if asset.category in _ROUND:
                half = 0.5 * float(hi[0] - lo[0])  # A diameter, whatever the direction.
            if asset.category == "mug":
                half = float(-lo[0])
                if pitch_deg > 0 and np.cos(yaw) < 0.5:
                    continue  # Only from the side opposite the handle (the handle is at +x).
            width = 2 * half
            if width > PARALLEL_MAX_OPENING_M - 2 * _FIT_M:
                continue
            # Depth along the approach from the object's near face to G: the pads' middle.
            if pitch_deg == 0.0:
                z = top + 0.01 - PARALLEL_PALM_BEHIND_G_M
                z = min(max(z, PARALLEL_TIP_BEYOND_G_M + _CLEARANCE_M), top)
            elif pitch_deg < 90.0:
                z = max(top - 0.03, 0.045)
            else:
                z = float(np.clip(0.5 * top, 0.035, max(top - 0.015, 0.035)))
            p = np.array([centre_xy[0], centre_xy[1], z])
            grasps.append(
                Grasp(
                    f"body_p{pitch_deg:02.0f}_y{np.rad2deg(yaw) % 360:03.0f}",
                    _frame(approach, closing, p, 1),
                    _parallel_command(width, squeeze),
                    width_m=width,
                )
            )
    return grasps


def _yaws(count: int) -> list[float]:
    return list(np.linspace(0.0, 2 * np.pi, count, endpoint=False))


def _rim_radius_height(asset: ObjectAsset) -> tuple[float, float]:
    hi = np.asarray(asset.bbox_max)
    return float(hi[0]), float(hi[2])


def _parallel_rim(asset: ObjectAsset, count: int, squeeze: float) -> list[Grasp]:
    """Parallel gripper from above pinching a rim (plates, bowls): fingers inside and outside the
    wall, closing radially."""
    r, top = _rim_radius_height(asset)
    if asset.category == "plate":
        r_grasp = 0.9 * r
        z = 0.012 + PARALLEL_TIP_BEYOND_G_M
        # The slanted rim crosses the pads' lowest 11 mm over about 20 mm: the pads touch its
        # edges that far apart. Squeezed gently, so that its edges do not sink into the pads.
        wall = 0.02
        squeeze = 15.0
    else:  # Bowls: a thin wall near the top.
        r_grasp = r - 0.006
        z = max(top - 0.02, 0.01) + PARALLEL_TIP_BEYOND_G_M
        wall = 0.006
    grasps = []
    for angle in np.linspace(0, 2 * np.pi, count, endpoint=False):
        radial = _horizontal(angle)
        p = np.array([r_grasp * radial[0], r_grasp * radial[1], z])
        grasps.append(
            Grasp(
                f"rim_{np.rad2deg(angle):03.0f}deg",
                _frame(DOWN, radial, p, 1),
                _parallel_command(wall, squeeze, 0.0005, 50.0)
                if asset.category == "plate"
                else _parallel_command(wall, squeeze),
                width_m=wall,
                pivot=_plate_pivot(asset, radial, p) if asset.category == "plate" else None,
            )
        )
    return grasps


def _parallel_rim_panel(asset: ObjectAsset, squeeze: float) -> list[Grasp]:
    """The parallel gripper pinching one flat panel of a plate's sloped rim (object_models:
    PLATE_RIM_PANELS panels PLATE_RIM_WALL_M thick), the pads flat on its two faces, coming in
    down the slope towards the plate's centre: a plate standing on its edge (in a rack or a
    plate stand) held at the top of its rim. Both pads touch the panel over an area, so the
    pinch resists turning every way, and the plate hangs straight below it. The fingertips stop
    short of the panel's inner end, where the upper one would meet the disc."""
    r, depth = _rim_radius_height(asset)
    inner = PLATE_RIM_INNER_FRACTION * r
    tilt = float(np.arctan2(r - inner, depth))  # The panels' outward lean from vertical.
    r_mid = 0.5 * (inner + r) - 0.5 * PLATE_RIM_WALL_M * np.cos(tilt)
    slant = float(np.hypot(r - inner, depth))
    short = 0.008  # The fingertips' distance from the panel's inner end, along it (m).
    grasps = []
    for k in range(PLATE_RIM_PANELS):
        theta = 2 * np.pi * k / PLATE_RIM_PANELS
        radial = _horizontal(theta)
        up_slope = np.sin(tilt) * radial + np.array([0.0, 0.0, np.cos(tilt)])
        normal = np.cos(tilt) * radial - np.array([0.0, 0.0, np.sin(tilt)])  # Out of the back.
        centre = r_mid * radial + np.array([0.0, 0.0, 0.5 * depth])
        inner_end = centre - 0.5 * slant * up_slope
        p = inner_end + (PARALLEL_TIP_BEYOND_G_M + short) * up_slope
        grasps.append(
            Grasp(
                f"rim_panel_{np.rad2deg(theta):05.1f}deg",
                _frame(-up_slope, normal, p, 1),
                _parallel_command(PLATE_RIM_WALL_M, squeeze, 0.0005),
                width_m=PLATE_RIM_WALL_M,
            )
        )
    return grasps


def _plate_pivot(asset: ObjectAsset, radial: np.ndarray, p_OG: np.ndarray) -> Pivot:
    """Tipping a plate up about its far side, first on its foot ring (radius 0.75 r, at z 0),
    then, once the rim touches, on the rim's outer edge (radius r, at its top), until its centre
    hangs straight below the grasped point p_OG (a little short of vertical: the grasped point
    is above the plate's middle)."""
    r, top = _rim_radius_height(asset)
    foot = -0.75 * r * radial
    rim = -r * radial + np.array([0.0, 0.0, top])
    first = float(np.arctan2(top, 0.25 * r))
    p_OC = 0.5 * (np.asarray(asset.bbox_min) + np.asarray(asset.bbox_max))
    r_CG = np.asarray(p_OG) - p_OC
    short = float(np.arctan2(r_CG[2], r_CG[:2] @ radial[:2]))
    axis = np.cross(radial, [0.0, 0.0, 1.0])  # Turning the near (grasped) side up.
    return Pivot(
        tuple(axis), ((tuple(foot), first), (tuple(rim), float(np.pi / 2 - short - first)))
    )


def _parallel_stem(
    asset: ObjectAsset,
    count: int,
    squeeze: float,
    pitches_deg: tuple[float, ...] = (35.0, 50.0, 0.0),
) -> list[Grasp]:
    """Parallel gripper across a martini glass's stem, from the side, level or leaning down
    (`pitches_deg`; an arm reaching level at table height would put its wrist on the table)."""
    stem = 0.004 + 0.5 * _martini_stem_height(asset)  # Half-way up the stem.
    grasps = []
    for pitch_deg in pitches_deg:
        pitch = np.deg2rad(pitch_deg)
        for angle in np.linspace(0, 2 * np.pi, count, endpoint=False):
            a_h = _horizontal(angle)
            approach = np.cos(pitch) * a_h + np.sin(pitch) * DOWN
            closing = np.cross([0.0, 0.0, 1.0], a_h)
            grasps.append(
                Grasp(
                    f"stem_p{pitch_deg:02.0f}_y{np.rad2deg(angle):03.0f}",
                    _frame(approach, closing, [0.0, 0.0, stem], 1),
                    _parallel_command(0.008, squeeze),
                    pre_grasp_m=0.1,
                    width_m=0.008,
                )
            )
    return grasps


def _martini_stem_height(asset: ObjectAsset) -> float:
    """The stem's height (m): the glass is a 4 mm foot, the stem and a cone 0.05 to 0.07 m tall;
    the cone's height is not in the metadata, so take its middle."""
    return max(float(asset.bbox_max[2]) - 0.004 - 0.06, 0.05)


def _parallel_thin_lying(asset: ObjectAsset, squeeze: float) -> list[Grasp]:
    """Spoons, pens, candy canes, tuning forks and hangers lying on a table (their z_O
    horizontal, y_O up): from above across the part near their middle (the hanger's neck)."""
    lo, hi = np.asarray(asset.bbox_min), np.asarray(asset.bbox_max)
    if asset.category == "hanger":
        z_along = float(hi[2]) - 0.06  # The neck, below the hook.
        width = 0.008
    else:
        z_along = 0.3 * float(hi[2])
        width = float(hi[0] - lo[0])
    y_tip = float(lo[1]) + 0.003  # Fingertips 3 mm above the table.
    p = np.array([0.0, y_tip + PARALLEL_TIP_BEYOND_G_M, z_along])
    down_O = np.array([0.0, -1.0, 0.0])
    grasps = []
    for sign in (1.0, -1.0):
        grasps.append(
            Grasp(
                f"lying_{'+' if sign > 0 else '-'}x",
                _frame(down_O, [sign, 0.0, 0.0], p, 1),
                _parallel_command(width, squeeze),
                width_m=width,
            )
        )
    return grasps


def _parallel_book(asset: ObjectAsset, squeeze: float) -> list[Grasp]:
    """A book standing (spine vertical): from above across its thickness."""
    hi = np.asarray(asset.bbox_max)
    t = 2 * float(hi[0])
    z = float(hi[2]) + 0.01 - PARALLEL_PALM_BEHIND_G_M
    return [
        Grasp(
            f"spine_{k}",
            _frame(DOWN, [s, 0.0, 0.0], [0.0, 0.0, z], 1),
            _parallel_command(t, squeeze),
            width_m=t,
        )
        for k, s in enumerate((1.0, -1.0))
    ]


def _three_finger_wall(asset: ObjectAsset, count: int, squeeze: float) -> list[Grasp]:
    """The three-fingered hand pinching a cup's, mug's or bowl's wall at the rim, or a plate's
    rim, approaching along the wall's slant."""
    r, top = _rim_radius_height(asset)
    if asset.category == "mug":
        r = -float(asset.bbox_min[0])  # The body's radius, not the handle's reach.
    if asset.category == "plate":
        depth = 0.014  # How far the fingertips reach below the rim's top (m).
        tilt = np.deg2rad(35.0)
        r_inner = 0.75 * r
        wall_r = r_inner + (r - r_inner) * (1.0 - depth / top)
        thickness = 0.01
    else:
        depth = min(0.056, 0.6 * top)  # How far the fingertips reach below the rim (m).
        tilt = np.deg2rad(10.0) if asset.category in ("bowl", "cup") else 0.0
        wall_r = r - 0.004 - depth * np.tan(tilt)
        thickness = 0.006
    z_tip = top - depth
    grasps = []
    for angle in np.linspace(0, 2 * np.pi, count, endpoint=False):
        if asset.category == "mug" and abs(np.cos(angle)) > 0.7:
            continue  # Not at the handle.
        radial = _horizontal(angle)
        # Approach down, leaning outwards at the top by `tilt` (along the wall).
        approach = np.cos(tilt) * DOWN + np.sin(tilt) * (-radial)
        p_tip = np.array([wall_r * radial[0], wall_r * radial[1], z_tip])
        p = p_tip - THREE_FINGER_TIP_BEYOND_G_M * approach  # G, the straight fingers' reach back.
        grasps.append(
            Grasp(
                f"wall_{np.rad2deg(angle):03.0f}deg",
                _frame(approach, radial, p, 0),
                _three_finger_command(thickness, 0.1, squeeze),
                width_m=thickness,
                closing_axis=0,
            )
        )
    return grasps


def _three_finger_stem(asset: ObjectAsset, count: int, squeeze: float) -> list[Grasp]:
    stem = 0.004 + 0.5 * _martini_stem_height(asset)
    grasps = []
    for angle in np.linspace(0, 2 * np.pi, count, endpoint=False):
        approach = _horizontal(angle)
        closing = np.cross([0.0, 0.0, 1.0], approach)
        p = np.array([0.0, 0.0, stem]) - 0.03 * approach
        grasps.append(
            Grasp(
                f"stem_{np.rad2deg(angle):03.0f}deg",
                _frame(approach, closing, p, 0),
                _three_finger_command(0.008, 0.09, squeeze),
                pre_grasp_m=0.1,
                width_m=0.008,
                closing_axis=0,
            )
        )
    return grasps


def GraspCandidates(asset: ObjectAsset, hand: str) -> list[Grasp]:
    """The candidate grasps of `asset` for `hand` (PARALLEL or THREE_FINGER), best first; empty
    when the hand cannot hold that category."""
    category = asset.category
    if hand == PARALLEL:
        squeeze = 50.0
        if category in ("plate", "bowl"):
            if category == "plate":
                return _parallel_rim_panel(asset, squeeze) + _parallel_rim(asset, 12, squeeze)
            return _body_grasps(asset, _yaws(8), squeeze) + _parallel_rim(asset, 12, squeeze)
        if category == "martini_glass":
            return _parallel_stem(asset, 8, squeeze)
        if category == "mug":
            # From above across the body (closing along y_O, clear of the handle), or from the
            # side opposite the handle.
            top = _body_grasps(asset, [0.0, np.pi], squeeze, (0.0,))
            return top + _body_grasps(asset, _yaws(8), squeeze, (45.0, 90.0))
        if category in ("cup", "can", "bottle", "fruit", "toy", "shoe"):
            return _body_grasps(asset, _yaws(8), squeeze)
        if category == "box":
            return _body_grasps(asset, _yaws(4), squeeze, aligned=True)
        if category == "book":
            return _parallel_book(asset, squeeze)
        if category in ("spoon", "pen", "candy_cane", "tuning_fork", "hanger"):
            return _parallel_thin_lying(asset, squeeze)
        return []
    if hand == THREE_FINGER:
        squeeze = 3.0
        if category in ("cup", "mug", "bowl", "plate"):
            return _three_finger_wall(asset, 12, squeeze)
        if category == "martini_glass":
            return _three_finger_stem(asset, 12, squeeze)
        return []
    raise ValueError(f"unknown hand '{hand}' (expected '{PARALLEL}' or '{THREE_FINGER}')")


def HandKind(robot_kind: str) -> str:
    """The hand on a robot: PANDA's parallel gripper, POLAR's three-fingered hand."""
    return {"panda": PARALLEL, "polar": THREE_FINGER}[robot_kind]


def RankGrasps(
    grasps: list[Grasp],
    X_WO_start: RigidTransform,
    X_WO_goal: RigidTransform,
    p_WR: np.ndarray,
    asset_bbox: tuple[Sequence[float], Sequence[float]] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
) -> list[Grasp]:
    """The grasps reordered for an arm whose shoulder is at p_WR (m, in W): those approaching
    away from the robot at both the pick and the place first (an arm reaches further that way),
    then those whose grasp points lie nearer the shoulder. Before all that, grasps that hold
    the object at the place with its centre (of its bounding box) nearly straight below the
    gripper come first: a pinch resists little gravity torque, so a plate stood in a rack is held
    at its top."""
    p_OC = 0.5 * (np.asarray(asset_bbox[0]) + np.asarray(asset_bbox[1]))

    def score(grasp: Grasp) -> tuple[float, float, float]:
        total, distance = 0.0, 0.0
        X_WG_place = X_WO_goal @ grasp.X_GO_held().inverse()
        r_GC = X_WO_goal @ p_OC - X_WG_place.translation()
        lever = float(np.linalg.norm(r_GC[:2]))  # Horizontal lever of gravity about the grasp.
        lever += max(0.0, float(r_GC[2]))  # Held from below, it would topple in the hand.
        for X_WO in (X_WO_start, X_WO_goal):
            X_WG = X_WO @ grasp.X_OG
            approach = X_WG.rotation().matrix()[:, 2]
            outward = X_WG.translation() - np.asarray(p_WR, dtype=float)
            outward[2] = 0.0
            distance += float(np.linalg.norm(outward))
            outward /= max(np.linalg.norm(outward), 1e-9)
            total += float(approach @ outward)
        return (round(lever / 0.02), -round(total, 1), round(distance, 3))

    return sorted(grasps, key=score)
