"""The vertical pose error measured against the exact models (evaluation.pose_accuracy)."""

import json

import numpy as np
import pytest

from drake_place.evaluation.pose_accuracy import VerticalError
from drake_place.perception.model_points import SampleModelSurface


@pytest.mark.parametrize("offset_m", [0.0, 0.01, -0.003])
def test_the_vertical_error_is_how_far_the_exact_object_moves_to_rest(library, offset_m):
    box, table = library.objects["box_1"], library.areas["flat_surface_table_1"]
    top = SampleModelSurface(table.file, 0.002, 0).xyz[:, 2].max()
    bottom = SampleModelSurface(box.file, 0.002, 0).xyz[:, 2].min()
    X_WM = np.eye(4)
    X_WM[:3, 3] = [0.0, 0.0, top - bottom + offset_m]
    assert VerticalError(box.file, table.file, X_WM) == pytest.approx(offset_m, abs=1e-4)


def test_a_plate_falls_onto_a_racks_pins_not_through_them(library):
    # Conservative advancement: the plate, flat and 1 cm above the spike rack, comes to rest on
    # the 8 mm pins' tops; lowered to the tray between them, the pins go through it (its
    # penetration depth, the shortest move out of them, is sideways: several millimetres).
    plate, rack = library.objects["plate_1"], library.areas["dish_rack_spikes_1"]
    X_WM = np.eye(4)
    X_WM[2, 3] = rack.bbox_max[2] - plate.bbox_min[2] + 0.01
    # (Its lowest point is 1 cm above the highest pin; its dished underside a little more.)
    assert 0.0095 < VerticalError(plate.file, rack.file, X_WM) < 0.02
    X_WM[2, 3] = 0.012 - plate.bbox_min[2] + 0.001
    assert VerticalError(plate.file, rack.file, X_WM) < -0.005


def test_an_object_beside_the_area_has_no_vertical_error(library):
    box, table = library.objects["box_1"], library.areas["flat_surface_table_1"]
    X_WM = np.eye(4)
    X_WM[:3, 3] = [10.0, 0.0, 1.0]
    assert VerticalError(box.file, table.file, X_WM) is None


def test_the_command_measures_a_spec_and_refuses_bad_options(tmp_path, capsys):
    from drake_place.cli import main

    assert main(["evaluate", "pose-accuracy"]) == 2
    assert "nothing to write" in capsys.readouterr().err
    assert main(["evaluate", "pose-accuracy", "--spec", "nope", "--json", "x.json"]) == 2
    assert "nope: no such dataset spec" in capsys.readouterr().err
    spec = tmp_path / "one.yaml"
    spec.write_text(
        "name: one\nkind: stability\npairs:\n- objects: [can_1]\n  areas: [flat_surface_table_1]\n"
    )
    out = tmp_path / "poses.json"
    assert main(["evaluate", "pose-accuracy", "--spec", str(spec), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["spec"]["name"] == "one" and result["summary"]["pairs"] == 1
    (row,) = result["rows"]
    assert (row["object"], row["area"]) == ("can_1", "flat_surface_table_1")
    # A can on a table: the pose is within a centimetre of resting, whatever its error.
    assert abs(row["error_m"]) < 0.01
    assert "run" in result and "command" in result["run"]
