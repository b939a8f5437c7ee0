"""Coarse-to-fine search over an area's locations: which candidates of one (object, area) pair
have their stability features computed.

The paper scores every candidate (configuration j, location k) of a pair. On a large area most
of them are alike: a shoe on a large floor has hundreds of locations per configuration whose
neighbourhoods are the same flat floor, and the features' cost is that of the many floor
points under each one. `CoarseToFine` scores the candidates on a coarse sub-grid of the locations
(every `factor`-th along each axis, so each location is within `factor // 2` steps of a coarse
one in both axes). The best `full_configurations` configurations, by their best coarse
candidate, are then scored at every location: a plan that packs several objects onto one area
needs many good locations of the configurations it uses. Then it climbs in the others: in the
same configuration, it scores every location within `factor // 2` steps of the best
`refine_best` candidates scored so far and of the best `refine_per_configuration` of each
configuration, and again around those of the new ones that became such, for up to `MAX_ROUNDS`
rounds. The best candidate is found wherever the score varies slowly over a coarse
cell (a flat area); near an edge or a wall the climb follows the score. Pairs on areas with few
locations are scored in full.

It is off by default (`factor` 1: every candidate, the paper's search). It trades the plan for
time: a plan packing many objects onto one area uses candidates at many locations, and the
ones it did not score are not there to use (`reports/benchmarks/README.md` has the measured
trade-off on apt_1).

Locations are those of `scene_candidates.AreaLocations`: the cell centres of a square grid, so a
location's grid index is its offset from the lowest one in steps of the spacing.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass
class LocationSearch:
    """How densely the locations of a pair are scored (see the module docstring). Read by
    `yaml_load_typed` as part of ScorerConfig (hence no `from __future__ import annotations`
    here, and not frozen)."""

    # Coarse sub-grid: every `factor`-th location along each axis (1: every location, the
    # paper's exhaustive scoring).
    factor: int = 1
    # The climb starts from the best this many coarse candidates, and from the best
    # `refine_per_configuration` of each configuration.
    refine_best: int = 64
    refine_per_configuration: int = 4
    # The best this many configurations (by their best coarse candidate) are scored at every
    # location.
    full_configurations: int = 3
    # Areas with fewer locations than this are scored in full.
    min_locations: int = 64

    def __post_init__(self) -> None:
        if min(self.factor, self.refine_best, self.refine_per_configuration) < 1 or (
            self.full_configurations < 0
        ):
            raise ValueError(
                "LocationSearch: factor, refine_best and refine_per_configuration must be >= 1 "
                f"and full_configurations >= 0; got {self.factor}, {self.refine_best}, "
                f"{self.refine_per_configuration}, {self.full_configurations}"
            )


def GridIndices(locations_xy: np.ndarray, spacing_m: float) -> np.ndarray:
    """(L, 2) int: each location's grid index, in steps of `spacing_m` from the lowest."""
    xy = np.asarray(locations_xy, dtype=np.float64).reshape(-1, 2)
    if not len(xy):
        return np.zeros((0, 2), dtype=np.int64)
    return np.round((xy - xy.min(axis=0)) / spacing_m).astype(np.int64)


def CoarseToFine(
    grid_ij: np.ndarray,
    location: np.ndarray,
    configuration: np.ndarray,
    score: Callable[[np.ndarray], np.ndarray],
    search: LocationSearch,
) -> tuple[np.ndarray, np.ndarray]:
    """The candidates of one pair to score and their scores: `grid_ij` (L, 2) the area's
    location grid indices (`GridIndices`), `location` (n,) and `configuration` (n,) each
    candidate's location and configuration, `score(indices) -> (len(indices),)` the scores of
    candidates (higher is better). Returns (indices (m,), scores (m,)) in increasing index
    order; every candidate when the area has fewer than `search.min_locations` locations or
    `search.factor` is 1."""
    n = len(location)
    everything = np.arange(n)
    if search.factor == 1 or len(grid_ij) < search.min_locations or n == 0:
        return everything, np.asarray(score(everything), dtype=np.float64)
    ij = grid_ij[location]
    # Candidates sharing a (configuration, location) with another (hanging ones, which lie off
    # the grid) are not in the climb's table: they are scored with the coarse ones.
    key = configuration * len(grid_ij) + location
    _, first, count = np.unique(key, return_index=True, return_counts=True)
    unique = np.zeros(n, dtype=bool)
    unique[first[count == 1]] = True
    on_coarse = np.all(ij % search.factor == search.factor // 2, axis=1)
    coarse = np.flatnonzero(on_coarse | ~unique)
    if not len(coarse):
        return everything, np.asarray(score(everything), dtype=np.float64)
    value = np.full(n, np.nan)
    value[coarse] = score(coarse)
    # The best configurations (by their best coarse score) at every location: a plan packing
    # several objects onto the area needs many good locations of each, not one.
    best = _BestConfigurations(value, configuration, coarse, search.full_configurations)
    rest = np.flatnonzero(np.isin(configuration, best) & np.isnan(value))
    if len(rest):
        value[rest] = score(rest)
    # By configuration, each candidate's row in a (location -> candidate) table.
    table = np.full((int(configuration.max()) + 1, *(ij.max(axis=0) + 1)), -1, dtype=np.int64)
    table[configuration[unique], ij[unique, 0], ij[unique, 1]] = everything[unique]
    seeds = _Seeds(value, configuration, coarse, search)
    radius = search.factor // 2
    offsets = [(a, b) for a in range(-radius, radius + 1) for b in range(-radius, radius + 1)]
    for _ in range(MAX_ROUNDS):
        near = []
        for a, b in offsets:
            u, v = ij[seeds, 0] + a, ij[seeds, 1] + b
            inside = (u >= 0) & (v >= 0) & (u < table.shape[1]) & (v < table.shape[2])
            near.append(table[configuration[seeds[inside]], u[inside], v[inside]])
        new = np.unique(np.concatenate(near))
        new = new[(new >= 0) & np.isnan(value[new])]
        if not len(new):
            break
        value[new] = score(new)
        # Climb on: the newly scored that are now among the best, or their configuration's best.
        best = set(_Seeds(value, configuration, np.flatnonzero(~np.isnan(value)), search))
        seeds = np.array(sorted(best.intersection(new.tolist())), dtype=np.int64)
        if not len(seeds):
            break
    indices = np.flatnonzero(~np.isnan(value))
    return indices, value[indices]


def _BestConfigurations(
    value: np.ndarray, configuration: np.ndarray, rows: np.ndarray, count: int
) -> np.ndarray:
    """The `count` configurations of `rows` (scored) with the best `value`s."""
    order = rows[np.argsort(-value[rows], kind="stable")]
    _, first = np.unique(configuration[order], return_index=True)
    return configuration[order[np.sort(first)[:count]]]


# Rounds of climbing from the best candidates to their neighbours.
MAX_ROUNDS = 4


def _Seeds(
    value: np.ndarray, configuration: np.ndarray, rows: np.ndarray, search: LocationSearch
) -> np.ndarray:
    """Of `rows` (scored), the best `search.refine_best` by `value` and the best
    `search.refine_per_configuration` of each configuration."""
    best = rows[np.argsort(-value[rows], kind="stable")[: search.refine_best]]
    order = rows[np.lexsort((-value[rows], configuration[rows]))]
    c = configuration[order]
    first = np.searchsorted(c, c, side="left")
    rank = np.arange(len(order)) - first
    return np.union1d(best, order[rank < search.refine_per_configuration])
