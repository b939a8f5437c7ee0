"""JSON-lines files (one JSON value per line), strict JSON both ways.

JSON has no NaN or Infinity (RFC 8259), and Python's `json` writes and reads them unless told
not to, so a file written with its defaults may not be JSON. Here:

- `JsonLine` and `AppendJsonLine` write a non-finite float (Python's or numpy's) as null, numpy
  scalars and arrays as numbers and lists, and `allow_nan=False` guards the rest;
- `ReadJsonLines` refuses NaN, Infinity and -Infinity tokens and anything else that is not JSON
  with `JsonLinesError`, naming the file and the line.

Used by the trial records of the robot experiments (`evaluation.robot_trials.TrialRecords`) and
by the benchmark rows (`benchmarks/run.py`).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np


class JsonLinesError(ValueError):
    """A JSON-lines file that cannot be read; the message names the file and line."""


def Finite(value: Any) -> Any:
    """`value` with every non-finite float (NaN, inf) replaced by None, numpy scalars and arrays
    turned into Python numbers and lists, and tuples into lists; other values as they are."""
    if isinstance(value, dict):
        return {key: Finite(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [Finite(item) for item in value]
    if isinstance(value, np.ndarray):
        return Finite(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def JsonLine(value: Any, *, sort_keys: bool = False) -> str:
    """The one-line JSON text of `value` (no newline), non-finite floats as null (`Finite`)."""
    return json.dumps(Finite(value), sort_keys=sort_keys, allow_nan=False)


def AppendJsonLine(path: Path, value: Any, *, sort_keys: bool = False) -> None:
    """Appends `value` as one line to `path` (creating its folder), flushed to the disk, so that
    an interrupted run loses at most the line being written (see `ReadJsonLines`)."""
    path = Path(path)
    line = JsonLine(value, sort_keys=sort_keys) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(line)
        f.flush()
        os.fsync(f.fileno())


class _NonFiniteTokenError(Exception):
    def __init__(self, token: str):
        super().__init__(token)
        self.token = token


def _RejectConstant(token: str):
    raise _NonFiniteTokenError(token)


def ParseJsonLine(text: str, path: Path | str, number: int) -> Any:
    """The value of line `number` of `path` (for the messages), strictly: JsonLinesError for a
    NaN, Infinity or -Infinity token or for text that is not JSON."""
    try:
        return json.loads(text, parse_constant=_RejectConstant)
    except _NonFiniteTokenError as e:
        raise JsonLinesError(
            f"{path}:{number}: {e.token} is not JSON (a JSON-lines file writes a non-finite "
            "number as null)"
        ) from None
    except ValueError as e:
        raise JsonLinesError(f"{path}:{number}: not a JSON line ({e})") from None


def ReadJsonLines(path: Path, *, drop_cut_last_line: bool = False) -> list[tuple[int, Any]]:
    """(line number, value) of each non-blank line of `path`, read strictly (`ParseJsonLine`).

    With `drop_cut_last_line`, a last line that is not JSON and lacks its newline (an append cut
    short by an interruption) is dropped, and removed from the file, instead of raising. OSError
    when the file cannot be read."""
    path = Path(path)
    text = path.read_text()
    lines = text.splitlines()
    rows = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            rows.append((number, ParseJsonLine(line, path, number)))
        except JsonLinesError:
            cut = number == len(lines) and not text.endswith("\n")
            if not (drop_cut_last_line and cut):
                raise
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text("".join(x + "\n" for x in lines[:-1]))
            os.replace(tmp, path)
    return rows
