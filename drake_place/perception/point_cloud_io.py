"""Reading and writing point clouds: `.ply` and `.pcd` (open3d) and `.npz` (numpy).

Every format stores points (m), colours (0-255 RGB), normals and integer labels when present:
`.npz` as the arrays `xyz`, `rgb`, `normals`, `labels`; `.ply` and `.pcd` through open3d's tensor
point cloud (attributes `positions`, `colors`, `normals`, `labels`). Any bad file raises
`CloudFileError`, a `UserError` whose message starts with the file's name.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import open3d as o3d

from drake_place.cloud import Cloud, CloudError
from drake_place.errors import UserError

CLOUD_SUFFIXES = (".ply", ".pcd", ".npz")


class CloudFileError(UserError):
    """A point cloud file that cannot be read or written; the message names the file."""


def IsCloudFile(path: str | Path) -> bool:
    """Whether `path` names a point cloud by its suffix (.ply, .pcd, .npz)."""
    return Path(path).suffix.lower() in CLOUD_SUFFIXES


def ReadCloud(path: str | Path, min_points: int = 1) -> Cloud:
    """Reads a cloud from a .ply, .pcd or .npz file. Raises CloudFileError naming the file when
    it is missing, not a point cloud, has fewer than `min_points` points or NaN points."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CLOUD_SUFFIXES:
        raise CloudFileError(
            f"{path}: not a point cloud file (expected one of {', '.join(CLOUD_SUFFIXES)})"
        )
    if not path.is_file():
        raise CloudFileError(f"{path}: file not found")
    try:
        cloud = _read_npz(path) if suffix == ".npz" else _read_open3d(path, suffix)
        if len(cloud) == 0:
            raise CloudFileError(f"{path}: the cloud is empty (no points)")
        return cloud.require_valid(what=str(path), min_points=min_points)
    except CloudError as e:
        message = str(e)
        raise CloudFileError(message if message.startswith(str(path)) else f"{path}: {e}") from e


def WriteCloud(path: str | Path, cloud: Cloud) -> Path:
    """Writes `cloud` as .ply, .pcd or .npz (by the suffix of `path`); returns the path."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CLOUD_SUFFIXES:
        raise CloudFileError(f"{path}: cannot write this format (use .ply, .pcd or .npz)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".npz":
            arrays = {"xyz": cloud.xyz}
            for name in ("rgb", "normals", "labels"):
                if getattr(cloud, name) is not None:
                    arrays[name] = getattr(cloud, name)
            with path.open("wb") as f:
                np.savez_compressed(f, **arrays)
        else:
            _write_open3d(path, cloud)
    except OSError as e:
        raise CloudFileError(f"{path}: cannot write ({e.strerror or e})") from e
    return path


def _read_npz(path: Path) -> Cloud:
    if not zipfile.is_zipfile(path):
        raise CloudFileError(f"{path}: not an .npz point cloud (not a zip archive)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        raise CloudFileError(f"{path}: not a readable .npz file ({e})") from e
    if "xyz" not in arrays:
        raise CloudFileError(
            f"{path}: an .npz cloud needs an array 'xyz' (N x 3, m); found "
            f"{sorted(arrays) or 'no arrays'}"
        )
    return Cloud(
        xyz=arrays["xyz"],
        rgb=arrays.get("rgb"),
        normals=arrays.get("normals"),
        labels=arrays.get("labels"),
    )


def _looks_like(path: Path, suffix: str) -> bool:
    """Whether the file starts like a PLY or PCD file (open3d only warns on garbage)."""
    with path.open("rb") as f:
        head = f.read(4096)
    if suffix == ".ply":
        return head.startswith(b"ply")
    return b"FIELDS" in head and b"DATA" in head


def _read_open3d(path: Path, suffix: str) -> Cloud:
    if not _looks_like(path, suffix):
        raise CloudFileError(f"{path}: not a {suffix[1:].upper()} point cloud (bad header)")
    try:
        with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
            pcd = o3d.t.io.read_point_cloud(str(path))
    except Exception as e:  # open3d raises RuntimeError on files it cannot parse.
        message = " ".join(str(e).split())[:200]
        raise CloudFileError(f"{path}: not a readable {suffix[1:].upper()} file ({message})") from e
    point = pcd.point
    if "positions" not in point:
        raise CloudFileError(f"{path}: no points could be read")
    xyz = point.positions.numpy().astype(np.float64)
    rgb = normals = labels = None
    if "colors" in point:
        colors = point.colors.numpy()
        if np.issubdtype(colors.dtype, np.floating):
            colors = np.clip(np.rint(colors * 255.0), 0, 255)
        rgb = colors.astype(np.uint8)
    if "normals" in point:
        normals = point.normals.numpy().astype(np.float64)
    if "labels" in point:
        labels = point.labels.numpy().reshape(-1).astype(np.int32)
    return Cloud(xyz=xyz, rgb=rgb, normals=normals, labels=labels)


def _write_open3d(path: Path, cloud: Cloud) -> None:
    if len(cloud) == 0:
        raise CloudFileError(f"{path}: cannot write an empty cloud as {path.suffix} (use .npz)")
    pcd = o3d.t.geometry.PointCloud()
    pcd.point.positions = o3d.core.Tensor(cloud.xyz)
    if cloud.rgb is not None:
        pcd.point.colors = o3d.core.Tensor(cloud.rgb.astype(np.float32) / 255.0)
    if cloud.normals is not None:
        pcd.point.normals = o3d.core.Tensor(cloud.normals)
    if cloud.labels is not None:
        pcd.point.labels = o3d.core.Tensor(cloud.labels.reshape(-1, 1))
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        ok = o3d.t.io.write_point_cloud(str(path), pcd)
    if not ok:
        raise CloudFileError(f"{path}: open3d could not write this file")
