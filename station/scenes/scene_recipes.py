"""What each kind of random scene holds (`random_scenes`): its room's size, the areas it may have
(each with a chance and where it stands) and the relative frequency of each object category.
Lengths in m.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class AreaRecipe:
    """An area a kind of scene may have: instance `name` of a library area of `kind` (of one of
    `designs`; any when empty), present with probability `chance`, standing `where`: "wall",
    "free", "corner" (the floor patch) or "on NAME" (on area NAME's top; only when NAME is)."""

    name: str
    kind: str
    chance: float = 1.0
    where: str = "wall"
    designs: tuple[str, ...] = ()


@dataclass(frozen=True)
class SceneRecipe:
    """What a kind of scene holds: its room's half size (m), its areas, the relative frequency of
    each object category, and the range of its object count."""

    room_half_size_m: float
    areas: tuple[AreaRecipe, ...]
    category_weights: Mapping[str, float]
    object_count: tuple[int, int]


RECIPES: dict[str, SceneRecipe] = {
    # The Table VII offices (office_1..3): a desk with a pen holder, shelves, a bin, a whiteboard.
    "office": SceneRecipe(
        room_half_size_m=3.2,
        areas=(
            AreaRecipe("desk", "flat_surface", 1.0, "free", ("desk",)),
            AreaRecipe("pen_holder", "pen_holder", 1.0, "on desk"),
            AreaRecipe("bookshelf", "bookshelf", 1.0),
            AreaRecipe("bookshelf_2", "bookshelf", 0.3),
            AreaRecipe("cabinet", "cabinet", 0.7),
            AreaRecipe("drawer", "drawer", 0.5),
            AreaRecipe("whiteboard", "whiteboard", 0.6),
            AreaRecipe("recycle_bin", "recycle_bin", 0.7, "free"),
            AreaRecipe("floor", "floor", 0.4, "corner"),
            AreaRecipe("table", "flat_surface", 0.3, "free", ("table",)),
            AreaRecipe("hooks", "hook", 0.2),
        ),
        category_weights={
            "book": 5,
            "pen": 4,
            "mug": 2,
            "cup": 2,
            "box": 2,
            "bottle": 1.5,
            "can": 1,
            "disc": 2,
            "toy": 1.5,
            "tuning_fork": 1,
            "candy_cane": 1,
            "spoon": 1,
            "shoe": 1,
        },  # fmt: skip
        object_count=(20, 35),
    ),
    # The Table VII apartments (apt_1, apt_2): a kitchen corner, a living room, a closet.
    "apartment": SceneRecipe(
        room_half_size_m=3.8,
        areas=(
            AreaRecipe("floor", "floor", 1.0, "corner"),
            AreaRecipe("counter", "flat_surface", 1.0, "wall", ("counter",)),
            AreaRecipe("dish_rack", "dish_rack", 1.0, "on counter"),
            AreaRecipe("stemware_holder", "stemware_holder", 0.7, "on counter"),
            AreaRecipe("utensil_organizer", "utensil_organizer", 0.4, "on counter"),
            AreaRecipe("sink", "sink", 0.8),
            AreaRecipe("fridge", "fridge", 1.0),
            AreaRecipe("cabinet", "cabinet", 0.9),
            AreaRecipe("bookshelf", "bookshelf", 1.0),
            AreaRecipe("couch", "couch", 1.0),
            AreaRecipe("closet", "hanging_rod", 1.0),
            AreaRecipe("hooks", "hook", 0.6),
            AreaRecipe("drawer", "drawer", 0.3),
            AreaRecipe("desk", "flat_surface", 0.3, "wall", ("desk",)),
            AreaRecipe("pen_holder", "pen_holder", 1.0, "on desk"),
            AreaRecipe("table", "flat_surface", 0.8, "free", ("table",)),
            AreaRecipe("recycle_bin", "recycle_bin", 0.8, "free"),
        ),
        category_weights={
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
            "tuning_fork": 1,
        },  # fmt: skip
        object_count=(30, 50),
    ),
    # The paper's kitchen (Fig. 1): a counter with racks and holders, a sink, a fridge, cabinets.
    "kitchen": SceneRecipe(
        room_half_size_m=3.0,
        areas=(
            AreaRecipe("counter", "flat_surface", 1.0, "wall", ("counter",)),
            AreaRecipe("dish_rack", "dish_rack", 1.0, "on counter"),
            AreaRecipe("stemware_holder", "stemware_holder", 0.8, "on counter"),
            AreaRecipe("utensil_organizer", "utensil_organizer", 0.7, "on counter"),
            AreaRecipe("sink", "sink", 1.0),
            AreaRecipe("fridge", "fridge", 1.0),
            AreaRecipe("cabinet", "cabinet", 1.0),
            AreaRecipe("cabinet_2", "cabinet", 0.3),
            AreaRecipe("drawer", "drawer", 0.5),
            AreaRecipe("hooks", "hook", 0.4),
            AreaRecipe("table", "flat_surface", 0.6, "free", ("table",)),
            AreaRecipe("recycle_bin", "recycle_bin", 0.5, "free"),
        ),
        category_weights={
            "plate": 4,
            "bowl": 3,
            "mug": 3,
            "martini_glass": 2,
            "cup": 3,
            "spoon": 3,
            "bottle": 2,
            "can": 2,
            "fruit": 2,
            "box": 1,
        },  # fmt: skip
        object_count=(20, 35),
    ),
}
