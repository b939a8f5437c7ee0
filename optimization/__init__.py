"""Scored candidates -> a placing strategy: the ILP of Sec. VII-D and its LP relaxation.

Knows nothing of drake_place or station: its input is a plain-data PlacementProblem.
"""

from optimization.brute_force import BruteForcePlan, BruteForceResult
from optimization.candidate_pruning import PruneCandidates, PrunedCandidates
from optimization.milp_translation import (
    LinearProgramData,
    MilpResult,
    SolveMilp,
    TranslateLinearProgram,
)
from optimization.placement_planner_system import PlacementPlanner
from optimization.placement_problem import (
    DirectCandidate,
    DirectCandidates,
    ObjectConfiguration,
    PlacementObject,
    PlacementProblem,
    PlacingArea,
    StackedCandidate,
    StackedCandidates,
)
from optimization.placement_program import BuildPlacementProgram, PlacementProgram, ProgramOptions
from optimization.plan import PlacedObject, PlacementInfeasibleError, Plan
from optimization.plan_checker import AssertPlanFeasible, CheckPlan
from optimization.rounding import RoundingResult, RoundLpSolution
from optimization.solve_placement import SOLVERS, SolvePlacement, SolveRelaxationClp
from optimization.special_cases import SolveByMatching, SolveSinglePile
from optimization.synthetic import MakeApt1Problem, MakeSyntheticProblem

__all__ = [
    "AssertPlanFeasible",
    "BruteForcePlan",
    "BruteForceResult",
    "BuildPlacementProgram",
    "CheckPlan",
    "DirectCandidate",
    "DirectCandidates",
    "LinearProgramData",
    "MakeApt1Problem",
    "MakeSyntheticProblem",
    "MilpResult",
    "ObjectConfiguration",
    "PlacedObject",
    "PlacementInfeasibleError",
    "PlacementObject",
    "PlacementPlanner",
    "PlacementProblem",
    "PlacementProgram",
    "PlacingArea",
    "Plan",
    "ProgramOptions",
    "PruneCandidates",
    "PrunedCandidates",
    "RoundLpSolution",
    "RoundingResult",
    "SOLVERS",
    "SolveByMatching",
    "SolveMilp",
    "SolvePlacement",
    "SolveRelaxationClp",
    "SolveSinglePile",
    "StackedCandidate",
    "StackedCandidates",
    "TranslateLinearProgram",
]
