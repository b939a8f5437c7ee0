"""Checking the scorer's best candidates before the placement program chooses among them.

The paper's robot, when the object's model was known, simulated its top placements and executed
the first one that stayed put, and retried with the next-best when a placement was unreachable.
`VerifyPlacements` does both before the program runs: for each (object, area) it goes down the
candidates in order of score and keeps the first `keep` that

1. the arm can reach (station.control.place_reachability: a grasp of the object reaches every
   pick-and-place pose, or for a mobile robot at least does not come from below), and
2. stay put when the object's model is dropped there in a simulation of the station's static
   scene (labeling.stability_test: at rest within 2 cm and 15 degrees, touching the scene),

checking at most `max_checks` of those with a grasp that does not come from below (a quick
test of every candidate first); the others are removed from the problem. Stacked candidates
keep only the reachability direction check (their pose depends on the base's placement), and
are dropped when the object has no verified direct placement either (then nothing about it is
known to work). The scorer's own scores are unchanged: verification only removes candidates.

`PlacementVerifier` is the same as a Drake system between the scorer and the planner.
"""

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_place.labeling.stability_test import StabilityTester, WeldedModel
from drake_place.scoring.config_parameter import ConfigInContext
from optimization.ranked_placements import RankedPlacements
from station.control.controller import ObjectAssets
from station.control.place_reachability import ReachabilityChecker


@dataclass
class VerificationConfig:
    """How many candidates are kept and checked per (object, area)."""

    keep: int = 3
    max_checks: int = 6
    stability: bool = True
    reachability: bool = True
    # Seed of the reachability check's random IK restarts; every verification starts from it.
    seed: int = 0


@dataclass
class Verdict:
    """One checked candidate."""

    object: str
    area: str
    candidate: int  # Row of problem.direct before verification.
    reachable: bool
    stable: bool | None  # None: not simulated (unreachable first).
    reason: str = ""


@dataclass
class VerificationReport:
    """What verification checked and kept; timings (s)."""

    verdicts: list[Verdict] = field(default_factory=list)
    kept_direct: int = 0
    kept_stacked: int = 0
    seconds: dict[str, float] = field(default_factory=dict)

    def Summary(self) -> dict:
        checked = len(self.verdicts)
        return {
            "checked": checked,
            "unreachable": sum(not v.reachable for v in self.verdicts),
            "unstable": sum(v.stable is False for v in self.verdicts),
            "kept_direct": self.kept_direct,
            "kept_stacked": self.kept_stacked,
            "seconds": self.seconds,
        }


class StationChecks:
    """The two checks against one scenario's station: reachability with its robot, and
    stability in a simulation of its static models (areas and furniture)."""

    def __init__(self, scenario, seed: int = 0):
        self._assets = ObjectAssets(scenario)
        self.reach = ReachabilityChecker(scenario, self._assets, seed=seed)
        self._static = _StaticModels(self.reach.scene, scenario)
        self._testers: dict[str, object] = {}
        self._files = {o.name: o.file for o in scenario.objects}

    def Reseed(self, seed: int) -> None:
        """Restarts the random IK restarts from `seed`, so that a verification depends only on
        its inputs and not on what was checked before."""
        self.reach.Reseed(seed)

    def Reachable(self, name: str, X_WM: np.ndarray, area: str):
        return self.reach.Check(name, X_WM, area)

    def ReachableDirection(self, name: str, X_WM: np.ndarray):
        """Only whether some grasp does not come at X_WM from below (no IK)."""
        return self.reach.CheckDirection(name, X_WM)

    def Stable(self, name: str, X_WM: np.ndarray):
        if name not in self._testers:
            asset = self._assets[name]
            extent = float(np.linalg.norm(np.subtract(asset.bbox_max, asset.bbox_min)))
            self._testers[name] = StabilityTester(
                self._files[name], self._static, object_extent_m=extent, with_ground=False
            )
        return self._testers[name].Test(np.asarray(X_WM, dtype=float))


def _StaticModels(scene, scenario) -> list:
    """Every model the scenario's directives add (areas, furniture, the ground), welded where
    the station has it."""
    plant, context = scene.plant, scene.plant_context
    models = []
    for directive in scenario.directives:
        if directive.add_model is None:
            continue
        name = directive.add_model.name
        instance = plant.GetModelInstanceByName(name)
        body = plant.get_body(plant.GetBodyIndices(instance)[0])  # Its root (welded) body.
        X_WB = body.EvalPoseInWorld(context).GetAsMatrix4()
        url = directive.add_model.file
        models.append(WeldedModel(url if "://" in url else f"file://{url}", X_WB, body.name()))
    return models


def VerifyPlacements(
    ranked: RankedPlacements,
    checks: StationChecks,
    config: VerificationConfig | None = None,
) -> tuple[RankedPlacements, VerificationReport]:
    """The candidates of `ranked` that pass the checks (see the module docstring)."""
    config = config or VerificationConfig()
    checks.Reseed(config.seed)
    report = VerificationReport()
    problem = ranked.problem
    direct = problem.direct
    start = time.perf_counter()
    keep = np.zeros(len(direct), dtype=bool)
    grasps = [""] * len(direct)
    seconds = {"direction": 0.0, "reach": 0.0, "stability": 0.0}
    for i, name in enumerate(problem.object_names):
        for r, area in enumerate(problem.area_names):
            rows = np.flatnonzero((direct.object_index == i) & (direct.area_index == r))
            rows = rows[np.argsort(-direct.weight[rows], kind="stable")]
            if config.reachability:
                # The quick part first (no IK): a grasp that does not come from below.
                t = time.perf_counter()
                rows = [
                    c
                    for c in rows
                    if checks.ReachableDirection(
                        name, ranked.ModelPose(name, ranked.X_WO_direct[c])
                    ).reachable
                ]
                seconds["direction"] += time.perf_counter() - t
            kept = 0
            for c in rows[: config.max_checks]:
                if kept == config.keep:
                    break
                X_WM = ranked.ModelPose(name, ranked.X_WO_direct[c])
                verdict = Verdict(name, area, int(c), True, None)
                if config.reachability:
                    t = time.perf_counter()
                    reach = checks.Reachable(name, X_WM, area)
                    seconds["reach"] += time.perf_counter() - t
                    verdict.reachable, verdict.reason = reach.reachable, reach.reason
                    grasps[c] = reach.grasp if reach.reachable else ""
                if verdict.reachable and config.stability:
                    t = time.perf_counter()
                    result = checks.Stable(name, X_WM)
                    seconds["stability"] += time.perf_counter() - t
                    verdict.stable = bool(result.stable)
                    if not result.stable:
                        verdict.reason = result.reason
                report.verdicts.append(verdict)
                if verdict.reachable and verdict.stable is not False:
                    keep[c] = True
                    kept += 1
    stacked = problem.stacked
    placeable = {int(direct.object_index[c]) for c in np.flatnonzero(keep)}
    keep_stacked = np.zeros(len(stacked), dtype=bool)
    for c in range(len(stacked)):
        i = int(stacked.object_index[c])
        if i not in placeable or int(stacked.base_object[c]) not in placeable:
            continue
        if not config.reachability:
            keep_stacked[c] = True
            continue
        # Upright on an upright base: the base's configuration rotation is not known here,
        # so the direction check uses the pose relative to the base as if the base were level.
        name = problem.object_names[i]
        keep_stacked[c] = checks.ReachableDirection(
            name, ranked.ModelPose(name, ranked.X_BO_stacked[c])
        ).reachable
    report.kept_direct = int(keep.sum())
    report.kept_stacked = int(keep_stacked.sum())
    seconds["total"] = time.perf_counter() - start
    report.seconds = seconds
    verified = RankedPlacements(
        problem=dataclasses.replace(
            problem, direct=direct.Subset(keep), stacked=stacked.Subset(keep_stacked)
        ),
        X_WO_direct=ranked.X_WO_direct[keep],
        X_BO_stacked=ranked.X_BO_stacked[keep_stacked],
        X_OM=dict(ranked.X_OM),
        direct_grasps=tuple(g for g, k in zip(grasps, keep, strict=True) if k),
    )
    return verified, report


class PlacementVerifier(ConfigInContext, LeafSystem):
    """Keeps the scorer's candidates that the robot can reach and that stay put in simulation.

    Input port:
      `ranked_placements` (abstract RankedPlacements): from the PlacementScorer.
    Output ports:
      `verified_placements` (abstract RankedPlacements): the candidates that passed
      (VerifyPlacements), for the PlacementPlanner.
      `verification_report` (abstract VerificationReport): every verdict, the seconds.
    Both come from one cache entry whose prerequisites are the input port and the parameters.

    Parameter: the VerificationConfig (abstract, its seed included; `SetConfig` / `SetSeed`).
    The station's checkers (a planning scene, stability simulators) are built on first use and
    kept: they are scratch, reseeded at every verification, and carry no result between calls.

    Constructor: the scenario (its robot, objects and static models), the default
    VerificationConfig; `seed`, when given, replaces the config's.
    """

    def __init__(self, scenario, config: VerificationConfig | None = None, seed: int | None = None):
        super().__init__()
        self._scenario = scenario
        config = config or VerificationConfig()
        if seed is not None:
            config = dataclasses.replace(config, seed=int(seed))
        self._checks: StationChecks | None = None
        self._DeclareConfig(config)
        self._ranked = self.DeclareAbstractInputPort(
            name="ranked_placements", model_value=AbstractValue.Make(RankedPlacements())
        )
        self._verification = self.DeclareCacheEntry(
            description="verification",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make((RankedPlacements(), VerificationReport())).Clone,
                calc=self._CalcVerification,
            ),
            prerequisites_of_calc={self._ranked.ticket(), self.all_parameters_ticket()},
        )
        ticket = {self._verification.ticket()}
        self.DeclareAbstractOutputPort(
            name="verified_placements",
            alloc=lambda: AbstractValue.Make(RankedPlacements()),
            calc=lambda context, out: out.set_value(self._verification.Eval(context)[0]),
            prerequisites_of_calc=ticket,
        )
        self.DeclareAbstractOutputPort(
            name="verification_report",
            alloc=lambda: AbstractValue.Make(VerificationReport()),
            calc=lambda context, out: out.set_value(self._verification.Eval(context)[1]),
            prerequisites_of_calc=ticket,
        )

    def _CalcVerification(self, context, value) -> None:
        ranked = self._ranked.Eval(context)
        if len(ranked.problem.objects) == 0:
            value.set_value((ranked, VerificationReport()))
            return
        if self._checks is None:
            self._checks = StationChecks(self._scenario)
        value.set_value(VerifyPlacements(ranked, self._checks, self.GetConfig(context)))
