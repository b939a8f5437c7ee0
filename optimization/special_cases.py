"""The two special cases the paper names (Sec. VII-D), solved without an integer program.

No stacking -> an assignment problem (`SolveByMatching`). When no stacked candidate survives
pruning (none given, or all against the stacking order or on unstackable bases) and no two direct
candidates at *different* locations of an area overlap, the only coupling between objects is "one
object per location" (Eq. 16). Each object then takes one (area, location) slot, worth its best
configuration there, and the best plan is a maximum-weight assignment of objects to slots, solved
exactly by `scipy.optimize.linear_sum_assignment`. If footprints at different locations overlap,
Eq. 17 couples the slots and the matching no longer applies: `SolveByMatching` refuses.

A single pile -> dynamic programming (`SolveSinglePile`): the best plan in which all objects form
one pile, one object on an area and every other on the previous one. In a pile the stacking order
(`PlacementProblem.StackingKey`) increases strictly from top to bottom, so once each object's
configuration is chosen the order of the pile is fixed. When the objects' ranges of keys do not
interleave, the order of the objects is fixed too and a chain DP over (position, configuration) is
exact in O(n J^2). Otherwise a DP over (set of objects so far, bottom object and configuration) is
exact in O(2^n (nJ)^2), for up to 12 objects. The best single pile is the optimum of the full
problem whenever no two objects can rest on the areas at once (e.g. all direct candidates share
one location).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import linear_sum_assignment

from optimization.candidate_pruning import PruneCandidates
from optimization.footprint_conflicts import OverlappingPairs
from optimization.placement_problem import PlacementProblem
from optimization.plan import PlacedObject, PlacementInfeasibleError, Plan

MAX_PILE_OBJECTS_FOR_SUBSET_DP = 12


def _direct_placement(problem: PlacementProblem, row: int) -> PlacedObject:
    d = problem.direct
    return PlacedObject(
        object=problem.objects[d.object_index[row]].name,
        base=problem.areas[d.area_index[row]].name,
        base_kind="area",
        configuration=int(d.configuration[row]),
        location=int(d.location[row]),
        candidate=int(row),
        weight=float(d.weight[row]),
    )


def _stacked_placement(problem: PlacementProblem, row: int) -> PlacedObject:
    s = problem.stacked
    return PlacedObject(
        object=problem.objects[s.object_index[row]].name,
        base=problem.objects[s.base_object[row]].name,
        base_kind="object",
        configuration=int(s.configuration[row]),
        location=int(s.location[row]),
        candidate=int(row),
        weight=float(s.weight[row]),
        base_configuration=int(s.base_configuration[row]),
    )


def _plan(problem, placements, unplaced, penalty, solver, seconds) -> Plan:
    order = {name: i for i, name in enumerate(problem.object_names)}
    placements = tuple(sorted(placements, key=lambda p: order[p.object]))
    total = sum(p.weight for p in placements)
    return Plan(
        placements=placements,
        unplaced=tuple(unplaced),
        objective=total - penalty * len(unplaced),
        solver=solver,
        solve_seconds=seconds,
    )


def MatchingApplies(problem: PlacementProblem, top_k: int | None = None) -> str:
    """Why the matching does not apply ("" if it does)."""
    pruned = PruneCandidates(problem, top_k)
    if len(pruned.stacked_rows):
        return (
            f"{len(pruned.stacked_rows)} stacked candidates are allowed (stacking couples objects)"
        )
    d = problem.direct.Subset(pruned.direct_rows)
    p_xy, half, yaw = problem.PlacedFootprints(pruned.direct_rows)
    pairs = OverlappingPairs(d.area_index, d.object_index, p_xy, half, yaw)
    apart = pairs[d.location[pairs[:, 0]] != d.location[pairs[:, 1]]]
    if len(apart):
        a, b = apart[0]
        return (
            f"{len(apart)} pairs of candidates at different locations overlap (e.g. "
            f"{problem.objects[d.object_index[a]].name} at {problem.areas[d.area_index[a]].name} "
            f"location {d.location[a]} and {problem.objects[d.object_index[b]].name} at "
            f"location {d.location[b]}), so Eq. 17 couples the locations"
        )
    return ""


def SolveByMatching(
    problem: PlacementProblem,
    top_k: int | None = None,
    allow_unplaced: bool = False,
    unplaced_penalty: float = 100.0,
) -> Plan:
    """The optimal plan of a problem without stacking, as an assignment (see the module
    docstring). Raises ValueError if it does not apply; PlacementInfeasibleError if the objects
    cannot all be placed (and not allow_unplaced)."""
    reason = MatchingApplies(problem, top_k)
    if reason:
        raise ValueError(f"the matching does not apply: {reason}")
    start = time.perf_counter()
    rows = PruneCandidates(problem, top_k).direct_rows
    d = problem.direct
    n = len(problem.objects)
    slot_key = d.area_index[rows] * (int(d.location.max(initial=0)) + 1) + d.location[rows]
    slots, slot = np.unique(slot_key, return_inverse=True)
    slot = slot.reshape(-1)
    # Best configuration of each object in each slot.
    value = np.full((n, len(slots)), -np.inf)
    best_row = np.full((n, len(slots)), -1)
    for row, k in zip(rows, slot, strict=True):
        i = d.object_index[row]
        if d.weight[row] > value[i, k]:
            value[i, k], best_row[i, k] = d.weight[row], row
    cost = np.where(np.isfinite(value), -value, np.inf)
    if allow_unplaced:
        dummy = np.full((n, n), np.inf)
        np.fill_diagonal(dummy, unplaced_penalty)
        cost = np.hstack([cost, dummy])
    try:
        objects, columns = linear_sum_assignment(cost)
        if len(objects) < n:  # more objects than slots: only len(slots) rows are assigned
            raise ValueError("cost matrix is infeasible")
    except ValueError:
        if allow_unplaced:
            raise
        partial = SolveByMatching(
            problem, top_k, True, 1.0 + 2 * n * np.abs(d.weight).max(initial=0.0)
        )
        raise PlacementInfeasibleError(
            f"cannot place all {n} objects: no two may share a location and there are "
            f"{len(slots)} locations with candidates; the best assignment leaves "
            f"{list(partial.unplaced)} unplaced",
            unplaced=partial.unplaced,
        ) from None
    placements, unplaced = [], []
    for i, k in zip(objects, columns, strict=True):
        if k < len(slots):
            placements.append(_direct_placement(problem, int(best_row[i, k])))
        else:
            unplaced.append(problem.objects[i].name)
    return _plan(
        problem, placements, unplaced, unplaced_penalty, "matching", time.perf_counter() - start
    )


def _pile_tables(problem: PlacementProblem, top_k: int | None):
    """Best direct candidate per (object, configuration) that can carry a pile (any, for one
    object), and best allowed stacked candidate per ((object, configuration), (base, base
    configuration)), of all and of those that can carry a pile."""
    pruned = PruneCandidates(problem, top_k)
    direct: dict[tuple[int, int], int] = {}
    d = problem.direct
    # The bottom of a pile of two or more carries it.
    rows = pruned.direct_rows
    if len(problem.objects) > 1:
        rows = rows[d.carries_pile[rows]]
    for row in rows:
        node = (int(d.object_index[row]), int(d.configuration[row]))
        if node not in direct or d.weight[row] > d.weight[direct[node]]:
            direct[node] = int(row)
    s = problem.stacked
    stack: dict[tuple[tuple[int, int], tuple[int, int]], int] = {}
    carrying: dict[tuple[tuple[int, int], tuple[int, int]], int] = {}
    for row in pruned.stacked_rows:
        edge = (
            (int(s.object_index[row]), int(s.configuration[row])),
            (int(s.base_object[row]), int(s.base_configuration[row])),
        )
        tables = (stack, carrying) if s.carries_pile[row] else (stack,)
        for table in tables:
            if edge not in table or s.weight[row] > s.weight[table[edge]]:
                table[edge] = int(row)
    return direct, stack, carrying


def _forced_order(problem, nodes) -> list[int] | None:
    """The objects from top to bottom if their key ranges do not interleave, else None."""
    ranges = {}
    for i, j in nodes:
        key = problem.StackingKey(i, j)
        low, high = ranges.get(i, (key, key))
        ranges[i] = (min(low, key), max(high, key))
    order = sorted(ranges, key=lambda i: ranges[i])
    for a, b in zip(order, order[1:], strict=False):
        if ranges[a][1] >= ranges[b][0]:
            return None
    return order


def _chain_dp(problem, order, direct, stack, carrying):
    """Best pile with the objects in `order` (top first): returns (value, [(kind, row)]). Every
    object but the top one carries the pile above it: its edge comes from `carrying`."""
    configs = {i: range(len(problem.objects[i].configurations)) for i in order}
    w = problem.stacked.weight
    # f[t] = (value, rows) of the pile of order[:p+1] with order[p] in configuration t.
    f = {j: (0.0, []) for j in configs[order[0]]}
    for p, (above, below) in enumerate(zip(order, order[1:], strict=False)):
        edges = stack if p == 0 else carrying
        g = {}
        for t in configs[below]:
            options = [
                (value + w[edges[(above, j), (below, t)]], rows + [edges[(above, j), (below, t)]])
                for j, (value, rows) in f.items()
                if ((above, j), (below, t)) in edges
            ]
            if options:
                g[t] = max(options, key=lambda o: o[0])
        f = g
    bottom = order[-1]
    finals = [
        (value + problem.direct.weight[direct[(bottom, t)]], rows, direct[(bottom, t)])
        for t, (value, rows) in f.items()
        if (bottom, t) in direct
    ]
    return max(finals, key=lambda o: o[0]) if finals else None


def _subset_dp(problem, n, direct, stack, carrying):
    """Best pile over all objects by DP over (objects so far, bottom node); every object but
    the top one carries the pile above it (its edge from `carrying`)."""
    w = problem.stacked.weight
    by_top: dict[tuple[int, int], list] = {}
    by_top_carrying: dict[tuple[int, int], list] = {}
    for table, out in ((stack, by_top), (carrying, by_top_carrying)):
        for (top, base), row in table.items():
            out.setdefault(top, []).append((base, row))
    nodes = {node for edge in stack for node in edge} | set(direct)
    # f[(mask, node)] = (value, rows): a pile of the objects in mask with `node` at the bottom.
    f = {(1 << node[0], node): (0.0, []) for node in nodes}
    for step in range(n - 1):
        g: dict = {}
        edges = by_top if step == 0 else by_top_carrying
        for (mask, node), (value, rows) in f.items():
            for base, row in edges.get(node, []):
                if mask & (1 << base[0]):
                    continue
                key = (mask | (1 << base[0]), base)
                candidate = (value + w[row], rows + [row])
                if key not in g or candidate[0] > g[key][0]:
                    g[key] = candidate
        f = g
    full = (1 << n) - 1
    finals = [
        (value + problem.direct.weight[direct[node]], rows, direct[node])
        for (mask, node), (value, rows) in f.items()
        if mask == full and node in direct
    ]
    return max(finals, key=lambda o: o[0]) if finals else None


def SolveSinglePile(problem: PlacementProblem, top_k: int | None = None) -> Plan:
    """The best plan that stacks all objects in one pile (see the module docstring). Raises
    PlacementInfeasibleError if no single pile holds them all."""
    start = time.perf_counter()
    n = len(problem.objects)
    direct, stack, carrying = _pile_tables(problem, top_k)
    nodes = {node for edge in stack for node in edge} | set(direct)
    order = _forced_order(problem, nodes) if len({i for i, _ in nodes}) == n else None
    if order is not None:
        best = _chain_dp(problem, order, direct, stack, carrying)
        solver = "single_pile(chain)"
    else:
        if n > MAX_PILE_OBJECTS_FOR_SUBSET_DP:
            raise ValueError(
                f"the objects' stacking orders interleave and there are {n} > "
                f"{MAX_PILE_OBJECTS_FOR_SUBSET_DP} objects: the subset DP would be too large"
            )
        best = _subset_dp(problem, n, direct, stack, carrying)
        solver = "single_pile(subset)"
    if best is None:
        raise PlacementInfeasibleError(
            f"no single pile holds all of {problem.object_names}", unplaced=tuple()
        )
    _, stacked_rows, direct_row = best
    placements = [_direct_placement(problem, direct_row)]
    placements += [_stacked_placement(problem, row) for row in stacked_rows]
    return _plan(problem, placements, [], 0.0, solver, time.perf_counter() - start)
