"""Which direct candidates on the same area overlap (the non-overlap constraint, Eq. 17).

Placed footprints are oriented rectangles. Two candidates conflict when their rectangles overlap by
more than `tolerance_m` along every separating axis (touching edges do not conflict). The test is
the separating axis theorem (SAT) on the four edge normals, vectorised with numpy; all-pairs
enumeration first finds the pairs whose bounding circles meet with a k-d tree per area.

Two ways to write Eq. 17 (`non_overlap` of `ProgramOptions`):

- "pairs": the paper's rows, t_a + t_b <= 1 for every overlapping pair, all enumerated up front.
- "cliques" (default): rows over a point lattice. Every candidate whose footprint strictly contains
  a lattice point overlaps every other such candidate (they share the point), so
  sum_{a contains p} t_a <= 1 is valid and much tighter than the pairs it implies. The lattice is a
  regular grid of spacing `lattice_spacing_m` in each area's frame plus the candidates' own centres.
  Overlapping pairs that share no lattice point (thin overlaps) are not enumerated: the solvers
  separate them lazily (`OverlappingPairsAmong` on the candidates a solution uses, add the violated
  pair rows, solve again), so every returned solution satisfies the row of every overlapping pair.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from optimization.integer_keys import DenseIds


def _frames(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.cos(yaw), np.sin(yaw)


def BoxesOverlap(
    p_a: np.ndarray,
    half_a: np.ndarray,
    yaw_a: np.ndarray,
    p_b: np.ndarray,
    half_b: np.ndarray,
    yaw_b: np.ndarray,
    tolerance_m: float = 1e-6,
) -> np.ndarray:
    """Separating-axis test on rows of oriented rectangles: centres (n, 2) m, half extents
    (n, 2) m along their own axes, yaws (n,) rad. Returns (n,) bool, True where rectangle a and
    rectangle b overlap by more than `tolerance_m` along all four edge normals."""
    ca, sa = _frames(np.asarray(yaw_a, dtype=np.float64))
    cb, sb = _frames(np.asarray(yaw_b, dtype=np.float64))
    dx = p_b[:, 0] - p_a[:, 0]
    dy = p_b[:, 1] - p_a[:, 1]
    cos_ab = np.abs(ca * cb + sa * sb)  # |cos(yaw_b - yaw_a)|
    sin_ab = np.abs(sb * ca - cb * sa)
    ha0, ha1, hb0, hb1 = half_a[:, 0], half_a[:, 1], half_b[:, 0], half_b[:, 1]
    # Axes of a: the offset in a's frame against a's half extent plus b's projected radius.
    overlap = np.abs(dx * ca + dy * sa) < ha0 + hb0 * cos_ab + hb1 * sin_ab - tolerance_m
    overlap &= np.abs(-dx * sa + dy * ca) < ha1 + hb0 * sin_ab + hb1 * cos_ab - tolerance_m
    # Axes of b.
    overlap &= np.abs(dx * cb + dy * sb) < hb0 + ha0 * cos_ab + ha1 * sin_ab - tolerance_m
    overlap &= np.abs(-dx * sb + dy * cb) < hb1 + ha0 * sin_ab + ha1 * cos_ab - tolerance_m
    return overlap


def _sorted_pairs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1).astype(np.int64)
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return pairs[order]


def OverlappingPairs(
    area: np.ndarray,
    owner: np.ndarray,
    p_xy: np.ndarray,
    half: np.ndarray,
    yaw: np.ndarray,
    tolerance_m: float = 1e-6,
) -> np.ndarray:
    """All pairs (a, b), a < b, of candidates on the same `area` with different `owner` objects
    whose footprints overlap. Returns (p, 2) int64, sorted."""
    radius = np.hypot(half[:, 0], half[:, 1])
    a_all, b_all = [], []
    for r in np.unique(area):
        rows = np.flatnonzero(area == r)
        if len(rows) < 2:
            continue
        tree = cKDTree(p_xy[rows])
        local = tree.query_pairs(2.0 * radius[rows].max(), output_type="ndarray")
        a_all.append(rows[local[:, 0]])
        b_all.append(rows[local[:, 1]])
    if not a_all:
        return np.zeros((0, 2), dtype=np.int64)
    a, b = np.concatenate(a_all), np.concatenate(b_all)
    d = p_xy[b] - p_xy[a]
    keep = (owner[a] != owner[b]) & (np.sum(d * d, 1) < (radius[a] + radius[b]) ** 2)
    a, b = a[keep], b[keep]
    hit = BoxesOverlap(p_xy[a], half[a], yaw[a], p_xy[b], half[b], yaw[b], tolerance_m)
    return _sorted_pairs(a[hit], b[hit])


def OverlappingPairsAmong(
    rows: np.ndarray,
    area: np.ndarray,
    owner: np.ndarray,
    p_xy: np.ndarray,
    half: np.ndarray,
    yaw: np.ndarray,
    tolerance_m: float = 1e-6,
) -> np.ndarray:
    """Overlapping pairs among the candidates `rows` only (every pair tested; for the few
    candidates a solution uses). Returns (p, 2) indices into the full arrays, sorted."""
    rows = np.unique(np.asarray(rows, dtype=np.int64))
    i, j = np.triu_indices(len(rows), k=1)
    a, b = rows[i], rows[j]
    keep = (area[a] == area[b]) & (owner[a] != owner[b])
    a, b = a[keep], b[keep]
    hit = BoxesOverlap(p_xy[a], half[a], yaw[a], p_xy[b], half[b], yaw[b], tolerance_m)
    return _sorted_pairs(a[hit], b[hit])


def _inside(points, centre, half, yaw, tolerance_m) -> np.ndarray:
    c, s = _frames(yaw)
    dx, dy = points[:, 0] - centre[:, 0], points[:, 1] - centre[:, 1]
    inside = np.abs(dx * c + dy * s) < half[:, 0] - tolerance_m
    inside &= np.abs(-dx * s + dy * c) < half[:, 1] - tolerance_m
    return inside


def _grid_membership(p_xy, half, yaw, spacing_m, tolerance_m):
    """(candidate, ix, iy) of grid points (ix, iy) * spacing_m strictly inside each footprint (the
    test of `_inside`, with each candidate's cos and sin taken once)."""
    cos, sin = np.cos(yaw), np.sin(yaw)
    c, s = np.abs(cos), np.abs(sin)
    ex = half[:, 0] * c + half[:, 1] * s  # axis-aligned half extents of each footprint
    ey = half[:, 0] * s + half[:, 1] * c
    ix0 = np.ceil((p_xy[:, 0] - ex) / spacing_m).astype(np.int64)
    iy0 = np.ceil((p_xy[:, 1] - ey) / spacing_m).astype(np.int64)
    nx = np.maximum(np.floor((p_xy[:, 0] + ex) / spacing_m).astype(np.int64) - ix0 + 1, 0)
    ny = np.maximum(np.floor((p_xy[:, 1] + ey) / spacing_m).astype(np.int64) - iy0 + 1, 0)
    count = nx * ny
    cand = np.repeat(np.arange(len(p_xy)), count)
    local = np.arange(len(cand)) - np.repeat(np.cumsum(count) - count, count)
    step_x, step_y = np.divmod(local, ny[cand])
    ix = ix0[cand] + step_x
    iy = iy0[cand] + step_y
    dx = ix * spacing_m - p_xy[cand, 0]
    dy = iy * spacing_m - p_xy[cand, 1]
    c, s = cos[cand], sin[cand]
    inside = np.abs(dx * c + dy * s) < half[cand, 0] - tolerance_m
    inside &= np.abs(-dx * s + dy * c) < half[cand, 1] - tolerance_m
    return cand[inside], ix[inside], iy[inside]


def _centre_membership(area, p_xy, half, yaw, tolerance_m):
    """(candidate, centre id) for every distinct candidate centre strictly inside a footprint.
    Centre ids run over the areas in turn, each area's distinct centres in lexicographic order."""
    radius = np.hypot(half[:, 0], half[:, 1])
    cand_all, centre_all = [], []
    n_centres = 0
    for r in np.unique(area):
        rows = np.flatnonzero(area == r)
        points = p_xy[rows]
        order = np.lexsort((points[:, 1], points[:, 0]))
        ordered = points[order]
        centres = ordered[np.r_[True, np.any(ordered[1:] != ordered[:-1], axis=1)]]
        # Every (candidate, centre) closer than the area's largest footprint radius (a centre
        # strictly inside a footprint is closer than its radius), then the exact test.
        reach = float(radius[rows].max()) * (1.0 + 1e-9) + 1e-12
        near = cKDTree(points).sparse_distance_matrix(
            cKDTree(centres), reach, output_type="ndarray"
        )
        cand = rows[near["i"]]
        centre = near["j"].astype(np.int64)
        inside = _inside(centres[centre], p_xy[cand], half[cand], yaw[cand], tolerance_m)
        cand_all.append(cand[inside])
        centre_all.append(centre[inside] + n_centres)
        n_centres += len(centres)
    if not cand_all:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(cand_all), np.concatenate(centre_all)


def LatticeCliques(
    area: np.ndarray,
    owner: np.ndarray,
    p_xy: np.ndarray,
    half: np.ndarray,
    yaw: np.ndarray,
    spacing_m: float = 0.05,
    tolerance_m: float = 1e-6,
) -> sp.csr_matrix:
    """(q, n) 0/1 rows, one per distinct set of candidates strictly containing a common lattice
    point (grid of `spacing_m` plus the candidates' centres), kept when the set holds candidates of
    at least two objects."""
    n = len(area)
    if spacing_m <= 0:
        raise ValueError(f"lattice_spacing_m must be positive, got {spacing_m}")
    if n == 0:
        return sp.csr_matrix((0, 0))
    cand_g, ix, iy = _grid_membership(p_xy, half, yaw, spacing_m, tolerance_m)
    # One id per (area, ix, iy): a single int64 key, then dense ids.
    span_x = int(ix.max() - ix.min() + 1) if len(ix) else 1
    span_y = int(iy.max() - iy.min() + 1) if len(iy) else 1
    key = (area[cand_g] * span_x + (ix - (ix.min() if len(ix) else 0))) * span_y + (
        iy - (iy.min() if len(iy) else 0)
    )
    grid_id = DenseIds(key)
    cand_c, centre_id = _centre_membership(area, p_xy, half, yaw, tolerance_m)
    n_grid = int(grid_id.max()) + 1 if len(grid_id) else 0
    cand = np.concatenate([cand_g, cand_c])
    point = np.concatenate([grid_id.reshape(-1), centre_id + n_grid])
    if len(cand) == 0:
        return sp.csr_matrix((0, n))
    # Columns of M are points; keep distinct member sets with two or more objects.
    M = sp.csc_matrix((np.ones(len(cand)), (cand, point)), shape=(n, int(point.max()) + 1))
    M.sum_duplicates()
    M.sort_indices()
    counts = np.diff(M.indptr)
    first_owner = owner[M.indices[np.minimum(M.indptr[:-1], max(len(M.indices) - 1, 0))]]
    mixed = np.zeros(M.shape[1], dtype=bool)
    column = np.repeat(np.arange(M.shape[1]), counts)
    np.logical_or.at(mixed, column, owner[M.indices] != first_owner[column])
    M = M[:, np.flatnonzero(mixed)]
    if M.shape[1] == 0:
        return sp.csr_matrix((0, n))
    return M[:, _FirstDistinctColumns(M)].T.tocsr()


def _segments(indptr: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """Positions in a CSC matrix's `indices` of the entries of `columns`, column after column."""
    lengths = indptr[columns + 1] - indptr[columns]
    offsets = np.repeat(indptr[columns] - (np.cumsum(lengths) - lengths), lengths)
    return offsets + np.arange(int(lengths.sum()))


def _FirstDistinctColumns(M: sp.csc_matrix) -> np.ndarray:
    """Ascending indices of the columns of M (CSC, sorted indices) whose row set no earlier column
    has: columns are grouped by (count, a random 64-bit sum over their rows) and checked entry by
    entry against their group's first column (a hash collision only keeps a repeat)."""
    q = M.shape[1]
    if q == 0:
        return np.zeros(0, dtype=np.int64)
    indptr = M.indptr.astype(np.int64)
    counts = np.diff(indptr)
    code = np.random.default_rng(0).integers(0, 2**63, size=M.shape[0], dtype=np.int64)
    sums = np.zeros(q, dtype=np.uint64)
    filled = np.flatnonzero(counts)
    if len(filled):
        sums[filled] = np.add.reduceat(code[M.indices].astype(np.uint64), indptr[filled])
    order = np.lexsort((np.arange(q), sums, counts))
    same = (counts[order][1:] == counts[order][:-1]) & (sums[order][1:] == sums[order][:-1])
    first = np.maximum.accumulate(np.where(np.r_[True, ~same], np.arange(q), 0))
    repeat = np.flatnonzero(np.r_[False, same])
    column, group_first = order[repeat], order[first[repeat]]
    equal = M.indices[_segments(indptr, column)] == M.indices[_segments(indptr, group_first)]
    mismatches = np.bincount(
        np.repeat(np.arange(len(column)), counts[column]), weights=~equal, minlength=len(column)
    )
    keep = np.ones(q, dtype=bool)
    keep[column[mismatches == 0]] = False
    return np.flatnonzero(keep)


def PairsOutsideCliques(pairs: np.ndarray, cliques: sp.csr_matrix) -> np.ndarray:
    """The pairs (p, 2) that no clique row holds both members of."""
    if len(pairs) == 0 or cliques.shape[0] == 0:
        return pairs
    n = cliques.shape[1]
    together = sp.triu(cliques.T @ cliques, k=1).tocoo()
    covered = together.row.astype(np.int64) * n + together.col
    return pairs[~np.isin(pairs[:, 0] * n + pairs[:, 1], covered)]
