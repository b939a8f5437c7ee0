"""Drake models from the meshes users bring (.obj, .stl, .ply): one rigid body whose mass comes
from the mesh's volume at a density, whose inertia is the solid mesh's, whose visual is the mesh
and whose collision geometry is the mesh's convex decomposition by CoACD (Wei et al. 2022), one
convex piece per `<collision>` (declared convex, so Drake uses the pieces' hulls for contact).

The model is written once per (mesh contents, density, threshold) into a cache folder and reused.
Lengths are taken to be metres; the model frame is the mesh's frame. The body is named `body`,
like the library's objects.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from station.generators import sdf

_LOG = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".stl", ".ply")
DEFAULT_DENSITY_KG_PER_M3 = 800.0


class MeshModelError(ValueError):
    """A mesh that cannot become a model; the message names the file and what was expected."""


@dataclass(frozen=True)
class MeshModel:
    """A model made from a mesh."""

    sdf_path: Path  # The SDFormat file.
    name: str  # Its model name.
    mass_kg: float
    num_convex_pieces: int


def IsMeshFile(path: str | Path) -> bool:
    """Whether `path` names a mesh: .obj and .stl always, .ply when it has faces."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".obj", ".stl"):
        return True
    if suffix != ".ply" or not path.exists():
        return False
    return _ply_face_count(path) > 0


def _ply_face_count(path: Path) -> int:
    with open(path, "rb") as f:
        for _ in range(200):
            line = f.readline()
            if not line or line.strip() == b"end_header":
                break
            parts = line.split()
            if len(parts) == 3 and parts[0] == b"element" and parts[1] == b"face":
                return int(parts[2])
    return 0


def _load(path: Path):
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as e:  # trimesh raises many types for bad files.
        raise MeshModelError(f"{path}: cannot read it as a mesh ({e})") from e
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshModelError(f"{path}: expected a triangle mesh with faces, found none")
    if not mesh.is_watertight:
        raise MeshModelError(
            f"{path}: the mesh is not watertight, so its volume (hence its mass and inertia) is "
            "undefined; close its holes (e.g. trimesh.repair.fill_holes) or give an SDFormat model"
        )
    if mesh.volume <= 0:
        mesh.invert()  # Inward-facing normals.
    if not mesh.volume > 1e-9:
        raise MeshModelError(f"{path}: expected a solid with positive volume, got {mesh.volume}")
    return mesh


def _model_name(path: Path) -> str:
    name = "".join(c if c.isalnum() else "_" for c in path.stem)
    return name if name and not name[0].isdigit() else f"mesh_{name}"


def MakeMeshModel(
    path: str | Path,
    cache_dir: str | Path,
    *,
    density_kg_per_m3: float = DEFAULT_DENSITY_KG_PER_M3,
    coacd_threshold: float = 0.08,
    max_convex_hulls: int = 16,
    seed: int = 0,
    rgba: sdf.Rgba = (0.7, 0.7, 0.72, 1.0),
) -> MeshModel:
    """Builds (or reuses from `cache_dir`) the Drake model of the mesh at `path`. Raises
    MeshModelError naming the file when it is missing, unreadable, not watertight or empty."""
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise MeshModelError(f"{path}: no such mesh file")
    if not density_kg_per_m3 > 0:
        raise MeshModelError(f"density must be positive, got {density_kg_per_m3} kg/m^3")
    key = hashlib.sha256(
        path.read_bytes()
        + f"{density_kg_per_m3}:{coacd_threshold}:{max_convex_hulls}:{seed}".encode()
    ).hexdigest()[:16]
    name = _model_name(path)
    out_dir = Path(cache_dir) / f"{name}-{key}"
    sdf_path = out_dir / f"{name}.sdf"
    mesh = _load(path)
    mass = float(mesh.volume * density_kg_per_m3)
    if sdf_path.exists():
        pieces = len(list(out_dir.glob("convex_*.obj")))
        return MeshModel(sdf_path, name, mass, pieces)
    out_dir.mkdir(parents=True, exist_ok=True)
    pieces = _ConvexPieces(mesh, coacd_threshold, max_convex_hulls, seed)
    visual_file = out_dir / "visual.obj"
    mesh.export(visual_file)
    collisions = []
    for k, (vertices, faces) in enumerate(pieces):
        trimesh.Trimesh(vertices, faces).export(out_dir / f"convex_{k:03d}.obj")
        collisions.append(
            f'<collision name="convex_{k:03d}"><geometry><mesh>'
            f"<uri>convex_{k:03d}.obj</uri><drake:declare_convex/></mesh></geometry>"
            f"{sdf.proximity_properties()}</collision>"
        )
    inertia = sdf.Inertia(
        mass=mass,
        com=np.asarray(mesh.center_mass, dtype=float),
        I_com=np.asarray(mesh.moment_inertia, dtype=float) * density_kg_per_m3,
    )
    visual = (
        f'<visual name="visual"><geometry><mesh><uri>visual.obj</uri></mesh></geometry>'
        f"{sdf.material(rgba)}</visual>"
    )
    body = sdf.link("body", None, inertia, visual + "".join(collisions))
    comment = (
        f"Made from {path.name} by station/generators/mesh_models.py: mass {mass:.4g} kg at "
        f"{density_kg_per_m3:g} kg/m^3, {len(pieces)} convex pieces (CoACD)."
    )
    tmp = sdf_path.with_suffix(".tmp")
    tmp.write_text(sdf.model(name, body, comment))
    tmp.replace(sdf_path)  # Written last and atomically: a complete folder is a valid cache.
    return MeshModel(sdf_path, name, mass, len(pieces))


def _ConvexPieces(mesh, threshold: float, max_convex_hulls: int, seed: int):
    """The mesh's convex pieces (vertices, faces) by CoACD; its hull when the mesh is convex."""
    if mesh.is_convex:
        return [(mesh.vertices, mesh.faces)]
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
        threshold=threshold,
        max_convex_hull=max_convex_hulls,
        seed=seed,
    )
    return [(np.asarray(v), np.asarray(f)) for v, f in parts]
