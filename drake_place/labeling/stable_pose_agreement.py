"""Stable resting poses on a flat surface: our simulation against trimesh's quasi-static estimate.

For an object, every one of the 24 cube-group configurations is dropped onto a table and
simulated until it settles; the settled pose's downward direction, expressed in the object frame
(d_O = R_WO^T (0, 0, -1)), names the face it rests on. `trimesh.poses.compute_stable_poses` (an
independent library) gives the stable poses of the object's convex hull about its true centre of
mass, with probabilities. Agreement is measured both ways, within `tolerance_deg`:
- recall: the fraction of trimesh's poses with probability >= `min_probability` that the
  simulation also reached;
- precision: the fraction of the simulation's settled poses that trimesh lists as stable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_place.candidates.sampling import CubeRotations
from drake_place.labeling.stability_test import StabilityTester, StabilityTestParams, WeldedModel
from drake_place.perception.model_points import SampleModelSurface
from station.generators.library import LoadLibrary
from station.parsing import MakeParser

TABLE = "flat_surface_table_1"


@dataclass(frozen=True)
class PoseAgreement:
    name: str
    recall: float
    precision: float
    trimesh_poses: int
    simulated_poses: int


def _centre_of_mass(url: str) -> np.ndarray:
    plant = MultibodyPlant(0.0)
    (model,) = MakeParser(plant).AddModels(url=url)
    plant.Finalize()
    body = plant.GetBodyByName("body", model)
    return np.asarray(body.CalcCenterOfMassInBodyFrame(plant.CreateDefaultContext()))


def _unique_directions(directions: np.ndarray, tolerance_rad: float) -> list[np.ndarray]:
    unique: list[np.ndarray] = []
    for d in directions:
        if all(np.arccos(np.clip(d @ u, -1, 1)) > tolerance_rad for u in unique):
            unique.append(d)
    return unique


def ComparePoses(
    object_name: str,
    tolerance_deg: float = 10.0,
    min_probability: float = 0.05,
) -> PoseAgreement:
    import trimesh

    library = LoadLibrary()
    asset, table = library.objects[object_name], library.areas[TABLE]
    points = SampleModelSurface(asset.file, 0.003).xyz
    hull = trimesh.convex.convex_hull(points)
    com = _centre_of_mass(asset.file)
    transforms, probabilities = trimesh.poses.compute_stable_poses(hull, center_mass=com)
    tolerance = np.deg2rad(tolerance_deg)
    down_trimesh = [T[:3, :3].T @ np.array([0.0, 0.0, -1.0]) for T in transforms]
    likely = [d for d, p in zip(down_trimesh, probabilities, strict=True) if p >= min_probability]

    extent = float(np.linalg.norm(np.subtract(asset.bbox_max, asset.bbox_min)))
    params = StabilityTestParams(
        stop_early=False, max_time_s=4.0, max_translation_m=10.0, max_rotation_deg=360.0
    )
    tester = StabilityTester(asset.file, [WeldedModel(table.file, np.eye(4))], params, extent)
    settled = []
    lo, hi = np.asarray(asset.bbox_min), np.asarray(asset.bbox_max)
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    for R in CubeRotations():
        X = np.eye(4)
        X[:3, :3] = R
        X[2, 3] = table.surface_height_m - (corners @ R.T)[:, 2].min() + 0.01
        result = tester.Test(X)
        if result.settled and np.all(np.isfinite(result.X_WO_settled)):
            settled.append(result.X_WO_settled[:3, :3].T @ np.array([0.0, 0.0, -1.0]))
    simulated = _unique_directions(np.array(settled), tolerance) if settled else []

    def near(d, pool):
        return any(np.arccos(np.clip(d @ u, -1, 1)) <= tolerance for u in pool)

    recall = float(np.mean([near(d, simulated) for d in likely])) if likely else 1.0
    precision = float(np.mean([near(d, down_trimesh) for d in simulated])) if simulated else 0.0
    return PoseAgreement(object_name, recall, precision, len(likely), len(simulated))
