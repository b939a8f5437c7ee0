"""Drake models from the meshes users bring (.obj, .stl, .ply): one rigid body whose visual is
the mesh and whose collision geometry is the mesh's convex decomposition by CoACD (Wei et al.
2022), one convex piece per `<collision>` (declared convex, so Drake uses the pieces' hulls for
contact).

Mass and inertia are those of a solid at a density (or scaled to a given mass):
- of the mesh itself, when it is closed (watertight, consistently wound, with volume);
- else, as meshes people download or scan rarely are closed (holes, open seams), of its CoACD
  convex pieces, which are closed and are the body Drake simulates; CoACD cuts the mesh (made
  manifold first, an open surface thickened into a thin shell) by planes, so the pieces hardly
  overlap and the sum of their volumes stands for the volume of their union;
- else of its convex hull: when CoACD fails, or its pieces' volumes add up to more than the
  hull's (they overlap), or the mesh is convex.
A one-line warning names the file, which of these was used, the volume and the mass. A mesh
whose convex hull has no volume (a flat sheet, a line) is refused.

The convex pieces are written once per (mesh contents, CoACD settings) into a cache folder, and
one model file per density or mass beside them; both are reused. Lengths are taken to be metres;
the model frame is the mesh's frame. The body is named `body`, like the library's objects.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from station.generators import sdf

_LOG = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".stl", ".ply")
DEFAULT_DENSITY_KG_PER_M3 = 800.0
# Volumes (m^3) at or below this count as none: a flat sheet's hull, a degenerate solid.
MIN_VOLUME_M3 = 1e-9

# Where the mass properties came from (MassProperties.source).
FROM_MESH = "mesh"
FROM_CONVEX_PIECES = "convex pieces"
FROM_CONVEX_HULL = "convex hull"


class MeshModelError(ValueError):
    """A mesh that cannot become a model; the message names the file and what was expected."""


@dataclass(frozen=True)
class MassProperties:
    """A rigid body's mass properties in the mesh frame O."""

    volume_m3: float  # The solid's volume.
    mass_kg: float
    p_OScm: np.ndarray  # Centre of mass, from Oo, expressed in O (m).
    I_SScm_O: np.ndarray  # 3x3 rotational inertia about the centre of mass, in O (kg m^2).
    source: str  # FROM_MESH, FROM_CONVEX_PIECES or FROM_CONVEX_HULL.


@dataclass(frozen=True)
class MeshModel:
    """A model made from a mesh."""

    sdf_path: Path  # The SDFormat file.
    name: str  # Its model name.
    mass_kg: float
    num_convex_pieces: int
    volume_m3: float  # The volume the mass is taken from.
    mass_source: str  # FROM_MESH, FROM_CONVEX_PIECES or FROM_CONVEX_HULL.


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
    """The mesh at `path` (vertices merged, unused ones dropped); a closed mesh facing inward is
    turned outward."""
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as e:  # trimesh raises many types for bad files.
        raise MeshModelError(f"{path}: cannot read it as a mesh ({e})") from e
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshModelError(f"{path}: expected a triangle mesh with faces, found none")
    mesh.remove_unreferenced_vertices()
    if mesh.is_watertight and mesh.is_winding_consistent and _Volume(mesh) < 0:
        mesh.invert()  # Inward-facing normals.
    return mesh


def _Volume(mesh) -> float:
    """The signed volume (m^3) the mesh encloses; 0 for a flat one, without numpy's warning
    about its undefined centre of mass."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(mesh.volume)


def _WhyNotClosed(mesh) -> str | None:
    """None when the mesh bounds a solid (its volume is defined); else why not, as a phrase."""
    if not mesh.is_watertight:
        return "is not watertight"
    if not mesh.is_winding_consistent:
        return "is not consistently wound"
    if not _Volume(mesh) > MIN_VOLUME_M3:
        return "encloses no volume"
    return None


def _ConvexHull(mesh, path: Path):
    """The mesh's convex hull; raises MeshModelError when even that has no volume (a flat
    sheet, a line): nothing to take a mass from."""
    try:
        with np.errstate(divide="ignore", invalid="ignore"):  # trimesh weighs a flat hull too.
            hull = mesh.convex_hull
        volume = _Volume(hull)
    except Exception:  # Qhull refuses coplanar or collinear points.
        hull, volume = None, 0.0
    if not volume > MIN_VOLUME_M3:
        raise MeshModelError(
            f"{path}: the mesh has no volume, not even its convex hull (a flat sheet or a line), "
            "so it has no mass or inertia; expected a solid, or a surface around one"
        )
    return hull


def _model_name(path: Path) -> str:
    name = "".join(c if c.isalnum() else "_" for c in path.stem)
    return name if name and not name[0].isdigit() else f"mesh_{name}"


def MakeMeshModel(
    path: str | Path,
    cache_dir: str | Path,
    *,
    density_kg_per_m3: float = DEFAULT_DENSITY_KG_PER_M3,
    mass_kg: float | None = None,
    coacd_threshold: float = 0.08,
    max_convex_hulls: int = 16,
    seed: int = 0,
    rgba: sdf.Rgba = (0.7, 0.7, 0.72, 1.0),
) -> MeshModel:
    """Builds (or reuses from `cache_dir`) the Drake model of the mesh at `path`, its mass from
    its volume at `density_kg_per_m3`, or `mass_kg` when given (the inertia scaled to it). A mesh
    that is not closed takes its mass properties from its convex pieces or hull, with a warning
    (see the module's docstring). Raises MeshModelError naming the file when it is missing,
    unreadable, without faces or without volume even for its convex hull."""
    path = Path(path)
    if not path.is_file():
        raise MeshModelError(f"{path}: no such mesh file")
    if not (density_kg_per_m3 > 0 and math.isfinite(density_kg_per_m3)):
        raise MeshModelError(f"density must be positive, got {density_kg_per_m3} kg/m^3")
    if mass_kg is not None and not (mass_kg > 0 and math.isfinite(mass_kg)):
        raise MeshModelError(f"mass must be positive, got {mass_kg} kg")
    mesh = _load(path)
    why = _WhyNotClosed(mesh)
    hull = None if why is None else _ConvexHull(mesh, path)  # Before the long decomposition.
    key = hashlib.sha256(
        path.read_bytes() + f"{coacd_threshold}:{max_convex_hulls}:{seed}".encode()
    ).hexdigest()[:16]
    name = _model_name(path)
    out_dir = Path(cache_dir) / f"{name}-{key}"
    pieces, method = _CachedConvexPieces(mesh, out_dir, coacd_threshold, max_convex_hulls, seed)
    if why is None:
        props = _SolidMassProperties([mesh], density_kg_per_m3, FROM_MESH)
    else:
        props = _OpenMeshMassProperties(pieces, method, hull, density_kg_per_m3)
    if mass_kg is not None:
        props = _ScaledToMass(props, mass_kg)
    if why is not None:
        _LOG.warning(_FallbackWarning(path, why, props, len(pieces), mass_kg is None))
    given = f"mass_{mass_kg!r}" if mass_kg is not None else f"density_{density_kg_per_m3!r}"
    sdf_path = out_dir / f"{name}-{given}.sdf"
    if not sdf_path.exists():
        _WriteModel(sdf_path, name, path, props, len(pieces), rgba)
    return MeshModel(sdf_path, name, props.mass_kg, len(pieces), props.volume_m3, props.source)


def _FallbackWarning(path: Path, why: str, props: MassProperties, pieces: int, at: bool) -> str:
    """One line: which solid the mass properties of the mesh at `path` came from, and what."""
    solid = f"its {pieces} CoACD convex pieces"
    if props.source == FROM_CONVEX_HULL:
        solid = "its convex hull"
    if at:
        density = f" at {props.mass_kg / props.volume_m3:.4g} kg/m^3 (give its mass to override)"
    else:
        density = " as given"
    return (
        f"{path}: the mesh {why}, so its mass and inertia are taken from {solid} instead: "
        f"volume {props.volume_m3:.4g} m^3, mass {props.mass_kg:.4g} kg{density}"
    )


def _Solid(vertices: np.ndarray, faces: np.ndarray):
    """The closed trimesh of a convex piece, facing outward whatever its winding."""
    import trimesh

    return trimesh.Trimesh(vertices, faces).convex_hull


def _SolidMassProperties(solids, density_kg_per_m3: float, source: str) -> MassProperties:
    """Of the closed meshes `solids` together, at `density_kg_per_m3`; overlaps count twice."""
    masses = np.array([float(s.volume) for s in solids]) * density_kg_per_m3
    mass = float(masses.sum())
    p_OScm = masses @ np.array([s.center_mass for s in solids]) / mass
    I_SScm_O = np.zeros((3, 3))
    for solid, m in zip(solids, masses, strict=True):
        d = np.asarray(solid.center_mass) - p_OScm  # Parallel axis theorem.
        I_SScm_O += np.asarray(solid.moment_inertia) * density_kg_per_m3
        I_SScm_O += m * (d @ d * np.eye(3) - np.outer(d, d))
    return MassProperties(mass / density_kg_per_m3, mass, p_OScm, I_SScm_O, source)


def _OpenMeshMassProperties(pieces, method: str, hull, density_kg_per_m3: float):
    """Of an open mesh: of its CoACD convex pieces (`method` "coacd"), unless their volumes add
    up to nothing or to more than the convex `hull`'s; else of the hull."""
    if method == "coacd":
        props = _SolidMassProperties(
            [_Solid(v, f) for v, f in pieces], density_kg_per_m3, FROM_CONVEX_PIECES
        )
        if MIN_VOLUME_M3 < props.volume_m3 <= hull.volume:
            return props
    return _SolidMassProperties([hull], density_kg_per_m3, FROM_CONVEX_HULL)


def _ScaledToMass(props: MassProperties, mass_kg: float) -> MassProperties:
    """`props` at the density that gives `mass_kg`: the inertia scaled with the mass."""
    scale = mass_kg / props.mass_kg
    return MassProperties(
        props.volume_m3, mass_kg, props.p_OScm, props.I_SScm_O * scale, props.source
    )


def _CachedConvexPieces(mesh, out_dir: Path, threshold: float, max_convex_hulls: int, seed: int):
    """The mesh's convex pieces [(vertices, faces)] and how they were made ("mesh": it is
    convex; "coacd"; "hull": CoACD failed), as read from `out_dir`; made and written there
    first (with the visual mesh) when missing, so a first run and a cached one agree."""
    import trimesh

    done = out_dir / "pieces.json"
    if not done.exists():
        out_dir.mkdir(parents=True, exist_ok=True)
        pieces, method = _ConvexPieces(mesh, threshold, max_convex_hulls, seed)
        mesh.export(out_dir / "visual.obj")
        for k, (vertices, faces) in enumerate(pieces):
            trimesh.Trimesh(vertices, faces).export(out_dir / f"convex_{k:03d}.obj")
        tmp = done.with_suffix(".tmp")
        tmp.write_text(json.dumps({"method": method, "num_pieces": len(pieces)}) + "\n")
        tmp.replace(done)  # Written last and atomically: a folder with it holds every piece.
    made = json.loads(done.read_text())
    files = [out_dir / f"convex_{k:03d}.obj" for k in range(made["num_pieces"])]
    loaded = [trimesh.load(f, force="mesh", process=False) for f in files]
    return [(np.asarray(m.vertices), np.asarray(m.faces)) for m in loaded], made["method"]


def _WriteModel(
    sdf_path: Path, name: str, path: Path, props: MassProperties, pieces: int, rgba: sdf.Rgba
) -> None:
    """Writes the model file beside its visual.obj and `pieces` convex_*.obj."""
    collisions = [
        f'<collision name="convex_{k:03d}"><geometry><mesh>'
        f"<uri>convex_{k:03d}.obj</uri><drake:declare_convex/></mesh></geometry>"
        f"{sdf.proximity_properties()}</collision>"
        for k in range(pieces)
    ]
    inertia = sdf.Inertia(mass=props.mass_kg, com=props.p_OScm, I_com=props.I_SScm_O)
    visual = (
        f'<visual name="visual"><geometry><mesh><uri>visual.obj</uri></mesh></geometry>'
        f"{sdf.material(rgba)}</visual>"
    )
    body = sdf.link("body", None, inertia, visual + "".join(collisions))
    comment = (
        f"Made from {path.name} by station/generators/mesh_models.py: mass {props.mass_kg:.4g} kg, "
        f"volume {props.volume_m3:.4g} m^3 (of the {props.source}), {pieces} convex pieces."
    )
    tmp = sdf_path.with_suffix(".tmp")
    tmp.write_text(sdf.model(name, body, comment))
    tmp.replace(sdf_path)  # Written last and atomically.


def _ConvexPieces(mesh, threshold: float, max_convex_hulls: int, seed: int):
    """The mesh's convex pieces [(vertices, faces)] and how they were made: the mesh itself
    when it is convex ("mesh"), by CoACD ("coacd"), or its hull when CoACD fails ("hull")."""
    if mesh.is_convex:
        return [(mesh.vertices, mesh.faces)], "mesh"
    import coacd

    coacd.set_log_level("error")
    try:
        parts = coacd.run_coacd(
            coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
            threshold=threshold,
            max_convex_hull=max_convex_hulls,
            seed=seed,
        )
    except Exception as e:  # CoACD's C++ errors surface as several types.
        _LOG.warning("CoACD failed (%s); the convex hull is the collision geometry", e)
        parts = []
    if not parts:
        hull = mesh.convex_hull
        return [(hull.vertices, hull.faces)], "hull"
    return [(np.asarray(v), np.asarray(f)) for v, f in parts], "coacd"
