"""Small helpers that write SDFormat 1.9 text: poses, inertias, primitive geometry, links, joints.

Every model generator in `station/` (arms, hands, areas, objects) writes its files through these,
so the generated models share one shape. Lengths in m, masses in kg, angles in rad.
"""

from __future__ import annotations

import xml.dom.minidom
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Rgba = tuple[float, float, float, float]


def fmt(x: float) -> str:
    """Formats a number compactly and deterministically (so generated files diff cleanly)."""
    value = float(x)
    if abs(value) < 1e-12:
        value = 0.0
    return f"{value:.9g}"


def rotation_to_rpy(R: np.ndarray) -> np.ndarray:
    """Returns SDFormat's roll-pitch-yaw (extrinsic X-Y-Z, R = Rz(y) Ry(p) Rx(r)) of R."""
    R = np.asarray(R, dtype=float)
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    if abs(np.cos(pitch)) > 1e-9:
        roll = np.arctan2(R[2, 1], R[2, 2])
        yaw = np.arctan2(R[1, 0], R[0, 0])
    else:  # Gimbal lock: put everything in yaw.
        roll = 0.0
        yaw = np.arctan2(-R[0, 1], R[1, 1])
    return np.array([roll, pitch, yaw])


def pose(X: np.ndarray | None = None, relative_to: str | None = None) -> str:
    """Returns a <pose> element for the 4x4 transform X (identity when None)."""
    X = np.eye(4) if X is None else np.asarray(X, dtype=float)
    values = [*X[:3, 3], *rotation_to_rpy(X[:3, :3])]
    attribute = f' relative_to="{relative_to}"' if relative_to else ""
    return f"<pose{attribute}>{' '.join(fmt(v) for v in values)}</pose>"


def translation(p: Sequence[float], R: np.ndarray | None = None) -> np.ndarray:
    """Returns the 4x4 transform with translation p and rotation R (identity when None)."""
    X = np.eye(4)
    X[:3, 3] = p
    if R is not None:
        X[:3, :3] = R
    return X


def rotation_z_to(direction: Sequence[float]) -> np.ndarray:
    """Returns a rotation whose z axis points along `direction` (any non-zero vector)."""
    z = np.asarray(direction, dtype=float)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


@dataclass(frozen=True)
class Inertia:
    """Mass (kg), centre of mass p_LoLcm in the link frame (m), and rotational inertia about the
    centre of mass, expressed in the link frame (kg m^2)."""

    mass: float
    com: np.ndarray
    I_com: np.ndarray

    def to_sdf(self) -> str:
        I = self.I_com
        return (
            "<inertial>"
            f"{pose(translation(self.com))}"
            f"<mass>{fmt(self.mass)}</mass>"
            "<inertia>"
            f"<ixx>{fmt(I[0, 0])}</ixx><ixy>{fmt(I[0, 1])}</ixy><ixz>{fmt(I[0, 2])}</ixz>"
            f"<iyy>{fmt(I[1, 1])}</iyy><iyz>{fmt(I[1, 2])}</iyz><izz>{fmt(I[2, 2])}</izz>"
            "</inertia>"
            "</inertial>"
        )


def solid_cylinder_inertia(mass: float, radius: float, length: float) -> np.ndarray:
    """Rotational inertia of a solid cylinder about its centre, axis along z (kg m^2)."""
    ixx = mass * (3 * radius**2 + length**2) / 12.0
    return np.diag([ixx, ixx, 0.5 * mass * radius**2])


def solid_box_inertia(mass: float, size: Sequence[float]) -> np.ndarray:
    """Rotational inertia of a solid box about its centre (kg m^2)."""
    x, y, z = size
    return mass / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])


def combine_inertias(parts: Sequence[tuple[float, np.ndarray, np.ndarray]]) -> Inertia:
    """Combines parts (mass, p_LoPcm, I_Pcm expressed in L) into one Inertia about the total
    centre of mass (parallel-axis theorem)."""
    total = sum(m for m, _, _ in parts)
    if total <= 0:
        raise ValueError("combine_inertias needs a positive total mass")
    com = sum(m * np.asarray(p, dtype=float) for m, p, _ in parts) / total
    I = np.zeros((3, 3))
    for m, p, I_part in parts:
        r = np.asarray(p, dtype=float) - com
        I += I_part + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return Inertia(mass=total, com=com, I_com=I)


def material(rgba: Rgba) -> str:
    values = " ".join(fmt(c) for c in rgba)
    return f"<material><diffuse>{values}</diffuse><ambient>{values}</ambient></material>"


def capsule(radius: float, length: float) -> str:
    return f"<capsule><radius>{fmt(radius)}</radius><length>{fmt(length)}</length></capsule>"


def cylinder(radius: float, length: float) -> str:
    return f"<cylinder><radius>{fmt(radius)}</radius><length>{fmt(length)}</length></cylinder>"


def box(size: Sequence[float]) -> str:
    return f"<box><size>{' '.join(fmt(s) for s in size)}</size></box>"


def sphere(radius: float) -> str:
    return f"<sphere><radius>{fmt(radius)}</radius></sphere>"


def proximity_properties(
    mu: float = 0.6,
    dissipation_s_per_m: float = 5.0,
    point_stiffness_N_per_m: float = 3e4,
    hydroelastic: str = "",
    hydroelastic_modulus_Pa: float = 1e6,
    resolution_hint_m: float = 0.005,
) -> str:
    """Drake contact properties for point contact: Coulomb friction mu, Hunt-Crossley
    dissipation (s/m) and contact stiffness (N/m).

    No hydroelastic tags: SceneGraph builds a hydroelastic mesh for every tagged geometry when it
    is registered, whatever the plant's contact model, which made a 50-object scene take seconds
    to build. A scenario that wants hydroelastic contact sets `scene_graph_config` instead
    (compliance for every geometry). `hydroelastic` "compliant" (with `hydroelastic_modulus_Pa`)
    or "rigid" tags one geometry only, for a model that needs contact patches in a few places
    (used with the plant's hydroelastic_with_fallback, under which untagged geometries keep point
    contact); no generated model uses it now (compliant finger pads on rigid plates were tried and
    did not hold a plate's rim)."""
    if hydroelastic not in ("", "rigid", "compliant"):
        raise ValueError(f"hydroelastic must be '', 'rigid' or 'compliant', not {hydroelastic!r}")
    tags = {
        "hunt_crossley_dissipation": dissipation_s_per_m,
        "mu_dynamic": mu,
        "mu_static": mu,
        "point_contact_stiffness": point_stiffness_N_per_m,
    }
    if hydroelastic == "compliant":
        tags["hydroelastic_modulus"] = hydroelastic_modulus_Pa
    if hydroelastic:
        tags["mesh_resolution_hint"] = resolution_hint_m
    text = "".join(f"<drake:{tag}>{fmt(value)}</drake:{tag}>" for tag, value in tags.items())
    if hydroelastic:
        text = f"<drake:{hydroelastic}_hydroelastic/>" + text
    return f"<drake:proximity_properties>{text}</drake:proximity_properties>"


def visual_and_collision(
    name: str,
    X_LG: np.ndarray,
    geometry: str,
    rgba: Rgba,
    collide: bool = True,
    proximity: str = "",
) -> str:
    """Returns a <visual> (and, when `collide`, a matching <collision> with the given
    `proximity_properties`) for one geometry G."""
    text = (
        f'<visual name="{name}_visual">{pose(X_LG)}<geometry>{geometry}</geometry>'
        f"{material(rgba)}</visual>"
    )
    if collide:
        text += f'<collision name="{name}_collision">{pose(X_LG)}<geometry>{geometry}</geometry>'
        text += f"{proximity}</collision>"
    return text


def link(name: str, X_ML: np.ndarray | None, inertia: Inertia | None, body: str) -> str:
    """Returns a <link> at pose X_ML in the model frame M, with an optional inertial."""
    inertial = inertia.to_sdf() if inertia is not None else ""
    return f'<link name="{name}">{pose(X_ML)}{inertial}{body}</link>'


@dataclass(frozen=True)
class JointLimits:
    lower: float
    upper: float
    velocity: float
    effort: float


def joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    axis: Sequence[float],
    limits: JointLimits | None,
    X_PJ: np.ndarray | None = None,
    damping: float = 0.0,
) -> str:
    """Returns a <joint>. Its frame J is placed at X_PJ relative to the parent link P (the axis is
    expressed in J); with X_PJ None it sits at the child's origin, SDFormat's default."""
    joint_pose = pose(X_PJ, relative_to=parent) if X_PJ is not None else ""
    limit = ""
    if limits is not None:
        limit = (
            f"<limit><lower>{fmt(limits.lower)}</lower><upper>{fmt(limits.upper)}</upper>"
            f"<velocity>{fmt(limits.velocity)}</velocity><effort>{fmt(limits.effort)}</effort>"
            "</limit>"
        )
    xyz = " ".join(fmt(a) for a in axis)
    dynamics = f"<dynamics><damping>{fmt(damping)}</damping></dynamics>" if damping else ""
    return (
        f'<joint name="{name}" type="{kind}">{joint_pose}<parent>{parent}</parent>'
        f"<child>{child}</child><axis><xyz>{xyz}</xyz>{limit}{dynamics}</axis></joint>"
    )


def frame(name: str, attached_to: str, X_AF: np.ndarray) -> str:
    """Returns a <frame> F fixed to frame A at X_AF."""
    return f'<frame name="{name}" attached_to="{attached_to}">{pose(X_AF)}</frame>'


def model(name: str, body: str, comment: str = "", static: bool = False) -> str:
    """Returns a whole SDFormat document holding one model."""
    header = '<?xml version="1.0"?>\n'
    if comment:
        header += f"<!-- {comment} -->\n"
    static_tag = "<static>true</static>" if static else ""
    text = (
        '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">'
        f'<model name="{name}">{static_tag}{body}</model></sdf>'
    )
    return header + pretty(text) + "\n"


def pretty(xml_text: str) -> str:
    """Indents XML text for people to read."""
    dom = xml.dom.minidom.parseString(xml_text)
    lines = dom.toprettyxml(indent="  ").splitlines()
    return "\n".join(line for line in lines[1:] if line.strip())
