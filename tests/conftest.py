"""Shared heavy resources: one Meshcat for the session, built stations per scenario."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def meshcat():
    from pydrake.geometry import Meshcat, MeshcatParams

    return Meshcat(MeshcatParams(port=0))


@pytest.fixture(scope="session")
def starter_station():
    from station.builder import MakeStation
    from station.scenario import LoadScenario

    return MakeStation(LoadScenario(name="starter"))


@pytest.fixture(scope="session")
def polar_station():
    from station.builder import MakeStation
    from station.scenario import LoadScenario

    return MakeStation(LoadScenario(name="starter_polar"))


SMALL_SEMANTIC_SPEC = """
name: semantic_small
kind: semantic
seed: 0
pairs:
- objects: [plate_1, pen_1, mug_1]
  areas: [dish_rack_spikes_1, pen_holder_cup_1]
"""


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    from drake_place.labeling.dataset_build import BuildDataset
    from drake_place.labeling.dataset_spec import LoadDatasetSpec

    out = tmp_path_factory.mktemp("tiny")
    BuildDataset(LoadDatasetSpec("tiny"), out, progress=False)
    return out


@pytest.fixture(scope="session")
def small_semantic_dataset(tmp_path_factory) -> Path:
    from drake_place.labeling.dataset_build import BuildDataset
    from drake_place.labeling.dataset_spec import LoadDatasetSpec

    folder = tmp_path_factory.mktemp("semantic_small")
    spec_path = folder / "semantic_small.yaml"
    spec_path.write_text(SMALL_SEMANTIC_SPEC)
    BuildDataset(LoadDatasetSpec(str(spec_path)), folder / "dataset", progress=False)
    return folder / "dataset"


@pytest.fixture(scope="session")
def open_box_model(tmp_path_factory):
    """A mesh with a hole, as users' downloads and scans come: a 10 cm box without its top
    (model frame at the bottom face), as `open_box.obj`, and its model at 800 kg/m^3 in a cache
    that later calls reuse (CoACD takes a minute or two). Returns (mesh, mesh file, cache
    folder, MeshModel)."""
    import numpy as np
    import trimesh

    from station.generators.mesh_models import MakeMeshModel

    folder = tmp_path_factory.mktemp("open_box")
    mesh = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    mesh.apply_translation([0.0, 0.0, 0.05])
    mesh.update_faces(mesh.face_normals[:, 2] < 0.9)  # No top face.
    mesh.remove_unreferenced_vertices()
    assert not mesh.is_watertight
    path = folder / "open_box.obj"
    mesh.export(path)
    model = MakeMeshModel(path, folder / "cache", density_kg_per_m3=800.0)
    assert np.isfinite(model.mass_kg)
    return mesh, path, folder / "cache", model


@pytest.fixture(scope="module")
def library():
    from station.generators.library import LoadLibrary

    return LoadLibrary()


@pytest.fixture(scope="module")
def panda_scenario():
    """PANDA before a table with a mug, a box and a bowl (test_motion.PandaScene)."""
    from test_motion import PandaScene

    from station.scenario import LoadScenario

    return LoadScenario(scenario_text=PandaScene(["mug_1", "box_4", "bowl_3"]))


@pytest.fixture(scope="module")
def panda_scene(panda_scenario):
    from station.control.planning_scene import PlanningScene

    return PlanningScene(panda_scenario)
