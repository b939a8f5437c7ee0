"""Fusing several views of one thing into one cloud.

Views are registered in the world frame W by the poses of the cameras that took them (exact in
simulation); `refine_max_distance_m` > 0 additionally aligns each view to the ones before it by
point-to-plane ICP, for real scans whose camera poses are only approximately known. Duplicates
where views overlap are merged by a voxel filter.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import open3d as o3d

from drake_place.cloud import Cloud
from drake_place.perception.preprocessing import ToOpen3d, VoxelDownsample


def Concatenate(clouds: Sequence[Cloud]) -> Cloud:
    """One cloud of all points of `clouds` (optional arrays kept only if every cloud has them)."""
    clouds = [c for c in clouds if len(c)]
    if not clouds:
        return Cloud(np.zeros((0, 3)))

    def stack(name: str):
        arrays = [getattr(c, name) for c in clouds]
        return None if any(a is None for a in arrays) else np.concatenate(arrays)

    return Cloud(
        xyz=stack("xyz"), rgb=stack("rgb"), normals=stack("normals"), labels=stack("labels")
    )


def FuseViews(views: Sequence[Cloud], voxel_m: float, refine_max_distance_m: float = 0.0) -> Cloud:
    """Fuses views already expressed in W: optionally refined by ICP (each view onto the union
    of the previous ones, within `refine_max_distance_m`), concatenated, then voxel-filtered
    with edge `voxel_m` (m) so overlapping views leave one point per voxel."""
    views = [v for v in views if len(v)]
    if refine_max_distance_m > 0 and len(views) > 1:
        views = _refine(views, refine_max_distance_m)
    return VoxelDownsample(Concatenate(views), voxel_m)


def _refine(views: list[Cloud], max_distance_m: float) -> list[Cloud]:
    registration = o3d.pipelines.registration
    fused = [views[0]]
    for view in views[1:]:
        target = Concatenate(fused)
        target_pcd = ToOpen3d(target)
        if target.normals is None:
            target_pcd.estimate_normals(
                o3d.geometry.KDTreeSearchParamHybrid(radius=4 * max_distance_m, max_nn=30)
            )
        result = registration.registration_icp(
            ToOpen3d(view),
            target_pcd,
            max_distance_m,
            np.eye(4),
            registration.TransformationEstimationPointToPlane(),
            registration.ICPConvergenceCriteria(max_iteration=50),
        )
        fused.append(view.transformed(np.asarray(result.transformation)))
    return fused
