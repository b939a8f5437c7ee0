"""Finding the placement model a command uses: the user's file, or the shipped default."""

from __future__ import annotations

import hashlib
from pathlib import Path

from drake_place.errors import UserError
from drake_place.learning import DefaultModelPath, LoadPlacementModel, ModelFileError


def LoadPlacementModelForUser(path: Path | None):
    """The model at `path` (or the shipped default when None); a missing or incompatible file
    raises UserError naming it."""
    path = Path(path) if path is not None else DefaultModelPath()
    if not path.is_file():
        hint = "" if path != DefaultModelPath() else " (make default-model rebuilds it)"
        raise UserError(f"--model {path}: file not found{hint}")
    try:
        return LoadPlacementModel(path)
    except ModelFileError as e:
        raise UserError(str(e)) from e


def ModelRecord(path: Path | None) -> dict:
    """Which model a result used: `{"file": its path, "digest": the first 16 hex digits of its
    SHA-256}` (the shipped default when `path` is None), as experiment records name it."""
    path = Path(path) if path is not None else DefaultModelPath()
    return {"file": str(path), "digest": hashlib.sha256(path.read_bytes()).hexdigest()[:16]}
