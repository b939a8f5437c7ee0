"""Placing what users bring: their objects and areas as model files, meshes or point clouds.

- An SDFormat/URDF model is used as it is; a mesh (.obj, .stl, .ply with faces) first becomes a
  model (station.generators.mesh_models: mass from volume at a density, or a given mass; a
  mesh with holes takes its volume from its convex pieces or hull, with a warning; CoACD
  convex collision pieces); a point cloud (.ply without faces, .pcd, .npz) is used as its
  cloud.
- Models are perceived with the simulated Kinect (objects scanned from several views, each area
  from one camera looking at it), or sampled as perfect clouds (`perfect_clouds`).
- Areas are welded with their model frame at `X_WA` (identity by default); an area cloud's
  points are taken in the area frame and moved by X_WA.
- Placements are reported for the object's model frame (a cloud's own frame for cloud files),
  in W, as `TopPlacements` rows; several objects go through the placement program.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import AddModel, AddWeld, ModelDirective

from drake_place.cloud import Cloud
from drake_place.errors import UserError
from drake_place.learning.placement_model import DefaultModelPath, LoadPlacementModel
from drake_place.perception.model_points import ModelGeometryError, SampleModelSurface
from drake_place.perception.perceive import PerceiveScenario
from drake_place.perception.point_cloud_io import IsCloudFile, ReadCloud
from drake_place.perception.preprocessing import EstimateNormals, PreprocessConfig
from drake_place.pipeline.planning import PlanToJson, SolveRanked
from drake_place.scoring.placement_scorer import ScorePlacements, ScorerConfig, TopPlacements
from drake_place.scoring.scene_candidates import AreaCloud, ObjectCloud, ObjectFromModelCloud
from station.generators.mesh_models import IsMeshFile, MakeMeshModel, MeshModelError
from station.robots import KinectCameraConfig
from station.scenario import ObjectInstance, Scenario, ScenarioError
from station.sensors import LookAtPose, WorldCameraConfig

MODEL_SUFFIXES = (".sdf", ".urdf", ".xml")
# Object cloud spacing (m) of perfect clouds; area clouds are sampled coarser.
OBJECT_SPACING_M = 0.004
AREA_SPACING_M = 0.01


@dataclass(frozen=True)
class UserFile:
    """One --object or --area argument, resolved."""

    path: Path
    name: str  # Unique name: the file's stem (with _2, _3... when repeated).
    kind: str  # "model" (SDFormat/URDF, possibly made from a mesh) or "cloud".
    model_path: Path | None = None  # The model file (for meshes, the generated one).


def _unique_names(paths: Sequence[Path], taken: set[str]) -> list[str]:
    names = []
    for path in paths:
        base = "".join(c if c.isalnum() else "_" for c in path.stem) or "item"
        name, k = base, 2
        while name in taken:
            name, k = f"{base}_{k}", k + 1
        taken.add(name)
        names.append(name)
    return names


def ResolveUserFiles(
    paths: Sequence[str | Path],
    what: str,
    cache_dir: Path,
    taken: set[str],
    density: float,
    masses_kg: Sequence[float] = (),
) -> list[UserFile]:
    """Classifies each file (model, mesh -> model, cloud); a mesh's model has `density`
    (kg/m^3), or the mass (kg) of `masses_kg` given for it (in order of `paths`; fewer masses
    leave the rest at `density`). Raises UserError naming the file and the flag (`what`) when
    it is missing, of an unknown type, or a mass is given for a file that is not a mesh."""
    paths = [Path(p) for p in paths]
    if len(masses_kg) > len(paths):
        raise UserError(f"{len(masses_kg)} --mass for {len(paths)} {what}")
    masses = list(masses_kg) + [None] * (len(paths) - len(masses_kg))
    out = []
    for path, name, mass in zip(paths, _unique_names(paths, taken), masses, strict=True):
        if not path.is_file():
            raise UserError(f"{what} {path}: file not found")
        suffix = path.suffix.lower()
        is_mesh = suffix not in MODEL_SUFFIXES and IsMeshFile(path)
        if mass is not None and not is_mesh:
            raise UserError(
                f"--mass {mass}: {what} {path} is not a mesh; --mass sets the mass of mesh files "
                "(a model file has its own inertia, a cloud none)"
            )
        if suffix in MODEL_SUFFIXES:
            out.append(UserFile(path, name, "model", path))
        elif is_mesh:
            try:
                model = MakeMeshModel(path, cache_dir, density_kg_per_m3=density, mass_kg=mass)
            except MeshModelError as e:
                raise UserError(f"{what} {e}") from e
            out.append(UserFile(path, name, "model", model.sdf_path))
        elif IsCloudFile(path):
            out.append(UserFile(path, name, "cloud"))
        else:
            raise UserError(
                f"{what} {path}: unknown file type (expected an SDFormat/URDF model "
                f"{', '.join(MODEL_SUFFIXES)}, a mesh .obj/.stl/.ply or a cloud .ply/.pcd/.npz)"
            )
    return out


def ParsePose(text: str, what: str) -> np.ndarray:
    """A 4x4 pose from 'x y z' (m) or 'x y z roll pitch yaw' (m, deg; SDFormat's fixed-axis
    roll-pitch-yaw)."""
    try:
        values = [float(v) for v in text.replace(",", " ").split()]
    except ValueError as e:
        raise UserError(f"{what} '{text}': expected numbers 'x y z [roll pitch yaw]'") from e
    if len(values) not in (3, 6):
        raise UserError(
            f"{what} '{text}': expected 3 (x y z, m) or 6 (x y z m, roll pitch yaw deg) numbers"
        )
    rpy = np.radians(values[3:]) if len(values) == 6 else np.zeros(3)
    return RigidTransform(RollPitchYaw(rpy), values[:3]).GetAsMatrix4()


def _sample_model(item: UserFile, spacing_m: float, seed: int, package_xmls) -> Cloud:
    try:
        return SampleModelSurface(str(item.model_path), spacing_m, seed, package_xmls)
    except ModelGeometryError as e:
        raise UserError(f"{item.path}: {e}") from e


def _read_cloud(item: UserFile) -> Cloud:
    cloud = ReadCloud(item.path, min_points=5)
    if cloud.normals is None:
        config = PreprocessConfig()
        cloud = EstimateNormals(cloud, config.normal_radius_m, config.normal_max_neighbors)
    return cloud


def PerfectClouds(
    objects: Sequence[UserFile],
    areas: Sequence[UserFile],
    X_WA: Sequence[np.ndarray],
    seed: int,
    package_xmls: Sequence[Path] = (),
) -> tuple[list[ObjectCloud], list[AreaCloud]]:
    """Model surfaces sampled exactly (cloud files as read)."""
    object_clouds = []
    for k, item in enumerate(objects):
        cloud = (
            _read_cloud(item)
            if item.kind == "cloud"
            else _sample_model(item, OBJECT_SPACING_M, seed + k, package_xmls)
        )
        object_clouds.append(ObjectFromModelCloud(item.name, cloud))
    area_clouds = []
    for k, (item, X) in enumerate(zip(areas, X_WA, strict=True)):
        cloud = (
            _read_cloud(item)
            if item.kind == "cloud"
            else _sample_model(item, AREA_SPACING_M, seed + 1000 + k, package_xmls)
        )
        area_clouds.append(AreaCloud(item.name, cloud.transformed(X)))
    return object_clouds, area_clouds


def PerceivedClouds(
    objects: Sequence[UserFile],
    areas: Sequence[UserFile],
    X_WA: Sequence[np.ndarray],
    seed: int,
    package_xmls: Sequence[Path] = (),
    num_views: int = 5,
) -> tuple[list[ObjectCloud], list[AreaCloud]]:
    """Clouds from the simulated noisy Kinect: every model object scanned from `num_views`
    views, every model area seen by one camera looking at it (cloud files are used as read)."""
    scenario = Scenario()
    scenario.random_seed = seed
    scenario.robot.kind = "none"
    for item, X in zip(areas, X_WA, strict=True):
        if item.kind != "model":
            continue
        scenario.directives.append(
            ModelDirective(
                add_model=AddModel(name=item.name, file=item.model_path.resolve().as_uri())
            )
        )
        scenario.directives.append(
            ModelDirective(
                add_weld=AddWeld(
                    parent="world",
                    child=f"{item.name}::__model__",
                    X_PC=Transform(RigidTransform(X)),
                )
            )
        )
        scenario.area_kinds[item.name] = "user"
        points = _sample_model(item, 0.02, seed, package_xmls).transformed(X).xyz
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre, size = (lo + hi) / 2, float(np.linalg.norm(hi - lo))
        eye = centre + np.array([-1.0, -0.6, 1.0]) / np.sqrt(2.36) * max(1.4, 1.3 * size)
        camera = f"{item.name}_camera"
        scenario.cameras[camera] = WorldCameraConfig(
            KinectCameraConfig(camera, "world"), camera, LookAtPose(eye, centre)
        )
    X_WStart = {}
    for k, item in enumerate(objects):
        if item.kind != "model":
            continue
        X_WStart[item.name] = RigidTransform([3.0 + 0.5 * k, 3.0, 0.0])
        scenario.objects.append(
            ObjectInstance(
                name=item.name,
                file=item.model_path.resolve().as_uri(),
                X_WO=Transform(X_WStart[item.name]),
            )
        )
    try:
        perception = PerceiveScenario(
            scenario, seed=seed, num_views=num_views, package_xmls=package_xmls, source="--object"
        )
    except ScenarioError as e:
        raise UserError(str(e)) from e
    clouds = {s.name: s.cloud for s in perception.segments}
    object_clouds = []
    for item in objects:
        if item.kind == "cloud":
            object_clouds.append(ObjectFromModelCloud(item.name, _read_cloud(item)))
            continue
        if item.name not in clouds:
            raise UserError(f"--object {item.path}: the simulated Kinect saw too few of its points")
        # As seen at its start pose (its unseen underside filled in, its noise off for
        # settling: ObjectCloud.FromWorldCloud), reported by its model frame.
        X_WM = X_WStart[item.name].GetAsMatrix4()
        object_clouds.append(ObjectCloud.FromWorldCloud(item.name, clouds[item.name], X_WM))
    area_clouds = []
    for item, X in zip(areas, X_WA, strict=True):
        if item.kind == "cloud":
            area_clouds.append(AreaCloud(item.name, _read_cloud(item).transformed(X)))
        elif item.name not in clouds:
            raise UserError(f"--area {item.path}: the simulated Kinect saw too few of its points")
        else:
            area_clouds.append(AreaCloud.Perceived(item.name, clouds[item.name]))
    return object_clouds, area_clouds


def PlaceClouds(
    objects: Sequence[ObjectCloud],
    areas: Sequence[AreaCloud],
    model,
    *,
    top: int = 5,
    seed: int = 0,
    spacing_m: float | None = None,
    solver: str = "lp",
    top_k: int | None = 10,
    allow_unplaced: bool = False,
    progress: bool = True,
) -> dict:
    """Scores placements of `objects` on `areas` and returns the `place` JSON: one object, its
    `top` ranked placements; several, the placement program's plan (rank 1 per object) followed
    by each object's other ranked placements, and the plan's bookkeeping under "plan"."""
    if not objects or not areas:
        raise UserError("place needs at least one --object and one --area")
    several = len(objects) > 1
    config = ScorerConfig(
        location_spacing_m=spacing_m or (0.10 if several else 0.02),
        keep_per_pair=None if not several else 200,
        stacking=several,
        seed=seed,
    )
    result = ScorePlacements(objects, areas, model, config, progress=progress)
    ranked = result.ranked
    no_candidates = [
        o.name for i, o in enumerate(objects) if not np.any(ranked.problem.direct.object_index == i)
    ]
    if no_candidates and not (several and allow_unplaced):
        raise UserError(
            f"objects {no_candidates} fit on none of the areas "
            f"{[a.name for a in areas]} (no candidate placement lands on them)"
        )
    out: dict = {"seconds": result.seconds, "num_scored": result.num_scored}
    if not several:
        out["placements"] = TopPlacements(ranked, objects[0].name, top)
        return out

    plan = SolveRanked(ranked, solver=solver, top_k=top_k, allow_unplaced=allow_unplaced)
    placements = []
    for entry in PlanToJson(plan)["plan"]:
        placements.append(_Row(**entry).AsPlacement())
        others = [
            p
            for p in TopPlacements(ranked, entry["object"], top + 1)
            if not np.allclose(p["translation"], entry["translation"]) or p["base"] != entry["base"]
        ]
        for rank, p in enumerate(others[: top - 1], start=2):
            placements.append(p | {"rank": rank})
    out["placements"] = placements
    out["plan"] = PlanToJson(plan)
    return out


@dataclass(frozen=True)
class _Row:
    object: str
    base: str
    configuration: int
    translation: list
    quaternion_wxyz: list
    score: float

    def AsPlacement(self) -> dict:
        return {
            "object": self.object,
            "base": self.base,
            "rank": 1,
            "score": self.score,
            "configuration": self.configuration,
            "translation": self.translation,
            "quaternion_wxyz": self.quaternion_wxyz,
        }


def PlaceObjects(
    objects: Sequence[str | Path | ObjectCloud],
    areas: Sequence[str | Path | AreaCloud],
    model=None,
    *,
    X_WA: Sequence[np.ndarray] | None = None,
    perceive: bool = False,
    top: int = 5,
    seed: int = 0,
    spacing_m: float | None = None,
    solver: str = "lp",
    allow_unplaced: bool = False,
    density_kg_per_m3: float = 800.0,
    cache_dir: Path | None = None,
    package_xmls: Sequence[Path] = (),
    progress: bool = False,
) -> dict:
    """Where and how to place `objects` on `areas`: what `drake-place place` computes, as a
    function. Each object is an ObjectCloud or a file (an SDFormat/URDF model, a mesh, a point
    cloud); each area an AreaCloud (in W) or a file, welded at its `X_WA` (4x4, default
    identity). Model files are sampled as perfect clouds, or perceived with the simulated
    Kinect when `perceive`. `model` is a PlacementModel (default: the shipped one).

    Returns the `place` JSON: "placements" (for one object its `top` placements; for several,
    the placement program's plan first, rank 1 per object), "seconds", "num_scored", and
    "plan" for several objects. Poses are of the object's model frame (a cloud's own frame),
    in W."""
    model = model if model is not None else LoadPlacementModel(DefaultModelPath())
    given_objects = [o for o in objects if isinstance(o, ObjectCloud)]
    given_areas = [a for a in areas if isinstance(a, AreaCloud)]
    object_files = [Path(o) for o in objects if not isinstance(o, ObjectCloud)]
    area_files = [Path(a) for a in areas if not isinstance(a, AreaCloud)]
    poses = list(X_WA) if X_WA is not None else []
    if len(poses) > len(area_files):
        raise UserError(f"{len(poses)} area poses for {len(area_files)} area files")
    poses += [np.eye(4)] * (len(area_files) - len(poses))
    taken = {c.name for c in [*given_objects, *given_areas]}
    with tempfile.TemporaryDirectory() as folder:
        cache = Path(cache_dir) if cache_dir is not None else Path(folder)
        area_items = ResolveUserFiles(area_files, "area", cache, taken, density_kg_per_m3)
        object_items = ResolveUserFiles(object_files, "object", cache, taken, density_kg_per_m3)
        clouds = PerceivedClouds if perceive else PerfectClouds
        made_objects, made_areas = clouds(object_items, area_items, poses, seed, package_xmls)
    return PlaceClouds(
        [*given_objects, *made_objects],
        [*given_areas, *made_areas],
        model,
        top=top,
        seed=seed,
        spacing_m=spacing_m,
        solver=solver,
        allow_unplaced=allow_unplaced,
        progress=progress,
    )
