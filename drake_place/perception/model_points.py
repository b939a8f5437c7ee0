"""Surface points of a Drake model's geometry: ICP targets and ground truth for coverage.

A body's perception geometries (what the renderer draws) are sampled uniformly by area at a
given spacing, with exact outward normals for primitives (box, cylinder, sphere, capsule) and
face normals for meshes (through trimesh). Points of one shape that lie inside (or on) another
shape of the same body are internal faces no camera can see, and are removed: a cup built of a
base and wall boxes has only its outer and inner skin. Sampling a surface needs no closed mesh;
only that inside test does, so a mesh with holes (users' scans) has no inside and hides nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    Convex,
    Cylinder,
    Ellipsoid,
    Mesh,
    Role,
    SceneGraphInspector,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import cKDTree

from drake_place.cloud import Cloud
from station.parsing import MakeParser

# Points within this distance (m) of another shape of the same body count as inside it.
_INSIDE_MARGIN_M = 2e-4


class ModelGeometryError(ValueError):
    """A model whose geometry cannot be sampled; the message names the model."""


def SampleModelSurface(
    url: str, spacing_m: float = 0.002, seed: int = 0, package_xmls: Sequence[Path] = ()
) -> Cloud:
    """Surface samples (with outward normals) of the single-body model at `url`, in its body
    frame (for our objects, the model frame O). About one point per `spacing_m`^2 of area."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = MakeParser(plant, package_xmls)
    try:
        (model,) = parser.AddModels(url=url) if "://" in url else parser.AddModels(file_name=url)
    except Exception as e:
        message = " ".join(str(e).split())[:300]
        raise ModelGeometryError(f"{url}: cannot be parsed ({message})") from e
    plant.Finalize()
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(model)]
    if len(bodies) != 1:
        raise ModelGeometryError(f"{url}: expected one body, found {len(bodies)}")
    frame_id = plant.GetBodyFrameIdOrThrow(bodies[0].index())
    return SampleFrameSurface(scene_graph.model_inspector(), frame_id, spacing_m, seed, url)


def SampleFrameSurface(
    inspector: SceneGraphInspector,
    frame_id,
    spacing_m: float = 0.002,
    seed: int = 0,
    what: str = "model",
    role: Role = Role.kPerception,
) -> Cloud:
    """Surface samples of every geometry of `role` attached to SceneGraph frame `frame_id`,
    expressed in that frame, without the faces hidden inside other geometries of the frame."""
    rng = np.random.default_rng(seed)
    shapes = []
    for geometry_id in inspector.GetGeometries(frame_id, role):
        shapes.append((inspector.GetShape(geometry_id), inspector.GetPoseInFrame(geometry_id)))
    if not shapes:
        raise ModelGeometryError(f"{what}: has no geometry to sample")
    points, normals = [], []
    for i, (shape, X_FG) in enumerate(shapes):
        p_G, n_G = _sample_shape(shape, spacing_m, rng, what)
        p_F = X_FG.multiply(p_G.T).T
        n_F = n_G @ X_FG.rotation().matrix().T
        keep = np.ones(len(p_F), dtype=bool)
        for j, (other, X_FH) in enumerate(shapes):
            if j != i:
                p_H = X_FH.inverse().multiply(p_F.T).T
                keep &= ~_inside(other, p_H, _INSIDE_MARGIN_M)
        points.append(p_F[keep])
        normals.append(n_F[keep])
    return Cloud(xyz=np.concatenate(points), normals=np.concatenate(normals))


def _count(area_m2: float, spacing_m: float) -> int:
    return max(1, int(np.ceil(area_m2 / spacing_m**2)))


def _sample_shape(shape, spacing_m: float, rng: np.random.Generator, what: str):
    """Points and outward unit normals on the surface of `shape`, in its frame G."""
    if isinstance(shape, Box):
        return _sample_box(np.array([shape.width(), shape.depth(), shape.height()]), spacing_m, rng)
    if isinstance(shape, Cylinder):
        return _sample_cylinder(shape.radius(), shape.length(), spacing_m, rng)
    if isinstance(shape, Sphere):
        return _sample_sphere(shape.radius(), spacing_m, rng)
    if isinstance(shape, Capsule):
        return _sample_capsule(shape.radius(), shape.length(), spacing_m, rng)
    if isinstance(shape, (Mesh, Convex, Ellipsoid)):
        return _sample_mesh(_to_trimesh(shape, what), spacing_m, rng)
    raise ModelGeometryError(f"{what}: cannot sample a {type(shape).__name__}")


def _sample_box(size: np.ndarray, spacing_m: float, rng: np.random.Generator):
    half = size / 2
    points, normals = [], []
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        for sign in (-1.0, 1.0):
            n = _count(size[a] * size[b], spacing_m)
            p = (rng.random((n, 3)) * 2 - 1) * half
            p[:, axis] = sign * half[axis]
            normal = np.zeros((n, 3))
            normal[:, axis] = sign
            points.append(p)
            normals.append(normal)
    return np.concatenate(points), np.concatenate(normals)


def _sample_disc(radius: float, z: float, sign: float, spacing_m, rng):
    n = _count(np.pi * radius**2, spacing_m)
    r = radius * np.sqrt(rng.random(n))
    phi = 2 * np.pi * rng.random(n)
    p = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.full(n, z)])
    return p, np.tile([0.0, 0.0, sign], (n, 1))


def _sample_cylinder(radius: float, length: float, spacing_m, rng):
    n = _count(2 * np.pi * radius * length, spacing_m)
    phi = 2 * np.pi * rng.random(n)
    side_n = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(n)])
    side_p = side_n * radius
    side_p[:, 2] = (rng.random(n) - 0.5) * length
    top = _sample_disc(radius, length / 2, 1.0, spacing_m, rng)
    bottom = _sample_disc(radius, -length / 2, -1.0, spacing_m, rng)
    return (
        np.concatenate([side_p, top[0], bottom[0]]),
        np.concatenate([side_n, top[1], bottom[1]]),
    )


def _sample_sphere(radius: float, spacing_m, rng, centre_z: float = 0.0, hemisphere: int = 0):
    n = _count(4 * np.pi * radius**2 / (2 if hemisphere else 1), spacing_m)
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    if hemisphere:
        d[:, 2] = hemisphere * np.abs(d[:, 2])
    p = d * radius
    p[:, 2] += centre_z
    return p, d


def _sample_capsule(radius: float, length: float, spacing_m, rng):
    n = _count(2 * np.pi * radius * length, spacing_m)
    phi = 2 * np.pi * rng.random(n)
    side_n = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(n)])
    side_p = side_n * radius
    side_p[:, 2] = (rng.random(n) - 0.5) * length
    top = _sample_sphere(radius, spacing_m, rng, length / 2, 1)
    bottom = _sample_sphere(radius, spacing_m, rng, -length / 2, -1)
    return (
        np.concatenate([side_p, top[0], bottom[0]]),
        np.concatenate([side_n, top[1], bottom[1]]),
    )


def _to_trimesh(shape, what: str):
    import trimesh

    if isinstance(shape, Ellipsoid):
        mesh = trimesh.creation.icosphere(subdivisions=4)
        mesh.apply_scale([shape.a(), shape.b(), shape.c()])
        return mesh
    path = shape.source().path()
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as e:
        raise ModelGeometryError(f"{what}: cannot read mesh {path} ({e})") from e
    mesh.apply_scale(np.asarray(shape.scale3()))
    return mesh.convex_hull if isinstance(shape, Convex) else mesh


def _sample_mesh(mesh, spacing_m: float, rng: np.random.Generator):
    areas = mesh.area_faces
    n = _count(float(areas.sum()), spacing_m)
    faces = rng.choice(len(areas), size=n, p=areas / areas.sum())
    r1, r2 = rng.random(n), rng.random(n)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    v = mesh.vertices[mesh.faces[faces]]
    p = v[:, 0] + r1[:, None] * (v[:, 1] - v[:, 0]) + r2[:, None] * (v[:, 2] - v[:, 0])
    return p, np.asarray(mesh.face_normals[faces])


def _inside(shape, p_G: np.ndarray, margin_m: float) -> np.ndarray:
    """Whether each point (in the shape's frame G) is inside the shape grown by `margin_m`."""
    if isinstance(shape, Box):
        half = np.array([shape.width(), shape.depth(), shape.height()]) / 2 + margin_m
        return np.all(np.abs(p_G) <= half, axis=1)
    if isinstance(shape, Cylinder):
        r = np.linalg.norm(p_G[:, :2], axis=1)
        return (r <= shape.radius() + margin_m) & (
            np.abs(p_G[:, 2]) <= shape.length() / 2 + margin_m
        )
    if isinstance(shape, Sphere):
        return np.linalg.norm(p_G, axis=1) <= shape.radius() + margin_m
    if isinstance(shape, Capsule):
        z = np.clip(p_G[:, 2], -shape.length() / 2, shape.length() / 2)
        axis_point = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
        return np.linalg.norm(p_G - axis_point, axis=1) <= shape.radius() + margin_m
    mesh = _to_trimesh(shape, "mesh")
    if not mesh.is_watertight:  # Open: no inside to hide points in.
        return np.zeros(len(p_G), dtype=bool)
    return mesh.contains(p_G)


def SurfaceDistances(points: np.ndarray, surface: Cloud) -> np.ndarray:
    """Distance (m) from each point to the nearest surface sample: the distance to the surface,
    overestimated by at most about the sampling spacing."""
    if len(points) == 0:
        return np.zeros(0)
    distances, _ = cKDTree(surface.xyz).query(np.asarray(points), k=1)
    return distances


def SurfaceCoverage(
    points: np.ndarray, surface: Cloud, tolerance_m: float = 0.005, mask: np.ndarray | None = None
) -> float:
    """The fraction of the surface samples (those in `mask`, if given) that have one of
    `points` within `tolerance_m`."""
    samples = surface.xyz if mask is None else surface.xyz[mask]
    if len(samples) == 0:
        return 0.0
    if len(points) == 0:
        return 0.0
    distances, _ = cKDTree(np.asarray(points)).query(samples, k=1)
    return float(np.mean(distances <= tolerance_m))


def UpperSurfaceMask(normals_W: np.ndarray, max_down_cos: float = 0.5) -> np.ndarray:
    """Surface samples that do not face down: the part a camera above and around an object
    resting on a support can see (outward normal n_W with n_W . (-z) < `max_down_cos`)."""
    return -np.asarray(normals_W)[:, 2] < max_down_cos


def Transformed(surface: Cloud, X_WB: RigidTransform) -> Cloud:
    """The surface samples (in body frame B) expressed in W."""
    return surface.transformed(X_WB.GetAsMatrix4())


def SampleInstanceSurfaces(
    plant, inspector: SceneGraphInspector, names: Sequence[str], spacing_m: float = 0.003, seed=0
) -> dict[str, Cloud]:
    """Surface samples in W of every body of each named model instance of a finalised `plant`
    (with its SceneGraph's `inspector`), at the plant's default poses; one cloud per instance."""
    context = plant.CreateDefaultContext()
    out = {}
    for name in names:
        model = plant.GetModelInstanceByName(name)
        parts = []
        for index in plant.GetBodyIndices(model):
            body = plant.get_body(index)
            frame_id = plant.GetBodyFrameIdOrThrow(index)
            if not inspector.GetGeometries(frame_id, Role.kPerception):
                continue
            surface = SampleFrameSurface(inspector, frame_id, spacing_m, seed, f"{name}")
            parts.append(Transformed(surface, body.EvalPoseInWorld(context)))
        out[name] = Cloud(
            xyz=np.concatenate([p.xyz for p in parts]) if parts else np.zeros((0, 3)),
            normals=np.concatenate([p.normals for p in parts]) if parts else np.zeros((0, 3)),
        )
    return out


def ModelLibrary(
    files: dict[str, str], spacing_m: float = 0.003, seed: int = 0, package_xmls=()
) -> dict[str, Cloud]:
    """Surface samples (model frame, with normals) of each named single-body model file: the
    known-object library `registration.RegisterToLibrary` matches against."""
    return {
        name: SampleModelSurface(url, spacing_m, seed, package_xmls) for name, url in files.items()
    }
