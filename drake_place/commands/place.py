"""`drake-place place`: ranked placements of the user's objects (models, meshes or clouds) on the
user's areas, as JSON."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

NAME = "place"
HELP = "rank placements of your objects (SDFormat/URDF, mesh or cloud files) on your areas"
EXAMPLE = (
    "drake-place place --area station/models/areas/dish_rack_spikes_1.sdf "
    "--object station/models/objects/plate_1.sdf --perfect-clouds --top 5 --json out/place.json"
)
# An object fits on none of the areas when even its thinnest side is longer than this many
# times the longest horizontal side of the largest area: sampling would only balance it on top
# (and a huge object's cloud takes minutes to score). The shipped library's tightest pair, a
# martini glass on a pen cup, is at 1.4.
FIT_RATIO = 3.0

_LOG = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--area",
        action="append",
        required=True,
        metavar="FILE",
        help="a placing area: SDFormat/URDF model, mesh (.obj/.stl/.ply) or cloud (.ply/.pcd/.npz)",
    )
    parser.add_argument(
        "--object", action="append", required=True, metavar="FILE", help="an object to place"
    )
    parser.add_argument(
        "--area-pose",
        action="append",
        default=None,
        metavar="'X Y Z [R P Y]'",
        help="pose of each --area's model frame in W (m, deg), in order; default identity",
    )
    parser.add_argument("--model", type=Path, default=None, help="model file (default: shipped)")
    parser.add_argument("--top", type=int, default=5, help="placements per object (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of sampling and sensor noise")
    parser.add_argument("--json", type=Path, required=True, metavar="OUT", help="output JSON")
    parser.add_argument(
        "--package-xml",
        action="append",
        type=Path,
        default=[],
        help="a package.xml resolving package:// URIs in your models (repeatable)",
    )
    parser.add_argument(
        "--perfect-clouds",
        action="store_true",
        help="sample the models' surfaces exactly instead of perceiving them with the Kinect",
    )
    parser.add_argument(
        "--density", type=float, default=800.0, help="density of mesh objects (kg/m^3)"
    )
    parser.add_argument(
        "--mass",
        action="append",
        type=float,
        default=None,
        metavar="KG",
        help="mass of each mesh --object, in order, instead of its volume x --density (the "
        "inertia scaled to it); e.g. for a mesh with holes, whose volume is only estimated",
    )
    parser.add_argument(
        "--spacing",
        type=float,
        default=None,
        help="location grid (m; 0.02 one object, 0.10 several)",
    )
    parser.add_argument(
        "--solver", choices=("lp", "exact", "bnb"), default="lp", help="several objects: program"
    )
    parser.add_argument(
        "--allow-unplaced", action="store_true", help="several objects: partial plans"
    )
    parser.add_argument("--cache", type=Path, default=Path("out/models"), help="mesh model cache")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from drake_place.errors import UserError
    from drake_place.io.json_output import CheckWritable, CheckWritableFolder, RunRecord, WriteJson
    from drake_place.pipeline.placing import (
        ParsePose,
        PerceivedClouds,
        PerfectClouds,
        PlaceClouds,
        ResolveUserFiles,
    )
    from drake_place.scoring.model_loading import LoadPlacementModelForUser
    from station.generators.mesh_models import IsMeshFile
    from station.parsing import PackageXmlError

    if args.top < 1:
        raise UserError(f"--top {args.top}: expected at least 1")
    if not (args.density > 0 and np.isfinite(args.density)):
        raise UserError(f"--density {args.density}: expected a positive density (kg/m^3)")
    masses = args.mass or []
    for mass in masses:
        if not (mass > 0 and np.isfinite(mass)):
            raise UserError(f"--mass {mass}: expected a positive mass (kg)")
    if len(masses) > len(args.object):
        raise UserError(f"{len(masses)} --mass for {len(args.object)} --object")
    if args.spacing is not None and not args.spacing > 0:
        raise UserError(f"--spacing {args.spacing}: expected a positive grid spacing (m)")
    CheckWritable(args.json)
    if any(IsMeshFile(f) for f in args.area + args.object):
        CheckWritableFolder(args.cache, "--cache", "the mesh models")
    poses = args.area_pose or []
    if len(poses) > len(args.area):
        raise UserError(f"{len(poses)} --area-pose for {len(args.area)} --area")
    X_WA = [ParsePose(p, "--area-pose") for p in poses]
    X_WA += [np.eye(4)] * (len(args.area) - len(X_WA))
    model = LoadPlacementModelForUser(args.model)
    taken: set[str] = set()
    areas = ResolveUserFiles(args.area, "--area", args.cache, taken, args.density)
    objects = ResolveUserFiles(args.object, "--object", args.cache, taken, args.density, masses)
    for what, items in (("--area", areas), ("--object", objects)):
        for item in items:
            made = "" if item.model_path in (None, item.path) else f" made into {item.model_path}"
            _LOG.info("%s %s: %s%s", what, item.path, item.kind, made)
    clouds = PerfectClouds if args.perfect_clouds else PerceivedClouds
    try:
        object_clouds, area_clouds = clouds(objects, areas, X_WA, args.seed, args.package_xml)
    except PackageXmlError as e:
        raise UserError(str(e)) from e
    for o in object_clouds:
        _LOG.info("object %s: %d points", o.name, len(o.cloud_O.xyz))
    for a in area_clouds:
        _LOG.info("area %s: %d points", a.name, len(a.cloud_W.xyz))
    if len(objects) == 1 or not args.allow_unplaced:
        CheckObjectsFit(objects, object_clouds, area_clouds)
    result = PlaceClouds(
        object_clouds,
        area_clouds,
        model,
        top=args.top,
        seed=args.seed,
        spacing_m=args.spacing,
        solver=args.solver,
        allow_unplaced=args.allow_unplaced,
    )
    seconds = ", ".join(f"{step} {t:.2f} s" for step, t in result["seconds"].items())
    _LOG.info("scored %d candidate placements (%s)", result["num_scored"], seconds)
    WriteJson(args.json, result | {"seed": args.seed, "run": RunRecord()})
    for p in result["placements"]:
        if p["rank"] == 1:
            t = ", ".join(f"{v:.3f}" for v in p["translation"])
            print(f"{p['object']}: on {p['base']} at ({t}) m, score {p['score']:.3f}")
    print(f"wrote {args.json}")
    return 0


def CheckObjectsFit(objects, object_clouds, area_clouds) -> None:
    """Raises UserError naming the first object whose thinnest side is more than FIT_RATIO
    times the longest horizontal side of every area."""
    import numpy as np

    from drake_place.errors import UserError

    area_side = max(float(np.ptp(a.cloud_W.xyz[:, :2], axis=0).max()) for a in area_clouds)
    for item, cloud in zip(objects, object_clouds, strict=True):
        xyz = cloud.cloud_O.xyz - cloud.cloud_O.xyz.mean(axis=0)
        principal = xyz @ np.linalg.eigh(xyz.T @ xyz)[1]
        thinnest = min(float(np.ptp(xyz, axis=0).min()), float(np.ptp(principal, axis=0).min()))
        if thinnest > FIT_RATIO * area_side:
            raise UserError(
                f"--object {item.path}: fits on none of the areas: its thinnest side is "
                f"{thinnest:.2f} m, more than {FIT_RATIO:g} times the longest side of the "
                f"largest area ({area_side:.2f} m)"
            )
