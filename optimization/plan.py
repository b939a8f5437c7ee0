"""The optimiser's answer: one placement per object, with the objective and how it was found."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class PlacedObject:
    """Where one object goes."""

    # The object's name.
    object: str
    # What it rests on: an area name (base_kind "area") or another object's name ("object").
    base: str
    base_kind: str
    # The object's configuration index j.
    configuration: int
    # Location index k: on the area, or on the base object's top.
    location: int
    # Row of the chosen candidate in PlacementProblem.direct (on an area) or .stacked (on an
    # object), in the problem given to the planner (before pruning).
    candidate: int
    # The candidate's weight (stability + preference log-potentials).
    weight: float
    # The base object's configuration t (stacked placements only).
    base_configuration: int | None = None
    # The pose (4x4, m) of the object's model frame in W, when the planner was given poses
    # (optimization.ranked_placements.RankedPlacements); None otherwise.
    X_WO: np.ndarray | None = field(default=None, compare=False)


@dataclass(frozen=True)
class Plan:
    """A placing strategy and its bookkeeping."""

    # One entry per placed object, in the order of PlacementProblem.objects.
    placements: tuple[PlacedObject, ...] = ()
    # Names of objects left unplaced (only with allow_unplaced).
    unplaced: tuple[str, ...] = ()
    # Value of the program's objective: the chosen weights minus unplaced_penalty per unplaced
    # object.
    objective: float = 0.0
    # Optimum of the LP relaxation over the same (pruned) candidates: an upper bound on the
    # objective of any plan from them. None when not computed.
    lp_bound: float | None = None
    # (lp_bound - objective) / max(1, |lp_bound|): how far the plan can be from the optimum.
    gap: float | None = None
    # Whether the LP relaxation's solution was already integral (None when no LP was solved).
    lp_integral: bool | None = None
    # Solver "lp": the objective of the rounded LP solution before polishing (None if the LP was
    # integral, or rounding failed).
    rounded_objective: float | None = None
    # Wall-clock seconds to prune and build the program, and to solve it (incl. rounding).
    build_seconds: float = 0.0
    solve_seconds: float = 0.0
    # Which solver produced it: "lp", "exact", "bnb", "matching" or "single_pile".
    solver: str = ""
    # Program size after pruning.
    num_variables: int = 0
    num_constraints: int = 0
    # Anything worth knowing about how the plan was found (rounding rounds, fallbacks).
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def total_weight(self) -> float:
        """Sum of the chosen candidates' weights (no penalty)."""
        return float(sum(p.weight for p in self.placements))

    def ForObject(self, name: str) -> PlacedObject | None:
        """The placement of object `name`, or None if it is unplaced."""
        for p in self.placements:
            if p.object == name:
                return p
        return None


class PlacementInfeasibleError(ValueError):
    """No plan places every object. `unplaced` names the objects the best partial plan leaves
    out (or those with no candidate at all)."""

    def __init__(self, message: str, unplaced: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.unplaced = tuple(unplaced)
