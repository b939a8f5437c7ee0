"""The placement program as a Drake system."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from optimization.placement_problem import PlacementProblem
from optimization.plan import Plan
from optimization.ranked_placements import RankedPlacements
from optimization.solve_placement import SOLVERS, SolvePlacement


class PlacementPlanner(LeafSystem):
    """Chooses one placement per object from the scorer's ranked candidates (Sec. VII-D).

    Input port:
      `ranked_placements` (abstract RankedPlacements, or a bare PlacementProblem): the objects,
      the areas and the scored candidates on areas and on other objects, with their poses.
    Output port:
      `plan` (abstract Plan): the placing strategy (each placement's X_WO filled in when the
      input carries poses), with its objective, LP bound and timings. An
      empty problem (no objects) gives an empty plan. The plan is cached by Drake and only
      recomputed when the input changes.

    Constructor: `solver` in {"lp", "exact", "bnb"} (see SolvePlacement), `top_k` candidates kept
    per (object, base) pair, `allow_unplaced` and `unplaced_penalty` for partial plans,
    `time_limit_s` per HiGHS solve.
    """

    def __init__(
        self,
        solver: str = "lp",
        top_k: int | None = 10,
        allow_unplaced: bool = False,
        unplaced_penalty: float = 100.0,
        time_limit_s: float | None = None,
    ):
        super().__init__()
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
        if top_k is not None and top_k < 1:
            raise ValueError(f"top_k must be a positive integer or None, got {top_k}")
        self._solver = solver
        self._top_k = top_k
        self._allow_unplaced = allow_unplaced
        self._unplaced_penalty = unplaced_penalty
        self._time_limit_s = time_limit_s
        self._problem_port = self.DeclareAbstractInputPort(
            name="ranked_placements", model_value=AbstractValue.Make(RankedPlacements())
        )
        self.DeclareAbstractOutputPort(
            name="plan", alloc=lambda: AbstractValue.Make(Plan()), calc=self._CalcPlan
        )

    @property
    def solver(self) -> str:
        return self._solver

    @property
    def top_k(self) -> int | None:
        return self._top_k

    def _CalcPlan(self, context, output) -> None:
        value = self._problem_port.Eval(context)
        ranked = value if isinstance(value, RankedPlacements) else None
        problem = ranked.problem if ranked is not None else value
        if not isinstance(problem, PlacementProblem):
            raise ValueError(
                "port ranked_placements must hold a RankedPlacements or a PlacementProblem, got "
                f"{type(value).__name__}"
            )
        if not problem.objects:
            output.set_value(Plan(solver=self._solver))
            return
        plan = SolvePlacement(
            problem,
            solver=self._solver,
            top_k=self._top_k,
            allow_unplaced=self._allow_unplaced,
            unplaced_penalty=self._unplaced_penalty,
            time_limit_s=self._time_limit_s,
        )
        output.set_value(plan if ranked is None else ranked.WithPoses(plan))
