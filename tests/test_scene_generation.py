"""Generated scenes (issue 21, `drake-place scenes generate`): deterministic, valid (footprints
apart, every area within POLAR's reach, 20-50 objects whose categories have a good area in the
scene), realistic (the areas the objects prefer are usually there), and accepted wherever a
scenario is (`experiment table7 --scenes FILE.yaml`, the station builder, base placement)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_place.cli import main
from drake_place.commands import scenes as scenes_command
from drake_place.evaluation.scene_experiments import _Load
from drake_place.visualization.scene_view import HoldRobot
from station.builder import MakeStation
from station.scenes.polar_reach import STANDOFF_M, CheckReach, WorldFootprints
from station.scenes.random_scenes import (
    SCENE_KINDS,
    GeneratedSceneText,
    GenerateScene,
    SceneGenerationError,
)
from station.scenes.scene_recipes import RECIPES
from station.scenes.scene_specs import AreaPlacement, SceneSpec, _check_layout, _draw_objects

# Seeds the shipped scenes never used (they use 0) and the generator was not tuned on.
SEEDS = range(1000, 1008)


@pytest.fixture(scope="module")
def generated(library):
    return {(k, s): GenerateScene(k, s, library) for k in SCENE_KINDS for s in SEEDS}


@pytest.mark.parametrize("kind", SCENE_KINDS)
def test_the_same_seed_gives_the_same_file_and_another_seed_another(kind, library):
    text = GeneratedSceneText(GenerateScene(kind, 5, library), library)
    assert GeneratedSceneText(GenerateScene(kind, 5, library), library) == text
    assert GeneratedSceneText(GenerateScene(kind, 6, library), library) != text
    assert text.startswith(f"# {kind}_5: generated {kind}, seed 5: ")
    assert f"`drake-place scenes generate --kind {kind} --seed 5`" in text.splitlines()[1]


def test_generated_scenes_are_valid(generated, library):
    for (kind, seed), spec in generated.items():
        where = f"{kind} seed {seed}"
        half = RECIPES[kind].room_half_size_m
        assert spec.robot == "polar" and spec.robot_xy == (0.0, 0.0), where
        _check_layout(spec, library)  # Raises naming overlapping footprints.
        CheckReach(spec, library, half)  # Raises naming what POLAR cannot reach.
        names = _draw_objects(library, spec)
        assert 20 <= len(names) <= 50, where
        assert len(names) == len(set(names)) == sum(spec.objects.values()), where
        kinds = {library.areas[a.asset].kind for a in spec.areas}
        for category in spec.objects:
            assert max(library.grade(category, k) for k in kinds) >= 2, f"{where}: {category}"
        boxes = WorldFootprints(spec, library)
        for area in spec.areas:
            box = boxes[area.name]
            assert max(abs(v) for v in box) <= half + 1e-9, f"{where}: {area.name} {box}"
            if area.parent != "world":  # On its parent's top, within its edges.
                (parent,) = [a for a in spec.areas if f"{a.name}::surface" == area.parent]
                assert library.areas[parent.asset].surface_height_m is not None, where
                top = boxes[parent.name]
                assert top[0] <= box[0] and box[1] <= top[1], f"{where}: {area.name}"
                assert top[2] <= box[2] and box[3] <= top[3], f"{where}: {area.name}"
        # The areas a kind always has are there.
        for recipe in RECIPES[kind].areas:
            if recipe.chance == 1.0 and not recipe.where.startswith("on "):
                assert recipe.name in {a.name for a in spec.areas}, f"{where}: {recipe.name}"


def test_the_areas_the_objects_prefer_are_usually_there(generated, library):
    """Most objects have an area graded best (3) for their category in their scene."""
    for kind in SCENE_KINDS:
        best = total = 0
        for seed in SEEDS:
            spec = generated[(kind, seed)]
            kinds = {library.areas[a.asset].kind for a in spec.areas}
            for category, count in spec.objects.items():
                total += count
                best += count * (max(library.grade(category, k) for k in kinds) == 3)
        assert best / total >= 0.8, (kind, best / total)


def test_kinds_hold_their_rooms_furniture(generated, library):
    for seed in SEEDS:
        kinds = {library.areas[a.asset].kind for a in generated[("apartment", seed)].areas}
        assert kinds >= {"dish_rack", "fridge", "bookshelf", "couch", "floor", "hanging_rod"}
        kinds = {library.areas[a.asset].kind for a in generated[("kitchen", seed)].areas}
        assert kinds >= {"dish_rack", "fridge", "sink", "cabinet", "flat_surface"}
        kinds = {library.areas[a.asset].kind for a in generated[("office", seed)].areas}
        assert kinds >= {"pen_holder", "bookshelf", "flat_surface"}


def test_check_reach_names_what_polar_cannot_get_to(library):
    # Four staging tables around the robot, ends almost touching: boxed in.
    boxed = SceneSpec(
        "boxed_in",
        "",
        "polar",
        (AreaPlacement("bookshelf", "bookshelf_levels_1", xy=(3.0, 2.0), yaw_deg=180),),
        ("cup_1",),
        staging=((1.3, 0.0, 0.0), (0.0, -1.3, 90.0), (-1.3, 0.0, 180.0), (0.0, 1.3, -90.0)),
        staging_asset="flat_surface_counter_2",
    )
    _check_layout(boxed, library)  # The footprints are apart ...
    with pytest.raises(ValueError, match="boxed_in: POLAR cannot reach bookshelf$"):
        CheckReach(boxed, library)  # ... but the chassis cannot pass between the tables.
    free = SceneSpec("free", "", "polar", boxed.areas, ("cup_1",), staging=((1.3, 0.0, 0.0),))
    CheckReach(free, library)
    with pytest.raises(ValueError, match="free: POLAR cannot reach bookshelf"):
        CheckReach(free, library, room_half_size_m=2.0)  # Beyond the room's side.


def test_constants_agree_with_the_code_they_stand_for():
    from station.control.base_placement import STANDOFFS_M

    assert STANDOFF_M == max(STANDOFFS_M)
    assert scenes_command.KINDS == SCENE_KINDS


def test_bad_kinds_and_seeds_are_refused(library):
    with pytest.raises(SceneGenerationError, match="kind 'garage': expected one of office"):
        GenerateScene("garage", 1, library)
    with pytest.raises(SceneGenerationError, match="seed -1"):
        GenerateScene("office", -1, library)


# ---- The command, and the commands that take its files. ----


def test_scenes_generate_writes_the_scenario_and_its_summary(tmp_path, library, capsys):
    out, summary = tmp_path / "scenes/office_3.yaml", tmp_path / "office_3.json"
    argv = ["scenes", "generate", "--seed", "3", "--kind", "office", "--out", str(out)]
    assert main([*argv, "--json", str(summary)]) == 0
    assert out.read_text() == GeneratedSceneText(GenerateScene("office", 3, library), library)
    data = json.loads(summary.read_text())
    assert data["file"] == str(out) and data["kind"] == "office" and data["seed"] == 3
    assert 20 <= data["num_objects"] == sum(data["objects"].values()) <= 50
    assert len(data["object_names"]) == data["num_objects"]
    assert {a["kind"] for a in data["areas"]} == set(data["area_kinds"])
    assert data["run"]["command"]
    printed = capsys.readouterr().out
    assert f"wrote {out} (office, seed 3): {len(data['areas'])} areas" in printed


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--seed", "-2", "--out", "x.yaml"], "--seed -2: expected a seed of 0 or more"),
        (["--out", "x.txt"], "--out x.txt: expected a .yaml file"),
    ],
)
def test_scenes_generate_bad_options_are_one_line_errors(
    extra, message, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(["scenes", "generate", "--kind", "kitchen", *extra]) == 2
    assert capsys.readouterr().err.strip() == f"drake-place: error: {message}"
    assert not list(tmp_path.iterdir())


@pytest.fixture(scope="module")
def apartment_file(tmp_path_factory):
    """A generated apartment, written by the command."""
    path = tmp_path_factory.mktemp("scenes") / "apartment_1001.yaml"
    argv = ["scenes", "generate", "--seed", "1001", "--kind", "apartment", "--out", str(path)]
    assert main(argv) == 0
    return path


def test_experiment_table7_takes_a_generated_file(apartment_file, library, tmp_path):
    """`experiment table7 --scenes FILE.yaml` loads it as every trial does (scene_experiments.
    _Load); with --tabulate-only nothing runs."""
    spec = GenerateScene("apartment", 1001, library)
    scenario, source = _Load(str(apartment_file), None)
    assert source == str(apartment_file)
    assert sorted(o.name for o in scenario.objects) == sorted(_draw_objects(library, spec))
    assert scenario.area_kinds == {a.name: library.areas[a.asset].kind for a in spec.areas}
    assert scenario.robot.kind == "polar"
    out, md = tmp_path / "t7.json", tmp_path / "t7.md"
    argv = ["experiment", "table7", "--scenes", str(apartment_file), "--tabulate-only",
            "--json", str(out), "--markdown", str(md), "--records", str(tmp_path / "t7.jsonl"),
            "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    assert json.loads(out.read_text())["rows"] == []


def test_a_generated_apartment_builds_and_rests_for_a_second(apartment_file):
    scenario, source = _Load(str(apartment_file), None)
    station = MakeStation(scenario, source=source)
    assert set(station.area_names) == set(scenario.area_kinds)
    simulator = Simulator(station.diagram)
    context = simulator.get_mutable_context()
    HoldRobot(station, context)
    simulator.AdvanceTo(1.0)
    plant = station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    assert np.all(np.isfinite(plant.GetPositions(plant_context)))
    default = plant.CreateDefaultContext()
    for obj in station.object_names:
        body = plant.GetBodyByName("body", plant.GetModelInstanceByName(obj))
        p = body.EvalPoseInWorld(plant_context).translation()
        moved = p - body.EvalPoseInWorld(default).translation()
        assert np.linalg.norm(moved[:2]) < 0.05, f"{obj} slid: {moved}"
        assert p[2] > 0.6, f"{obj} fell"


def test_base_placement_finds_a_clear_base_pose_for_every_area(apartment_file, library):
    """The controller's own base placement (BasePoseCandidates, the real collision geometry)
    finds clear stand-offs for the point of every area nearest the robot's start."""
    from station.arm_specs import WAM7
    from station.control.base_placement import BasePoseCandidates
    from station.control.planning_scene import PlanningScene

    scenario, _ = _Load(str(apartment_file), None)
    scene = PlanningScene(scenario)
    spec = GenerateScene("apartment", 1001, library)
    boxes = WorldFootprints(spec, library)
    for area in spec.areas:
        x0, x1, y0, y1 = boxes[area.name]
        height = library.areas[area.asset].bbox_max[2]
        if area.parent != "world":
            (parent,) = [a for a in spec.areas if f"{a.name}::surface" == area.parent]
            height += library.areas[parent.asset].surface_height_m
        target = np.array([np.clip(0.0, x0, x1), np.clip(0.0, y0, y1), height])
        bases = list(BasePoseCandidates(scene, target, np.array(WAM7.home_rad)))
        assert bases, f"{area.name}: no clear base pose near {target}"
