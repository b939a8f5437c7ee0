"""Finding the placement model a command uses: the user's file, or the shipped default."""

from __future__ import annotations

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
