"""Versioned model files: one `.npz` holding a JSON header and plain arrays, never a pickle.

Users share model files, and unpickling runs code, so a file holds only numbers and text:
`header` (a UTF-8 JSON string: the format name, the version, hyper-parameters, feature names,
how the model was made) and named float/int arrays. Files are written byte-for-byte
reproducibly: entries in sorted order, a fixed zip timestamp, deflate compression.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

# The zip timestamp of every entry (the earliest a zip can hold): same model -> same bytes.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


class ModelFileError(ValueError):
    """A model file that cannot be read; the message names the file and what was expected."""


def WriteModelFile(path: Path, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> Path:
    """Writes `header` (JSON-serialisable) and `arrays` to the .npz `path`, atomically."""
    path = Path(path)
    if "header" in arrays:
        raise ValueError("WriteModelFile: 'header' is reserved")
    entries = {"header": np.array(json.dumps(header, sort_keys=True))}
    for name, value in arrays.items():
        value = np.asarray(value)
        if value.dtype == object:
            raise ValueError(f"WriteModelFile: array '{name}' has dtype object")
        entries[name] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=".npz")
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for name in sorted(entries):
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, entries[name], allow_pickle=False)
                info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, buffer.getvalue(), compresslevel=9)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a model file is for sharing.
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def ReadModelFile(
    path: Path, format_name: str, version: int
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(header, arrays) of a model file of `format_name` and `version`; ModelFileError naming
    the file otherwise (missing, not an npz, another format, another version)."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: model file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except Exception as e:
        message = " ".join(str(e).split())[:200]
        raise ModelFileError(f"{path}: not a model file (cannot read it as .npz: {message})") from e
    if "header" not in arrays:
        raise ModelFileError(f"{path}: not a drake-place model file (no header)")
    try:
        header = json.loads(str(arrays.pop("header")))
    except ValueError as e:
        raise ModelFileError(f"{path}: not a drake-place model file (bad header)") from e
    found = header.get("format")
    if found != format_name:
        raise ModelFileError(f"{path}: a file of format '{found}', expected '{format_name}'")
    if header.get("version") != version:
        raise ModelFileError(
            f"{path}: {format_name} version {header.get('version')}, this drake-place reads "
            f"version {version}; retrain it (`drake-place train`, or `make default-model`)"
        )
    return header, arrays
