"""Pricing candidates that were never scored: which (object, area) pairs can matter to the plan.

Scoring every candidate of every object on every area costs far more than the program. Most
pairs cannot matter: a shoe is not wanted in a dish rack however stable it is there. When every
candidate of a pair has a weight (log psi_s + log psi_p) of at most a known bound W (a model with
calibrated stability has log psi_s <= 0, so W is the pair's own semantic log-potential), the LP
relaxation's row duals say whether any of them could be used:

- For the LP over the candidates scored so far, max w'x s.t. the rows of Eq. 14-18 (built with
  `allow_unplaced`, so that it is feasible whatever was scored), let y be the optimum's row duals
  (Clp's convention: min c'x with c = -w, reduced costs c - A'y).
- A direct candidate of object i has +1 in i's coverage row, -1 in the chain rows of the piles
  it may carry (bases (i, t)), and nonnegative entries in rows that can only cost it (one per
  location, non-overlap), whose duals are <= 0. So its reduced profit w + A'y is at most
  W + y_cov(i) + max(0, max_t -y_chain(i, t)).
- The LP optimum over all candidates stays that of the scored ones if no unscored candidate has
  a positive reduced profit. An integer plan that uses a candidate of reduced profit -d (d >= 0)
  is worth at most lp_bound - d (reduced-cost fixing), so none better than an incumbent of
  objective z uses one with d > lp_bound - z.

A chain row whose base has no candidate that could carry a pile holds its stacked candidates at
0, and the LP leaves it out with dual 0; its pile value is then what its stacked candidates would
gain (`_PileValues`), so that a newly scored candidate that could carry the pile is priced with it.

`ObjectThresholds` gives, per object, the weight bound a pair of that object must exceed to
matter: a pair whose bound is at or below it holds no candidate that could raise the LP optimum
or enter an integer plan better than the incumbent (the LP method's plan), whichever solver
(lp, exact, bnb) then solves the program. The scorer (drake_place.scoring) scores the pairs above
their object's threshold, prices again with them, and stops when no unscored pair is above: column
generation over whole pairs.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from optimization.placement_problem import PlacementProblem
from optimization.placement_program import BuildPlacementProgram, ProgramOptions
from optimization.solve_placement import SolvePlacement, SolveRelaxationClp


@dataclass(frozen=True, eq=False)
class ObjectThresholds:
    """Per object, the weight an unscored pair's candidates must be able to exceed to matter."""

    threshold: np.ndarray  # (n_objects,) log-potential
    lp_bound: float  # the LP optimum over the scored candidates (maximised)
    incumbent: float  # the objective of the LP method's plan (<= lp_bound)


def PriceObjects(problem: PlacementProblem, options: ProgramOptions) -> ObjectThresholds:
    """The thresholds of `problem`'s objects (see the module docstring) for the program built
    with `options` (its top_k, non-overlap rows and penalty for unplaced objects; it is relaxed
    and allows unplaced objects here, whatever `options` say)."""
    options = dataclasses.replace(options, relaxed=True, allow_unplaced=True)
    program = BuildPlacementProgram(problem, options)
    lp = SolveRelaxationClp(program)
    if lp.x is None or lp.duals is None:
        raise RuntimeError("the pricing LP (with unplaced objects allowed) has no optimum")
    incumbent = lp.objective
    if not lp.integral:
        # The plan the LP method finds (rounding, then polish): the better the incumbent, the
        # fewer pairs reduced-cost fixing must keep.
        incumbent = SolvePlacement(
            problem,
            solver="lp",
            top_k=options.top_k,
            allow_unplaced=True,
            unplaced_penalty=options.unplaced_penalty,
            non_overlap=options.non_overlap,
            lattice_spacing_m=options.lattice_spacing_m,
        ).objective
    n = len(problem.objects)
    y = lp.duals
    bonus = np.zeros(n)
    if program.family_rows.get("chain_stacking", 0):
        pile = _PileValues(program, -y[:n], y[n:])
        np.maximum.at(bonus, pile.base_object, pile.value)
    gap = max(lp.objective - incumbent, 0.0)
    return ObjectThresholds(
        threshold=-y[:n] - bonus - gap, lp_bound=float(lp.objective), incumbent=float(incumbent)
    )


@dataclass(frozen=True, eq=False)
class _Piles:
    """Per chain row (a base object in one configuration): the base object and the value mu >= 0
    (minus the row's dual) that a candidate placing it there and carrying a pile gains."""

    base_object: np.ndarray
    value: np.ndarray


def _PileValues(program, coverage_price: np.ndarray, chain_duals: np.ndarray) -> _Piles:
    """Each chain row's mu: minus its dual, raised where needed so that no stacked candidate on
    it has a positive reduced profit w_s - price(object) - mu(base) + mu(its own pile, if it
    carries one) (rows the LP left out have dual 0 although candidates on them would gain).
    `coverage_price`: minus the coverage rows' duals."""
    problem, stacked = program.problem, program.stacked
    nt = len(program.t)
    max_config = int(problem.NumConfigurations().max())
    keys, row = np.unique(
        stacked.base_object * max_config + stacked.base_configuration, return_inverse=True
    )
    row = row.reshape(-1)
    mu = np.maximum(-chain_duals[: len(keys)], 0.0)
    # The row of the pile each stacked candidate would carry (-1: none).
    own_key = stacked.object_index * max_config + stacked.configuration
    position = np.minimum(np.searchsorted(keys, own_key), len(keys) - 1)
    own = np.where((keys[position] == own_key) & stacked.carries_pile, position, -1)
    gain = program.weight[nt : nt + len(stacked)] - coverage_price[stacked.object_index]
    for _ in range(len(problem.objects) + 1):  # Piles are acyclic: at most n levels.
        needed = gain + np.where(own >= 0, mu[np.maximum(own, 0)], 0.0)
        raised = mu.copy()
        np.maximum.at(raised, row, needed)
        if np.array_equal(raised, mu):
            break
        mu = raised
    return _Piles(base_object=keys // max_config, value=mu)
