"""Writes the SDFormat models of our robots into `station/models/`.

Models: the two arms from their DH tables (`station.arm_specs`), PANDA's parallel-plate gripper,
POLAR's three-fingered BarrettHand-like hand, POLAR's omnidirectional base (planar x, y, yaw) and a
Kinect-like camera body. The files are committed; `python -m station.generators.robot_models`
rewrites them and a test checks that the committed files match this generator.

Arm links: link i carries DH frame i (at q = 0). Its geometry runs from the origin of frame i-1
along z_{i-1} by d_i, then along x_i by a_i (capsules), plus a joint housing on the axis of joint i.
Joint i sits at frame i-1 and turns about its z axis, as the DH convention says.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from station.arm_specs import ARMS, ArmSpec
from station.denavit_hartenberg import dh_transform
from station.generators import sdf

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"

_ARM_COLOURS = {
    "viper_s850": (0.93, 0.93, 0.90, 1.0),
    "wam7": (0.80, 0.80, 0.82, 1.0),
}
_DARK = (0.15, 0.15, 0.17, 1.0)


def _zero_config_frames(spec: ArmSpec) -> list[np.ndarray]:
    """Returns X_M0, X_M1, ..., X_Mn: DH frames in the model (mounting plate) frame M at q = 0."""
    X = sdf.translation([0.0, 0.0, spec.base_height_m])
    frames = [X]
    for row in spec.dh:
        X = X @ dh_transform(row.theta_offset, row.d, row.a, row.alpha)
        frames.append(X)
    return frames


def _segment_parts(
    name: str, p_start: np.ndarray, p_end: np.ndarray, radius: float, rgba: sdf.Rgba
) -> tuple[str, tuple[np.ndarray, float]] | None:
    """A capsule from p_start to p_end (in the link frame); None when they coincide."""
    length = float(np.linalg.norm(p_end - p_start))
    if length < 1e-6:
        return None
    X_LG = sdf.translation(0.5 * (p_start + p_end), sdf.rotation_z_to(p_end - p_start))
    text = sdf.visual_and_collision(name, X_LG, sdf.capsule(radius, length), rgba)
    return text, (0.5 * (p_start + p_end), length)


def _arm_link(spec: ArmSpec, i: int, X_prev: np.ndarray, X_i: np.ndarray) -> str:
    """Link i (1-based) of the arm: geometry, inertia, pose."""
    radius = spec.link_radius_m[i - 1]
    rgba = _ARM_COLOURS[spec.name] if i % 2 else _DARK
    X_i_prev = np.linalg.inv(X_i) @ X_prev  # Frame i-1 in frame i.
    p_prev = X_i_prev[:3, 3]
    z_prev = X_i_prev[:3, 2]
    a = spec.dh[i - 1].a
    p_knee = np.array([-a, 0.0, 0.0])  # After moving d along z_{i-1}, before a along x_i.
    if i == 1:
        # Nothing of the first link reaches below the arm's mounting plate.
        p_prev = p_prev + radius * 1.1 * z_prev
    bodies = []
    pieces = []  # (centre, length, axis) for the inertia.
    for label, start, end in (("d", p_prev, p_knee), ("a", p_knee, np.zeros(3))):
        part = _segment_parts(f"link{i}_{label}", start, end, radius, rgba)
        if part is not None:
            bodies.append(part[0])
            pieces.append((part[1][0], part[1][1], end - start))
    # Joint housing: a short cylinder on joint i's axis (z_{i-1}) at the origin of frame i-1.
    housing_length = 2.2 * radius
    X_LH = sdf.translation(p_prev, sdf.rotation_z_to(z_prev))
    bodies.append(
        sdf.visual_and_collision(
            f"link{i}_housing", X_LH, sdf.cylinder(radius * 1.05, housing_length), _DARK
        )
    )
    pieces.append((p_prev, housing_length, z_prev))
    mass = spec.link_mass_kg[i - 1]
    total_length = sum(length for _, length, _ in pieces)
    parts = []
    for centre, length, axis in pieces:
        m = mass * length / total_length
        R = sdf.rotation_z_to(axis)
        I_local = sdf.solid_cylinder_inertia(m, radius, length)
        parts.append((m, centre, R @ I_local @ R.T))
    inertia = sdf.combine_inertias(parts)
    return sdf.link(f"link{i}", X_i, inertia, "".join(bodies))


def arm_sdf(spec: ArmSpec) -> str:
    """Returns the SDFormat text of an arm from its DH table."""
    frames = _zero_config_frames(spec)
    body = []
    # The base: a column from the mounting plate up to (near) frame 0.
    base_top = max(spec.base_height_m - spec.link_radius_m[0] * 1.2, 0.12)
    X_LB = sdf.translation([0.0, 0.0, 0.5 * base_top])
    base_inertia = sdf.Inertia(
        mass=spec.base_mass_kg,
        com=X_LB[:3, 3],
        I_com=sdf.solid_cylinder_inertia(spec.base_mass_kg, spec.base_radius_m, base_top),
    )
    base_geometry = sdf.visual_and_collision(
        "base", X_LB, sdf.cylinder(spec.base_radius_m, base_top), _DARK
    )
    body.append(sdf.link("base", None, base_inertia, base_geometry))
    for i in range(1, spec.num_joints + 1):
        body.append(_arm_link(spec, i, frames[i - 1], frames[i]))
    for i in range(1, spec.num_joints + 1):
        parent = "base" if i == 1 else f"link{i - 1}"
        X_P = frames[i - 1] if i > 1 else np.eye(4)  # Link i-1 carries DH frame i-1.
        X_PJ = np.linalg.inv(X_P) @ frames[i - 1]  # Joint frame = DH frame i-1.
        limits = sdf.JointLimits(
            lower=spec.lower_rad[i - 1],
            upper=spec.upper_rad[i - 1],
            velocity=spec.velocity_rad_per_s[i - 1],
            effort=spec.effort_Nm[i - 1],
        )
        body.append(
            sdf.joint(f"joint{i}", "revolute", parent, f"link{i}", (0, 0, 1), limits, X_PJ, 0.1)
        )
    n = spec.num_joints
    body.append(sdf.frame("flange", f"link{n}", np.eye(4)))
    body.append(sdf.frame("dh0", "base", frames[0]))
    comment = (
        f"{spec.name}: generated by station/generators/robot_models.py from station/arm_specs.py "
        f"({spec.reach_source}). Do not edit by hand."
    )
    return sdf.model(spec.name, "".join(body), comment)


def parallel_gripper_sdf() -> str:
    """PANDA's parallel-plate gripper: a palm and two prismatic fingers, opening 0 to 0.11 m.

    Frames: the model frame is the mounting face (z along the approach direction); `grasp` lies
    between the finger pads. Finger joints move each finger outwards by q (opening = 2 q).
    """
    palm_size = (0.05, 0.15, 0.05)
    finger_size = (0.02, 0.012, 0.07)
    z_palm = palm_size[2]
    body = [
        sdf.link(
            "palm",
            None,
            sdf.Inertia(0.6, np.array([0, 0, z_palm / 2]), sdf.solid_box_inertia(0.6, palm_size)),
            sdf.visual_and_collision(
                "palm", sdf.translation([0, 0, z_palm / 2]), sdf.box(palm_size), _DARK
            ),
        )
    ]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        p_pad = np.array([0.0, sign * finger_size[1] / 2, z_palm + finger_size[2] / 2])
        X_LG = sdf.translation(p_pad)
        body.append(
            sdf.link(
                f"{side}_finger",
                None,
                sdf.Inertia(0.05, p_pad, sdf.solid_box_inertia(0.05, finger_size)),
                sdf.visual_and_collision(
                    f"{side}_finger",
                    X_LG,
                    sdf.box(finger_size),
                    (0.35, 0.35, 0.38, 1.0),
                    proximity=_PAD_PROXIMITY,
                )
                + _pad_contact_spheres(f"{side}_finger", sign, finger_size, z_palm),
            )
        )
        body.append(
            sdf.joint(
                f"{side}_finger_slider",
                "prismatic",
                "palm",
                f"{side}_finger",
                (0, sign, 0),
                sdf.JointLimits(0.0, 0.055, 0.2, 60.0),
                np.eye(4),
                2.0,
            )
        )
    body.append(sdf.frame("grasp", "palm", sdf.translation([0, 0, z_palm + 0.045])))
    return sdf.model("parallel_gripper", "".join(body), "PANDA's parallel-plate gripper.")


# The finger pads: soft rubber, mu 3.0 (rubber's adhesion on smooth glazed surfaces), against a
# plate's 1.0 (station/generators/object_models.py) combines to 2 mu1 mu2 / (mu1 + mu2) = 1.5,
# above the tan(54 deg) = 1.38 that a pinch of a plate's sloped rim needs. The plant's default,
# 1.0, gave 0.75 against a plate's 0.6, and the rim squeezed out; pads 2.0 (1.33) held the
# plate up but it slipped in the fast transit. Point contact, the plant's default stiffness (no
# hydroelastic tags: compliant pads on rigid-hydroelastic plates did not hold the rim either).
PAD_MU = 3.0
_PAD_PROXIMITY = (
    "<drake:proximity_properties>"
    f"<drake:mu_dynamic>{PAD_MU:g}</drake:mu_dynamic><drake:mu_static>{PAD_MU:g}</drake:mu_static>"
    "</drake:proximity_properties>"
)
_PAD_SPHERE_PROXIMITY = _PAD_PROXIMITY  # The pad spheres: the same rubber.


def _pad_contact_spheres(name: str, sign: float, finger_size, z_palm: float) -> str:
    """Collision-only spheres (radius 1 mm) in a 2 x 4 grid just inside a finger's pad face
    (the face towards the other finger, at y = 0 in the finger's frame).

    Under point contact a box pad pressing on a box or a cylinder reports a single contact
    point, so a grasp would turn freely about the line through the two pads' points (a box
    held off-centre swings round in the hand); spheres spread over the pad give the grasp a
    contact patch that resists that torque. The same remedy as the objects' corner spheres
    (station/generators/geometry_parts.py)."""
    radius = 0.001
    text = ""
    k = 0
    for x in (-0.4 * finger_size[0], 0.4 * finger_size[0]):
        for z in np.linspace(0.1, 0.9, 4) * finger_size[2]:
            centre = [x, sign * radius, z_palm + z]
            text += (
                f'<collision name="{name}_pad{k}">{sdf.pose(sdf.translation(centre))}'
                f"<geometry>{sdf.sphere(radius)}</geometry>{_PAD_SPHERE_PROXIMITY}</collision>"
            )
            k += 1
    return text


def barrett_hand_sdf() -> str:
    """POLAR's BarrettHand-like hand: a cylindrical palm and three fingers of two links each.

    Fingers 1 and 2 stand side by side (60 degrees spread, fixed), finger 3 opposes them.
    Proximal joints 0..2.44 rad, distal 0..0.84 rad (the BH8-280's ranges). Proximal links 0.07 m,
    distal 0.056 m. The model frame is the mounting face, z along the approach direction.
    """
    palm_r, palm_h = 0.045, 0.085
    finger_r = 0.011
    lengths = (0.07, 0.056)
    ranges = ((0.0, 2.44), (0.0, 0.84))
    body = [
        sdf.link(
            "palm",
            None,
            sdf.Inertia(
                0.9,
                np.array([0, 0, palm_h / 2]),
                sdf.solid_cylinder_inertia(0.9, palm_r, palm_h),
            ),
            sdf.visual_and_collision(
                "palm", sdf.translation([0, 0, palm_h / 2]), sdf.cylinder(palm_r, palm_h), _DARK
            ),
        )
    ]
    # Knuckle positions on the palm's top face, and the direction each finger closes towards.
    knuckles = {
        1: (np.array([0.025, 0.025, palm_h]), np.array([-1.0, 0.0, 0.0])),
        2: (np.array([0.025, -0.025, palm_h]), np.array([-1.0, 0.0, 0.0])),
        3: (np.array([-0.025, 0.0, palm_h]), np.array([1.0, 0.0, 0.0])),
    }
    for k, (p_knuckle, closing) in knuckles.items():
        axis = np.cross(np.array([0.0, 0.0, 1.0]), closing)  # Rotating +z towards `closing`.
        parent = "palm"
        p_joint = p_knuckle
        for j, (length, (lower, upper)) in enumerate(zip(lengths, ranges, strict=True)):
            name = f"finger{k}_{'proximal' if j == 0 else 'distal'}"
            p_centre = p_joint + np.array([0, 0, length / 2])
            X_LG = sdf.translation(p_centre)
            m = 0.1 if j == 0 else 0.07
            body.append(
                sdf.link(
                    name,
                    None,
                    sdf.Inertia(m, p_centre, sdf.solid_cylinder_inertia(m, finger_r, length)),
                    sdf.visual_and_collision(
                        name, X_LG, sdf.capsule(finger_r, length), (0.3, 0.3, 0.33, 1.0)
                    ),
                )
            )
            body.append(
                sdf.joint(
                    f"{name}_joint",
                    "revolute",
                    parent,
                    name,
                    axis,
                    sdf.JointLimits(lower, upper, 2.0, 5.0),
                    sdf.translation(p_joint),  # Every hand link's frame is the model frame.
                    0.05,
                )
            )
            parent = name
            p_joint = p_joint + np.array([0, 0, length])
    body.append(sdf.frame("grasp", "palm", sdf.translation([0, 0, palm_h + 0.06])))
    return sdf.model("barrett_hand", "".join(body), "POLAR's BarrettHand-like three-finger hand.")


def omni_base_sdf() -> str:
    """POLAR's omnidirectional mobile base: planar x, y (prismatic) and yaw (revolute) joints.

    The root link `odom` is welded to the world; `chassis` carries `arm_mount` (top face) and
    `camera_mount` (a mast at the back). Base speeds 0.5 m/s and 1 rad/s.
    """
    size = (0.6, 0.5, 0.35)
    body = [sdf.link("odom", None, None, "")]
    small = sdf.Inertia(0.5, np.zeros(3), np.eye(3) * 1e-3)
    body.append(sdf.link("carriage_x", None, small, ""))
    body.append(sdf.link("carriage_y", None, small, ""))
    chassis = sdf.visual_and_collision(
        "chassis", sdf.translation([0, 0, size[2] / 2 + 0.03]), sdf.box(size), _DARK
    )
    mast = sdf.visual_and_collision(
        "mast", sdf.translation([-0.22, 0.2, size[2] + 0.6]), sdf.cylinder(0.025, 1.2), _DARK
    )
    mass = 60.0
    body.append(
        sdf.link(
            "chassis",
            None,
            sdf.Inertia(mass, np.array([0, 0, 0.2]), sdf.solid_box_inertia(mass, size)),
            chassis + mast,
        )
    )
    for name, kind, parent, child, axis in (
        ("base_x", "prismatic", "odom", "carriage_x", (1, 0, 0)),
        ("base_y", "prismatic", "carriage_x", "carriage_y", (0, 1, 0)),
        ("base_yaw", "revolute", "carriage_y", "chassis", (0, 0, 1)),
    ):
        limit = 1.0 if kind == "revolute" else 0.5
        lower, upper = (-np.pi, np.pi) if kind == "revolute" else (-10.0, 10.0)
        body.append(
            sdf.joint(
                name,
                kind,
                parent,
                child,
                axis,
                sdf.JointLimits(lower, upper, limit, 400.0),
                np.eye(4),
                5.0,
            )
        )
    body.append(sdf.frame("arm_mount", "chassis", sdf.translation([0.1, 0, size[2] + 0.03])))
    body.append(
        sdf.frame("camera_mount", "chassis", sdf.translation([-0.22, 0.2, size[2] + 0.03 + 1.2]))
    )
    return sdf.model("omni_base", "".join(body), "POLAR's omnidirectional mobile base.")


def kinect_sdf() -> str:
    """A Kinect-like RGB-D camera body. The model frame is the body's centre, x out of its face;
    the frame `optical` has z out of the face, x to the image's right and y down (Drake's camera
    convention), for a `CameraConfig` X_PB."""
    size = (0.06, 0.28, 0.04)
    R_KO = np.column_stack([[0, -1, 0], [0, 0, -1], [1, 0, 0]]).astype(float)
    body = sdf.link(
        "kinect",
        None,
        sdf.Inertia(0.5, np.zeros(3), sdf.solid_box_inertia(0.5, size)),
        sdf.visual_and_collision("kinect", np.eye(4), sdf.box(size), (0.1, 0.1, 0.1, 1.0)),
    )
    body += sdf.frame("optical", "kinect", sdf.translation([size[0] / 2, 0, 0], R_KO))
    return sdf.model("kinect", body, "A Kinect-like RGB-D camera body.")


def generated_models() -> dict[str, str]:
    """Returns {file name: SDFormat text} for every robot model."""
    files = {f"{name}.sdf": arm_sdf(spec) for name, spec in ARMS.items()}
    files["parallel_gripper.sdf"] = parallel_gripper_sdf()
    files["barrett_hand.sdf"] = barrett_hand_sdf()
    files["omni_base.sdf"] = omni_base_sdf()
    files["kinect.sdf"] = kinect_sdf()
    return files


def write_robot_models(out_dir: Path = MODELS_DIR) -> list[Path]:
    """Writes every robot model into `out_dir`; returns the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in generated_models().items():
        path = out_dir / name
        path.write_text(text)
        written.append(path)
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=MODELS_DIR)
    args = parser.parse_args()
    for path in write_robot_models(args.out):
        print(path)


if __name__ == "__main__":
    main()
