"""Random scenes composed from the libraries: `drake-place scenes generate --seed S --kind K`.

A generated scene is a `SceneSpec` (station/scenes/scene_specs.py), written by the same
`scenario_text` as the shipped ones, so it loads, builds and runs wherever a shipped scenario
does. The same (kind, seed) gives the same file, byte for byte. Lengths in m, angles in
degrees, in the world's x-y plane (z up).

Layout, as the shipped room scenes (`apt_1`, `office_1`, `kitchen`) arrange theirs:
- POLAR (the WAM on its mobile base) starts at the origin, in a square room [-R, R]^2 (R: the
  kind's `room_half_size_m`, station/scenes/scene_recipes.py; no walls are modelled, as in the
  shipped scenes).
- The objects start on staging tables (STAGING_ASSET), as many as they need (shelf-packed by
  `scene_specs._pack`), in seeded ones of the four STAGING_SLOTS: on a ring around the robot,
  with corridors between them and a clear strip ACCESS_M wide around each.
- "wall" areas (shelves, fridge, cabinet, couch, counter, sink, hooks, ...) stand with their back
  to a side of the room and their front (FRONT_DEG, in the model frame) facing into it, with a
  strip ACCESS_M deep in front of them where nothing else stands; "free" ones (a dining table, a
  desk, a recycle bin) stand anywhere but within ACCESS_M of the robot's start, turned to face
  it (to the nearest 90 degrees); the floor patch lies in a
  corner; racks, holders and organisers ("on NAME") stand at the front edge of that table's or
  counter's top (its `surface` frame), where the arm reaches them.
- Valid when `scene_specs._check_layout` finds no floor footprints overlapping and
  `polar_reach.CheckReach` finds every area and staging table within POLAR's reach: a base
  position (its chassis' turning circle clear of every footprint and inside the room) connected
  to the start by free floor within STANDOFF_M of it (the farthest stand-off
  `station.control.base_placement` tries).

Objects: `object_count` of them (20..50), of the kind's categories (`category_weights`) that have
an area graded good (2) or best (3) in the scene (station/preferences.yaml); a category whose
best area there is only good is drawn half as often. The instances of each category are drawn by
`scene_specs._draw_objects` with the scene's seed, like the shipped scenes'.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from station.generators.library import Library, LoadLibrary
from station.scenes.polar_reach import (
    CHASSIS_RADIUS_M,
    Box,
    CheckReach,
    WorldFootprints,
    _Footprint,
    _Traversable,
    _Unreachable,
)
from station.scenes.scene_recipes import RECIPES, AreaRecipe, SceneRecipe
from station.scenes.scene_specs import (
    AreaPlacement,
    SceneSpec,
    _check_layout,
    _draw_objects,
    _pack,
    _piles,
    scenario_text,
)

STAGING_ASSET = "flat_surface_table_1"
STAGING_RING_M = 1.9  # Distance of a staging table's centre from the robot's start.
# (x, y, yaw) of the four staging slots: on the ring, long side across the radius, so that the
# diagonal corridors between neighbours are over a metre wide.
STAGING_SLOTS: tuple[tuple[float, float, float], ...] = (
    (STAGING_RING_M, 0.0, 90.0),
    (0.0, STAGING_RING_M, 180.0),
    (-STAGING_RING_M, 0.0, -90.0),
    (0.0, -STAGING_RING_M, 0.0),
)
ACCESS_M = 2 * CHASSIS_RADIUS_M + 0.05  # Clear strip in front of a wall area, around a table.
GAP_M = 0.05  # Least gap between two footprints (scene_specs._check_layout asks for 0.03).
WALL_GAP_M = 0.02  # Between a wall area's back and the room's side.
SURFACE_MARGIN_M = 0.03  # Between an area standing on a top and the top's edge, or another.
MAX_LAYOUTS = 40  # Layouts tried (each with the areas drawn afresh) before giving up.
MAX_PROPOSALS = 150  # Poses tried for one area in one layout.

# The direction an area's front faces, in its model frame (deg about z): shelving, fridges,
# cabinets, couches, hooks, whiteboards, drawers and closets open along +x; tables, counters,
# desks and sinks are long along x, their front along +y.
FRONT_DEG = {"flat_surface": 90.0, "sink": 90.0}
# Yaw (deg) of an area standing on a top, relative to the top's frame: a stemware holder's slots
# open at its -x, turned to the top's front (+y).
SURFACE_YAW_DEG = {"stemware_holder": -90.0}
# The side of the room a wall area backs onto -> the direction (deg) of its front, into the room.
WALL_INWARD_DEG = {"+x": 180.0, "+y": -90.0, "-x": 0.0, "-y": 90.0}

SCENE_KINDS: tuple[str, ...] = tuple(RECIPES)


class SceneGenerationError(ValueError):
    """A scene that cannot be generated: an unknown kind, a bad seed, or no valid layout."""


@dataclass(frozen=True)
class _Placed:
    """An area placed in a layout attempt: its placement, its footprint (in W; on a top, in the
    top's frame) and clear strip."""

    placement: AreaPlacement
    body: Box
    access: Box | None
    traversable: bool  # A floor patch: POLAR drives over it.


def _Overlap(a: Box, b: Box, margin: float = 0.0) -> bool:
    """Whether boxes a and b come closer than `margin` (m), as scene_specs._check_layout judges."""
    return (
        a[0] < b[1] + margin
        and b[0] < a[1] + margin
        and a[2] < b[3] + margin
        and b[2] < a[3] + margin
    )


def _WrapDeg(angle: float) -> float:
    """`angle` (deg) in (-180, 180]."""
    wrapped = (angle + 180.0) % 360.0 - 180.0
    return 180.0 if wrapped == -180.0 else wrapped + 0.0


def _DrawAreas(
    recipe: SceneRecipe, library: Library, rng: np.random.Generator
) -> list[tuple[AreaRecipe, str]]:
    """The recipe's areas drawn by their chances (an area "on" another only with it), each with
    a library asset of its kind and designs."""
    present: list[tuple[AreaRecipe, str]] = []
    names = set()
    for area in recipe.areas:
        if rng.random() >= area.chance:
            continue
        if area.where.startswith("on ") and area.where[3:] not in names:
            continue
        pool = sorted(
            name
            for name, asset in library.areas.items()
            if asset.kind == area.kind and (not area.designs or asset.design in area.designs)
        )
        if not pool:
            raise SceneGenerationError(f"area {area.name}: the library has no {area.kind}")
        present.append((area, pool[int(rng.integers(len(pool)))]))
        names.add(area.name)
    return present


def _LayoutOrder(chosen: list[tuple[AreaRecipe, str]], library: Library) -> list[int]:
    """Indices of `chosen` in the order they are placed: the corner patch, the wall areas widest
    first, the free-standing ones, then those standing on a top (after their parent)."""
    rank = {"corner": 0, "wall": 1, "free": 2}

    def key(i: int) -> tuple[int, float]:
        area, asset = chosen[i]
        a = library.areas[asset]
        width = max(a.bbox_max[0] - a.bbox_min[0], a.bbox_max[1] - a.bbox_min[1])
        return rank.get(area.where, 3), -width

    return sorted(range(len(chosen)), key=key)


def _WallProposal(
    area: AreaRecipe, asset: str, library: Library, half: float, rng: np.random.Generator
) -> tuple[AreaPlacement, Box, Box]:
    """A pose with the area's back WALL_GAP_M off a random side of the room [-half, half]^2 (m)
    and its front into the room, anywhere along that side; its footprint and the strip ACCESS_M
    deep in front of it."""
    side = ("+x", "+y", "-x", "-y")[int(rng.integers(4))]
    kind = library.areas[asset].kind
    yaw = _WrapDeg(WALL_INWARD_DEG[side] - FRONT_DEG.get(kind, 0.0))
    x0, x1, y0, y1 = _Footprint(library, asset, 0.0, 0.0, yaw)
    edge = half - WALL_GAP_M
    if side in ("+x", "-x"):
        x = edge - x1 if side == "+x" else -edge - x0
        y = rng.uniform(-edge - y0, edge - y1)
    else:
        y = edge - y1 if side == "+y" else -edge - y0
        x = rng.uniform(-edge - x0, edge - x1)
    x, y = round(float(x), 2), round(float(y), 2)
    body = _Footprint(library, asset, x, y, yaw)
    access = {
        "+x": (body[0] - ACCESS_M, body[0], body[2], body[3]),
        "-x": (body[1], body[1] + ACCESS_M, body[2], body[3]),
        "+y": (body[0], body[1], body[2] - ACCESS_M, body[2]),
        "-y": (body[0], body[1], body[3], body[3] + ACCESS_M),
    }[side]
    return AreaPlacement(area.name, asset, xy=(x, y), yaw_deg=yaw), body, access


def _FreeProposal(
    area: AreaRecipe, asset: str, library: Library, half: float, rng: np.random.Generator
) -> tuple[AreaPlacement, Box, None]:
    """A pose anywhere in the room [-half, half]^2 (m), the front turned towards the robot's
    start (to the nearest 90 degrees); its footprint (it may stick out of the room)."""
    x, y = (round(float(v), 2) for v in rng.uniform(-half, half, 2))
    kind = library.areas[asset].kind
    facing = math.degrees(math.atan2(-y, -x))  # Towards the robot's start.
    yaw = _WrapDeg(90.0 * round((facing - FRONT_DEG.get(kind, 0.0)) / 90.0))
    body = _Footprint(library, asset, x, y, yaw)
    return AreaPlacement(area.name, asset, xy=(x, y), yaw_deg=yaw), body, None


def _CornerProposal(
    area: AreaRecipe, asset: str, library: Library, half: float, rng: np.random.Generator
) -> tuple[AreaPlacement, Box, None]:
    """A pose filling a random corner of the room [-half, half]^2 (m); its footprint."""
    sx, sy = (1 if v else -1 for v in rng.integers(2, size=2))
    x0, x1, y0, y1 = _Footprint(library, asset, 0.0, 0.0, 0.0)
    edge = half - WALL_GAP_M
    x = edge - x1 if sx > 0 else -edge - x0
    y = edge - y1 if sy > 0 else -edge - y0
    x, y = round(float(x), 2), round(float(y), 2)
    body = _Footprint(library, asset, x, y, 0.0)
    return AreaPlacement(area.name, asset, xy=(x, y)), body, None


def _SurfaceProposal(
    area: AreaRecipe,
    asset: str,
    parent: AreaPlacement,
    library: Library,
    rng: np.random.Generator,
) -> tuple[AreaPlacement, Box] | None:
    """A pose at the front edge (+y) of the parent's top, in the parent's frame, and the box it
    covers there; None when it does not fit."""
    top = library.areas[parent.asset]
    kind = library.areas[asset].kind
    yaw = SURFACE_YAW_DEG.get(kind, 0.0)
    x0, x1, y0, y1 = _Footprint(library, asset, 0.0, 0.0, yaw)
    lo = top.bbox_min[0] + SURFACE_MARGIN_M - x0
    hi = top.bbox_max[0] - SURFACE_MARGIN_M - x1
    y = top.bbox_max[1] - SURFACE_MARGIN_M - y1
    if hi < lo or y + y0 < top.bbox_min[1] + SURFACE_MARGIN_M:
        return None
    x, y = round(float(rng.uniform(lo, hi)), 2), round(float(y), 2)
    placement = AreaPlacement(area.name, asset, f"{parent.name}::surface", (x, y), yaw)
    return placement, _Footprint(library, asset, x, y, yaw)


def _StagingBoxes(
    library: Library, staging: Sequence[tuple[float, float, float]]
) -> list[tuple[Box, Box]]:
    """(footprint, clear strip around it) of every staging table (x, y, yaw)."""
    boxes = []
    for x, y, yaw in staging:
        b = _Footprint(library, STAGING_ASSET, x, y, yaw)
        boxes.append((b, (b[0] - ACCESS_M, b[1] + ACCESS_M, b[2] - ACCESS_M, b[3] + ACCESS_M)))
    return boxes


def _Fits(
    body: Box,
    access: Box | None,
    traversable: bool,
    placed: Sequence[_Placed],
    fixed: Sequence[tuple[Box, Box]],
) -> bool:
    """Whether a proposed floor footprint keeps clear of what is placed (areas; `fixed`: the
    staging tables' and the robot's footprints with their clear strips): GAP_M from every
    footprint; an obstacle (not `traversable`) off every clear strip; its own strip off every
    obstacle."""
    on_floor = [p for p in placed if p.placement.parent == "world"]
    bodies = [(p.body, p.traversable) for p in on_floor] + [(b, False) for b, _ in fixed]
    strips = [p.access for p in on_floor if p.access is not None] + [s for _, s in fixed]
    if any(_Overlap(body, b, GAP_M) for b, _ in bodies):
        return False
    if not traversable and any(_Overlap(body, s) for s in strips):
        return False
    return access is None or not any(_Overlap(access, b) for b, t in bodies if not t)


def _LayOut(
    recipe: SceneRecipe,
    chosen: list[tuple[AreaRecipe, str]],
    staging: Sequence[tuple[float, float, float]],
    library: Library,
    rng: np.random.Generator,
) -> list[AreaPlacement] | None:
    """One attempt at placing the chosen areas around the staging tables (x, y, yaw); the
    placements in the recipe's order, or None when one of them finds no valid pose."""
    half = recipe.room_half_size_m
    # POLAR as scene_specs._check_layout sees it, starting in the open.
    robot: Box = (-0.35, 0.35, -0.3, 0.3)
    around = (robot[0] - ACCESS_M, robot[1] + ACCESS_M, robot[2] - ACCESS_M, robot[3] + ACCESS_M)
    fixed = _StagingBoxes(library, staging) + [(robot, around)]
    staging_obstacles = [b for b, _ in fixed[:-1]]
    placed: dict[str, _Placed] = {}
    on_top: dict[str, list[Box]] = {}  # Parent -> boxes taken on its top (its frame).
    proposers = {"wall": _WallProposal, "free": _FreeProposal, "corner": _CornerProposal}
    for index in _LayoutOrder(chosen, library):
        area, asset = chosen[index]
        for _ in range(MAX_PROPOSALS):
            if area.where.startswith("on "):
                parent = placed[area.where[3:]].placement
                proposal = _SurfaceProposal(area, asset, parent, library, rng)
                if proposal is None:
                    return None
                placement, local = proposal
                taken = on_top.setdefault(parent.name, [])
                if any(_Overlap(local, b, SURFACE_MARGIN_M) for b in taken):
                    continue
                candidate = _Placed(placement, local, None, False)
            else:
                placement, body, access = proposers[area.where](area, asset, library, half, rng)
                if max(abs(v) for v in body) > half:
                    continue
                traversable = _Traversable(library, asset)
                if not _Fits(body, access, traversable, list(placed.values()), fixed):
                    continue
                candidate = _Placed(placement, body, access, traversable)
            trial = {**placed, area.name: candidate}
            spec = SceneSpec("layout", "", "polar", tuple(p.placement for p in trial.values()), ())
            targets = WorldFootprints(spec, library)
            obstacles = staging_obstacles + [
                p.body
                for p in trial.values()
                if p.placement.parent == "world" and not p.traversable
            ]
            targets |= {f"staging{k}": b for k, b in enumerate(staging_obstacles)}
            if _Unreachable(obstacles, targets, (0.0, 0.0), half):
                continue
            placed = trial
            if area.where.startswith("on "):
                on_top[area.where[3:]].append(candidate.body)
            break
        else:
            return None
    # In the recipe's order, parents before what stands on them.
    order = {area.name: k for k, (area, _) in enumerate(chosen)}
    return [placed[name].placement for name in sorted(placed, key=order.__getitem__)]


def _DrawObjectCounts(
    recipe: SceneRecipe,
    area_kinds: set[str],
    library: Library,
    rng: np.random.Generator,
    count: int,
) -> dict[str, int]:
    """{category: count} of `count` objects: the recipe's categories with a good (2) or best
    (3) area kind among `area_kinds`, drawn one object at a time by weight (halved when the
    best there is only good), never more than the library has of a category."""
    weights, pool = {}, {}
    for category, weight in recipe.category_weights.items():
        best = max(library.grade(category, kind) for kind in area_kinds)
        if best >= 2:
            weights[category] = weight * (1.0 if best == 3 else 0.5)
            pool[category] = sum(o.category == category for o in library.objects.values())
    if sum(pool.values()) < count:
        raise SceneGenerationError(f"{count} objects wanted, the library has {sum(pool.values())}")
    counts = dict.fromkeys(weights, 0)
    for _ in range(count):
        open_ = [c for c in weights if counts[c] < pool[c]]
        p = np.array([weights[c] for c in open_])
        counts[open_[int(rng.choice(len(open_), p=p / p.sum()))]] += 1
    return {c: n for c, n in counts.items() if n}


def StagingTablesNeeded(library: Library, objects: dict[str, int], seed: int) -> int:
    """How many staging tables (STAGING_ASSET) the objects drawn with `seed` take, packed as
    scene_specs.build_scenario packs them."""
    probe = SceneSpec("probe", "", "polar", (), objects, seed=seed)
    staging = library.areas[STAGING_ASSET]
    size = (
        staging.bbox_max[0] - staging.bbox_min[0] - 0.06,
        staging.bbox_max[1] - staging.bbox_min[1] - 0.06,
    )
    return len(_pack(library, _piles(library, _draw_objects(library, probe)), size))


def GenerateScene(kind: str, seed: int, library: Library | None = None) -> SceneSpec:
    """A random, valid scene of `kind` (one of SCENE_KINDS) for POLAR; the same (kind, seed)
    gives the same scene. Raises SceneGenerationError for an unknown kind or a negative seed."""
    if kind not in RECIPES:
        raise SceneGenerationError(f"kind {kind!r}: expected one of {', '.join(SCENE_KINDS)}")
    if seed < 0:
        raise SceneGenerationError(f"seed {seed}: expected 0 or more")
    library = library or LoadLibrary()
    recipe = RECIPES[kind]
    rng = np.random.default_rng([seed, zlib.crc32(kind.encode())])
    for _ in range(MAX_LAYOUTS):
        chosen = _DrawAreas(recipe, library, rng)
        area_kinds = {library.areas[asset].kind for _, asset in chosen}
        count = int(rng.integers(recipe.object_count[0], recipe.object_count[1] + 1))
        objects = _DrawObjectCounts(recipe, area_kinds, library, rng, count)
        tables = StagingTablesNeeded(library, objects, seed)
        if tables > len(STAGING_SLOTS):
            continue
        staging = tuple(STAGING_SLOTS[int(k)] for k in rng.permutation(len(STAGING_SLOTS)))
        areas = _LayOut(recipe, chosen, staging[:tables], library, rng)
        if areas is not None:
            break
    else:
        raise SceneGenerationError(f"{kind} seed {seed}: no valid layout in {MAX_LAYOUTS} tries")
    spec = SceneSpec(
        name=f"{kind}_{seed}",
        comment=f"generated {kind}, seed {seed}: {len(areas)} areas, {count} objects (POLAR).",
        robot="polar",
        areas=tuple(areas),
        objects=objects,
        staging=staging[:tables],
        staging_asset=STAGING_ASSET,
        seed=seed,
        extra={"kind": kind},
    )
    _check_layout(spec, library)
    CheckReach(spec, library, recipe.room_half_size_m)
    return spec


def GeneratedSceneText(spec: SceneSpec, library: Library) -> str:
    """The scenario YAML of a scene made by GenerateScene, its header naming the command."""
    command = f"drake-place scenes generate --kind {spec.extra['kind']} --seed {spec.seed}"
    return scenario_text(spec, library, generated_by=f"`{command}`")


def SceneSummary(spec: SceneSpec, library: Library) -> dict:
    """What a generated scene holds, as plain data: its areas (name, asset, kind, parent frame,
    x, y in m, yaw in deg), its objects (per category, and the instances drawn) and its staging
    tables."""
    objects = dict(spec.objects) if isinstance(spec.objects, dict) else {}
    return {
        "name": spec.name,
        "kind": spec.extra.get("kind"),
        "robot": spec.robot,
        "seed": spec.seed,
        "areas": [
            {
                "name": a.name,
                "asset": a.asset,
                "kind": library.areas[a.asset].kind,
                "parent": a.parent,
                "xy": list(a.xy),
                "yaw_deg": a.yaw_deg,
            }
            for a in spec.areas
        ],
        "area_kinds": sorted({library.areas[a.asset].kind for a in spec.areas}),
        "objects": objects,
        "num_objects": sum(objects.values()),
        "object_names": _draw_objects(library, spec),
        "staging_tables": len(spec.staging),
    }
