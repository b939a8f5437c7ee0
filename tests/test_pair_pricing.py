"""Pricing unscored (object, area) pairs from the LP's duals (optimization.pair_pricing): scoring
only the pairs it says can matter gives the same LP optimum and the same integer optimum as
scoring them all; and in a scene, the scorer's priced pairs give the plan of every pair."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from placement_strategies import tiny_problems

from optimization import (
    BruteForcePlan,
    DirectCandidate,
    ObjectConfiguration,
    PlacementObject,
    PlacementProblem,
    PlacingArea,
    StackedCandidate,
)
from optimization.pair_pricing import PriceObjects
from optimization.placement_program import ProgramOptions
from optimization.solve_placement import SolvePlacement
from optimization.synthetic import MakeSyntheticProblem


def _only_pairs(problem, active: np.ndarray):
    """The problem with the direct candidates of the pairs `active` (n_objects, n_areas)."""
    d = problem.direct
    rows = np.flatnonzero(active[d.object_index, d.area_index])
    return dataclasses.replace(problem, direct=d.Subset(rows))


def _pair_bounds(problem) -> np.ndarray:
    """Each pair's largest candidate weight (-inf for pairs without a candidate)."""
    d = problem.direct
    bound = np.full((len(problem.objects), len(problem.areas)), -np.inf)
    np.maximum.at(bound, (d.object_index, d.area_index), d.weight)
    return bound


def _priced(problem, options: ProgramOptions, first: np.ndarray) -> tuple[np.ndarray, int]:
    """The pairs scored by pricing from the pairs `first`, and the rounds it took."""
    bound = _pair_bounds(problem)
    active, rounds = first.copy(), 0
    while True:
        rounds += 1
        prices = PriceObjects(_only_pairs(problem, active), options)
        more = ~active & (bound > prices.threshold[:, None] + 1e-6)
        if not more.any():
            return active, rounds
        active |= more


@given(tiny_problems())
@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_the_priced_pairs_hold_the_brute_force_optimum(problem):
    # Piles (chain rows), shared locations and integrality gaps: whatever the LP's duals, the
    # pairs pricing leaves out are in no plan better than the one found without them.
    options = ProgramOptions(top_k=None)
    bound = _pair_bounds(problem)
    first = np.isfinite(bound) & (bound >= bound.max(axis=1, keepdims=True))
    active, _ = _priced(problem, options, first)
    full = BruteForcePlan(problem, allow_unplaced=True)
    priced = BruteForcePlan(_only_pairs(problem, active), allow_unplaced=True)
    assert priced.objective == pytest.approx(full.objective, abs=1e-6)
    lp = PriceObjects(_only_pairs(problem, active), options).lp_bound
    assert lp == pytest.approx(PriceObjects(problem, options).lp_bound, abs=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_priced_pairs_give_the_lp_and_integer_optima_of_all_pairs(seed):
    # Small areas and many objects: the areas' capacity binds, so an object's best pair is not
    # always enough and pricing must bring in others.
    problem = MakeSyntheticProblem(12, 5, seed=seed, n_configurations=6, stack_partners=3)
    options = ProgramOptions(top_k=5)
    bound = _pair_bounds(problem)
    first = bound >= bound.max(axis=1, keepdims=True)  # Each object's best pair only.
    active, rounds = _priced(problem, options, first)
    assert active.sum() < np.isfinite(bound).sum()  # Some pairs never needed scoring.
    full_lp = PriceObjects(problem, options).lp_bound
    priced_lp = PriceObjects(_only_pairs(problem, active), options).lp_bound
    assert priced_lp == pytest.approx(full_lp, abs=1e-6)
    full = SolvePlacement(problem, solver="exact", top_k=5, allow_unplaced=True)
    priced = SolvePlacement(
        _only_pairs(problem, active), solver="exact", top_k=5, allow_unplaced=True
    )
    assert priced.objective == pytest.approx(full.objective, abs=1e-6)


def test_a_better_pair_left_out_is_priced_in():
    # Each object starts on its worst pair only: the LP over those is worse than the full LP,
    # and the prices must bring in the pairs that close the gap.
    problem = MakeSyntheticProblem(6, 4, seed=5, n_configurations=6, stack_partners=0)
    options = ProgramOptions(top_k=5)
    bound = _pair_bounds(problem)
    worst = np.where(np.isfinite(bound), bound, np.inf)
    first = worst <= worst.min(axis=1, keepdims=True)
    assert PriceObjects(_only_pairs(problem, first), options).lp_bound < (
        PriceObjects(problem, options).lp_bound - 0.1
    )
    active, rounds = _priced(problem, options, first)
    assert rounds >= 2
    assert PriceObjects(_only_pairs(problem, active), options).lp_bound == pytest.approx(
        PriceObjects(problem, options).lp_bound, abs=1e-6
    )


def _one_location_areas(*names):
    return [PlacingArea(name, ((0.0, 0.0),)) for name in names]


def _priced_from(problem, first_pairs: dict[str, list[str]]) -> set[tuple[str, str]]:
    """The (object, area) pairs pricing scores, starting from `first_pairs`."""
    objects, areas = problem.object_names, problem.area_names
    first = np.zeros((len(objects), len(areas)), dtype=bool)
    for name, on in first_pairs.items():
        for area in on:
            first[objects.index(name), areas.index(area)] = True
    active, _ = _priced(problem, ProgramOptions(top_k=None), first)
    return {(objects[i], areas[r]) for i, r in zip(*np.nonzero(active), strict=True)}


def test_a_pair_just_above_its_objects_dual_is_scored_and_one_just_below_is_not():
    # a and b compete for the shelf; b also fits the box (-0.9) and the bin. With a on the
    # shelf, b's dual is 0.9: b in the bin at -0.87 is a better plan (-0.97 against -1.0), at
    # -0.93 it is not.
    box = (ObjectConfiguration((0.05, 0.05)),)
    for bin_weight, needed in ((-0.87, True), (-0.93, False)):
        problem = PlacementProblem.FromRecords(
            [PlacementObject("a", box), PlacementObject("b", box)],
            _one_location_areas("shelf", "box", "bin", "tray"),
            [
                DirectCandidate("a", 0, "shelf", 0, -0.1),
                DirectCandidate("a", 0, "tray", 0, -1.0),
                DirectCandidate("b", 0, "shelf", 0, -0.2),
                DirectCandidate("b", 0, "box", 0, -0.9),
                DirectCandidate("b", 0, "bin", 0, bin_weight),
            ],
        )
        scored = _priced_from(problem, {"a": ["shelf", "tray"], "b": ["shelf", "box"]})
        assert (("b", "bin") in scored) == needed


def test_a_pair_where_an_object_could_carry_a_pile_is_priced_with_the_pile():
    # The cup is wanted on the plate (-0.1) and nowhere else (the floor, -2). The plate's
    # scored pair (the rack, -0.9) cannot carry it; the unscored table (-1.5) can: worse for
    # the plate alone, better for the two (-1.6 against -2.9).
    plate = (ObjectConfiguration((0.12, 0.12), supports_stacking=True),)
    cup = (ObjectConfiguration((0.04, 0.04)),)
    problem = PlacementProblem.FromRecords(
        [PlacementObject("plate", plate), PlacementObject("cup", cup)],
        _one_location_areas("rack", "table", "floor"),
        [
            DirectCandidate("plate", 0, "rack", 0, -0.9, carries_pile=False),
            DirectCandidate("plate", 0, "table", 0, -1.5, carries_pile=True),
            DirectCandidate("cup", 0, "floor", 0, -2.0),
        ],
        [StackedCandidate("cup", 0, "plate", 0, 0, -0.1)],
    )
    scored = _priced_from(problem, {"plate": ["rack"], "cup": ["floor"]})
    assert ("plate", "table") in scored
    plan = SolvePlacement(problem, solver="exact", top_k=None)
    assert plan.objective == pytest.approx(-1.6)
