"""Models from users' meshes: mass from volume, convex pieces, clear errors."""

import numpy as np
import pytest
import trimesh
from pydrake.multibody.plant import MultibodyPlant

from station.generators.mesh_models import IsMeshFile, MakeMeshModel, MeshModelError
from station.parsing import MakeParser


@pytest.fixture(scope="module")
def ring_model(tmp_path_factory):
    folder = tmp_path_factory.mktemp("meshes")
    mesh = trimesh.creation.annulus(0.03, 0.045, 0.09)  # A concave (hollow) ring.
    mesh.export(folder / "ring.obj")
    return (
        mesh,
        folder,
        MakeMeshModel(folder / "ring.obj", folder / "cache", density_kg_per_m3=1000),
    )


def test_mesh_model_mass_is_volume_times_density_and_it_loads_in_drake(ring_model):
    mesh, _, model = ring_model
    assert model.mass_kg == pytest.approx(mesh.volume * 1000)
    plant = MultibodyPlant(0.001)
    MakeParser(plant).AddModels(str(model.sdf_path))
    plant.Finalize()
    body = plant.GetBodyByName("body")
    assert body.default_mass() == pytest.approx(model.mass_kg, rel=1e-6)
    # Inertia of a thick ring about its axis: m (r1^2 + r2^2) / 2.
    I = body.default_rotational_inertia().CopyToFullMatrix3()
    assert I[2, 2] == pytest.approx(model.mass_kg * (0.03**2 + 0.045**2) / 2, rel=0.02)


def test_concave_mesh_becomes_several_convex_pieces_and_is_cached(ring_model):
    _, folder, model = ring_model
    assert model.num_convex_pieces >= 3  # A ring is not convex: its hole stays open.
    again = MakeMeshModel(folder / "ring.obj", folder / "cache", density_kg_per_m3=1000)
    assert again.sdf_path == model.sdf_path
    assert again.num_convex_pieces == model.num_convex_pieces


def test_mesh_that_is_not_watertight_is_refused_by_name(tmp_path):
    mesh = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    mesh.update_faces(np.arange(len(mesh.faces) - 2))  # Remove a face: a hole.
    mesh.export(tmp_path / "open_box.stl")
    assert IsMeshFile(tmp_path / "open_box.stl")
    with pytest.raises(MeshModelError, match=r"open_box\.stl: the mesh is not watertight"):
        MakeMeshModel(tmp_path / "open_box.stl", tmp_path / "cache")


def test_ply_is_a_mesh_only_when_it_has_faces(tmp_path):
    trimesh.creation.box().export(tmp_path / "box.ply")
    trimesh.PointCloud(np.random.default_rng(0).random((20, 3))).export(tmp_path / "points.ply")
    assert IsMeshFile(tmp_path / "box.ply")
    assert not IsMeshFile(tmp_path / "points.ply")
