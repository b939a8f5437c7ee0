"""`drake-place assets`: the object and placing-area libraries."""

from __future__ import annotations

import argparse
import logging

NAME = "assets"
HELP = "list the object and placing-area libraries (name, category or kind, file)"
EXAMPLE = "drake-place assets --json out/assets.json"

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from drake_place.io.json_output import AddOptionalJsonArgument

    AddOptionalJsonArgument(
        parser,
        'write {"objects": [...], "areas": [...]} to FILE (print it when no FILE is given)',
    )


def run(args: argparse.Namespace) -> int:
    from drake_place.io.json_output import CheckWritable, EmitJson
    from station.generators.library import INDEX_PATH, LoadLibrary

    CheckWritable(args.json)
    library = LoadLibrary()
    _LOG.info("%s: %d objects, %d areas", INDEX_PATH, len(library.objects), len(library.areas))
    data = {
        "objects": [
            {"name": o.name, "category": o.category, "file": o.file}
            for o in library.objects.values()
        ],
        "areas": [{"name": a.name, "kind": a.kind, "file": a.file} for a in library.areas.values()],
    }
    if args.json:
        EmitJson(args.json, data)
        return 0
    print(f"{len(data['objects'])} objects in {len(library.categories)} categories:")
    for category in library.categories:
        count = sum(o["category"] == category for o in data["objects"])
        print(f"  {category:<16} {count:>3}")
    print(f"{len(data['areas'])} areas of {len(library.area_kinds)} kinds:")
    for kind in library.area_kinds:
        count = sum(a["kind"] == kind for a in data["areas"])
        print(f"  {kind:<18} {count:>3}")
    return 0
