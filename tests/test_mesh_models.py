"""Models from users' meshes: mass from volume (of the mesh, else of its convex pieces or hull,
with a warning), or a given mass; convex pieces; clear errors."""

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


def test_watertight_mesh_takes_its_mass_from_itself_without_warning(ring_model, caplog):
    _, folder, model = ring_model
    assert model.mass_source == "mesh"
    with caplog.at_level("WARNING", logger="station.generators.mesh_models"):
        MakeMeshModel(folder / "ring.obj", folder / "cache", density_kg_per_m3=1000)
    assert not caplog.records


def _no_decomposition(*args, **kwargs):
    raise AssertionError("the convex decomposition ran")


def _SpatialInertia(sdf_path):
    plant = MultibodyPlant(0.001)
    MakeParser(plant).AddModels(str(sdf_path))
    plant.Finalize()
    M_BBo_B = plant.GetBodyByName("body").default_spatial_inertia()
    p_BoBcm = M_BBo_B.get_com()
    I_BBcm = M_BBo_B.Shift(p_BoBcm).CalcRotationalInertia().CopyToFullMatrix3()
    return M_BBo_B.get_mass(), p_BoBcm, I_BBcm


def _Pieces(model):
    """The model's convex pieces as written, as one trimesh (its integrals add up the pieces')."""
    files = sorted(model.sdf_path.parent.glob("convex_*.obj"))
    assert len(files) == model.num_convex_pieces
    return trimesh.util.concatenate(
        [trimesh.load(f, force="mesh", process=False).convex_hull for f in files]
    )


def test_mesh_with_a_hole_takes_its_mass_from_its_convex_pieces_with_a_warning(
    open_box_model, caplog
):
    mesh, path, cache, _ = open_box_model
    with caplog.at_level("WARNING", logger="station.generators.mesh_models"):
        model = MakeMeshModel(path, cache, density_kg_per_m3=1000.0)
    (warning,) = [r.getMessage() for r in caplog.records]
    assert "\n" not in warning
    assert warning.startswith(f"{path}: the mesh is not watertight, so its mass and inertia are ")
    assert f"taken from its {model.num_convex_pieces} CoACD convex pieces instead" in warning
    shown = f"volume {model.volume_m3:.4g} m^3, mass {model.mass_kg:.4g} kg at 1000 kg/m^3"
    assert shown in warning and warning.endswith("(give its mass to override)")
    assert model.mass_source == "convex pieces" and model.num_convex_pieces >= 2
    pieces = _Pieces(model)
    assert model.volume_m3 == pytest.approx(pieces.volume, rel=1e-9)
    assert 0 < model.volume_m3 < mesh.convex_hull.volume  # A shell: the box is open.
    mass, p_BoBcm, I_BBcm = _SpatialInertia(model.sdf_path)
    assert mass == pytest.approx(model.mass_kg, rel=1e-6)
    assert mass == pytest.approx(pieces.volume * 1000.0, rel=1e-6)
    np.testing.assert_allclose(p_BoBcm, pieces.center_mass, atol=1e-6)
    np.testing.assert_allclose(I_BBcm, pieces.moment_inertia * 1000.0, rtol=1e-4, atol=1e-9)
    assert p_BoBcm[2] < 0.05  # No lid: the centre of mass is below the box's middle.


def test_given_mass_scales_the_inertia_and_reuses_the_convex_pieces(
    open_box_model, monkeypatch, caplog
):
    _, path, cache, at_density = open_box_model
    monkeypatch.setattr("station.generators.mesh_models._ConvexPieces", _no_decomposition)
    with caplog.at_level("WARNING", logger="station.generators.mesh_models"):
        model = MakeMeshModel(path, cache, mass_kg=0.25)
    assert "mass 0.25 kg as given" in caplog.records[0].getMessage()
    assert model.mass_kg == 0.25 and model.sdf_path != at_density.sdf_path
    assert model.sdf_path.parent == at_density.sdf_path.parent
    mass, p_BoBcm, I_BBcm = _SpatialInertia(model.sdf_path)
    mass_0, p_0, I_0 = _SpatialInertia(at_density.sdf_path)
    assert mass == pytest.approx(0.25, rel=1e-9)
    np.testing.assert_allclose(p_BoBcm, p_0, atol=1e-9)
    np.testing.assert_allclose(I_BBcm, I_0 * 0.25 / mass_0, rtol=1e-6)


def _open_cup(path):
    """A cylinder without its top disc: open, concave."""
    cup = trimesh.creation.cylinder(radius=0.04, height=0.1, sections=24)
    cup.update_faces(cup.face_normals[:, 2] < 0.9)
    cup.remove_unreferenced_vertices()
    cup.export(path)
    return cup


def test_mesh_with_a_hole_takes_its_hulls_mass_when_coacd_fails(tmp_path, monkeypatch, caplog):
    cup = _open_cup(tmp_path / "cup.obj")

    def failing_coacd(*args, **kwargs):
        raise RuntimeError("CoACD: bad mesh")

    monkeypatch.setattr("coacd.run_coacd", failing_coacd)
    with caplog.at_level("WARNING", logger="station.generators.mesh_models"):
        model = MakeMeshModel(tmp_path / "cup.obj", tmp_path / "cache", density_kg_per_m3=500)
    hull = cup.convex_hull
    assert model.mass_source == "convex hull" and model.num_convex_pieces == 1
    assert model.volume_m3 == pytest.approx(hull.volume, rel=1e-6)
    assert model.mass_kg == pytest.approx(hull.volume * 500, rel=1e-6)
    assert _SpatialInertia(model.sdf_path)[0] == pytest.approx(model.mass_kg, rel=1e-6)
    warning = caplog.records[-1].getMessage()
    assert "cup.obj: the mesh is not watertight" in warning
    assert "taken from its convex hull instead" in warning and "at 500 kg/m^3" in warning


def _quad(path):
    path.write_text("v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n")


def _disc(path):
    disc = trimesh.creation.cylinder(radius=0.1, height=0.01)
    disc.update_faces(disc.face_normals[:, 2] > 0.9)  # Its top face only.
    disc.remove_unreferenced_vertices()
    disc.export(path)


def _two_sided_sheet(path):
    path.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 2\n")  # Closed, flat.


@pytest.mark.parametrize("make", [_quad, _disc, _two_sided_sheet], ids=lambda f: f.__name__)
def test_flat_sheet_is_refused_by_name_before_the_decomposition(make, tmp_path, monkeypatch):
    monkeypatch.setattr("station.generators.mesh_models._ConvexPieces", _no_decomposition)
    make(tmp_path / "sheet.obj")
    with pytest.raises(MeshModelError, match=r"sheet\.obj: the mesh has no volume, not even "):
        MakeMeshModel(tmp_path / "sheet.obj", tmp_path / "cache")


def test_mesh_without_faces_is_refused_by_name(tmp_path):
    (tmp_path / "points.obj").write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\n")
    with pytest.raises(MeshModelError, match=r"points\.obj: expected a triangle mesh with faces"):
        MakeMeshModel(tmp_path / "points.obj", tmp_path / "cache")


@pytest.mark.parametrize("mass_kg", [0.0, -1.0, float("nan"), float("inf")])
def test_mass_must_be_positive_and_finite(mass_kg, tmp_path):
    trimesh.creation.box().export(tmp_path / "box.obj")
    with pytest.raises(MeshModelError, match="mass must be positive"):
        MakeMeshModel(tmp_path / "box.obj", tmp_path / "cache", mass_kg=mass_kg)


def test_surface_of_a_mesh_with_a_hole_is_sampled_without_its_missing_face(open_box_model):
    from drake_place.perception.model_points import SampleModelSurface

    _, _, _, model = open_box_model
    cloud = SampleModelSurface(str(model.sdf_path), spacing_m=0.004)
    xyz = cloud.xyz
    assert len(xyz) > 5 * 0.01 / 0.004**2 * 0.9  # The five faces, 0.01 m^2 each.
    on_side = np.isclose(np.abs(xyz[:, 0]), 0.05) | np.isclose(np.abs(xyz[:, 1]), 0.05)
    on_bottom = np.isclose(xyz[:, 2], 0.0)
    assert np.all(on_side | on_bottom)
    assert not np.any(np.isclose(xyz[:, 2], 0.1) & ~on_side)  # Nothing where the top was.


def test_ply_is_a_mesh_only_when_it_has_faces(tmp_path):
    trimesh.creation.box().export(tmp_path / "box.ply")
    trimesh.PointCloud(np.random.default_rng(0).random((20, 3))).export(tmp_path / "points.ply")
    assert IsMeshFile(tmp_path / "box.ply")
    assert not IsMeshFile(tmp_path / "points.ply")
