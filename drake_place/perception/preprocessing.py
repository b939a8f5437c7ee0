"""Cloud preprocessing with open3d: voxel down-sampling, statistical outlier removal, normals.

Every function takes and returns a `Cloud` (colours, normals and labels carried along); none
edits its input. open3d's algorithms here are deterministic (no random sampling).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from drake_place.cloud import Cloud, LocalCovariances


@dataclass(frozen=True)
class PreprocessConfig:
    """Parameters of the preprocessing of every perceived cloud."""

    # Voxel edge of each single view before its normals are estimated (m).
    view_voxel_m: float = 0.002
    # Voxel edge of a fused object cloud: points of several views in one voxel are merged (m).
    object_voxel_m: float = 0.003
    # Voxel edge of an area cloud (areas are large; m).
    area_voxel_m: float = 0.005
    # Statistical outlier removal: neighbours considered, and how many standard deviations of
    # the mean neighbour distance a point may lie beyond the average before it is removed.
    outlier_neighbors: int = 20
    outlier_std_ratio: float = 2.0
    # Normal estimation: neighbourhood radius (m) and at most this many neighbours.
    normal_radius_m: float = 0.012
    normal_max_neighbors: int = 30
    # Segments with fewer points than this are reported as not seen.
    min_segment_points: int = 30


def ToOpen3d(cloud: Cloud):
    """The open3d.geometry.PointCloud of `cloud` (points, colours in [0, 1], normals)."""
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.xyz))
    if cloud.rgb is not None:
        pcd.colors = o3d.utility.Vector3dVector(cloud.rgb.astype(np.float64) / 255.0)
    if cloud.normals is not None:
        pcd.normals = o3d.utility.Vector3dVector(cloud.normals)
    return pcd


def VoxelDownsample(cloud: Cloud, voxel_m: float) -> Cloud:
    """One point per occupied voxel of edge `voxel_m` (m): the mean of its points, with their
    mean colour, their mean (re-normalised) normal and their most frequent label."""
    if len(cloud) == 0 or voxel_m <= 0:
        return cloud
    cells = np.floor((cloud.xyz - cloud.xyz.min(axis=0)) / voxel_m).astype(np.int64)
    keys = np.ravel_multi_index(cells.T, tuple(cells.max(axis=0) + 1))
    _, first, inverse, counts = np.unique(
        keys, return_index=True, return_inverse=True, return_counts=True
    )
    inverse = inverse.reshape(-1)
    order = np.argsort(first, kind="stable")  # Voxels in the order their points first appear.
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    inverse = rank[inverse]
    counts = counts[order]
    n = len(counts)

    def mean(values: np.ndarray) -> np.ndarray:
        columns = [np.bincount(inverse, weights=values[:, i], minlength=n) for i in range(3)]
        return np.column_stack(columns) / counts[:, None]

    rgb = None if cloud.rgb is None else np.rint(mean(cloud.rgb.astype(np.float64)))
    normals = None if cloud.normals is None else _unit(mean(cloud.normals))
    labels = None if cloud.labels is None else _majority(inverse, cloud.labels, n)
    return Cloud(xyz=mean(cloud.xyz), rgb=rgb, normals=normals, labels=labels)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    out = np.divide(v, norm, out=np.zeros_like(v), where=norm > 1e-12)
    out[norm[:, 0] <= 1e-12] = [0.0, 0.0, 1.0]
    return out


def _majority(group: np.ndarray, labels: np.ndarray, n: int) -> np.ndarray:
    """The most frequent label of each of the `n` groups (ties: the smallest label)."""
    values, label_index = np.unique(labels, return_inverse=True)
    if len(values) == 1:
        return np.full(n, values[0], dtype=np.int32)
    counts = np.bincount(group * len(values) + label_index.reshape(-1), minlength=n * len(values))
    return values[np.argmax(counts.reshape(n, len(values)), axis=1)].astype(np.int32)


def RemoveStatisticalOutliers(cloud: Cloud, num_neighbors: int = 20, std_ratio: float = 2.0):
    """Removes points whose mean distance to their `num_neighbors` nearest neighbours exceeds
    the cloud's average by more than `std_ratio` standard deviations (open3d)."""
    if len(cloud) <= num_neighbors:
        return cloud
    _, kept = ToOpen3d(cloud).remove_statistical_outlier(
        nb_neighbors=num_neighbors, std_ratio=std_ratio
    )
    return cloud.select(np.asarray(kept, dtype=np.int64))


def EstimateNormals(
    cloud: Cloud,
    radius_m: float = 0.012,
    max_neighbors: int = 30,
    p_WViewpoint: Sequence[float] | None = None,
) -> Cloud:
    """The cloud with unit normals fitted to its neighbourhoods (open3d), oriented towards the
    viewpoint p_WViewpoint (the camera that saw the points) when given, else to agree with the
    cloud's existing normals, else towards +z."""
    if len(cloud) < 3:
        return Cloud(cloud.xyz, cloud.rgb, np.tile([0.0, 0.0, 1.0], (len(cloud), 1)), cloud.labels)
    pcd = ToOpen3d(Cloud(cloud.xyz))
    pcd.estimate_normals(
        o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=max_neighbors)
    )
    normals = np.asarray(pcd.normals).copy()
    if p_WViewpoint is not None:
        towards = np.asarray(p_WViewpoint, dtype=np.float64) - cloud.xyz
    elif cloud.normals is not None:
        towards = cloud.normals
    else:
        towards = np.array([[0.0, 0.0, 1.0]])
    flip = np.sum(normals * towards, axis=1) < 0
    normals[flip] *= -1
    return Cloud(cloud.xyz, cloud.rgb, _unit(normals), cloud.labels)


def ProjectOntoLocalPlanes(
    xyz: np.ndarray, neighbours: int = 16, chunk_points: int = 65_536
) -> np.ndarray:
    """The points (n, 3) moved onto the plane fitted (least squares) to each one's `neighbours`
    nearest points: the depth noise across a surface is removed, its shape kept where it is
    smooth at that scale (the moving-least-squares surface of order 1). A thin vertical part
    (a rack's spike, a wire) keeps its height: its points move sideways. Computed
    `chunk_points` at a time, so that a floor's million points need little memory."""
    xyz = np.asarray(xyz, dtype=np.float64)
    k = min(neighbours, len(xyz))
    if k < 3:
        return xyz.copy()
    out = np.empty_like(xyz)
    for first, part, mean, covariance in LocalCovariances(xyz, k, chunk_points):
        normal = np.linalg.eigh(covariance)[1][:, :, 0]  # Smallest eigenvalue's eigenvector.
        offset = np.einsum("ni,ni->n", part - mean, normal)
        out[first : first + len(part)] = part - offset[:, None] * normal
    return out
