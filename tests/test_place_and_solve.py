"""`drake-place place` on users' files and `drake-place solve` on a scenario, with the shipped
default model, through the command line."""

import json

import numpy as np
import pytest
import trimesh

from drake_place.cli import main
from drake_place.learning import DefaultModelPath
from station.generators.library import LoadLibrary
from station.parsing import ResolveUrl

pytestmark = pytest.mark.skipif(
    not DefaultModelPath().is_file(), reason="no shipped default model (make default-model)"
)


def _table_file() -> str:
    return str(ResolveUrl(LoadLibrary().areas["flat_surface_table_1"].file))


def test_place_a_mesh_box_on_a_table_lies_on_it(tmp_path, capsys):
    box = trimesh.creation.box(extents=(0.12, 0.08, 0.05))
    box.apply_translation([0.0, 0.0, 0.025])  # Model frame at the bottom face.
    box.export(tmp_path / "box.obj")
    out = tmp_path / "place.json"
    code = main(
        [
            "place",
            "--area", _table_file(),
            "--object", str(tmp_path / "box.obj"),
            "--perfect-clouds",
            "--top", "3",
            "--json", str(out),
            "--cache", str(tmp_path / "models"),
        ]
    )  # fmt: skip
    assert code == 0
    placements = json.loads(out.read_text())["placements"]
    assert [p["rank"] for p in placements] == [1, 2, 3]
    assert [p["score"] for p in placements] == sorted(
        (p["score"] for p in placements), reverse=True
    )
    top = LoadLibrary().areas["flat_surface_table_1"].bbox_max[2]
    for p in placements:
        assert p["object"] == "box" and p["base"] == "flat_surface_table_1"
        assert np.linalg.norm(p["quaternion_wxyz"]) == pytest.approx(1.0)
        # Every corner of the placed box is at or above the table top, the lowest on it.
        from pydrake.common.eigen_geometry import Quaternion
        from pydrake.math import RigidTransform

        X = RigidTransform(Quaternion(p["quaternion_wxyz"]), p["translation"])
        corners = X.multiply(np.asarray(box.vertices).T).T
        assert corners[:, 2].min() == pytest.approx(top, abs=0.01)


def test_place_takes_a_mesh_with_a_hole_warns_and_honours_its_mass(
    open_box_model, tmp_path, caplog
):
    mesh, path, cache, _ = open_box_model
    out = tmp_path / "place.json"
    with caplog.at_level("WARNING", logger="station.generators.mesh_models"):
        code = main(
            ["place", "--area", _table_file(), "--object", str(path), "--perfect-clouds",
             "--top", "1", "--mass", "0.3", "--json", str(out), "--cache", str(cache)]
        )  # fmt: skip
    assert code == 0
    (warning,) = [r.getMessage() for r in caplog.records]
    assert warning.startswith(f"{path}: the mesh is not watertight, so its mass and inertia")
    assert "CoACD convex pieces" in warning and "mass 0.3 kg as given" in warning
    (model_file,) = cache.glob("open_box-*/open_box-mass_0.3.sdf")
    from pydrake.multibody.plant import MultibodyPlant

    from station.parsing import MakeParser

    plant = MultibodyPlant(0.001)
    MakeParser(plant).AddModels(str(model_file))
    plant.Finalize()
    assert plant.GetBodyByName("body").default_mass() == pytest.approx(0.3)
    (placement,) = json.loads(out.read_text())["placements"]
    assert placement["object"] == "open_box"
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RigidTransform

    X = RigidTransform(Quaternion(placement["quaternion_wxyz"]), placement["translation"])
    corners = X.multiply(np.asarray(mesh.vertices).T).T
    top = LoadLibrary().areas["flat_surface_table_1"].bbox_max[2]
    assert corners[:, 2].min() == pytest.approx(top, abs=0.01)  # On the table, not in it.


def test_place_refuses_a_flat_sheet_in_one_line(tmp_path, capsys):
    (tmp_path / "sheet.obj").write_text("v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3 4\n")
    code = main(
        ["place", "--area", _table_file(), "--object", str(tmp_path / "sheet.obj"),
         "--json", str(tmp_path / "x.json"), "--cache", str(tmp_path / "models")]
    )  # fmt: skip
    assert code == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith(f"drake-place: error: --object {tmp_path / 'sheet.obj'}: the mesh has ")
    assert "flat sheet" in err
    assert not (tmp_path / "x.json").exists()


def test_place_missing_file_names_it(tmp_path, capsys):
    code = main(["place", "--area", _table_file(), "--object", "nope.obj", "--json", "x.json"])
    assert code == 2
    assert "--object nope.obj: file not found" in capsys.readouterr().err


def test_solve_writes_the_plan_json(tmp_path):
    out = tmp_path / "plan.json"
    code = main(["solve", "starter", "--no-noise", "--solver", "exact", "--json", str(out)])
    assert code == 0
    data = json.loads(out.read_text())
    for key in ("plan", "objective", "lp_bound", "gap", "build_seconds", "solve_seconds",
                "lp_integral"):  # fmt: skip
        assert key in data
    names = {p["object"] for p in data["plan"]}
    assert names <= {"plate_1", "plate_3", "cup_1", "box_2"} and names
    for p in data["plan"]:
        assert set(p) >= {"object", "base", "configuration", "translation", "quaternion_wxyz",
                          "score"}  # fmt: skip
        assert p["base"] in {"table", "dish_rack", "plate_1", "plate_3", "cup_1", "box_2"}
    assert data["objective"] == pytest.approx(sum(p["score"] for p in data["plan"]), abs=1e-6)
    # The plan's preference grades: every placed object graded where its pile stands.
    semantics = data["semantics"]
    assert semantics["objects"] == 4 and set(semantics["per_object"]) == names
    grades = [g["grade"] for g in semantics["per_object"].values()]
    assert semantics["correct"] == sum(g >= 2 for g in grades)
    assert semantics["graded_0"] == sum(g == 0 for g in grades)
    for g in semantics["per_object"].values():
        assert g["area"] in {"table", "dish_rack"} and 0 <= g["grade"] <= 3


def _gltf_box_with_texture(folder, image: str) -> str:
    """An SDFormat box whose visual is a glTF naming the texture file `image`."""
    import base64

    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    positions = np.asarray(box.vertices, dtype=np.float32)
    indices = np.asarray(box.faces, dtype=np.uint16).reshape(-1)
    uv = np.zeros((len(positions), 2), dtype=np.float32)
    data = indices.tobytes() + positions.tobytes() + uv.tobytes()
    n_i, n_p = indices.nbytes, positions.nbytes
    gltf = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "buffers": [
            {
                "byteLength": len(data),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode(),
            }
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": n_i, "target": 34963},
            {"buffer": 0, "byteOffset": n_i, "byteLength": n_p, "target": 34962},
            {"buffer": 0, "byteOffset": n_i + n_p, "byteLength": uv.nbytes, "target": 34962},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5123, "count": len(indices), "type": "SCALAR"},
            {
                "bufferView": 1,
                "componentType": 5126,
                "count": len(positions),
                "type": "VEC3",
                "min": positions.min(axis=0).tolist(),
                "max": positions.max(axis=0).tolist(),
            },
            {"bufferView": 2, "componentType": 5126, "count": len(positions), "type": "VEC2"},
        ],
        "images": [{"uri": image}],
        "textures": [{"source": 0}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "meshes": [
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": 1, "TEXCOORD_0": 2},
                        "indices": 0,
                        "material": 0,
                    }
                ]
            }
        ],
    }
    (folder / "box.gltf").write_text(json.dumps(gltf))
    sdf = folder / "box.sdf"
    sdf.write_text(
        """<?xml version="1.0"?>
<sdf version="1.7"><model name="textured_box"><link name="body">
  <inertial><mass>0.2</mass><inertia><ixx>3e-4</ixx><iyy>3e-4</iyy><izz>3e-4</izz>
    <ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>
  <visual name="v"><geometry><mesh><uri>box.gltf</uri></mesh></geometry></visual>
  <collision name="c"><geometry><box><size>0.1 0.1 0.1</size></box></geometry></collision>
</link></model></sdf>"""
    )
    return str(sdf)


def test_place_names_a_gltf_texture_that_is_missing_in_one_line(tmp_path, capsys):
    sdf = _gltf_box_with_texture(tmp_path, "box_texture.png")
    code = main(
        ["place", "--area", _table_file(), "--object", sdf, "--json", str(tmp_path / "x.json")]
    )
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert str(tmp_path / "box.gltf") in err and str(tmp_path / "box_texture.png") in err
    from station.builder import MissingGltfResources

    assert MissingGltfResources(tmp_path / "box.gltf") == [str(tmp_path / "box_texture.png")]
    from PIL import Image

    Image.new("RGB", (2, 2), (128, 128, 128)).save(tmp_path / "box_texture.png")
    assert MissingGltfResources(tmp_path / "box.gltf") == []
