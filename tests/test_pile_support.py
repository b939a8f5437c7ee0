"""Which placements can carry a pile: flat on a surface, not balanced on a rod."""

from __future__ import annotations

import numpy as np
import pytest

from drake_place.candidates.pile_support import CarriesPile, PileSupport, ProbePoints
from drake_place.candidates.sampling import BaseSurface
from drake_place.cloud import Cloud


def _box_surface(size=(0.20, 0.10, 0.05), spacing=0.005) -> np.ndarray:
    """Points on a box's faces, centred at the origin (m)."""
    axes = [np.arange(-s / 2, s / 2 + 1e-9, spacing) for s in size]
    faces = []
    for k in range(3):
        a, b = [axes[m] for m in range(3) if m != k]
        u, v = np.meshgrid(a, b, indexing="ij")
        for w in (-size[k] / 2, size[k] / 2):
            p = np.zeros((u.size, 3))
            p[:, [m for m in range(3) if m != k]] = np.column_stack([u.ravel(), v.ravel()])
            p[:, k] = w
            faces.append(p)
    return np.unique(np.round(np.vstack(faces), 6), axis=0)


def _pose(yaw: float, z: float) -> np.ndarray:
    X = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    X[:2, :2] = [[c, -s], [s, c]]
    X[2, 3] = z
    return X


def _table() -> BaseSurface:
    x, y = np.meshgrid(np.arange(-0.4, 0.4, 0.005), np.arange(-0.4, 0.4, 0.005))
    return BaseSurface.Make(Cloud(np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])))


def _rod_over_a_floor() -> BaseSurface:
    x = np.arange(-0.4, 0.4, 0.005)
    rod = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    fx, fy = np.meshgrid(x, x)
    floor = np.column_stack([fx.ravel(), fy.ravel(), np.full(fx.size, -1.2)])
    return BaseSurface.Make(Cloud(np.vstack([rod, floor])))


def test_a_box_flat_on_a_table_carries_a_pile_whatever_its_yaw():
    box = ProbePoints(_box_surface())
    poses = np.stack([_pose(yaw, 0.025) for yaw in np.linspace(0.0, np.pi, 7)])
    support = PileSupport(box, poses, _table())
    assert np.all(support > 0.5)
    assert np.ptp(support) < 0.1
    assert CarriesPile(box, poses, _table()).all()


@pytest.mark.parametrize("yaw", [0.0, np.pi / 2, 0.3])
def test_a_box_balanced_on_a_rod_carries_nothing(yaw):
    box = ProbePoints(_box_surface())
    support = PileSupport(box, _pose(yaw, 0.025)[None], _rod_over_a_floor())
    assert support[0] < 0.15  # a strip the rod's width (3 columns), against 0.88 on a table
    assert not CarriesPile(box, _pose(yaw, 0.025)[None], _rod_over_a_floor())[0]


def test_a_box_held_above_the_table_rests_on_nothing():
    box = ProbePoints(_box_surface())
    assert PileSupport(box, _pose(0.0, 0.08)[None], _table())[0] == 0.0


def test_probe_points_are_a_bounded_deterministic_subset():
    points = _box_surface()
    probe = ProbePoints(points, 100)
    assert len(probe) <= 100
    np.testing.assert_array_equal(probe, ProbePoints(points, 100))
