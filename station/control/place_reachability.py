"""Whether the arm could carry an object to a placement, checked before the plan is executed.

The paper's robot tried the next-best placement when the best one was unreachable; checking the
candidates first lets the placement program choose among reachable ones instead. A placement
X_WO (the object's model frame in W) is reachable when, for one of the object's grasps (in the
controller's order, `RankGrasps`), the hand does not come at the place from below (z_G at most
`max_upward_deg` above the horizontal: the table would be in the way) and every pose of the
pick-and-place, pre-grasp to retreat, has an IK solution clear of the scene
(`SolvePickAndPlace`, straight down, from the home configuration), with the other objects
out of the way (they move as the plan is carried out; the program keeps placed footprints
apart). A mobile robot (POLAR)
chooses its base pose while executing, so only the grasp direction is checked for it.

Frames: W world, O object (model frame), G gripper.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from station.control.grasps import GraspCandidates, HandKind, RankGrasps
from station.control.inverse_kinematics import IkParams, SolvePickAndPlace, UnreachableError
from station.control.planning_scene import PlanningScene
from station.generators.library import ObjectAsset
from station.scenario import Scenario

# Quicker than the controller's: fewer random restarts (the check is repeated per candidate).
CHECK_IK_PARAMS = IkParams(restarts=1, constrained_solves=1)


@dataclass(frozen=True)
class Reach:
    """The outcome of one check: reachable, and with which grasp, or why not."""

    reachable: bool
    grasp: str = ""
    reason: str = ""


class ReachabilityChecker:
    """Checks placements of `scenario`'s objects with the scenario's robot, in a planning copy
    of its station (objects at their start poses)."""

    def __init__(
        self,
        scenario: Scenario,
        assets: dict[str, ObjectAsset],
        *,
        max_grasps: int = 2,
        max_upward_deg: float = 15.0,
        ik_params: IkParams = CHECK_IK_PARAMS,
        seed: int = 0,
    ):
        self.scene = PlanningScene(scenario)
        self._assets = dict(assets)
        self._hand = HandKind(scenario.robot.kind)
        self._max_grasps = max_grasps
        self._max_up = np.sin(np.radians(max_upward_deg))
        self._params = ik_params
        self._rng = np.random.default_rng(seed)
        self._mobile = self.scene.base is not None
        self._q_home = self.scene.positions()[self.scene.arm_indices]
        self._grasps: dict[str, list] = {}
        self._z_OG: dict[str, np.ndarray] = {}
        self.checks = 0

    def Reseed(self, seed: int) -> None:
        """Restarts the random IK restarts' generator from `seed`."""
        self._rng = np.random.default_rng(seed)

    def _Grasps(self, object_name: str, X_goal: RigidTransform) -> list:
        """The object's grasps not from below at X_goal, in the controller's order."""
        asset = self._assets[object_name]
        above = {g.name for g in self._FromAbove(object_name, X_goal.GetAsMatrix4())}
        grasps = RankGrasps(
            self._Candidates(object_name),
            self.scene.X_WO(object_name),
            X_goal,
            self.scene.p_WShoulder(),
            (asset.bbox_min, asset.bbox_max),
        )
        return [g for g in grasps if g.name in above]

    def _Candidates(self, object_name: str) -> list:
        if object_name not in self._grasps:
            grasps = GraspCandidates(self._assets[object_name], self._hand)
            self._grasps[object_name] = grasps
            # z_G in O of each grasp as held: the place's hand direction is R_WO z_OG.
            self._z_OG[object_name] = np.array(
                [g.X_GO_held().inverse().rotation().matrix()[:, 2] for g in grasps]
            ).reshape(-1, 3)
        return self._grasps[object_name]

    def _FromAbove(self, object_name: str, X_WO_goal: np.ndarray) -> list:
        """The object's grasps (candidate order) whose hand does not point up at X_WO_goal."""
        grasps = self._Candidates(object_name)
        z_W = self._z_OG[object_name] @ np.asarray(X_WO_goal, dtype=float)[2, :3]
        return [grasps[k] for k in np.flatnonzero(z_W <= self._max_up)]

    def CheckDirection(self, object_name: str, X_WO_goal: np.ndarray) -> Reach:
        """Only whether some grasp does not come at X_WO_goal from below (no IK)."""
        if object_name not in self._assets:
            return Reach(False, reason=f"'{object_name}' is not a library object: no grasps")
        if not self._Candidates(object_name):
            return Reach(False, reason="no grasp of this object for this hand")
        above = self._FromAbove(object_name, X_WO_goal)
        if not above:
            return Reach(False, reason="every grasp would come at the place from below")
        return Reach(True, grasp=above[0].name)

    def Check(self, object_name: str, X_WO_goal: np.ndarray, base: str = "") -> Reach:
        """Whether `object_name` can be picked from its start pose and put at X_WO_goal (4x4,
        m) on `base` (an area's model instance name; its contact with the object and the
        hand at the place does not count)."""
        self.checks += 1
        direction = self.CheckDirection(object_name, X_WO_goal)
        if not direction.reachable or self._mobile:
            return direction
        X_goal = RigidTransform(np.asarray(X_WO_goal, dtype=float))
        X_start = self.scene.X_WO(object_name)
        from_above = self._Grasps(object_name, X_goal)
        reason = ""
        with self._Alone(object_name):
            for grasp in from_above[: self._max_grasps]:
                try:
                    SolvePickAndPlace(
                        self.scene,
                        object_name,
                        X_goal,
                        [grasp],
                        self._q_home,
                        base=base,
                        params=self._params,
                        rng=self._rng,
                        X_WO_start=X_start,
                        supports=self.scene.Supports(object_name),
                    )
                    return Reach(True, grasp=grasp.name)
                except UnreachableError as e:
                    reason = f"grasp {grasp.name}: {e.pose}: {e.reason}"
                except RuntimeError as e:  # A solver's failure counts as unreachable.
                    reason = f"grasp {grasp.name}: IK failed: {e}"
        return Reach(False, reason=reason)

    @contextmanager
    def _Alone(self, object_name: str) -> Iterator[None]:
        """Within the block every other object is parked far away (100 m below the floor)."""
        q = self.scene.positions()
        try:
            for k, other in enumerate(self._assets):
                if other != object_name:
                    self.scene.SetObjectPose(other, RigidTransform([10.0 * k, 0.0, -100.0]))
            yield
        finally:
            self.scene.SetPositions(q)
