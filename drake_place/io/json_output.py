"""Writing a command's JSON result (and checking, before the work, that it can be written)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from drake_place.errors import UserError

# `--json` given without a FILE (listing commands): print the JSON on stdout.
STDOUT = "-"


def AddOptionalJsonArgument(parser, help_text: str) -> None:
    """`--json [FILE]`: write to FILE, or print to standard output (STDOUT) when no FILE is
    given; None when the flag is absent."""
    parser.add_argument(
        "--json", nargs="?", const=STDOUT, default=None, metavar="FILE", help=help_text
    )


def CheckWritable(path: Path | None, what: str = "--json") -> None:
    """Raises UserError (naming `what` and the file) when `path` could not be written: it is a
    folder, or its nearest existing ancestor is a file or read-only. Commands call this before
    their long work, so that a typo in an output path fails in a second, not after the run.
    Creates nothing. None (no output asked for) passes."""
    if path is None or str(path) == STDOUT:
        return
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{what} {path}: is a folder; expected a file name")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise UserError(f"{what} {path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"{what} {path}: folder {parent} is not writable")


def WriteJson(path: Path, data: dict | list) -> Path:
    """Writes `data` as indented JSON to `path` (creating its folder); returns the path."""
    path = Path(path)
    CheckWritable(path, "cannot write JSON to")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n")
    except OSError as e:
        raise UserError(f"{path}: cannot write JSON ({e.strerror})") from e
    return path


def EmitJson(target: str | Path, data: dict | list) -> None:
    """`--json [FILE]` of the listing commands: prints `data` on stdout for STDOUT, else writes
    it to the file and says so."""
    if str(target) == STDOUT:
        print(json.dumps(data, indent=2))
    else:
        print(f"wrote {WriteJson(Path(target), data)}")


def RunRecord() -> dict:
    """What made a result: `{"command": the command line, "commit": the checkout's git commit
    (with "-dirty" when it has uncommitted changes; None outside a git checkout)}`."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    commit = None
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
        commit += "-dirty" if dirty else ""
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {"command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]), "commit": commit}
