"""Whether an object placed on an area can carry a pile: it rests on the area across its
footprint, not on a line or a point of it.

A plate flat on a table, a box on a shelf or a book on the floor can take another object on top.
A hanger balanced on a closet's rod, a cup on a rack's rail or a candy cane hooked over an edge
rest on a line: whatever is put on them tips them over. The placement program (Eq. 14) only lets
an object rest on another that stands in the right configuration; this tells it which of the
base's placements may carry one.

The measure is the spread of the object's resting points (those within `RESTING_GAP_M` of the
area's surface beneath them, in the area's height map) against the spread of its whole
footprint, each as the square root of the determinant of its XY covariance (an area, invariant
to the yaw): about 1 for a flat bottom on a flat surface, 0.3-0.7 for a foot ring, near 0 on a
line of contact.
"""

from __future__ import annotations

import numpy as np

from drake_place.candidates.sampling import BaseSurface, TransformPoints

# An object's point counts as resting on the area when it is within this (m) of the area's top
# beneath it (3 x 3 columns of the height map, so that the holes of a perceived cloud do not
# count as air).
RESTING_GAP_M = 0.01
# Object points used, at most (a deterministic stride through its cloud).
PROBE_POINTS = 256
# A placement carries a pile when its resting points spread over at least this fraction of its
# footprint's (see the module docstring).
PILE_SUPPORT_MIN = 0.2


def ProbePoints(points_O: np.ndarray, count: int = PROBE_POINTS) -> np.ndarray:
    """At most `count` of the object's points (n, 3), a deterministic stride through them."""
    points_O = np.asarray(points_O, dtype=np.float64).reshape(-1, 3)
    return points_O[:: max(1, int(np.ceil(len(points_O) / count)))]


def _SpreadArea(xy: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """sqrt(det(cov)) of the XY points (n, P, 2) where `mask` (n, P), per row; 0 under 3."""
    count = mask.sum(axis=1)
    w = mask / np.maximum(count, 1)[:, None]
    mean = np.einsum("np,npk->nk", w, xy)
    d = xy - mean[:, None, :]
    cov = np.einsum("np,npk,npl->nkl", w, d, d)
    det = cov[:, 0, 0] * cov[:, 1, 1] - cov[:, 0, 1] ** 2
    return np.where(count >= 3, np.sqrt(np.maximum(det, 0.0)), 0.0)


def PileSupport(points_O: np.ndarray, X_WO: np.ndarray, surface: BaseSurface) -> np.ndarray:
    """(n,) the spread of each placement's resting points over that of its footprint (see the
    module docstring), for the object's points `points_O` (P, 3) (e.g. `ProbePoints`) at the
    poses X_WO (n, 4, 4) on the area whose `surface` is given."""
    X_WO = np.asarray(X_WO, dtype=np.float64).reshape(-1, 4, 4)
    if not len(X_WO):
        return np.zeros(0)
    p_W = TransformPoints(X_WO, np.asarray(points_O, dtype=np.float64))
    height_map = surface.height_map
    top = height_map.Lookup(p_W[..., :2], height_map.top_3x3)
    with np.errstate(invalid="ignore"):
        resting = np.abs(p_W[..., 2] - top) <= RESTING_GAP_M
    everything = np.ones(resting.shape, dtype=bool)
    whole = _SpreadArea(p_W[..., :2], everything)
    return np.where(whole > 0, _SpreadArea(p_W[..., :2], resting) / np.maximum(whole, 1e-12), 0.0)


def CarriesPile(points_O: np.ndarray, X_WO: np.ndarray, surface: BaseSurface) -> np.ndarray:
    """(n,) bool: whether each placement can carry a pile (`PileSupport` >= PILE_SUPPORT_MIN)."""
    return PileSupport(points_O, X_WO, surface) >= PILE_SUPPORT_MIN
