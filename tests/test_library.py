"""The object and area libraries, the preference table and the paper's scenes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_place.cli import main
from drake_place.visualization.scene_view import HoldRobot
from station.builder import MakeStation
from station.drop_test import DropObjects
from station.generators import area_models, object_models
from station.generators.library import MODELS_DIR, LoadPreferences, generated_files
from station.parsing import MakeParser
from station.scenario import LoadScenario
from station.scenes.paper_scenes import SCENARIOS_DIR, SCENES
from station.scenes.scene_specs import scenario_text

PAPER_AREA_KINDS = {
    "dish_rack",
    "flat_surface",
    "pen_holder",
    "stemware_holder",
    "hook",
    "hanging_rod",
    "bookshelf",
    "fridge",
    "cabinet",
    "drawer",
    "sink",
    "utensil_organizer",
    "floor",
    "couch",
    "recycle_bin",
}
PAPER_CATEGORIES = {
    "plate",
    "bowl",
    "mug",
    "martini_glass",
    "cup",
    "spoon",
    "pen",
    "candy_cane",
    "disc",
    "tuning_fork",
    "book",
    "bottle",
    "box",
    "hanger",
    "shoe",
    "toy",
}


def test_library_counts_match_the_paper(library):
    assert len(library.objects) >= 98
    assert set(library.categories) >= PAPER_CATEGORIES
    assert len(library.areas) >= 40
    assert set(library.area_kinds) >= PAPER_AREA_KINDS
    racks = {a.design for a in library.areas.values() if a.kind == "dish_rack"}
    assert racks >= {"spikes", "slots", "wire"}


def test_committed_library_matches_its_generators():
    for relative, text in generated_files().items():
        assert (MODELS_DIR / relative).read_text() == text, (
            f"{relative}: run python -m station.generators.library"
        )


def test_committed_scenes_match_their_generator(library):
    for spec in SCENES:
        path = SCENARIOS_DIR / f"{spec.name}.yaml"
        assert path.read_text() == scenario_text(spec, library), (
            f"{path}: run python -m station.scenes.paper_scenes"
        )


def test_generators_are_deterministic_and_make_new_instances():
    a = object_models.generate_object("mug", 3, seed=0)
    assert a.sdf_text == object_models.generate_object("mug", 3, seed=0).sdf_text
    new = object_models.generate_object("mug", 40, seed=0)  # Beyond the shipped seven: NENO.
    assert new.sdf_text != a.sdf_text and new.name == "mug_41"
    area = area_models.generate_area("dish_rack", "wire", 7)
    assert area.kind == "dish_rack" and area.name == "dish_rack_wire_8"


@pytest.mark.parametrize("kind", ["areas", "objects"])
def test_every_model_parses_with_visual_and_collision(library, kind):
    assets = library.areas if kind == "areas" else library.objects
    for asset in assets.values():
        plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.001)
        (model,) = MakeParser(plant).AddModels(url=asset.file)
        plant.Finalize()
        context = plant.CreateDefaultContext()
        bodies = [plant.get_body(index) for index in plant.GetBodyIndices(model)]
        assert [b.name() for b in bodies] == (["base"] if kind == "areas" else ["body"])
        for body in bodies:
            assert plant.GetVisualGeometriesForBody(body), asset.name
            assert plant.GetCollisionGeometriesForBody(body), asset.name
            if kind == "objects":
                assert body.is_floating_base_body()
                assert body.get_mass(context) > 0
                assert body.CalcSpatialInertiaInBodyFrame(context).IsPhysicallyValid()


def test_object_masses_come_from_volume_and_density(library):
    mugs = [o for o in library.objects.values() if o.category == "mug"]
    assert all(0.15 < o.mass_kg < 1.0 for o in mugs)  # Ceramic mugs weigh a few hundred grams.
    pens = [o for o in library.objects.values() if o.category == "pen"]
    assert all(o.mass_kg < 0.03 for o in pens)


def test_every_object_comes_to_rest_on_a_table_without_penetration(library):
    assets = list(library.objects.values())
    results = []
    for i in range(0, len(assets), 12):  # Batches keep the contact solver's tolerance tight.
        results += DropObjects(assets[i : i + 12])
    for r in results:
        assert r.finite, r
        assert r.penetration_m < 0.002, r  # Less than 2 mm deep.
        assert r.speed_m_per_s < 0.02, r  # At rest.
        assert r.drift_m < 0.05, r  # Did not roll or tumble away.


def test_preference_table_is_complete_and_graded(library):
    table = LoadPreferences()
    assert set(table) >= set(library.categories)
    for category in library.categories:
        assert set(table[category]) >= set(library.area_kinds), category
        assert all(g in (0, 1, 2, 3) for g in table[category].values())


def test_preference_table_says_what_people_say(library):
    g = library.grade
    assert g("book", "bookshelf") == 3 and g("book", "flat_surface") == 2  # Shelf, then table.
    assert g("shoe", "floor") == 3 and g("shoe", "flat_surface") == 0
    assert g("hanger", "hanging_rod") == 3 and g("hanger", "flat_surface") == 2
    assert g("plate", "dish_rack") == 3 and g("martini_glass", "stemware_holder") == 3
    assert library.is_semantically_correct("pen", "pen_holder")
    assert not library.is_semantically_correct("shoe", "dish_rack")


def _R(rpy_deg):
    return RollPitchYaw(np.deg2rad(rpy_deg)).ToRotationMatrix().matrix()


def test_preferred_orientations_follow_the_paper(library):
    plate = library.objects["plate_1"]
    assert plate.is_preferred(_R([90, 0, 30]), "dish_rack")  # Vertical in the rack.
    assert not plate.is_preferred(_R([0, 0, 0]), "dish_rack")  # Lying across the spikes.
    assert plate.is_preferred(_R([0, 0, 0]), "flat_surface")
    glass = library.objects["martini_glass_1"]
    assert glass.is_preferred(_R([180, 0, 0]), "stemware_holder")  # Upside down.
    assert not glass.is_preferred(_R([0, 0, 0]), "stemware_holder")
    assert glass.is_preferred(_R([10, 0, 0]), "flat_surface")  # Upright, within 15 degrees.
    assert not glass.is_preferred(_R([20, 0, 0]), "flat_surface")
    pen = library.objects["pen_1"]
    assert pen.is_preferred(_R([0, 0, 0]), "pen_holder") and pen.is_preferred(
        _R([90, 0, 0]), "drawer"
    )


PAPER_SCENES = {
    "dish_rack_loading": (None, 16),
    "small_table": (None, 17),
    "closet_rod": (None, 5),
    "bookshelf": (None, 6),
    "fridge": (None, 5),
    "room_arrangement": (4, 14),
    "kitchen": (None, None),
    "office_1": (7, 29),
    "office_2": (4, 29),
    "office_3": (5, 29),
    "apt_1": (13, 51),
    "apt_2": (8, 50),
}


@pytest.mark.parametrize("name", sorted(PAPER_SCENES))
def test_paper_scene_has_the_papers_counts(name):
    areas, objects = PAPER_SCENES[name]
    scenario = LoadScenario(name=name)
    if areas is not None:
        assert len(scenario.area_kinds) == areas
    if objects is not None:
        assert len(scenario.objects) == objects


@pytest.mark.parametrize("name", [s.name for s in SCENES])
def test_every_scene_builds_and_simulates_for_a_second(name):
    station = MakeStation(LoadScenario(name=name))
    simulator = Simulator(station.diagram)
    context = simulator.get_mutable_context()
    HoldRobot(station, context)
    simulator.AdvanceTo(1.0)
    plant = station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    q = plant.GetPositions(plant_context)
    assert np.all(np.isfinite(q))
    default = plant.CreateDefaultContext()
    for obj in station.object_names:
        body = plant.GetBodyByName("body", plant.GetModelInstanceByName(obj))
        moved = (
            body.EvalPoseInWorld(plant_context).translation()
            - body.EvalPoseInWorld(default).translation()
        )
        # Piled plates and bowls nest into each other (dropping by centimetres); nothing slides
        # away or falls off its staging table (every table top is over 0.7 m high).
        assert np.linalg.norm(moved[:2]) < 0.05, f"{obj} slid: {moved}"
        assert body.EvalPoseInWorld(plant_context).translation()[2] > 0.6, f"{obj} fell"


def test_assets_json_lists_the_libraries(capsys):
    assert main(["assets", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["objects"]) >= 98 and len(data["areas"]) >= 40
    assert set(data["objects"][0]) == {"name", "category", "file"}
    assert set(data["areas"][0]) == {"name", "kind", "file"}
    assert all(a["file"].startswith("package://drake_place/models/areas/") for a in data["areas"])


def test_show_office_1_writes_the_scene(tmp_path):
    out = tmp_path / "office_1.html"
    assert main(["show", "office_1", "--html", str(out)]) == 0
    assert out.stat().st_size > 100_000
