"""An independent check that a plan satisfies every constraint of Eq. 14-18.

It reads only the PlacementProblem and the Plan, never the program or the solvers' code: overlap
is computed by clipping the two footprint polygons (Sutherland-Hodgman) rather than by the solvers'
separating-axis test, and stacking is checked by walking each pile down to an area.

Checks: every placement is a candidate of the problem and repeats its fields and weight; every
object is placed exactly once (or listed unplaced, with allow_unplaced); at most one object per
(area, location); no two objects on the same area whose footprints overlap by more than
`overlap_area_tolerance_m2`; an object rests on another only if that object is placed in the
candidate's base configuration, which supports stacking, with at most one object on each; the
stacking order (the base's StackingKey above the top's: not a smaller projected area, ties by object
index); and no pile is a cycle.
"""

from __future__ import annotations

import math

from optimization.placement_problem import PlacementProblem
from optimization.plan import PlacedObject, Plan

OVERLAP_AREA_TOLERANCE_M2 = 1e-7


def _corners(centre, half, yaw) -> list[tuple[float, float]]:
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):  # counter-clockwise
        x, y = sx * half[0], sy * half[1]
        out.append((centre[0] + c * x - s * y, centre[1] + s * x + c * y))
    return out


def _clip(subject: list[tuple[float, float]], clip: list[tuple[float, float]]):
    """Sutherland-Hodgman: the part of convex polygon `subject` inside convex CCW `clip`."""
    output = subject
    for k in range(len(clip)):
        a, b = clip[k], clip[(k + 1) % len(clip)]
        inputs, output = output, []
        if not inputs:
            break

        def side(p, a=a, b=b):
            return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])

        for m in range(len(inputs)):
            p, q = inputs[m], inputs[(m + 1) % len(inputs)]
            sp, sq = side(p), side(q)
            if sp >= 0:
                output.append(p)
            if (sp >= 0) != (sq >= 0):
                t = sp / (sp - sq)
                output.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return output


def _area(polygon) -> float:
    return 0.5 * abs(
        sum(
            polygon[k][0] * polygon[(k + 1) % len(polygon)][1]
            - polygon[(k + 1) % len(polygon)][0] * polygon[k][1]
            for k in range(len(polygon))
        )
    )


def FootprintOverlapArea(problem: PlacementProblem, a: PlacedObject, b: PlacedObject) -> float:
    """Area (m^2) of the intersection of two direct placements' footprints (0 if on different
    areas)."""
    if a.base_kind != "area" or b.base_kind != "area" or a.base != b.base:
        return 0.0
    polygons = []
    area = next(x for x in problem.areas if x.name == a.base)
    for p in (a, b):
        config = next(o for o in problem.objects if o.name == p.object).configurations[
            p.configuration
        ]
        polygons.append(
            _corners(area.locations_xy_m[p.location], config.half_extents_m, config.yaw_rad)
        )
    return _area(_clip(polygons[0], polygons[1])) if polygons else 0.0


def CandidateViolations(problem: PlacementProblem, p: PlacedObject) -> list[str]:
    """Whether placement p repeats a candidate of the problem (fields, weight)."""
    names = problem.object_names
    if p.object not in names:
        return [f"{p.object}: not an object of the problem"]
    i = names.index(p.object)
    if p.base_kind == "area":
        d = problem.direct
        if not 0 <= p.candidate < len(d):
            return [f"{p.object}: direct candidate {p.candidate} does not exist"]
        c = p.candidate
        expected = (i, problem.area_names[d.area_index[c]], d.configuration[c], d.location[c])
        got = (d.object_index[c], p.base, p.configuration, p.location)
        weight = d.stability[c] + d.preference[c]
    elif p.base_kind == "object":
        s = problem.stacked
        if not 0 <= p.candidate < len(s):
            return [f"{p.object}: stacked candidate {p.candidate} does not exist"]
        c = p.candidate
        expected = (
            i,
            names[s.base_object[c]],
            s.configuration[c],
            s.location[c],
            s.base_configuration[c],
        )
        got = (s.object_index[c], p.base, p.configuration, p.location, p.base_configuration)
        weight = s.stability[c] + s.preference[c]
    else:
        return [f"{p.object}: base_kind must be 'area' or 'object', got {p.base_kind!r}"]
    out = []
    if tuple(int(v) if not isinstance(v, str) else v for v in expected) != tuple(
        int(v) if not isinstance(v, str) else v for v in got
    ):
        out.append(f"{p.object}: fields {got} do not match candidate {c}: {expected}")
    if abs(float(weight) - p.weight) > 1e-9 * max(1.0, abs(float(weight))):
        out.append(f"{p.object}: weight {p.weight} but candidate {c} has {float(weight)}")
    return out


def PairViolations(problem: PlacementProblem, a: PlacedObject, b: PlacedObject) -> list[str]:
    """Constraints between two placements of different objects: location, overlap, one per base,
    and the base configuration when one rests on the other."""
    out = []
    if a.base_kind == "area" and b.base_kind == "area" and a.base == b.base:
        if a.location == b.location:
            out.append(f"{a.object} and {b.object} share location {a.location} of {a.base}")
        overlap = FootprintOverlapArea(problem, a, b)
        if overlap > OVERLAP_AREA_TOLERANCE_M2:
            out.append(f"{a.object} and {b.object} overlap by {overlap:.3g} m^2 on {a.base}")
    if a.base_kind == "object" and b.base_kind == "object" and a.base == b.base:
        out.append(f"{a.object} and {b.object} both rest on {a.base}")
    for top, base in ((a, b), (b, a)):
        if top.base_kind == "object" and top.base == base.object:
            if top.base_configuration != base.configuration:
                out.append(
                    f"{top.object} needs {base.object} in configuration "
                    f"{top.base_configuration}, but it is in {base.configuration}"
                )
            elif not _CarriesPile(problem, base):
                out.append(
                    f"{top.object} rests on {base.object}, whose placement on {base.base} "
                    "cannot carry a pile"
                )
    return out


def _CarriesPile(problem: PlacementProblem, p: PlacedObject) -> bool:
    """Whether p's candidate can carry a pile (an unknown candidate is reported elsewhere)."""
    c = problem.direct if p.base_kind == "area" else problem.stacked
    return not 0 <= p.candidate < len(c) or bool(c.carries_pile[p.candidate])


def StackingOrderViolations(problem: PlacementProblem, p: PlacedObject) -> list[str]:
    """For a stacked placement: the base configuration supports stacking and is above p in the
    stacking order."""
    if p.base_kind != "object":
        return []
    names = problem.object_names
    i, r = names.index(p.object), names.index(p.base)
    base = problem.objects[r].configurations[p.base_configuration]
    out = []
    if not base.supports_stacking:
        out.append(
            f"{p.object} rests on {p.base} in configuration {p.base_configuration}, "
            "which does not support stacking"
        )
    top = problem.objects[i].configurations[p.configuration]
    if base.projected_area_m2 < top.projected_area_m2 - 1e-12:
        out.append(
            f"{p.object} ({top.projected_area_m2:.4g} m^2) rests on the smaller "
            f"{p.base} ({base.projected_area_m2:.4g} m^2)"
        )
    elif not problem.StackingKey(r, p.base_configuration) > problem.StackingKey(i, p.configuration):
        out.append(f"{p.object} rests on {p.base} of equal area against the index tie-break")
    return out


def PileViolations(plan: Plan) -> list[str]:
    """Every stacked object's base is placed, and following bases reaches an area (no cycle)."""
    by_name = {p.object: p for p in plan.placements}
    out = []
    for p in plan.placements:
        seen, q = {p.object}, p
        while q.base_kind == "object":
            if q.base not in by_name:
                out.append(f"{q.object} rests on {q.base}, which is not placed")
                break
            q = by_name[q.base]
            if q.object in seen:
                out.append(f"{p.object} is in a cycle of stacked objects")
                break
            seen.add(q.object)
    return out


def CheckPlan(problem: PlacementProblem, plan: Plan, allow_unplaced: bool = False) -> list[str]:
    """Every violated constraint, as one message each (empty: the plan is feasible)."""
    out = []
    names = [p.object for p in plan.placements]
    for name in sorted({n for n in names if names.count(n) > 1}):
        out.append(f"{name} is placed {names.count(name)} times")
    missing = [n for n in problem.object_names if n not in names]
    if missing and not allow_unplaced:
        out.append(f"objects {missing} are not placed")
    if sorted(missing) != sorted(plan.unplaced):
        out.append(f"unplaced list {list(plan.unplaced)} but objects {missing} are not placed")
    for p in plan.placements:
        out += CandidateViolations(problem, p)
    if out:
        return out
    for p in plan.placements:
        out += StackingOrderViolations(problem, p)
    for m, a in enumerate(plan.placements):
        for b in plan.placements[m + 1 :]:
            out += PairViolations(problem, a, b)
    out += PileViolations(plan)
    total = sum(p.weight for p in plan.placements)
    if abs(total - plan.total_weight) > 1e-9:
        out.append(f"total weight {plan.total_weight} but the placements sum to {total}")
    return out


def AssertPlanFeasible(problem: PlacementProblem, plan: Plan, allow_unplaced: bool = False) -> None:
    """Raises ValueError listing the violations, if any."""
    violations = CheckPlan(problem, plan, allow_unplaced)
    if violations:
        raise ValueError("infeasible plan: " + "; ".join(violations))
