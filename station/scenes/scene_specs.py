"""A scene as a `SceneSpec` and the scenario it makes (`build_scenario`, `scenario_text`): the
form the paper's scenes (`paper_scenes`), the robot trials' (`trial_scenes`) and the random ones
(`random_scenes`) are written in.

Each scene names its placing areas (library models welded at poses, on the ground or on another
area's `surface`), its robot, and the objects to place. Objects start on a `staging` table (or
tables) next to the robot, packed in rows by their footprint; identical flat things (plates,
bowls, discs) start in piles, as a dish-rack loading task would give them. The staging tables and
the ground are furniture, not placing areas (they are not in `area_kinds`).

Lengths in m, angles in degrees.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import yaml

from station.generators.library import Library

FURNITURE = "package://drake_place/models/furniture"
PILEABLE = ("plate", "bowl", "disc")


@dataclass(frozen=True)
class AreaPlacement:
    """Area model `asset` welded as instance `name` at (x, y, yaw) on `parent` (a frame name:
    'world' for the ground, or 'OTHER::surface'), plus `z` above the parent frame."""

    name: str
    asset: str
    parent: str = "world"
    xy: tuple[float, float] = (0.0, 0.0)
    yaw_deg: float = 0.0
    z: float = 0.0


@dataclass(frozen=True)
class PlateStand:
    """A plate stand (station/furniture_models.plate_stand_sdf, slots along x, PLATE_STAND_PITCH
    apart) welded as instance `name` at `xy` (m) on `parent`'s frame (e.g. 'table::surface', at
    `surface_height` (m) above the world's ground), holding `plates` standing on their edges,
    one plate every other slot (from slot 0), each plate's concave face towards +x."""

    name: str
    parent: str
    xy: tuple[float, float]
    parent_xy_W: tuple[float, float]  # Where the parent frame is in W (x, y).
    surface_height: float
    plates: tuple[str, ...]


PLATE_STAND_FILE = "package://drake_place/models/furniture/plate_stand.sdf"
PLATE_STAND_SLOTS = 3
PLATE_STAND_PITCH = 0.042  # Gap 0.034 m plus a 0.008 m ridge (furniture_models).
PLATE_STAND_BOARD = 0.012


@dataclass(frozen=True)
class SceneSpec:
    name: str
    comment: str
    robot: str  # panda or polar
    areas: tuple[AreaPlacement, ...]
    objects: tuple[str, ...] | dict[str, int]  # Object assets, or {category: count} to draw.
    staging: tuple[tuple[float, float, float], ...] = ((0.55, -0.55, 0.0),)  # (x, y, yaw) each.
    staging_asset: str = "flat_surface_table_1"
    robot_xy: tuple[float, float] = (0.0, 0.0)
    seed: int = 0
    extra: dict = field(default_factory=dict)
    # Where each pile goes on the first staging table ((x, y) in its frame, m, and optionally
    # its yaw, degrees), instead of shelf-packing (for scenes whose objects must all be within
    # a fixed arm's reach).
    pile_spots: tuple[tuple[float, ...], ...] | None = None
    # Most objects of one category in a pile at the start (1: none piled).
    max_pile_height: int = 4
    # Plates that start standing in a plate stand instead of on the staging table.
    plate_stand: PlateStand | None = None


def _yaw_matrix(yaw_deg: float) -> np.ndarray:
    c, s = np.cos(np.deg2rad(yaw_deg)), np.sin(np.deg2rad(yaw_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rpy_matrix(rpy_deg: Sequence[float]) -> np.ndarray:
    r, p, y = np.deg2rad(rpy_deg)
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _rpy_deg(R: np.ndarray) -> tuple[float, float, float]:
    """Roll-pitch-yaw (deg) of R = Rz(y) Ry(p) Rx(r)."""
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    if abs(np.cos(pitch)) < 1e-9:
        return (0.0, float(np.rad2deg(pitch)), float(np.rad2deg(np.arctan2(-R[0, 1], R[1, 1]))))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return tuple(float(np.rad2deg(a)) for a in (roll, pitch, yaw))


def _rest_extent(
    library: Library, name: str, yaw_deg: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (min, max) of object `name` in its rest pose turned by `yaw_deg` about the
    vertical (rotated, not translated)."""
    asset = library.objects[name]
    lo, hi = np.array(asset.bbox_min), np.array(asset.bbox_max)
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    rotated = corners @ (_yaw_matrix(yaw_deg) @ _rpy_matrix(asset.rest_rpy_deg)).T
    return rotated.min(axis=0), rotated.max(axis=0)


def _draw_objects(library: Library, spec: SceneSpec) -> list[str]:
    if isinstance(spec.objects, tuple):
        return list(spec.objects)
    rng = np.random.default_rng(spec.seed)
    names = []
    for category, count in spec.objects.items():
        pool = sorted(n for n, o in library.objects.items() if o.category == category)
        if count > len(pool):
            raise ValueError(
                f"scene {spec.name}: wants {count} {category}, library has {len(pool)}"
            )
        names += [pool[i] for i in sorted(rng.choice(len(pool), size=count, replace=False))]
    return names


def _piles(library: Library, names: list[str], max_height: int = 4) -> list[list[str]]:
    """Groups pileable objects of one category into piles of up to `max_height`."""
    piles, by_category = [], {}
    for name in names:
        category = library.objects[name].category
        if category in PILEABLE:
            by_category.setdefault(category, []).append(name)
        else:
            piles.append([name])
    for members in by_category.values():
        members.sort(key=lambda n: -library.objects[n].bbox_max[0])  # Largest at the bottom.
        piles += [members[i : i + max_height] for i in range(0, len(members), max_height)]
    return piles


def _pack(
    library: Library, piles: list[list[str]], size: tuple[float, float], margin: float = 0.03
) -> list[list[tuple[float, float, float]]]:
    """Shelf-packs piles onto tables of `size` (x, y), filling table by table in the order of
    `piles`; returns per table (x, y, yaw_deg) of each pile's model frame in the table frame.
    A pile too deep for the table is turned by 90 degrees."""
    tables: list[list[tuple[float, float, float, float, float]]] = [[]]
    x_cursor, y_cursor, row_depth = -size[0] / 2, -size[1] / 2, 0.0
    for pile in piles:
        yaw = 0.0
        lo, hi = _rest_extent(library, pile[0])
        if hi[1] - lo[1] + margin > size[1]:
            yaw = 90.0
            lo, hi = _rest_extent(library, pile[0], yaw)
        w, d = hi[0] - lo[0] + margin, hi[1] - lo[1] + margin
        if d > size[1] or w > size[0]:
            raise ValueError(f"{pile[0]} ({w:.2f} x {d:.2f} m) does not fit a staging table")
        if y_cursor + d > size[1] / 2:  # Next row.
            x_cursor += row_depth
            y_cursor, row_depth = -size[1] / 2, 0.0
        if x_cursor + w > size[0] / 2:  # Next table.
            tables.append([])
            x_cursor, y_cursor, row_depth = -size[0] / 2, -size[1] / 2, 0.0
        cx = x_cursor + w / 2 - (lo[0] + hi[0]) / 2
        cy = y_cursor + d / 2 - (lo[1] + hi[1]) / 2
        tables[-1].append((cx, cy, yaw, x_cursor + w / 2, y_cursor + d / 2, w, d))
        y_cursor += d
        row_depth = max(row_depth, w)
    return [_centred(table) for table in tables]


def _centred(placed: list[tuple]) -> list[tuple[float, float, float]]:
    """Shifts packed piles (x, y, yaw, slot centre x, slot centre y, width, depth) so that the
    slots' bounding box is centred on the table."""
    if not placed:
        return []
    x_lo = min(sx - w / 2 for *_, sx, _, w, _ in placed)
    x_hi = max(sx + w / 2 for *_, sx, _, w, _ in placed)
    y_lo = min(sy - d / 2 for *_, sy, _, d in placed)
    y_hi = max(sy + d / 2 for *_, sy, _, d in placed)
    dx, dy = -(x_lo + x_hi) / 2, -(y_lo + y_hi) / 2
    return [(x + dx, y + dy, yaw) for x, y, yaw, *_ in placed]


def _pose(xyz: Sequence[float], rpy_deg: Sequence[float] = (0, 0, 0)) -> dict:
    out: dict = {"translation": [round(float(v), 5) for v in xyz]}
    if any(abs(a) > 1e-9 for a in rpy_deg):
        out["rotation"] = {"_tag": "!Rpy", "deg": [round(float(a), 4) for a in rpy_deg]}
    return out


def build_scenario(spec: SceneSpec, library: Library) -> dict:
    """The scenario (as plain YAML data) of a scene."""
    directives = [
        {"add_model": {"name": "ground", "file": f"{FURNITURE}/ground.sdf"}},
        {"add_weld": {"parent": "world", "child": "ground::base"}},
    ]
    surface_height = {"world": 0.0}
    area_kinds = {}
    for area in spec.areas:
        asset = library.areas[area.asset]
        parent_height = surface_height[area.parent.split("::")[0]] if area.parent != "world" else 0
        del parent_height
        directives.append({"add_model": {"name": area.name, "file": asset.file}})
        directives.append(
            {
                "add_weld": {
                    "parent": area.parent,
                    "child": f"{area.name}::base",
                    "X_PC": _pose([area.xy[0], area.xy[1], area.z], (0, 0, area.yaw_deg)),
                }
            }
        )
        if asset.surface_height_m is not None:
            surface_height[area.name] = asset.surface_height_m
        area_kinds[area.name] = asset.kind
    robot: dict = {"kind": spec.robot}
    if spec.robot == "panda":
        directives.append(
            {"add_model": {"name": "robot_pedestal", "file": f"{FURNITURE}/pedestal.sdf"}}
        )
        directives.append(
            {
                "add_weld": {
                    "parent": "world",
                    "child": "robot_pedestal::base",
                    "X_PC": _pose([*spec.robot_xy, 0.0]),
                }
            }
        )
        robot["X_WB"] = _pose([*spec.robot_xy, 0.75])
        robot["X_WK"] = _pose([spec.robot_xy[0] + 1.9, spec.robot_xy[1], 1.9], (0, 40, 180))
    else:
        robot["X_WB"] = _pose([*spec.robot_xy, 0.0])
    # Objects: piles packed on the staging tables.
    names = _draw_objects(library, spec)
    if spec.plate_stand is not None:
        directives += _plate_stand_directives(spec.plate_stand)
        names = [n for n in names if n not in spec.plate_stand.plates]
    staging = library.areas[spec.staging_asset]
    table_size = (
        staging.bbox_max[0] - staging.bbox_min[0] - 0.06,
        staging.bbox_max[1] - staging.bbox_min[1] - 0.06,
    )
    piles = _piles(library, names, spec.max_pile_height)
    layout = _pack(library, piles, table_size)
    if spec.pile_spots is not None:
        if len(spec.pile_spots) != len(piles):
            raise ValueError(
                f"scene {spec.name}: {len(spec.pile_spots)} pile_spots for {len(piles)} piles"
            )
        layout = [[(s[0], s[1], s[2] if len(s) > 2 else 0.0) for s in spec.pile_spots]]
    if len(layout) > len(spec.staging):
        raise ValueError(
            f"scene {spec.name}: objects need {len(layout)} staging tables, "
            f"{len(spec.staging)} given"
        )
    objects = []
    pile_iter = iter(piles)
    for t, centres in enumerate(layout):
        sx, sy, syaw = spec.staging[t]
        table_name = f"staging{t + 1}" if len(spec.staging) > 1 else "staging"
        directives.append({"add_model": {"name": table_name, "file": staging.file}})
        directives.append(
            {
                "add_weld": {
                    "parent": "world",
                    "child": f"{table_name}::base",
                    "X_PC": _pose([sx, sy, 0.0], (0, 0, syaw)),
                }
            }
        )
        R = _yaw_matrix(syaw)
        for cx, cy, pile_yaw in centres:
            z = staging.surface_height_m + 0.002
            for name in next(pile_iter):
                asset = library.objects[name]
                lo, hi = _rest_extent(library, name, pile_yaw)
                p = np.array([sx, sy, 0.0]) + R @ np.array([cx, cy, 0.0])
                R_WO = _yaw_matrix(syaw + pile_yaw) @ _rpy_matrix(asset.rest_rpy_deg)
                objects.append(
                    {
                        "name": name,
                        "file": asset.file,
                        "X_WO": _pose([p[0], p[1], z - lo[2]], _rpy_deg(R_WO)),
                    }
                )
                z += hi[2] - lo[2] + 0.002
    if spec.plate_stand is not None:
        objects += _stand_plates(spec.plate_stand, library)
    _check_layout(spec, library)
    return {
        "random_seed": spec.seed,
        "simulation_duration": 2.0,
        "directives": directives,
        "area_kinds": area_kinds,
        "robot": robot,
        "objects": objects,
    }


def _plate_stand_directives(stand: PlateStand) -> list[dict]:
    return [
        {"add_model": {"name": stand.name, "file": PLATE_STAND_FILE}},
        {
            "add_weld": {
                "parent": stand.parent,
                "child": f"{stand.name}::base",
                "X_PC": _pose([stand.xy[0], stand.xy[1], 0.0]),
            }
        },
    ]


def _stand_plates(stand: PlateStand, library: Library) -> list[dict]:
    """The plates standing in the stand's every other slot, on the rim edge, leaning back on a
    ridge once simulated (they start upright, 3 mm up)."""
    if 2 * len(stand.plates) - 1 > PLATE_STAND_SLOTS:
        raise ValueError(f"plate stand {stand.name}: {len(stand.plates)} plates, 2 at most")
    objects = []
    for k, name in enumerate(stand.plates):
        asset = library.objects[name]
        radius, depth = asset.bbox_max[0], asset.bbox_max[2]
        slot_x = (2 * k - (PLATE_STAND_SLOTS - 1) / 2) * PLATE_STAND_PITCH
        x = stand.parent_xy_W[0] + stand.xy[0] + slot_x - depth / 2
        y = stand.parent_xy_W[1] + stand.xy[1]
        z = stand.surface_height + PLATE_STAND_BOARD + radius + 0.003
        objects.append(
            {
                "name": name,
                "file": asset.file,
                "X_WO": _pose([x, y, z], (0.0, 90.0, 0.0)),
            }
        )
    return objects


def _footprint(
    lo: Sequence[float], hi: Sequence[float], x: float, y: float, yaw_deg: float
) -> tuple[float, float, float, float]:
    """World x-y bounding box (xmin, xmax, ymin, ymax) of a model's box turned by yaw."""
    R = _yaw_matrix(yaw_deg)[:2, :2]
    corners = np.array([[a, b] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])]) @ R.T + [x, y]
    return corners[:, 0].min(), corners[:, 0].max(), corners[:, 1].min(), corners[:, 1].max()


def _check_layout(spec: SceneSpec, library: Library, margin: float = 0.03) -> None:
    """Raises ValueError naming any two floor-standing things (areas, staging tables, the robot)
    whose footprints overlap."""
    boxes = {}
    for area in spec.areas:
        if area.parent == "world":
            a = library.areas[area.asset]
            boxes[area.name] = _footprint(a.bbox_min, a.bbox_max, *area.xy, area.yaw_deg)
    staging = library.areas[spec.staging_asset]
    for t, (x, y, yaw) in enumerate(spec.staging):
        boxes[f"staging{t + 1}"] = _footprint(staging.bbox_min, staging.bbox_max, x, y, yaw)
    half = (0.2, 0.2) if spec.robot == "panda" else (0.35, 0.3)
    boxes["robot"] = (
        spec.robot_xy[0] - half[0],
        spec.robot_xy[0] + half[0],
        spec.robot_xy[1] - half[1],
        spec.robot_xy[1] + half[1],
    )
    names = list(boxes)
    clashes = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            A, B = boxes[a], boxes[b]
            if (
                A[0] < B[1] + margin
                and B[0] < A[1] + margin
                and A[2] < B[3] + margin
                and (B[2] < A[3] + margin)
            ):
                clashes.append(f"{a}/{b}")
    if clashes:
        raise ValueError(f"scene {spec.name}: footprints overlap: {', '.join(clashes)}")


class _Dumper(yaml.SafeDumper):
    pass


def _represent_dict(dumper: yaml.SafeDumper, data: dict) -> yaml.Node:
    if "_tag" in data:
        rest = {k: v for k, v in data.items() if k != "_tag"}
        return dumper.represent_mapping(data["_tag"], rest, flow_style=True)
    flow = all(not isinstance(v, dict | list) for v in data.values()) or set(data) <= {
        "translation",
        "rotation",
    }
    return dumper.represent_mapping("tag:yaml.org,2002:map", data, flow_style=flow)


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(isinstance(v, int | float) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(dict, _represent_dict)
_Dumper.add_representer(list, _represent_list)


def scenario_text(
    spec: SceneSpec,
    library: Library,
    generated_by: str = "`python -m station.scenes.paper_scenes`; do not edit by hand",
) -> str:
    """The scenario YAML of a scene, under a header naming it and what generated it."""
    header = f"# {spec.name}: {spec.comment}\n# Generated by {generated_by}. Units: m, degrees.\n"
    body = yaml.dump(build_scenario(spec, library), Dumper=_Dumper, sort_keys=False, width=100)
    return header + body
