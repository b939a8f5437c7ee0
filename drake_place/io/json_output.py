"""Writing a command's JSON result (and checking, before the work, that it can be written)."""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
import tempfile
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
    folder, or its nearest existing ancestor is a file or cannot take a new file (read-only,
    or a kernel's folder such as /proc). Commands call this before their long work, so that a
    typo in an output path fails in a second, not after the run. Leaves nothing behind. None
    (no output asked for) passes."""
    if path is None or str(path) == STDOUT:
        return
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{what} {path}: is a folder; expected a file name")
    _CheckCanCreateUnder(path, what)


def CheckWritableFolder(path: Path | None, what: str, holds: str = "the output") -> None:
    """Raises UserError (naming `what` and the folder) when `path` could not be made or written
    as a folder for `holds`: it is a file, or it (or its nearest existing ancestor) cannot take
    a new file. As CheckWritable, for commands that write a folder. None passes."""
    if path is None:
        return
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserError(f"{what} {path}: is a file; expected a folder for {holds}")
    _CheckCanCreateUnder(path / "file", what, path)


def _CheckCanCreateUnder(path: Path, what: str, shown: Path | None = None) -> None:
    """Raises UserError unless `path`'s nearest existing ancestor is a folder where a file can
    be created; the message shows `shown` (default `path`)."""
    shown = path if shown is None else shown
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise UserError(f"{what} {shown}: {parent} is a file, not a folder")
    if not _CanCreateFileIn(parent):
        raise UserError(f"{what} {shown}: folder {parent} is not writable")


def _CanCreateFileIn(folder: Path) -> bool:
    """Whether a file can be created in `folder`, found by creating an unnamed temporary one
    (gone when closed). `os.access` is not enough: it says yes to root even where the kernel
    refuses every new file (/proc, /sys)."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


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


@functools.cache
def CheckoutCommit() -> str | None:
    """The checkout's git commit (with "-dirty" when it has uncommitted changes; None outside a
    git checkout), read once per process: the CLI reads it when a command starts, so that a
    result records the code that ran even when the checkout changes before the run ends."""
    root = Path(__file__).resolve().parents[2]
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
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("-dirty" if dirty else "")


def RunRecord() -> dict:
    """What made a result: `{"command": the command line, "commit": CheckoutCommit()}`."""
    command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])
    return {"command": command, "commit": CheckoutCommit()}
