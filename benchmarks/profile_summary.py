"""The top entries of a cProfile file as JSON: `python -m benchmarks.profile_summary PROF --json
OUT [--top N]`. Each entry: the function (file:line name), its internal and cumulative seconds
and its call count; the record names the profile (its path and sha256) and this command's run
(command and commit), so that a profile quoted in a note can be traced to its file."""

from __future__ import annotations

import argparse
import hashlib
import json
import pstats
from pathlib import Path


def Summary(path: Path, top: int) -> dict:
    """The `top` entries of the profile at `path` by internal time, and its total."""
    stats = pstats.Stats(str(path))
    rows = []
    for (file, line, name), (_, calls, tottime, cumtime, _) in stats.stats.items():
        rows.append(
            {
                "function": f"{Path(file).name}:{line}({name})",
                "internal_seconds": tottime,
                "cumulative_seconds": cumtime,
                "calls": calls,
            }
        )
    rows.sort(key=lambda r: -r["internal_seconds"])
    return {
        "profile": str(path),
        "profile_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "total_seconds": stats.total_tt,
        "top": rows[:top],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("profile", type=Path)
    parser.add_argument("--json", type=Path, required=True)
    parser.add_argument("--top", type=int, default=25)
    args = parser.parse_args(argv)
    from drake_place.io.json_output import RunRecord

    summary = Summary(args.profile, args.top) | {"run": RunRecord()}
    args.json.write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
