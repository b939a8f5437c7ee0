"""The candidate placements of `sampling.SamplePlacements` the way it computed them before
issue 20: every object point looked up in the height map at every location, and each landing
candidate's low points tested for penetration one candidate at a time with k-d-tree queries.
The reference that tests compare the sampler with, and the baseline of its benchmark.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from drake_place.candidates.sampling import CubeRotations, _LowerOnto, _MakeHeightMap
from drake_place.cloud import Cloud


def NaivePlacements(
    object_cloud: Cloud,
    base_cloud: Cloud,
    locations: np.ndarray,
    column_size_m: float = 0.005,
    tolerance_m: float = 0.001,
) -> list[tuple[int, np.ndarray]]:
    """(configuration, translation p_WO (3,)) of every kept candidate of the object (points in
    its frame O) over each XY location (L, 2), configurations in order, then locations: lowered
    onto the highest base point in each object point's column (of `column_size_m`), discarded
    when a base point within `column_size_m` horizontally of an object point lies above it by
    more than `tolerance_m`."""
    xyz = base_cloud.xyz
    height_map = _MakeHeightMap(xyz, column_size_m)
    tree = cKDTree(xyz[:, :2])
    kept = []
    for j, R in enumerate(CubeRotations()):
        p = object_cloud.xyz @ R.T
        p_WO, low = _LowerOnto(p, locations, height_map, tolerance_m)
        for translation, low_points in zip(p_WO, low, strict=True):
            if not np.isfinite(translation[2]):
                continue
            q = p[low_points] + translation
            near = tree.query_ball_point(q[:, :2], column_size_m)
            if any(
                n and xyz[n, 2].max() > z + tolerance_m for n, z in zip(near, q[:, 2], strict=True)
            ):
                continue
            kept.append((j, translation))
    return kept
