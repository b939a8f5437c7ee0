"""`drake-place show`: a scenario's station in Meshcat, live or as a static HTML page."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

NAME = "show"
HELP = "open a scenario's station in Meshcat (or write it as static HTML)"
EXAMPLE = "drake-place show starter --html out/starter.html"

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="a shipped scenario name or a path to a scenario YAML")
    parser.add_argument("--port", type=int, default=None, help="Meshcat port (0: any free port)")
    parser.add_argument("--html", type=Path, default=None, help="write a static page and exit")
    parser.add_argument("--scenario-text", default="{}", help="inline YAML overriding the scenario")
    parser.add_argument("--seconds", type=float, default=None, help="serve this long, then quit")


def run(args: argparse.Namespace) -> int:
    from drake_place.io.json_output import CheckWritable
    from drake_place.visualization.meshcat_session import StartMeshcat
    from drake_place.visualization.scene_view import (
        BuildStation,
        LoadUserScenario,
        PublishStation,
        WriteStaticHtml,
    )

    CheckWritable(args.html, "--html")
    scenario, source = LoadUserScenario(args.scenario, args.scenario_text)
    _LOG.info("scenario from %s", source)
    meshcat = StartMeshcat(0 if args.html and args.port is None else args.port)
    start = time.perf_counter()
    station = BuildStation(scenario, source, meshcat)
    PublishStation(station)
    _LOG.info(
        "station built and published in %.1f s: areas %s, objects %s",
        time.perf_counter() - start,
        ", ".join(station.area_names) or "none",
        ", ".join(station.object_names) or "none",
    )
    if args.html:
        print(f"wrote {WriteStaticHtml(meshcat, args.html)}")
        return 0
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    try:
        if args.seconds is not None:
            time.sleep(args.seconds)
        else:
            print("Press Ctrl-C to quit.", flush=True)
            while True:
                time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    return 0
