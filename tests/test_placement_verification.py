"""Checking candidates before the program: reachability with the arm, stability in simulation,
and the verifier's bookkeeping (which candidates it keeps)."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from test_motion import TABLE_TOP_M, PandaScene

from drake_place.scoring.placement_verification import (
    StationChecks,
    VerificationConfig,
    VerifyPlacements,
)
from optimization.placement_problem import (
    DirectCandidate,
    PlacementObject,
    PlacementProblem,
    PlacingArea,
)
from optimization.ranked_placements import RankedPlacements
from station.control.place_reachability import Reach
from station.scenario import LoadScenario


def _pose(x: float, y: float, z: float, roll_deg: float = 0.0) -> np.ndarray:
    return RigidTransform(RollPitchYaw(np.radians(roll_deg), 0.0, 0.0), [x, y, z]).GetAsMatrix4()


@pytest.fixture(scope="module")
def checks():
    return StationChecks(LoadScenario(scenario_text=PandaScene(["mug_1", "bowl_3"])))


def test_an_upside_down_bowl_cannot_be_put_down_by_a_hand_from_above(checks):
    upright = _pose(0.05, 0.45, TABLE_TOP_M + 0.002)
    flipped = _pose(0.05, 0.45, TABLE_TOP_M + 0.1, roll_deg=180.0)
    assert checks.ReachableDirection("bowl_3", upright).reachable
    verdict = checks.ReachableDirection("bowl_3", flipped)
    assert not verdict.reachable and "below" in verdict.reason
    # A mug has grasps from the side: upside down, only those remain.
    assert checks.ReachableDirection("mug_1", flipped).grasp.startswith("body_p90")


def test_reachability_solves_the_whole_pick_and_place(checks):
    near = checks.Reachable("mug_1", _pose(0.05, 0.45, TABLE_TOP_M + 0.002), "table")
    assert near.reachable and near.grasp
    far = checks.Reachable("mug_1", _pose(0.45, 1.3, TABLE_TOP_M + 0.002), "table")
    assert not far.reachable and far.reason


def test_a_reseeded_reachability_check_does_not_depend_on_what_came_before(checks):
    X = _pose(0.3, 0.6, TABLE_TOP_M + 0.002)
    checks.Reseed(4)
    first = checks.Reachable("mug_1", X, "table")
    checks.Reachable("bowl_3", _pose(0.1, 0.5, TABLE_TOP_M + 0.002), "table")  # History.
    checks.Reseed(4)
    again = checks.Reachable("mug_1", X, "table")
    assert (first.reachable, first.grasp, first.reason) == (
        again.reachable,
        again.grasp,
        again.reason,
    )


def test_stability_is_simulated_in_the_static_scene(checks):
    on_table = checks.Stable("mug_1", _pose(0.05, 0.45, TABLE_TOP_M + 0.001))
    assert on_table.stable
    # Centred 2 cm beyond the table's edge (x = 0.45 + 0.600592 m): it falls.
    off_edge = checks.Stable("bowl_3", _pose(0.45 + 0.600592 + 0.02, 0.6, TABLE_TOP_M + 0.001))
    assert not off_edge.stable
    # Tipped 60 degrees onto its side, it does not stay so.
    on_side = checks.Stable("mug_1", _pose(0.05, 0.45, TABLE_TOP_M + 0.05, roll_deg=60.0))
    assert not on_side.stable


class _ScriptedChecks:
    """Checks with known answers: unreachable and unstable candidates by row."""

    def __init__(self, poses, unreachable=(), unstable=(), from_below=()):
        self._x = [float(p[0, 3]) for p in poses]  # Candidate k is at x = 0.1 k.
        self.unreachable, self.unstable, self.from_below = (
            set(unreachable),
            set(unstable),
            set(from_below),
        )
        self.calls = []
        self.seeds = []

    def Reseed(self, seed: int) -> None:
        self.seeds.append(seed)

    def _k(self, X):
        return int(np.argmin(np.abs(np.subtract(self._x, np.asarray(X)[0, 3]))))

    def ReachableDirection(self, name, X):
        return Reach(self._k(X) not in self.from_below)

    def Reachable(self, name, X, area):
        self.calls.append(("reach", self._k(X)))
        k = self._k(X)
        reachable = k not in self.unreachable | self.from_below
        return Reach(reachable, grasp=f"grasp_{k}" if reachable else "", reason="scripted")

    def Stable(self, name, X):
        self.calls.append(("stable", self._k(X)))

        class R:
            stable = self._k(X) not in self.unstable
            reason = "scripted"

        return R()


def test_verification_keeps_the_best_candidates_that_pass_each_check():
    n = 8
    problem = PlacementProblem.FromRecords(
        [PlacementObject("a")],
        [PlacingArea("table", locations_xy_m=tuple((0.1 * k, 0.0) for k in range(n)))],
        [DirectCandidate("a", 0, "table", k, stability=-0.1 * k) for k in range(n)],
    )
    poses = np.stack([_pose(0.1 * k + 0.05, 0.0, 0.0) for k in range(n)])
    ranked = RankedPlacements(problem, poses)
    # Best first: 0 from below (never simulated or solved), 1 unreachable, 2 unstable, 3 and 4 pass.
    checks = _ScriptedChecks(poses, unreachable={1}, unstable={2}, from_below={0})
    verified, report = VerifyPlacements(ranked, checks, VerificationConfig(keep=2, max_checks=6))
    np.testing.assert_allclose(verified.X_WO_direct, poses[[3, 4]])
    assert list(verified.problem.direct.location) == [3, 4]
    # The grasp each kept candidate was reached with goes along, for the controller to try first.
    assert verified.direct_grasps == ("grasp_3", "grasp_4")
    assert verified.GraspHint(1) == "grasp_4"
    assert ("reach", 0) not in checks.calls and ("stable", 1) not in checks.calls
    assert report.kept_direct == 2
    assert [v.candidate for v in report.verdicts] == [1, 2, 3, 4]
    # At most max_checks are checked: with only 2 allowed, nothing passes.
    checks = _ScriptedChecks(poses, unreachable={1}, unstable={2}, from_below={0})
    verified, _ = VerifyPlacements(ranked, checks, VerificationConfig(keep=2, max_checks=2))
    assert len(verified.problem.direct) == 0


def test_the_top_of_a_pile_falls_back_to_direct_placements():
    """PlanTasks: the base of a pile goes first; the object planned on top of it gets the
    planned placement and then its next-best direct ones (in case its base cannot be
    reached), skipping poses within 2 cm of each other."""
    from drake_place.pipeline.diagram import PlanTasks
    from optimization.placement_problem import (
        DirectCandidate,
        PlacementObject,
        PlacementProblem,
        PlacingArea,
    )
    from optimization.plan import PlacedObject, Plan
    from optimization.ranked_placements import RankedPlacements

    records = [DirectCandidate("plate", 0, "table", k, stability=1.0 - 0.1 * k) for k in range(3)]
    records += [DirectCandidate("cup", 0, "table", k, stability=0.5 - 0.1 * k) for k in range(3)]
    records.append(DirectCandidate("cup", 0, "table", 2, stability=0.0))  # Within 2 cm of k=2.
    problem = PlacementProblem.FromRecords(
        [PlacementObject("plate"), PlacementObject("cup")],
        [PlacingArea("table", ((0.0, 0.0), (0.1, 0.0), (0.2, 0.0)))],
        records,
    )
    poses = np.tile(np.eye(4), (len(records), 1, 1))
    for row, record in enumerate(records):
        poses[row, 0, 3] = 0.1 * record.location + (0.005 if row == 6 else 0.0)
    ranked = RankedPlacements(problem, poses)
    on_plate = np.eye(4)
    on_plate[2, 3] = 0.05
    plan = Plan(
        placements=(
            PlacedObject("plate", "table", "area", 0, 0, 0, 1.0, X_WO=np.eye(4)),
            PlacedObject("cup", "plate", "object", 0, 0, 0, 0.2, X_WO=on_plate),
        )
    )
    tasks = PlanTasks(plan, ranked, alternatives=3)
    assert [t.object_name for t in tasks] == ["plate", "cup"]
    cup = tasks[1]
    assert [p.base for p in cup.placements] == ["plate", "table", "table", "table"]
    xs = [p.X_WO.translation()[0] for p in cup.placements[1:]]
    np.testing.assert_allclose(xs, [0.0, 0.1, 0.2])
