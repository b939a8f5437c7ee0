"""`Cloud`: the point cloud every stage passes on (perception -> sampling -> features).

Points are in metres, in the frame the owner says (usually the world W); colours are 0-255 RGB.
Optional arrays are None when unknown. Clouds are immutable by convention: functions return new
clouds rather than editing one in place.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


class CloudError(ValueError):
    """A cloud that cannot be used: empty, NaN points, mismatched arrays."""


@dataclass(frozen=True)
class Cloud:
    xyz: np.ndarray  # (N, 3) float64, metres.
    rgb: np.ndarray | None = None  # (N, 3) uint8.
    normals: np.ndarray | None = None  # (N, 3) float64, unit length.
    labels: np.ndarray | None = None  # (N,) int32, e.g. the renderer's label per point.

    def __post_init__(self) -> None:
        xyz = np.asarray(self.xyz, dtype=np.float64)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise CloudError(f"cloud points must have shape (N, 3), got {xyz.shape}")
        object.__setattr__(self, "xyz", xyz)
        n = len(xyz)
        for name, dtype, width in (("rgb", np.uint8, 3), ("normals", np.float64, 3)):
            value = getattr(self, name)
            if value is not None:
                value = np.asarray(value, dtype=dtype)
                if value.shape != (n, width):
                    raise CloudError(
                        f"cloud {name} must have shape ({n}, {width}), got {value.shape}"
                    )
                object.__setattr__(self, name, value)
        if self.labels is not None:
            labels = np.asarray(self.labels, dtype=np.int32)
            if labels.shape != (n,):
                raise CloudError(f"cloud labels must have shape ({n},), got {labels.shape}")
            object.__setattr__(self, "labels", labels)

    def __len__(self) -> int:
        return len(self.xyz)

    def select(self, mask_or_indices: np.ndarray) -> Cloud:
        """Returns the sub-cloud of the given boolean mask or indices."""
        pick = np.asarray(mask_or_indices)
        return Cloud(
            xyz=self.xyz[pick],
            rgb=None if self.rgb is None else self.rgb[pick],
            normals=None if self.normals is None else self.normals[pick],
            labels=None if self.labels is None else self.labels[pick],
        )

    def transformed(self, X_AB: np.ndarray) -> Cloud:
        """Returns the cloud with points (and normals) mapped by the 4x4 transform X_AB, i.e.
        from frame B to frame A."""
        X = np.asarray(X_AB, dtype=np.float64)
        R, p = X[:3, :3], X[:3, 3]
        return Cloud(
            xyz=self.xyz @ R.T + p,
            rgb=self.rgb,
            normals=None if self.normals is None else self.normals @ R.T,
            labels=self.labels,
        )

    def require_valid(self, what: str = "cloud", min_points: int = 1) -> Cloud:
        """Raises CloudError naming `what` when the cloud is empty, too small or not finite."""
        if len(self) < min_points:
            raise CloudError(f"{what}: needs at least {min_points} points, has {len(self)}")
        if not np.all(np.isfinite(self.xyz)):
            bad = int(np.count_nonzero(~np.all(np.isfinite(self.xyz), axis=1)))
            raise CloudError(f"{what}: {bad} of {len(self)} points are NaN or infinite")
        return self


def LocalCovariances(
    xyz: np.ndarray, neighbours: int, chunk_points: int = 65_536
) -> Iterator[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """The covariance of each point's `neighbours` nearest points (itself included), the points
    (n, 3) taken `chunk_points` at a time so that a floor's million neighbourhoods are never in
    memory at once: yields (first, part (m, 3), mean (m, 3), covariance (m, 3, 3)) with `part`
    = xyz[first : first + m]. The k-d tree queries use every core."""
    tree = cKDTree(xyz)
    k = min(neighbours, len(xyz))
    for first in range(0, len(xyz), chunk_points):
        part = xyz[first : first + chunk_points]
        _, index = tree.query(part, k=k, workers=-1)
        near = xyz[index.reshape(len(part), k)]  # (m, k, 3)
        mean = near.mean(axis=1)
        centred = near - mean[:, None, :]
        yield first, part, mean, np.matmul(centred.transpose(0, 2, 1), centred) / k
