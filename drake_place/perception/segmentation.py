"""Segmentation: one cloud per object and per placing area.

In simulation every pixel carries the renderer's label, which our stations set to the plant's
body index; `LabelSegmentMap` maps body indices to the scenario's objects and areas and
`SegmentByLabels` splits a cloud by it. A cloud with no labels (a real scan loaded from a file)
goes through `SegmentGeometric`: RANSAC removes the supporting plane (an area), then open3d's
Euclidean (DBSCAN) clustering splits what stands on it into objects.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_place.cloud import Cloud
from drake_place.perception.preprocessing import ToOpen3d, VoxelDownsample

OBJECT = "object"
AREA = "area"


@dataclass(frozen=True)
class Segment:
    """The cloud of one object or one placing area, in the world frame W."""

    name: str  # The object's or area's model instance name (or object_K/area_K if unlabelled).
    kind: str  # OBJECT or AREA.
    cloud: Cloud
    num_views: int = 1  # How many camera views were fused into it.

    def Summary(self) -> dict:
        """The JSON summary: name, kind, point count, axis-aligned bounding box in W (m)."""
        xyz = self.cloud.xyz
        bbox = (
            {"min": xyz.min(axis=0).round(5).tolist(), "max": xyz.max(axis=0).round(5).tolist()}
            if len(xyz)
            else None
        )
        return {"name": self.name, "kind": self.kind, "point_count": len(xyz), "bbox": bbox}


@dataclass(frozen=True)
class SegmentName:
    """What a label stands for."""

    name: str
    kind: str


def LabelSegmentMap(
    plant: MultibodyPlant, object_names: Sequence[str], area_names: Sequence[str]
) -> dict[int, SegmentName]:
    """Renderer label (= body index) -> segment, for every body of each object and area model
    instance. Other bodies (the robot, furniture) map to nothing."""
    segments = {}
    for kind, names in ((OBJECT, object_names), (AREA, area_names)):
        for name in names:
            model = plant.GetModelInstanceByName(name)
            for index in plant.GetBodyIndices(model):
                segments[int(index)] = SegmentName(name, kind)
    return segments


def SegmentByLabels(cloud: Cloud, segment_of_label: Mapping[int, SegmentName]) -> list[Segment]:
    """Splits a labelled cloud into segments, in the order of `segment_of_label`'s first
    appearance of each name; points of other labels are dropped, segments with no points left
    out."""
    if cloud.labels is None:
        raise ValueError("SegmentByLabels: the cloud has no labels (use SegmentGeometric)")
    groups: dict[SegmentName, list[int]] = {}
    for label, segment in segment_of_label.items():
        groups.setdefault(segment, []).append(label)
    out = []
    for segment, labels in groups.items():
        mask = np.isin(cloud.labels, labels)
        if np.any(mask):
            out.append(Segment(segment.name, segment.kind, cloud.select(mask)))
    return out


@dataclass(frozen=True)
class GeometricSegmentationConfig:
    """Parameters of the geometric fallback segmentation."""

    # Voxel edge the cloud is first down-sampled to (m); 0 keeps every point.
    voxel_m: float = 0.004
    # RANSAC plane fit: inlier distance (m), iterations, and the smallest fraction of the points
    # a plane must hold to count as a supporting area.
    plane_distance_m: float = 0.008
    plane_iterations: int = 500
    min_plane_fraction: float = 0.1
    # How many planes to remove at most (the largest first); planes after the first must be
    # parallel to it within `max_plane_tilt_deg` and hold at least `min_plane_ratio` of its
    # points (supports such as a floor, a table and shelves do; a plane grazing the tops of a
    # few objects does not).
    max_planes: int = 3
    max_plane_tilt_deg: float = 10.0
    min_plane_ratio: float = 0.25
    # Points within this distance (m) of a plane decide which side the camera was on (below a
    # seen support the region next to it is hidden, so nearly empty) when no viewpoint is given.
    side_band_m: float = 0.3
    # Euclidean clustering (DBSCAN): neighbour distance (m) and core-point neighbours.
    cluster_distance_m: float = 0.02
    cluster_min_neighbors: int = 10
    # Clusters with fewer points are dropped as clutter.
    min_cluster_points: int = 50


def FitPlaneRansac(
    xyz: np.ndarray, distance_m: float, iterations: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """The plane (unit normal n, offset d with n.p + d = 0) with the most points within
    `distance_m`, refined by least squares on its inliers; and the inlier mask."""
    n_points = len(xyz)
    best_count, best = -1, None
    for _ in range(iterations):
        a, b, c = xyz[rng.choice(n_points, size=3, replace=False)]
        normal = np.cross(b - a, c - a)
        norm = np.linalg.norm(normal)
        if norm < 1e-12:
            continue
        normal /= norm
        count = np.count_nonzero(np.abs((xyz - a) @ normal) <= distance_m)
        if count > best_count:
            best_count, best = count, (normal, -normal @ a)
    if best is None:
        raise ValueError("FitPlaneRansac: every sample was degenerate (collinear points)")
    normal, offset = best
    inliers = np.abs(xyz @ normal + offset) <= distance_m
    centroid = xyz[inliers].mean(axis=0)
    _, _, vt = np.linalg.svd(xyz[inliers] - centroid, full_matrices=False)
    normal = vt[2] * np.sign(vt[2] @ normal or 1.0)
    offset = -normal @ centroid
    return np.append(normal, offset), np.abs(xyz @ normal + offset) <= distance_m


def SegmentGeometric(
    cloud: Cloud,
    config: GeometricSegmentationConfig = GeometricSegmentationConfig(),
    seed: int = 0,
    p_WViewpoint: Sequence[float] | None = None,
) -> list[Segment]:
    """Segments an unlabelled cloud, in any frame: the largest planes become areas `area_0`,
    ...; what lies on the camera's side of each (towards p_WViewpoint if given, else the side
    with more points near the plane) is clustered into objects `object_0`, ... (largest
    first)."""
    cloud = VoxelDownsample(cloud, config.voxel_m)
    rng = np.random.default_rng(seed)
    segments = []
    rest = cloud
    first_normal, first_count = None, 0
    for k in range(config.max_planes):
        if len(rest) < max(3, config.min_cluster_points):
            break
        plane, inliers = FitPlaneRansac(
            rest.xyz, config.plane_distance_m, config.plane_iterations, rng
        )
        if np.count_nonzero(inliers) < config.min_plane_fraction * len(cloud):
            break
        normal, offset = plane[:3], plane[3]
        count = np.count_nonzero(inliers)
        if first_normal is None:
            first_normal, first_count = normal, count
        elif (
            abs(normal @ first_normal) < np.cos(np.deg2rad(config.max_plane_tilt_deg))
            or count < config.min_plane_ratio * first_count
        ):
            break
        if p_WViewpoint is not None:
            flip = normal @ np.asarray(p_WViewpoint, dtype=float) + offset < 0
        else:
            signed = rest.xyz @ normal + offset
            near = (np.abs(signed) > config.plane_distance_m) & (
                np.abs(signed) <= config.side_band_m
            )
            flip = np.count_nonzero(near & (signed > 0)) < np.count_nonzero(near & (signed < 0))
        if flip:
            normal, offset = -normal, -offset
        segments.append(Segment(f"area_{k}", AREA, rest.select(inliers)))
        above = rest.xyz @ normal + offset > config.plane_distance_m
        rest = rest.select(above & ~inliers)
    if len(rest) >= config.min_cluster_points:
        labels = np.asarray(
            ToOpen3d(rest).cluster_dbscan(
                eps=config.cluster_distance_m, min_points=config.cluster_min_neighbors
            )
        )
        ids, counts = np.unique(labels[labels >= 0], return_counts=True)
        order = np.lexsort((ids, -counts))
        for rank, i in enumerate(k for k in order if counts[k] >= config.min_cluster_points):
            segments.append(Segment(f"object_{rank}", OBJECT, rest.select(labels == ids[i])))
    return segments
