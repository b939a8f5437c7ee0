"""The paper's scenes as scenarios, generated from the asset library.

Each scene is a `SceneSpec` (`scene_specs`): its placing areas, its robot, and the objects to
place, which start on staging tables next to the robot.

`python -m station.scenes.paper_scenes` rewrites `station/scenarios/*.yaml`; a test checks the
committed files match. Same seed, same scenes. Lengths in m, angles in degrees.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from station.generators.library import LoadLibrary
from station.scenes.scene_specs import AreaPlacement, PlateStand, SceneSpec, scenario_text

SCENARIOS_DIR = Path(__file__).resolve().parents[1] / "scenarios"

SCENES: tuple[SceneSpec, ...] = (
    SceneSpec(
        "starter",
        "PANDA beside a table with a spike dish rack; two plates, a cup and a box.",
        "panda",
        (
            AreaPlacement("table", "flat_surface_table_1", xy=(0.45, 0.75)),
            AreaPlacement("dish_rack", "dish_rack_spikes_1", "table::surface", (0.0, -0.2), 0),
        ),
        ("plate_1", "plate_3", "cup_1", "box_2"),
        staging=((0.35, -0.65, 0.0),),
        staging_asset="flat_surface_desk_1",
    ),
    SceneSpec(
        "kitchen_corner",
        "The demo: PANDA in a small kitchen corner; plates for the dish rack, a martini glass "
        "for the stemware holder, a mug and a bowl for the table.",
        "panda",
        (
            AreaPlacement("table", "flat_surface_table_1", xy=(0.35, 0.75)),
            AreaPlacement("dish_rack", "dish_rack_spikes_1", "table::surface", (-0.2, -0.22), 0),
            AreaPlacement(
                "stemware_holder", "stemware_holder_rails_1", "table::surface", (0.22, -0.24), 0
            ),
        ),
        ("plate_1", "plate_2", "martini_glass_1", "mug_1", "bowl_1"),
        staging=((0.35, -0.6, 0.0),),
        staging_asset="flat_surface_desk_1",
        # One object a spot (glass, mug, bowl), within reach and 3 cm or more apart, the glass
        # where its stem grasps reach.
        pile_spots=((-0.04, 0.18), (-0.38, 0.1), (0.17, 0.15)),
        max_pile_height=1,
        # The plates stand in a plate stand at the table's left end, beside the rack: a plate
        # lying flat cannot be lifted by its rim with a parallel gripper (the pinch is a hinge),
        # one standing on its edge is held at the top of its rim and hangs straight below.
        plate_stand=PlateStand(
            "plate_stand",
            "table::surface",
            (-0.528, -0.3),
            (0.35, 0.75),
            0.741484,
            ("plate_1", "plate_2"),
        ),
    ),
    SceneSpec(
        "starter_polar",
        "POLAR (WAM on a mobile base) beside a table, a cup and a plate.",
        "polar",
        (AreaPlacement("table", "flat_surface_table_2", xy=(1.3, 0.0)),),
        ("cup_1", "plate_3"),
        staging=((0.2, -1.1, 0.0),),
    ),
    SceneSpec(
        "dish_rack_loading",
        "Fig. 10: load 16 plates into a dish rack (PANDA).",
        "panda",
        (
            AreaPlacement("table", "flat_surface_counter_1", xy=(0.35, 0.62)),
            AreaPlacement("dish_rack", "dish_rack_spikes_3", "table::surface", (0.0, -0.05), 0),
        ),
        {"plate": 16},
        staging=((0.35, -0.65, 0.0),),
        staging_asset="flat_surface_desk_1",
    ),
    SceneSpec(
        "small_table",
        "Fig. 12: 17 objects onto a small table; stacking is needed (PANDA).",
        "panda",
        (AreaPlacement("table", "flat_surface_desk_1", xy=(0.35, 0.62)),),
        {"plate": 3, "bowl": 3, "cup": 2, "mug": 2, "box": 3, "book": 2, "fruit": 2},
        staging=((0.35, -0.6, 0.0), (-0.9, -0.3, 90.0)),
        staging_asset="flat_surface_counter_2",
    ),
    SceneSpec(
        "closet_rod",
        "Fig. 12: hang 5 clothes on hangers on the closet rod (PANDA).",
        "panda",
        (AreaPlacement("closet", "hanging_rod_closet_1", xy=(0.35, 0.6), yaw_deg=90),),
        {"hanger": 5},
        staging=((0.3, -0.62, 0.0), (-1.05, 0.1, 90.0)),
        staging_asset="flat_surface_counter_1",
    ),
    SceneSpec(
        "bookshelf",
        "Fig. 12: put 6 items onto the bookshelf (PANDA).",
        "panda",
        (AreaPlacement("bookshelf", "bookshelf_levels_1", xy=(0.55, 0.5), yaw_deg=180),),
        {"book": 4, "toy": 1, "disc": 1},
        staging=((0.35, -0.65, 0.0),),
        staging_asset="flat_surface_desk_1",
    ),
    SceneSpec(
        "fridge",
        "Fig. 12: put 5 items into the fridge (PANDA).",
        "panda",
        (AreaPlacement("fridge", "fridge_shelves_1", xy=(1.0, 0.65), yaw_deg=180),),
        {"bottle": 2, "can": 2, "fruit": 1},
        staging=((0.35, -0.65, 0.0),),
        staging_asset="flat_surface_desk_1",
    ),
    SceneSpec(
        "room_arrangement",
        "Fig. 13: arrange a room, 14 objects (POLAR).",
        "polar",
        (
            AreaPlacement("bookshelf", "bookshelf_levels_2", xy=(2.2, 1.6), yaw_deg=-90),
            AreaPlacement("fridge", "fridge_shelves_2", xy=(2.3, -1.5), yaw_deg=180),
            AreaPlacement("recycle_bin", "recycle_bin_round_1", xy=(0.2, 2.0)),
            AreaPlacement("whiteboard", "whiteboard_tray_1", xy=(3.0, 0.2), yaw_deg=180),
        ),
        {"book": 3, "bottle": 2, "can": 2, "pen": 2, "box": 2, "toy": 1, "fruit": 1, "cup": 1},
        staging=((1.2, 0.0, 0.0),),
    ),
    SceneSpec(
        "kitchen",
        "Fig. 1: a kitchen with racks, a stemware holder, sink, fridge (POLAR).",
        "polar",
        (
            AreaPlacement("counter", "flat_surface_counter_1", xy=(2.0, 1.2), yaw_deg=0),
            AreaPlacement("dish_rack", "dish_rack_wire_1", "counter::surface", (0.0, 0.35), 90),
            AreaPlacement(
                "stemware_holder", "stemware_holder_rails_1", "counter::surface", (0.0, -0.45), 0
            ),
            AreaPlacement(
                "utensil_organizer", "utensil_organizer_tray_1", "counter::surface", (0.05, -0.05)
            ),
            AreaPlacement("sink", "sink_basin_1", xy=(2.2, -0.2)),
            AreaPlacement("fridge", "fridge_shelves_1", xy=(2.3, -1.7), yaw_deg=180),
            AreaPlacement("cabinet", "cabinet_shelves_1", xy=(0.5, 2.1), yaw_deg=-90),
        ),
        {
            "plate": 3,
            "bowl": 2,
            "mug": 2,
            "martini_glass": 2,
            "cup": 2,
            "spoon": 2,
            "bottle": 1,
            "fruit": 1,
        },
        staging=((0.3, -1.0, 0.0),),
        staging_asset="flat_surface_counter_2",
    ),
    SceneSpec(
        "office_1",
        "Table VII office-1: 7 areas, 29 objects (POLAR).",
        "polar",
        (
            AreaPlacement("desk", "flat_surface_desk_1", xy=(1.8, 1.2)),
            AreaPlacement("pen_holder", "pen_holder_cup_1", "desk::surface", (0.2, 0.2)),
            AreaPlacement("bookshelf", "bookshelf_levels_3", xy=(0.2, 2.3), yaw_deg=-90),
            AreaPlacement("cabinet", "cabinet_shelves_2", xy=(2.6, -0.3), yaw_deg=180),
            AreaPlacement("recycle_bin", "recycle_bin_round_2", xy=(2.3, -1.6)),
            AreaPlacement("whiteboard", "whiteboard_tray_1", xy=(-1.2, 0.5)),
            AreaPlacement("floor", "floor_ground_1", xy=(-0.6, -3.4)),
        ),
        {
            "book": 6,
            "pen": 5,
            "mug": 2,
            "cup": 2,
            "box": 3,
            "bottle": 2,
            "can": 2,
            "disc": 2,
            "toy": 2,
            "shoe": 2,
            "tuning_fork": 1,
        },
        staging=((1.2, 0.0, 0.0), (0.0, -1.2, 90.0)),
    ),
    SceneSpec(
        "office_2",
        "Table VII office-2: 4 areas, 29 objects (POLAR).",
        "polar",
        (
            AreaPlacement("desk", "flat_surface_desk_2", xy=(1.8, 1.0)),
            AreaPlacement("pen_holder", "pen_holder_cup_2", "desk::surface", (0.15, -0.2)),
            AreaPlacement("bookshelf", "bookshelf_levels_1", xy=(2.4, -1.0), yaw_deg=180),
            AreaPlacement("recycle_bin", "recycle_bin_round_1", xy=(0.3, 2.0)),
        ),
        {
            "book": 7,
            "pen": 5,
            "candy_cane": 2,
            "mug": 2,
            "cup": 2,
            "box": 3,
            "bottle": 2,
            "can": 2,
            "disc": 2,
            "toy": 2,
        },
        staging=((1.2, 0.0, 0.0), (0.0, -1.2, 90.0)),
    ),
    SceneSpec(
        "office_3",
        "Table VII office-3: 5 areas, 29 objects (POLAR).",
        "polar",
        (
            AreaPlacement("desk", "flat_surface_desk_1", xy=(1.8, 1.1)),
            AreaPlacement("pen_holder", "pen_holder_cup_3", "desk::surface", (-0.2, 0.25)),
            AreaPlacement("bookshelf", "bookshelf_levels_2", xy=(2.5, -0.9), yaw_deg=180),
            AreaPlacement("cabinet", "cabinet_shelves_1", xy=(0.3, 2.2), yaw_deg=-90),
            AreaPlacement("drawer", "drawer_pulled_out_1", xy=(-1.3, 0.8)),
        ),
        {
            "book": 6,
            "pen": 5,
            "tuning_fork": 2,
            "mug": 2,
            "cup": 2,
            "box": 3,
            "bottle": 2,
            "disc": 3,
            "toy": 2,
            "spoon": 2,
        },
        staging=((1.2, 0.0, 0.0), (0.0, -1.2, 90.0)),
    ),
    SceneSpec(
        "apt_1",
        "Table VII apt-1: 13 areas, 51 objects (POLAR).",
        "polar",
        (
            AreaPlacement("counter", "flat_surface_counter_1", xy=(3.0, 1.5)),
            AreaPlacement("dish_rack", "dish_rack_slots_1", "counter::surface", (0.0, 0.5), 90),
            AreaPlacement(
                "stemware_holder", "stemware_holder_rails_2", "counter::surface", (0.0, -0.5)
            ),
            AreaPlacement("sink", "sink_basin_2", xy=(3.0, -0.2)),
            AreaPlacement("fridge", "fridge_shelves_2", xy=(3.3, -1.6), yaw_deg=180),
            AreaPlacement("cabinet", "cabinet_shelves_2", xy=(1.5, 3.0), yaw_deg=-90),
            AreaPlacement("bookshelf", "bookshelf_levels_3", xy=(-1.0, 3.0), yaw_deg=-90),
            AreaPlacement("couch", "couch_three_seat_1", xy=(-3.0, 0.5)),
            AreaPlacement("floor", "floor_ground_2", xy=(-1.8, -3.2)),
            AreaPlacement("closet", "hanging_rod_closet_2", xy=(1.0, -3.2)),
            AreaPlacement("hooks", "hook_wall_board_1", xy=(-3.3, -1.0)),
            AreaPlacement("table", "flat_surface_table_3", xy=(0.9, 1.8)),
            AreaPlacement("recycle_bin", "recycle_bin_round_2", xy=(2.0, -2.4)),
        ),
        {
            "plate": 4,
            "bowl": 3,
            "mug": 3,
            "martini_glass": 2,
            "cup": 3,
            "spoon": 2,
            "book": 5,
            "bottle": 3,
            "can": 2,
            "fruit": 2,
            "box": 3,
            "hanger": 3,
            "shoe": 4,
            "toy": 4,
            "pen": 3,
            "candy_cane": 2,
            "disc": 3,
        },
        staging=((1.3, 0.0, 0.0), (0.0, -1.3, 90.0), (-1.3, 0.0, 180.0), (0.0, 1.3, -90.0)),
        staging_asset="flat_surface_counter_2",
    ),
    SceneSpec(
        "apt_2",
        "Table VII apt-2: 8 areas, 50 objects (POLAR).",
        "polar",
        (
            AreaPlacement("table", "flat_surface_table_2", xy=(2.6, 1.2)),
            AreaPlacement("dish_rack", "dish_rack_wire_2", "table::surface", (0.1, 0.2), 90),
            AreaPlacement("fridge", "fridge_shelves_1", xy=(3.0, -1.2), yaw_deg=180),
            AreaPlacement("bookshelf", "bookshelf_levels_1", xy=(0.0, 3.0), yaw_deg=-90),
            AreaPlacement("couch", "couch_three_seat_2", xy=(-3.0, 1.0)),
            AreaPlacement("floor", "floor_ground_1", xy=(-1.6, -2.4)),
            AreaPlacement("closet", "hanging_rod_closet_1", xy=(1.2, -3.2)),
            AreaPlacement("recycle_bin", "recycle_bin_round_1", xy=(2.2, 2.8)),
        ),
        {
            "plate": 5,
            "bowl": 3,
            "mug": 2,
            "cup": 3,
            "book": 6,
            "bottle": 3,
            "can": 2,
            "fruit": 2,
            "box": 4,
            "hanger": 3,
            "shoe": 4,
            "toy": 5,
            "pen": 3,
            "disc": 3,
            "candy_cane": 2,
        },
        staging=((1.3, 0.0, 0.0), (0.0, -1.3, 90.0), (-1.3, 0.0, 180.0), (0.0, 1.3, -90.0)),
        staging_asset="flat_surface_counter_2",
    ),
)


def write_scenes(out_dir: Path = SCENARIOS_DIR) -> list[Path]:
    library = LoadLibrary()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for spec in SCENES:
        path = out_dir / f"{spec.name}.yaml"
        path.write_text(scenario_text(spec, library))
        paths.append(path)
    return paths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=SCENARIOS_DIR)
    for path in write_scenes(parser.parse_args().out):
        print(path)


if __name__ == "__main__":
    main()
