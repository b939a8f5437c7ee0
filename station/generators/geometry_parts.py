"""Rigid parts from primitives, for composing area and object models.

A `Part` is one primitive (box, cylinder, capsule, sphere) at a pose X_LG in its link L, with its
volume and unit-mass inertia, so that a model's mass and inertia follow from volume x density and
its bounding box from the parts. Concave shapes (bowls, cups, racks, hooks) are unions of convex
parts, so their collision geometry stays concave. Lengths in m.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from station.generators import sdf


@dataclass(frozen=True)
class Part:
    name: str
    X_LG: np.ndarray  # 4x4 pose of the geometry frame G in the link frame L.
    geometry: str  # SDFormat <geometry> content.
    volume_m3: float
    I_unit: np.ndarray  # Rotational inertia per kg about G's origin, expressed in G.
    half_extent: np.ndarray  # Half sizes of the primitive's box in G (for bounding boxes).
    # Whether the part can rest flat on a face (gets point-contact support spheres); False for
    # the slanted thin walls of cups, bowls and plate rims.
    rests_flat: bool = True


def box(name: str, p: Sequence[float], size: Sequence[float], R: np.ndarray | None = None) -> Part:
    size = np.asarray(size, dtype=float)
    return Part(
        name,
        sdf.translation(p, R),
        sdf.box(size),
        float(np.prod(size)),
        sdf.solid_box_inertia(1.0, size),
        size / 2,
    )


def cylinder(
    name: str, p: Sequence[float], radius: float, length: float, R: np.ndarray | None = None
) -> Part:
    return Part(
        name,
        sdf.translation(p, R),
        sdf.cylinder(radius, length),
        float(np.pi * radius**2 * length),
        sdf.solid_cylinder_inertia(1.0, radius, length),
        np.array([radius, radius, length / 2]),
    )


def capsule_between(name: str, p0: Sequence[float], p1: Sequence[float], radius: float) -> Part:
    """A capsule whose axis runs from p0 to p1 (in the link frame)."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    length = float(np.linalg.norm(p1 - p0))
    R = sdf.rotation_z_to(p1 - p0)
    volume = np.pi * radius**2 * length + 4.0 / 3.0 * np.pi * radius**3
    return Part(
        name,
        sdf.translation((p0 + p1) / 2, R),
        sdf.capsule(radius, length),
        float(volume),
        sdf.solid_cylinder_inertia(1.0, radius, length + 2 * radius),
        np.array([radius, radius, length / 2 + radius]),
    )


def sphere(name: str, p: Sequence[float], radius: float) -> Part:
    return Part(
        name,
        sdf.translation(p),
        sdf.sphere(radius),
        float(4.0 / 3.0 * np.pi * radius**3),
        np.eye(3) * 0.4 * radius**2,
        np.array([radius, radius, radius]),
    )


def rotation_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_y(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def frustum_wall(
    name: str,
    r_bottom: float,
    r_top: float,
    z_bottom: float,
    z_top: float,
    wall: float,
    segments: int = 12,
    centre: Sequence[float] = (0.0, 0.0),
) -> list[Part]:
    """The side wall of an open cup, bowl or cone: `segments` flat boxes around the z axis,
    tilted to run from radius r_bottom at z_bottom to r_top at z_top (outer radii)."""
    parts = []
    dr, dz = r_top - r_bottom, z_top - z_bottom
    slant = float(np.hypot(dr, dz))
    tilt = np.arctan2(dr, dz)  # Outwards lean of the wall from vertical.
    r_mid = (r_bottom + r_top) / 2 - wall / 2 * np.cos(tilt)
    chord = 2 * max(r_bottom, r_top) * np.tan(np.pi / segments) + wall
    for k in range(segments):
        theta = 2 * np.pi * k / segments
        R = rotation_z(theta) @ rotation_y(tilt)
        p = [
            centre[0] + r_mid * np.cos(theta),
            centre[1] + r_mid * np.sin(theta),
            (z_bottom + z_top) / 2,
        ]
        wall_part = box(f"{name}{k}", p, (wall, chord, slant), R)
        parts.append(dataclasses.replace(wall_part, rests_flat=False))
    return parts


def arc(
    name: str,
    centre: Sequence[float],
    radius: float,
    angle_start: float,
    angle_end: float,
    tube_radius: float,
    segments: int,
    plane: str = "xz",
) -> list[Part]:
    """Capsules along a circular arc in the given plane ('xz' or 'yz' or 'xy') through `centre`;
    angles in rad from the plane's first axis towards its second."""
    axes = {"xz": (0, 2), "yz": (1, 2), "xy": (0, 1)}[plane]
    centre = np.asarray(centre, dtype=float)
    angles = np.linspace(angle_start, angle_end, segments + 1)
    points = []
    for a in angles:
        p = centre.copy()
        p[axes[0]] += radius * np.cos(a)
        p[axes[1]] += radius * np.sin(a)
        points.append(p)
    return [
        capsule_between(f"{name}{k}", points[k], points[k + 1], tube_radius)
        for k in range(segments)
    ]


def bounding_box(parts: Iterable[Part]) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned bounding box (min, max) of the parts in their link frame."""
    corners = []
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    for part in parts:
        local = signs * part.half_extent
        corners.append(local @ part.X_LG[:3, :3].T + part.X_LG[:3, 3])
    stacked = np.vstack(corners)
    return stacked.min(axis=0), stacked.max(axis=0)


def inertia_of(parts: Sequence[Part], density_kg_m3: float) -> sdf.Inertia:
    """Mass and inertia of the parts at a uniform density (overlaps counted twice: they are
    small where parts meet)."""
    pieces = []
    for part in parts:
        mass = density_kg_m3 * part.volume_m3
        R = part.X_LG[:3, :3]
        pieces.append((mass, part.X_LG[:3, 3], mass * (R @ part.I_unit @ R.T)))
    return sdf.combine_inertias(pieces)


def contact_sphere_centres(part: Part, radius: float) -> np.ndarray:
    """Centres (in the link frame) of small spheres just inside a box's 8 corners or a
    cylinder's two rims (8 points each); none for other primitives.

    Under Drake's point contact model a box or cylinder resting flat on a box reports a single
    contact point (FCL), so it rocks and sinks; spheres at its corners give it a stable support
    polygon, the manipulation course's remedy. They touch the part's faces from inside."""
    h = np.maximum(part.half_extent - radius, 0.0)
    if not part.rests_flat:
        return np.zeros((0, 3))
    if part.geometry.startswith("<box>"):
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    elif part.geometry.startswith("<cylinder>"):
        angles = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        ring = np.column_stack([np.cos(angles) * h[0], np.sin(angles) * h[1]])
        local = np.vstack([np.column_stack([ring, np.full(8, z)]) for z in (-h[2], h[2])])
    else:
        return np.zeros((0, 3))
    return local @ part.X_LG[:3, :3].T + part.X_LG[:3, 3]


def link_body(
    parts: Sequence[Part], rgba: sdf.Rgba, proximity: str, contact_spheres: bool = False
) -> str:
    """The <visual>/<collision> pairs of the parts, one colour; with `contact_spheres`, also
    collision-only spheres (radius 1 mm) at the corners of boxes and rims of cylinders."""
    text = "".join(
        sdf.visual_and_collision(p.name, p.X_LG, p.geometry, rgba, proximity=proximity)
        for p in parts
    )
    if contact_spheres:
        radius = 0.001
        for p in parts:
            for k, centre in enumerate(contact_sphere_centres(p, radius)):
                text += (
                    f'<collision name="{p.name}_contact{k}">{sdf.pose(sdf.translation(centre))}'
                    f"<geometry>{sdf.sphere(radius)}</geometry>{proximity}</collision>"
                )
    return text
