"""The placement ILP (Eq. 14-18): brute-force agreement, feasibility, stacking, special cases,
infeasible input, pruning, the program's structure and the PlacementPlanner system."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from placement_strategies import WEIGHTS, configurations, tiny_problems
from pydrake.common.value import AbstractValue
from pydrake.solvers import ClpSolver, GetProgramType, MathematicalProgram, ProgramType

from optimization import (
    BruteForcePlan,
    BuildPlacementProgram,
    CheckPlan,
    DirectCandidate,
    MakeApt1Problem,
    MakeSyntheticProblem,
    ObjectConfiguration,
    PlacementInfeasibleError,
    PlacementObject,
    PlacementPlanner,
    PlacementProblem,
    PlacingArea,
    ProgramOptions,
    PruneCandidates,
    RoundLpSolution,
    SolveByMatching,
    SolvePlacement,
    SolveSinglePile,
    StackedCandidate,
)
from optimization.column_generation import MAX_BINDING_ENTRIES
from optimization.milp_translation import TranslateLinearProgram
from optimization.plan_checker import PairViolations
from optimization.solve_placement import SolveHighs, SolveRelaxationClp


def _solve_or_none(problem, **kwargs):
    try:
        return SolvePlacement(problem, top_k=None, **kwargs)
    except PlacementInfeasibleError:
        return None


def _bnb_tolerance(optimum: float) -> float:
    """Drake's MixedIntegerBranchAndBound stops at absolute gap 1e-2 or relative gap 1e-2 (its
    C++ defaults; not settable from Python)."""
    return 0.01 + 0.02 * max(1.0, abs(optimum))


@given(tiny_problems(), st.booleans(), st.sampled_from(["cliques", "pairs"]))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_exact_matches_brute_force_and_every_plan_is_feasible(problem, allow_unplaced, mode):
    truth = BruteForcePlan(problem, allow_unplaced=allow_unplaced)
    kwargs = {"allow_unplaced": allow_unplaced, "non_overlap": mode}
    exact = _solve_or_none(problem, solver="exact", **kwargs)
    lp = _solve_or_none(problem, solver="lp", **kwargs)
    rounded = _solve_or_none(problem, solver="lp", polish=False, **kwargs)
    bnb = _solve_or_none(problem, solver="bnb", **kwargs)
    if truth.best is None:
        assert exact is None and lp is None and rounded is None and bnb is None
        return
    assert CheckPlan(problem, truth.best, allow_unplaced) == []
    for plan in (exact, lp, rounded, bnb):
        assert plan is not None
        assert CheckPlan(problem, plan, allow_unplaced) == []
        assert plan.objective <= truth.objective + 1e-7
        assert plan.lp_bound >= plan.objective - 1e-7
    assert exact.objective == pytest.approx(truth.objective, abs=1e-7)
    assert truth.objective - bnb.objective <= _bnb_tolerance(truth.objective)


@given(tiny_problems(spacing_m=0.5, stacking=False), st.booleans())
@settings(max_examples=40, deadline=None)
def test_matching_is_exact_without_stacking(problem, allow_unplaced):
    """Locations 0.5 m apart: footprints at different locations never overlap, so the only
    coupling is one object per location and the assignment is exact."""
    truth = BruteForcePlan(problem, allow_unplaced=allow_unplaced)
    try:
        matching = SolveByMatching(problem, allow_unplaced=allow_unplaced)
    except PlacementInfeasibleError as error:
        assert truth.best is None
        assert error.unplaced
        return
    assert CheckPlan(problem, matching, allow_unplaced) == []
    assert matching.objective == pytest.approx(truth.objective, abs=1e-9)
    exact = SolvePlacement(problem, solver="exact", top_k=None, allow_unplaced=allow_unplaced)
    assert exact.objective == pytest.approx(matching.objective, abs=1e-7)


def test_matching_refuses_when_neighbouring_footprints_overlap():
    problem = MakeSyntheticProblem(3, 1, seed=0, n_configurations=2, stack_partners=0)
    with pytest.raises(ValueError, match="different locations overlap"):
        SolveByMatching(problem)
    with pytest.raises(ValueError, match="stacked candidates"):
        SolveByMatching(MakeSyntheticProblem(3, 1, seed=0, n_configurations=2))


@st.composite
def single_pile_problems(draw, ordered):
    """One area with one location, so only one object rests on it and the rest must pile up.
    With `ordered`, object i's footprints are all smaller than object i+1's (a forced order)."""
    n = draw(st.integers(1, 4))
    objects = []
    for i in range(n):
        if ordered:
            side = 0.03 + 0.02 * i
            configs = tuple(
                ObjectConfiguration((side, side + 0.005 * k), supports_stacking=True)
                for k in range(draw(st.integers(1, 2)))
            )
        else:
            configs = draw(configurations())
        objects.append(PlacementObject(f"o{i}", configs))
    area = PlacingArea("shelf")
    direct = [
        DirectCandidate(o.name, j, "shelf", 0, draw(WEIGHTS), carries_pile=draw(st.booleans()))
        for o in objects
        for j in range(len(o.configurations))
        if draw(st.booleans())
    ]
    stacked = [
        StackedCandidate(
            o.name,
            j,
            b.name,
            t,
            draw(st.integers(0, 1)),
            draw(WEIGHTS),
            carries_pile=draw(st.floats(0, 1)) < 0.8,
        )
        for o in objects
        for b in objects
        if b is not o
        for j in range(len(o.configurations))
        for t in range(len(b.configurations))
        if draw(st.floats(0, 1)) < 0.7
    ]
    return PlacementProblem.FromRecords(objects, [area], direct, stacked)


@pytest.mark.parametrize("ordered", [True, False])
@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_single_pile_dp_matches_the_ilp_and_brute_force(ordered, data):
    problem = data.draw(single_pile_problems(ordered))
    truth = BruteForcePlan(problem)
    try:
        pile = SolveSinglePile(problem)
    except PlacementInfeasibleError:
        assert truth.best is None
        return
    assert pile.solver == ("single_pile(chain)" if ordered else pile.solver)
    assert CheckPlan(problem, pile) == []
    assert pile.objective == pytest.approx(truth.objective, abs=1e-9)
    exact = SolvePlacement(problem, solver="exact", top_k=None)
    assert exact.objective == pytest.approx(pile.objective, abs=1e-7)


# ---- stacking ----------------------------------------------------------------------------------

PLATE = ObjectConfiguration(half_extents_m=(0.12, 0.12))


def _plates(location_spacing_m: float) -> PlacementProblem:
    plates = [PlacementObject(f"plate_{k}", (PLATE,)) for k in range(3)]
    cabinet = PlacingArea("cabinet", tuple((location_spacing_m * k, 0.0) for k in range(3)))
    direct = [DirectCandidate(p.name, 0, "cabinet", k, 1.0) for p in plates for k in range(3)]
    stacked = [
        StackedCandidate(p.name, 0, q.name, 0, 0, 0.5) for p in plates for q in plates if p is not q
    ]
    return PlacementProblem.FromRecords(plates, [cabinet], direct, stacked)


@pytest.mark.parametrize("solver", ["lp", "exact", "bnb"])
def test_three_plates_pile_up_when_the_area_has_room_for_one(solver):
    problem = _plates(location_spacing_m=0.1)  # 24 cm plates 10 cm apart: any two overlap
    plan = SolvePlacement(problem, solver=solver, top_k=None)
    assert CheckPlan(problem, plan) == []
    kinds = sorted(p.base_kind for p in plan.placements)
    assert kinds == ["area", "object", "object"]
    bases = {p.base for p in plan.placements if p.base_kind == "object"}
    assert len(bases) == 2  # a chain of three, not two plates on one
    assert plan.objective == pytest.approx(1.0 + 0.5 + 0.5)


def test_plates_go_side_by_side_when_there_is_room():
    problem = _plates(location_spacing_m=0.3)
    plan = SolvePlacement(problem, solver="exact", top_k=None)
    assert [p.base_kind for p in plan.placements] == ["area"] * 3
    assert plan.objective == pytest.approx(3.0)


def test_a_large_plate_never_goes_on_a_small_cup():
    objects = [
        PlacementObject("plate", (PLATE,)),
        PlacementObject("cup", (ObjectConfiguration((0.04, 0.04)),)),
    ]
    shelf = PlacingArea("shelf")  # one location: only one object rests on the shelf
    direct = [
        DirectCandidate("plate", 0, "shelf", 0, 0.0),
        DirectCandidate("cup", 0, "shelf", 0, 0.0),
    ]
    stacked = [
        StackedCandidate("plate", 0, "cup", 0, 0, 10.0),  # tempting, but against the order
        StackedCandidate("cup", 0, "plate", 0, 0, 1.0),
    ]
    problem = PlacementProblem.FromRecords(objects, [shelf], direct, stacked)
    assert PruneCandidates(problem, None).dropped_against_order == 1
    for solver in ("lp", "exact", "bnb"):
        plan = SolvePlacement(problem, solver=solver, top_k=None)
        assert plan.ForObject("cup").base == "plate"
        assert plan.ForObject("plate").base == "shelf"
        assert CheckPlan(problem, plan) == []


def test_nothing_stacks_on_a_hanger_hung_from_the_rod():
    flat = ObjectConfiguration((0.20, 0.10))
    objects = [
        PlacementObject("hanger", (flat,)),
        PlacementObject("book", (ObjectConfiguration((0.10, 0.07)),)),
    ]
    closet = PlacingArea("closet", ((0.0, 0.0), (0.5, 0.0)))  # 0: the rod, 1: the shelf
    direct = [
        DirectCandidate("hanger", 0, "closet", 0, 3.0, carries_pile=False),
        DirectCandidate("hanger", 0, "closet", 1, 1.0),
        DirectCandidate("book", 0, "closet", 1, 0.5),
    ]
    stacked = [StackedCandidate("book", 0, "hanger", 0, 0, 2.0)]
    problem = PlacementProblem.FromRecords(objects, [closet], direct, stacked)
    for solver in ("lp", "exact", "bnb"):
        plan = SolvePlacement(problem, solver=solver, top_k=None)
        assert CheckPlan(problem, plan) == []
        # The book on the hanger only with the hanger on the shelf (1 + 2), not on the rod
        # (3 + 2); the hanger on the rod and the book on the shelf (3 + 0.5) is better still.
        assert plan.objective == pytest.approx(3.5)
        assert plan.ForObject("book").base == "closet"
    assert BruteForcePlan(problem).objective == pytest.approx(3.5)
    pile = SolveSinglePile(problem, top_k=None)
    assert pile.ForObject("hanger").location == 1 and pile.objective == pytest.approx(3.0)
    on_rod = dataclasses.replace(
        pile.placements[0] if pile.placements[0].object == "hanger" else pile.placements[1],
        location=0,
        candidate=0,
        weight=3.0,
    )
    book = pile.ForObject("book")
    assert any("cannot carry a pile" in v for v in PairViolations(problem, on_rod, book))


def test_nothing_stacks_on_a_vertical_book():
    flat = ObjectConfiguration((0.10, 0.14))
    on_edge = ObjectConfiguration((0.10, 0.02), supports_stacking=False)
    objects = [
        PlacementObject("book", (flat, on_edge)),
        PlacementObject("cup", (ObjectConfiguration((0.04, 0.04)),)),
    ]
    shelf = PlacingArea("shelf")
    direct = [
        DirectCandidate("book", 0, "shelf", 0, 1.0),
        DirectCandidate("book", 1, "shelf", 0, 5.0, preference=1.0),  # books like standing
        DirectCandidate("cup", 0, "shelf", 0, 0.0),
    ]
    stacked = [
        StackedCandidate("cup", 0, "book", 1, 0, 3.0),  # on the standing book: not allowed
        StackedCandidate("cup", 0, "book", 0, 0, 3.0),
    ]
    problem = PlacementProblem.FromRecords(objects, [shelf], direct, stacked)
    assert PruneCandidates(problem, None).dropped_unstackable_base == 1
    for solver in ("lp", "exact", "bnb"):
        plan = SolvePlacement(problem, solver=solver, top_k=None)
        assert plan.ForObject("book").configuration == 0  # lies flat so the cup can go on it
        assert plan.ForObject("cup").base == "book"
        assert plan.objective == pytest.approx(4.0)


def test_thin_overlaps_between_lattice_points_are_separated():
    """Two 4.6 cm boxes whose 1 cm overlap holds no point of the 5 cm lattice, nor either centre:
    only the lazily separated pair row keeps them apart."""
    box = ObjectConfiguration((0.023, 0.023))
    objects = [PlacementObject("a", (box,)), PlacementObject("b", (box,))]
    table = PlacingArea("table", ((0.012, 0.012), (0.048, 0.012), (0.4, 0.4)))
    direct = [
        DirectCandidate("a", 0, "table", 0, 2.0),
        DirectCandidate("b", 0, "table", 1, 2.0),
        DirectCandidate("b", 0, "table", 2, 0.5),
    ]
    problem = PlacementProblem.FromRecords(objects, [table], direct)
    program = BuildPlacementProgram(problem, ProgramOptions(relaxed=True, top_k=None))
    assert "non_overlap" not in program.family_rows  # no lattice point is shared
    lp = SolveRelaxationClp(program)
    assert program.family_rows["non_overlap_pairs"] == 1  # added by separation
    assert lp.objective == pytest.approx(2.5)
    for solver in ("lp", "exact"):
        for mode in ("cliques", "pairs"):
            plan = SolvePlacement(problem, solver=solver, top_k=None, non_overlap=mode)
            assert CheckPlan(problem, plan) == []
            assert plan.ForObject("b").location == 2
            assert plan.objective == pytest.approx(2.5)


# ---- infeasible input ----------------------------------------------------------------------------


def test_an_object_that_fits_nowhere_is_named():
    objects = [PlacementObject("cup"), PlacementObject("piano")]
    problem = PlacementProblem.FromRecords(
        objects, [PlacingArea("table")], [DirectCandidate("cup", 0, "table", 0, 1.0)]
    )
    for solver in ("lp", "exact"):
        with pytest.raises(PlacementInfeasibleError, match="piano") as error:
            SolvePlacement(problem, solver=solver)
        assert error.value.unplaced == ("piano",)
    plan = SolvePlacement(problem, allow_unplaced=True)
    assert plan.unplaced == ("piano",)
    assert plan.ForObject("cup").base == "table"
    assert CheckPlan(problem, plan, allow_unplaced=True) == []


def test_more_objects_than_locations_names_the_objects_left_out():
    objects = [PlacementObject(f"bowl_{k}") for k in range(3)]
    table = PlacingArea("table", ((0.0, 0.0), (0.5, 0.0)))
    weights = {"bowl_0": 3.0, "bowl_1": 2.0, "bowl_2": 1.0}
    direct = [
        DirectCandidate(o.name, 0, "table", k, weights[o.name]) for o in objects for k in (0, 1)
    ]
    problem = PlacementProblem.FromRecords(objects, [table], direct)
    for solver in ("lp", "exact", "bnb"):
        with pytest.raises(PlacementInfeasibleError, match=r"at most 2 fit.*\['bowl_2'\]"):
            SolvePlacement(problem, solver=solver)
    with pytest.raises(PlacementInfeasibleError, match="bowl_2"):
        SolveByMatching(problem)
    plan = SolvePlacement(problem, allow_unplaced=True, unplaced_penalty=10.0)
    assert plan.unplaced == ("bowl_2",)
    assert plan.objective == pytest.approx(3.0 + 2.0 - 10.0)
    assert CheckPlan(problem, plan, allow_unplaced=True) == []


def test_bad_input_names_the_field():
    objects = [PlacementObject("cup")]
    with pytest.raises(ValueError, match="unknown areas"):
        PlacementProblem.FromRecords(
            objects, [PlacingArea("table")], [DirectCandidate("cup", 0, "sink", 0, 1)]
        )
    with pytest.raises(ValueError, match="configurations that objects \\['cup'\\]"):
        PlacementProblem.FromRecords(
            objects, [PlacingArea("table")], [DirectCandidate("cup", 3, "table", 0, 1)]
        )
    with pytest.raises(ValueError, match="'location' is out of range"):
        PlacementProblem.FromRecords(
            objects, [PlacingArea("table")], [DirectCandidate("cup", 0, "table", 5, 1)]
        )
    with pytest.raises(ValueError, match="repeated"):
        PlacementProblem(objects=(PlacementObject("cup"), PlacementObject("cup")))
    with pytest.raises(ValueError, match="solver must be one of"):
        SolvePlacement(MakeSyntheticProblem(2, 1, n_configurations=1), solver="magic")
    with pytest.raises(ValueError, match="top_k"):
        PruneCandidates(MakeSyntheticProblem(2, 1, n_configurations=1), top_k=0)


# ---- pruning and the program ---------------------------------------------------------------------


def test_top_k_keeps_the_best_candidates_per_object_and_base():
    problem = MakeSyntheticProblem(6, 3, seed=1, n_configurations=4)
    pruned = PruneCandidates(problem, top_k=3)
    d = problem.direct
    kept = set(pruned.direct_rows.tolist())
    for i in range(6):
        for r in range(3):
            rows = np.flatnonzero((d.object_index == i) & (d.area_index == r))
            best = rows[np.argsort(-d.weight[rows], kind="stable")[:3]]
            assert kept & set(rows.tolist()) == set(best.tolist())
    s = problem.stacked.Subset(pruned.stacked_rows)
    pairs = s.object_index * 6 + s.base_object
    assert np.bincount(pairs).max() <= 3
    assert pruned.dropped_against_order > 0 and pruned.dropped_duplicate_location > 0


def test_larger_k_never_lowers_the_optimum():
    problem = MakeSyntheticProblem(6, 2, seed=2, n_configurations=4)
    objectives = [SolvePlacement(problem, solver="exact", top_k=k).objective for k in (1, 3, None)]
    assert objectives[0] <= objectives[1] + 1e-9 <= objectives[2] + 2e-9


def test_each_constraint_family_is_one_sparse_binding():
    problem = MakeSyntheticProblem(8, 3, seed=3, n_configurations=6)
    program = BuildPlacementProgram(problem, ProgramOptions(top_k=5))
    assert GetProgramType(program.prog) == ProgramType.kMILP
    descriptions = sorted(b.evaluator().get_description() for b in program.prog.GetAllConstraints())
    assert descriptions == sorted(program.family_rows)
    assert set(program.family_rows) == {
        "coverage",
        "chain_stacking",
        "one_per_location",
        "non_overlap",
    }
    assert program.family_rows["coverage"] == 8
    relaxed = BuildPlacementProgram(problem, ProgramOptions(top_k=5, relaxed=True))
    assert GetProgramType(relaxed.prog) == ProgramType.kLP
    assert relaxed.num_variables == program.num_variables


def _row_set(data) -> list:
    A = data.A.tocsr()
    A.sort_indices()
    return sorted(
        (
            tuple(A.indices[A.indptr[i] : A.indptr[i + 1]].tolist()),
            tuple(A.data[A.indptr[i] : A.indptr[i + 1]].tolist()),
            float(data.row_lb[i]),
            float(data.row_ub[i]),
        )
        for i in range(A.shape[0])
    )


def test_the_programs_matrices_are_its_bindings():
    """LinearData (what the LP, rounding, polish and HiGHS read) is what Drake holds: the same
    rows, costs and bounds as TranslateLinearProgram(prog), before and after separation; every
    family's binding stays under the Clp reservation bound and lists only variables it uses."""
    problem = MakeSyntheticProblem(12, 4, seed=5, n_configurations=6)
    for relaxed in (False, True):
        program = BuildPlacementProgram(problem, ProgramOptions(relaxed=relaxed))
        data, drake = program.LinearData(), TranslateLinearProgram(program.prog)
        assert _row_set(data) == _row_set(drake)
        np.testing.assert_array_equal(data.c, drake.c)
        np.testing.assert_array_equal(data.var_lb, drake.var_lb)
        np.testing.assert_array_equal(data.var_ub, drake.var_ub)
        np.testing.assert_array_equal(data.integrality, drake.integrality)
        assert data.A.shape == (program.num_constraints, program.num_variables)
        prog = program.prog
        for binding in [*prog.linear_constraints(), *prog.linear_equality_constraints()]:
            rows = binding.evaluator().num_constraints()
            assert rows * len(binding.variables()) <= MAX_BINDING_ENTRIES
            assert np.all(np.diff(binding.evaluator().get_sparse_A().tocsc().indptr) > 0)
    lp = SolveRelaxationClp(program)  # the relaxed one: separation adds pair rows
    assert program.family_rows.get("non_overlap_pairs", 0) > 0
    assert _row_set(program.LinearData()) == _row_set(TranslateLinearProgram(program.prog))
    assert lp.x is not None


def test_column_generation_lp_is_the_whole_relaxations_optimum():
    """SolveRelaxationClp (Clp over a working set of columns, pair rows separated on the way)
    reaches the optimum of Clp on the whole relaxed program, and of HiGHS on the relaxation with
    every overlapping pair written up front."""
    problem = MakeSyntheticProblem(25, 6, seed=11, max_candidates_per_pair=300)
    program = BuildPlacementProgram(problem, ProgramOptions(relaxed=True))
    lp = SolveRelaxationClp(program)
    assert lp.columns is not None and len(lp.columns) < program.num_variables
    whole = ClpSolver().Solve(program.prog)  # with the pair rows the separation added
    assert lp.objective == pytest.approx(-whole.get_optimal_cost(), abs=1e-6)
    everything = BuildPlacementProgram(problem, ProgramOptions(non_overlap="cliques+pairs"))
    highs, _ = SolveHighs(everything, relax=True)
    assert lp.objective == pytest.approx(-highs.objective, abs=1e-6)


def test_lp_method_is_within_one_percent_of_the_exact_optimum():
    problem = MakeSyntheticProblem(25, 6, seed=11, max_candidates_per_pair=300)
    exact = SolvePlacement(problem, solver="exact")
    lp = SolvePlacement(problem, solver="lp")
    assert CheckPlan(problem, lp) == []
    assert lp.objective <= exact.objective + 1e-7
    assert exact.objective - lp.objective <= 0.01 * abs(exact.objective)
    assert lp.lp_bound >= exact.objective - 1e-6


def test_plans_are_deterministic():
    problem = MakeSyntheticProblem(10, 3, seed=4, n_configurations=6)
    again = MakeSyntheticProblem(10, 3, seed=4, n_configurations=6)
    a, b = SolvePlacement(problem), SolvePlacement(again)
    assert a.placements == b.placements
    assert CheckPlan(problem, a) == []


def test_apt1_scale_builds_fast_and_the_rounded_plan_is_feasible():
    problem = MakeApt1Problem(seed=0)
    program = BuildPlacementProgram(problem, ProgramOptions(top_k=10, relaxed=True))
    assert program.num_variables > 10_000
    assert program.build_seconds < 2.0  # typically 0.4 s; loose for a loaded CI machine
    plan = SolvePlacement(problem, solver="lp", top_k=10)
    assert CheckPlan(problem, plan) == []
    assert len(plan.placements) == 51
    assert plan.lp_integral is False
    assert plan.rounded_objective <= plan.objective <= plan.lp_bound
    assert plan.gap < 0.02


# ---- the system --------------------------------------------------------------------------------


def test_placement_planner_system_ports():
    planner = PlacementPlanner(solver="exact", top_k=None)
    assert planner.get_input_port(0).get_name() == "ranked_placements"
    assert planner.get_output_port(0).get_name() == "plan"
    context = planner.CreateDefaultContext()
    port = planner.GetInputPort("ranked_placements")
    port.FixValue(context, AbstractValue.Make(PlacementProblem()))
    assert planner.GetOutputPort("plan").Eval(context).placements == ()  # empty problem
    problem = _plates(location_spacing_m=0.1)
    port.FixValue(context, AbstractValue.Make(problem))
    plan = planner.GetOutputPort("plan").Eval(context)
    assert plan.solver == "exact"
    assert plan.objective == pytest.approx(2.0)
    assert CheckPlan(problem, plan) == []
    with pytest.raises(ValueError, match="solver must be one of"):
        PlacementPlanner(solver="simplex")
    with pytest.raises(ValueError, match="top_k"):
        PlacementPlanner(top_k=0)


def test_rounding_is_generic_and_keeps_every_row():
    """RoundLpSolution on a relaxed set-packing program that has nothing to do with placement:
    the fractional LP optimum (x = 1/2 on a triangle of conflicts) rounds to a feasible 0/1 x."""
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(4, "x")
    prog.AddBoundingBoxConstraint(np.zeros(4), np.ones(4), x)
    pairs = np.array([[1.0, 1, 0, 0], [0, 1, 1, 0], [1, 0, 1, 0], [0, 0, 1, 1]])
    prog.AddLinearConstraint(pairs, np.full(4, -np.inf), np.ones(4), x)
    prog.AddLinearCost(-np.array([1.0, 1.0, 1.0, 0.2]), 0.0, x)
    lp = ClpSolver().Solve(prog)
    x_lp = lp.GetSolution(x)
    assert np.any(np.abs(x_lp - 0.5) < 1e-6)  # fractional
    result = RoundLpSolution(prog, x_lp)
    assert result.success
    assert set(np.unique(result.x)) <= {0.0, 1.0}
    assert np.all(pairs @ result.x <= 1.0 + 1e-9)
    assert len(prog.bounding_box_constraints()) == 1  # the diver's bounds are removed again
    with pytest.raises(ValueError, match="relaxed"):
        binary = MathematicalProgram()
        binary.NewBinaryVariables(2, "b")
        RoundLpSolution(binary, np.zeros(2))


def test_ranked_placements_resolve_piles_bottom_up():
    from optimization.plan import PlacedObject, Plan
    from optimization.ranked_placements import RankedPlacements

    problem = PlacementProblem.FromRecords(
        objects=[PlacementObject("a"), PlacementObject("b"), PlacementObject("c")],
        areas=[PlacingArea("table")],
        direct=[DirectCandidate("a", 0, "table", 0, 1.0)],
        stacked=[
            StackedCandidate("b", 0, "a", 0, 0, 1.0),
            StackedCandidate("c", 0, "b", 0, 0, 1.0),
        ],
    )
    X_table = np.eye(4)
    X_table[:3, 3] = [1.0, 2.0, 0.7]
    X_up = np.eye(4)
    X_up[:3, 3] = [0.0, 0.01, 0.05]
    ranked = RankedPlacements(problem, X_table[None], np.stack([X_up, X_up]), {"c": X_up})
    plan = Plan(
        placements=(
            PlacedObject("a", "table", "area", 0, 0, 0, 1.0),
            PlacedObject("b", "a", "object", 0, 0, 0, 1.0, 0),
            PlacedObject("c", "b", "object", 0, 0, 1, 1.0, 0),
        )
    )
    poses = ranked.PlannedPoses(plan)
    np.testing.assert_allclose(poses["c"][:3, 3], [1.0, 2.02, 0.8])
    with_poses = ranked.WithPoses(plan)
    np.testing.assert_allclose(with_poses.ForObject("c").X_WO[:3, 3], [1.0, 2.03, 0.85])
    np.testing.assert_allclose(with_poses.ForObject("a").X_WO, X_table)
