"""Stability tests and preference labels of placements."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from drake_place.labeling.preference_labels import LabelPreference, PositiveLabel
from drake_place.labeling.stability_test import StabilityTester, WeldedModel
from station.generators import area_models


def _X(rpy_deg, p):
    return RigidTransform(RollPitchYaw(np.deg2rad(rpy_deg)), p).GetAsMatrix4()


@pytest.fixture(scope="module")
def box_on_table(library):
    table, box = library.areas["flat_surface_table_1"], library.objects["box_2"]
    extent = float(np.linalg.norm(np.subtract(box.bbox_max, box.bbox_min)))
    tester = StabilityTester(box.file, [WeldedModel(table.file, np.eye(4))], object_extent_m=extent)
    return tester, box, table.surface_height_m


def test_box_resting_flat_on_a_table_is_stable(box_on_table):
    tester, _, h = box_on_table
    result = tester.Test(_X([0, 0, 30], [0.1, -0.2, h]))
    assert result.stable and result.supported and result.settled, result.reason
    assert result.translation_m < 0.005


def test_box_balanced_on_an_edge_falls(box_on_table):
    tester, box, h = box_on_table
    lo, hi = np.array(box.bbox_min), np.array(box.bbox_max)
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    X = _X([45, 0, 0], [0, 0, 0])
    X[2, 3] = h - (corners @ X[:3, :3].T)[:, 2].min()
    result = tester.Test(X)
    assert not result.stable and "turned" in result.reason


def test_box_placed_beyond_the_table_edge_falls(box_on_table):
    tester, _, h = box_on_table
    result = tester.Test(_X([0, 0, 0], [0.65, 0.0, h]))  # The table ends at x = 0.60 m.
    assert not result.stable and ("moved" in result.reason or "turned" in result.reason)


def test_box_in_the_air_is_not_supported_by_the_base(box_on_table):
    tester, _, h = box_on_table
    result = tester.Test(_X([0, 0, 0], [2.0, 2.0, 0.0]))  # On the ground, not on the table.
    assert not result.stable and not result.supported and "not supported" in result.reason


def test_tester_reuses_one_diagram_and_is_deterministic(box_on_table):
    tester, _, h = box_on_table
    a = tester.Test(_X([0, 0, 10], [0.0, 0.0, h]), seed=3)
    b = tester.Test(_X([0, 0, 10], [0.0, 0.0, h]), seed=3)
    np.testing.assert_array_equal(a.X_WO_settled, b.X_WO_settled)


@pytest.fixture(scope="module")
def plate_on_rack(library):
    rack = area_models.generate_area("dish_rack", "spikes", 2)  # dish_rack_spikes_3
    plate = library.objects["plate_10"]  # The thinnest plate: it fits between two spikes.
    tester = StabilityTester(
        plate.file, [WeldedModel(library.areas[rack.name].file, np.eye(4))], object_extent_m=0.3
    )
    return tester, plate, rack


def test_plate_standing_between_rack_spikes_is_stable_and_preferred(library, plate_on_rack):
    tester, plate, rack = plate_on_rack
    n, pitch = rack.params["slots"], rack.params["pitch"]
    thickness, radius = plate.bbox_max[2], plate.bbox_max[0]
    gap_centre = (n // 2 - 0.5 - (n - 1) / 2) * pitch
    X = _X([0, 90, 0], [gap_centre - thickness / 2, 0, 0.012 + radius + 0.001])
    result = tester.Test(X)
    assert result.stable, result.reason
    label = LabelPreference(library, plate.name, "dish_rack", result.X_WO_settled[:3, :3])
    assert label.preferred and label.correct and PositiveLabel(result.stable, label)


def test_plate_lying_across_the_spikes_is_not_preferred(library, plate_on_rack):
    tester, plate, rack = plate_on_rack
    result = tester.Test(_X([0, 0, 0], [0, 0, rack.bbox_max[2]]))
    label = LabelPreference(library, plate.name, "dish_rack", result.X_WO_settled[:3, :3])
    assert not label.preferred and not PositiveLabel(result.stable, label)


def test_failed_simulation_is_unstable_with_a_reason(box_on_table):
    tester, _, _ = box_on_table
    X = np.full((4, 4), np.nan)
    result = tester.Test(X)
    assert not result.stable and result.reason


@pytest.mark.slow
def test_simulated_stable_poses_agree_with_trimesh():
    from drake_place.labeling.stable_pose_agreement import ComparePoses

    names = [
        "box_2",
        "book_1",
        "mug_1",
        "cup_1",
        "plate_3",
        "bottle_1",
        "can_1",
        "shoe_1",
        "toy_1",
        "bowl_1",
    ]
    results = [ComparePoses(n) for n in names]
    assert np.mean([r.precision for r in results]) >= 0.9
    assert np.mean([r.recall for r in results]) >= 0.7
