"""The scenes of the paper's single-object robot trials (Table III, Sec. VI-F), one per trial.

"In each trial, the robot had to pick up the object and place it in the designated area": the
PANDA of the demo's kitchen corner, one object (a plate, a martini glass or a bowl) on the desk
beside it (the plate standing in a plate stand on the table), and one designated placing area on
the table (spike rack "rack1", wire rack "rack3", stemware holder) or the table itself ("flat").
Only the designated area is a placing area; the table under a rack is furniture.

A trial's seed randomises the object's start (a shift of up to START_SHIFT_M each way and any
turn about the vertical on the desk; the plate stand shifted up to STAND_SHIFT_M), and is the
scenario's `random_seed`, which seeds the Kinect noise. Lengths in m, angles in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import yaml

from station.generators.library import Library, LoadLibrary
from station.scenes.scene_specs import (
    AreaPlacement,
    PlateStand,
    SceneSpec,
    _Dumper,
    build_scenario,
)

# The paper's Table III columns: object, then its areas, in the paper's order.
TABLE3_COLUMNS: tuple[tuple[str, str], ...] = (
    ("plate", "rack1"),
    ("plate", "rack3"),
    ("plate", "flat"),
    ("martini", "rack1"),
    ("martini", "rack3"),
    ("martini", "flat"),
    ("martini", "stemware"),
    ("bowl", "rack1"),
    ("bowl", "rack3"),
    ("bowl", "flat"),
)
OBJECT_ASSETS = {"plate": "plate_1", "martini": "martini_glass_1", "bowl": "bowl_1"}
AREA_ASSETS = {
    "rack1": "dish_rack_spikes_1",
    "rack3": "dish_rack_wire_1",
    "flat": "flat_surface_table_1",
    "stemware": "stemware_holder_rails_1",
}
AREA_NAMES = {"rack1": "dish_rack", "rack3": "dish_rack", "flat": "table", "stemware": "holder"}
# Where the designated area stands on the table (table frame, m): the demo's spots.
AREA_SPOTS = {"rack1": (-0.2, -0.22), "rack3": (-0.2, -0.22), "stemware": (0.22, -0.24)}
# Where the object starts on the desk (desk frame, m): the demo's spots of a glass and a bowl.
START_SPOTS = {"martini": (-0.04, 0.18), "bowl": (0.17, 0.15)}
START_SHIFT_M = 0.02
STAND_SHIFT_M = 0.01
TABLE_XY = (0.35, 0.75)
TABLE_SURFACE_M = 0.741484
STAND_XY = (-0.528, -0.3)  # On the table (its frame): the demo's.


@dataclass(frozen=True)
class TrialCell:
    """One column of Table III: an object and its designated area (the paper's names)."""

    object: str  # plate, martini, bowl
    area: str  # rack1, rack3, flat, stemware

    @property
    def name(self) -> str:
        return f"{self.object}@{self.area}"

    @property
    def object_asset(self) -> str:
        return OBJECT_ASSETS[self.object]

    @property
    def area_asset(self) -> str:
        return AREA_ASSETS[self.area]

    @property
    def area_name(self) -> str:
        """The designated area's model instance name in the trial's scenario."""
        return AREA_NAMES[self.area]


TABLE3_CELLS = tuple(TrialCell(o, a) for o, a in TABLE3_COLUMNS)


class TrialCellError(ValueError):
    """A cell name that is not one of Table III's."""


def ParseCell(text: str) -> TrialCell:
    """'plate@rack1' -> TrialCell; TrialCellError listing the cells otherwise."""
    for cell in TABLE3_CELLS:
        if cell.name == text.strip():
            return cell
    names = ", ".join(c.name for c in TABLE3_CELLS)
    raise TrialCellError(f"{text!r}: not a Table III cell (expected one of {names})")


def TrialSceneSpec(cell: TrialCell, seed: int) -> SceneSpec:
    """The scene of one trial of `cell`: start pose randomised by `seed`."""
    rng = np.random.default_rng([seed, TABLE3_CELLS.index(cell)])
    areas = [AreaPlacement("table", "flat_surface_table_1", xy=TABLE_XY)]
    if cell.area != "flat":
        areas.append(
            AreaPlacement(cell.area_name, cell.area_asset, "table::surface", AREA_SPOTS[cell.area])
        )
    shift = rng.uniform(-1.0, 1.0, size=2)
    yaw = float(rng.uniform(0.0, 360.0))
    common = dict(
        robot="panda",
        areas=tuple(areas),
        staging=((0.35, -0.6, 0.0),),
        staging_asset="flat_surface_desk_1",
        seed=seed,
        max_pile_height=1,
    )
    name = f"table3_{cell.object}_{cell.area}"
    comment = f"Table III trial: place {cell.object_asset} on {cell.area_asset} (seed {seed})."
    if cell.object == "plate":
        stand_xy = tuple(np.add(STAND_XY, STAND_SHIFT_M * shift))
        stand = PlateStand(
            "plate_stand", "table::surface", stand_xy, TABLE_XY, TABLE_SURFACE_M, ("plate_1",)
        )
        return SceneSpec(name, comment, objects=("plate_1",), plate_stand=stand, **common)
    x, y = np.add(START_SPOTS[cell.object], START_SHIFT_M * shift)
    return SceneSpec(
        name,
        comment,
        objects=(cell.object_asset,),
        pile_spots=((float(x), float(y), yaw),),
        **common,
    )


def TrialScenarioData(cell: TrialCell, seed: int, library: Library | None = None) -> dict:
    """The trial's scenario as plain YAML data; only the designated area is a placing area."""
    library = library or LoadLibrary()
    data = build_scenario(TrialSceneSpec(cell, seed), library)
    data["area_kinds"] = {
        name: kind for name, kind in data["area_kinds"].items() if name == cell.area_name
    }
    return data


def TrialScenarioText(cell: TrialCell, seed: int, library: Library | None = None) -> str:
    """The trial's scenario as YAML text (for station.scenario.LoadScenario(scenario_text=))."""
    return yaml.dump(
        TrialScenarioData(cell, seed, library), Dumper=_Dumper, sort_keys=False, width=100
    )


def TrialStart(cell: TrialCell, seed: int) -> dict:
    """Where a trial's object starts (the desk spot and yaw, or the plate stand's spot; m,
    degrees), for its record."""
    spec = TrialSceneSpec(cell, seed)
    start = spec.pile_spots[0] if spec.pile_spots else spec.plate_stand.xy
    return {"spot": [round(float(v), 5) for v in start]}
