"""Registration to a library of known objects: the paper's "object model known" mode.

Each library model is a surface-sample cloud with normals in its model frame M
(`model_points.SampleModelSurface`). The observed cloud (in W) is aligned to each model by
open3d's point-to-plane ICP from a deterministic set of starts (the 24 rotations of the cube,
times `yaw_steps` turns about z, about the centroids): a coarse ICP on down-sampled points from
every start, then a fine ICP from the best few. At every stage ICP matches the observation only
against the model's samples that would not face down at the current hypothesis: scans see
objects from above and the sides, never underneath, and without this the observed top of a thin
object (a plate) slides onto the model's bottom face a few millimetres below.

A model's score is its fitness (the fraction of observed points within `fine_max_distance_m` of
it) times its coverage (the fraction of its not-downward-facing surface within
`coverage_distance_m` of an observed point), so a larger model that merely contains the observed
points (a big plate under a small plate's cloud) scores lower than the right one.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from pydrake.math import RigidTransform, RotationMatrix
from scipy.spatial import cKDTree

from drake_place.cloud import Cloud, CloudError
from drake_place.perception.model_points import UpperSurfaceMask
from drake_place.perception.preprocessing import ToOpen3d, VoxelDownsample


@dataclass(frozen=True)
class RegistrationConfig:
    """Parameters of the multi-start ICP."""

    # Coarse stage: voxel edge of the observed points (m), at most this many model points
    # (open3d rebuilds the model's k-d tree on every call, so a small coarse model keeps many
    # starts cheap), correspondence distance (m), and iterations, from every start.
    coarse_voxel_m: float = 0.012
    coarse_model_points: int = 2000
    coarse_max_distance_m: float = 0.03
    coarse_iterations: int = 15
    # Extra turns about z added to each of the 24 cube rotations (1: the 24 only).
    yaw_steps: int = 1
    # Fine stage from the best `num_refined` coarse results: distances (m) shrinking in turn.
    num_refined: int = 2
    fine_voxel_m: float = 0.003
    fine_max_distances_m: tuple[float, ...] = (0.008, 0.003)
    fine_iterations: int = 20
    # Scoring: fitness distance and coverage distance (m).
    fine_max_distance_m: float = 0.005
    coverage_distance_m: float = 0.005


@dataclass(frozen=True)
class ModelMatch:
    """The best alignment of an observed cloud to one library model."""

    model: str  # The library model's name.
    X_WM: RigidTransform  # The model frame M in the world W.
    fitness: float  # Fraction of observed points within fine_max_distance_m of the model.
    inlier_rmse_m: float  # RMS distance of those points (m).
    coverage: float  # Fraction of the model's non-downward surface the observation explains.

    @property
    def score(self) -> float:
        return self.fitness * self.coverage


def CubeRotations() -> list[np.ndarray]:
    """The 24 proper rotations mapping the coordinate axes onto themselves."""
    rotations = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            R = np.zeros((3, 3))
            R[range(3), perm] = signs
            if np.linalg.det(R) > 0:
                rotations.append(R)
    return rotations


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _starts(yaw_steps: int) -> list[np.ndarray]:
    yaws = [_rz(2 * np.pi * k / (4 * yaw_steps)) for k in range(yaw_steps)]
    return [R @ Y for R in CubeRotations() for Y in yaws]


def _visible(model_M: Cloud, X_MW: np.ndarray) -> Cloud:
    """The model's samples that do not face down when placed by X_WM = X_MW^-1: the only ones
    the scanning cameras can have seen. ICP against these alone cannot slide the observed top
    of a thin object (a plate) onto the model's bottom face a few millimetres below it."""
    n_W = model_M.normals @ X_MW[:3, :3]  # R_WM n_M, with R_WM = R_MW^T.
    return model_M.select(UpperSurfaceMask(n_W))


def _icp(source, model_M: Cloud, X_MW: np.ndarray, distance_m: float, iterations: int):
    registration = o3d.pipelines.registration
    return registration.registration_icp(
        source,
        ToOpen3d(_visible(model_M, X_MW)),
        distance_m,
        X_MW,
        registration.TransformationEstimationPointToPlane(),
        registration.ICPConvergenceCriteria(max_iteration=iterations),
    )


def _subsample(cloud: Cloud, max_points: int) -> Cloud:
    """Every k-th point, so that at most `max_points` remain (samples are in random order, so
    this is a uniform subsample; unlike a voxel mean it keeps thin shells apart)."""
    stride = max(1, int(np.ceil(len(cloud) / max_points)))
    return cloud.select(np.arange(0, len(cloud), stride))


def RegisterToModel(
    observed_W: Cloud, model_M: Cloud, name: str = "model", config=RegistrationConfig()
) -> ModelMatch:
    """Aligns `observed_W` to one model (surface samples with normals in M); returns X_WM."""
    observed_W.require_valid(what=f"observed cloud for {name}", min_points=10)
    if model_M.normals is None:
        raise CloudError(f"model {name}: needs normals for point-to-plane ICP")
    model_M = Cloud(model_M.xyz, normals=model_M.normals)
    coarse_model = _subsample(model_M, config.coarse_model_points)
    coarse_observed = VoxelDownsample(Cloud(observed_W.xyz), config.coarse_voxel_m)
    coarse_tree = cKDTree(coarse_observed.xyz)
    coarse = ToOpen3d(coarse_observed)
    fine = ToOpen3d(VoxelDownsample(Cloud(observed_W.xyz), config.fine_voxel_m))
    c_W = observed_W.xyz.mean(axis=0)
    c_M = model_M.xyz.mean(axis=0)
    results = []
    for R_MW in _starts(config.yaw_steps):
        X_MW = np.eye(4)
        X_MW[:3, :3] = R_MW
        X_MW[:3, 3] = c_M - R_MW @ c_W
        result = _icp(
            coarse, coarse_model, X_MW, config.coarse_max_distance_m, config.coarse_iterations
        )
        X_MW = np.asarray(result.transformation)
        coverage = _coverage(coarse_tree, coarse_model, X_MW, config.coarse_voxel_m)
        results.append((-result.fitness * coverage, len(results), X_MW))
    results.sort(key=lambda r: r[:2])
    best = None
    for *_, X_MW in results[: config.num_refined]:
        for distance in config.fine_max_distances_m:
            X_MW = np.asarray(
                _icp(fine, model_M, X_MW, distance, config.fine_iterations).transformation
            )
        match = _evaluate(observed_W, model_M, X_MW, name, config)
        if best is None or match.score > best.score + 1e-9:
            best = match
    return best


def _coverage(tree: cKDTree, model_M: Cloud, X_MW: np.ndarray, distance_m: float) -> float:
    """The fraction of the model's non-downward surface within `distance_m` of the observed
    points (in the k-d tree `tree`), with the model placed by X_WM = X_MW^-1."""
    model_W = model_M.transformed(np.linalg.inv(X_MW))
    upper = UpperSurfaceMask(model_W.normals)
    if not np.any(upper):
        return 0.0
    distances, _ = tree.query(model_W.xyz[upper], k=1, distance_upper_bound=distance_m)
    return float(np.mean(np.isfinite(distances)))


def _evaluate(
    observed_W: Cloud, model_M: Cloud, X_MW: np.ndarray, name: str, config: RegistrationConfig
) -> ModelMatch:
    X_WM = np.linalg.inv(X_MW)
    model_W = model_M.transformed(X_WM)
    distances, _ = cKDTree(model_W.xyz).query(observed_W.xyz, k=1)
    inliers = distances <= config.fine_max_distance_m
    fitness = float(np.mean(inliers))
    rmse = float(np.sqrt(np.mean(distances[inliers] ** 2))) if np.any(inliers) else np.inf
    upper = UpperSurfaceMask(model_W.normals)
    back, _ = cKDTree(observed_W.xyz).query(model_W.xyz[upper], k=1)
    coverage = float(np.mean(back <= config.coverage_distance_m)) if len(back) else 0.0
    X = RigidTransform(RotationMatrix.ProjectToRotationMatrix(X_WM[:3, :3]), X_WM[:3, 3])
    return ModelMatch(name, X, fitness, rmse, coverage)


def RegisterToLibrary(
    observed_W: Cloud, library: Mapping[str, Cloud], config=RegistrationConfig()
) -> list[ModelMatch]:
    """Aligns `observed_W` to every library model; the matches, best score first."""
    if not library:
        raise ValueError("RegisterToLibrary: the library is empty")
    matches = [RegisterToModel(observed_W, model, name, config) for name, model in library.items()]
    return sorted(matches, key=lambda m: -m.score)


def PoseError(
    X_WA: RigidTransform,
    X_WB: RigidTransform,
    symmetries_M: Sequence[RigidTransform] = (),
    symmetry_axis_M: Sequence[float] | None = None,
) -> tuple[float, float]:
    """Translation (m) and rotation (rad) error between a true pose X_WA and an estimate X_WB of
    the same model frame, the smallest over the model's symmetries X_MS (identity included);
    with a continuous symmetry about `symmetry_axis_M`, only the tilt of that axis counts."""
    best, best_key = (np.inf, np.inf), np.inf
    for S in [RigidTransform(), *symmetries_M]:
        X = X_WB @ S
        dp = float(np.linalg.norm(X.translation() - X_WA.translation()))
        if symmetry_axis_M is not None:
            axis = np.asarray(symmetry_axis_M, dtype=float)
            a = X_WA.rotation().multiply(axis)
            b = X.rotation().multiply(axis)
            angle = float(
                np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))
            )
        else:
            R = X_WA.rotation().inverse().multiply(X.rotation())
            angle = float(np.arccos(np.clip((np.trace(R.matrix()) - 1) / 2, -1.0, 1.0)))
        # Pick the symmetry that best explains both errors (5 mm and 3 degrees weigh alike).
        key = max(dp / 0.005, angle / np.deg2rad(3.0))
        if key < best_key:
            best, best_key = (dp, angle), key
    return best


def AverageSurfaceDistance(model_M: Cloud, X_WA: RigidTransform, X_WB: RigidTransform) -> float:
    """ADD-S (Hinterstoisser et al. 2012): the mean distance (m) from each model sample placed by
    X_WB to the nearest sample placed by X_WA. Zero for any pose the model's symmetries make
    indistinguishable from the true one, so it scores symmetric objects fairly."""
    true_W = model_M.transformed(X_WA.GetAsMatrix4()).xyz
    estimated_W = model_M.transformed(X_WB.GetAsMatrix4()).xyz
    return float(np.mean(cKDTree(true_W).query(estimated_W, k=1)[0]))
