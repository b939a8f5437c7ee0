"""What the placement scorer hands the planner: the placement problem plus the candidates' poses.

`PlacementProblem` holds what the program needs (footprints, locations, log-potentials). To turn a
plan back into poses, every candidate also carries a pose:

- a direct candidate (row c of `problem.direct`): `X_WO_direct[c]`, the pose of the object's frame
  O in the world W when it rests on its area;
- a stacked candidate (row c of `problem.stacked`): `X_BO_stacked[c]`, the pose of the object's
  frame O in the frame B of the object underneath, when that object is in the candidate's base
  configuration. The planned pose is then X_WO = X_WB @ X_BO, with X_WB the base object's planned
  pose: piles resolve from the bottom up.

Poses are 4x4 homogeneous matrices (metres).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from optimization.placement_problem import PlacementProblem
from optimization.plan import Plan


def _poses(value, n: int, what: str) -> np.ndarray:
    poses = np.asarray(value, dtype=np.float64)
    if n == 0 and poses.size == 0:
        return np.zeros((0, 4, 4))
    if poses.shape != (n, 4, 4):
        raise ValueError(f"{what}: expected shape ({n}, 4, 4), got {poses.shape}")
    return poses


@dataclass(frozen=True, eq=False)
class RankedPlacements:
    """Scored candidate placements of every object on every area and on every other object."""

    problem: PlacementProblem = field(default_factory=PlacementProblem)
    X_WO_direct: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    X_BO_stacked: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    # Per object: the pose of its model frame M in its cloud frame O, so that the model's
    # planned pose is X_WM = X_WO @ X_OM (identity when the cloud is expressed in M).
    X_OM: dict[str, np.ndarray] = field(default_factory=dict)
    # Per direct candidate (row of problem.direct): the name of a grasp known to reach it (the
    # PlacementVerifier's), or "" when none is known; empty when nothing was checked.
    direct_grasps: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(
            self,
            "X_WO_direct",
            _poses(self.X_WO_direct, len(self.problem.direct), "X_WO_direct"),
        )
        object.__setattr__(
            self,
            "X_BO_stacked",
            _poses(self.X_BO_stacked, len(self.problem.stacked), "X_BO_stacked"),
        )
        object.__setattr__(self, "direct_grasps", tuple(self.direct_grasps))
        if self.direct_grasps and len(self.direct_grasps) != len(self.problem.direct):
            raise ValueError(
                f"direct_grasps: {len(self.direct_grasps)} names for "
                f"{len(self.problem.direct)} direct candidates"
            )

    def GraspHint(self, row: int) -> str:
        """The grasp known to reach direct candidate `row`, or ""."""
        return self.direct_grasps[row] if self.direct_grasps else ""

    def ModelPose(self, name: str, X_WO: np.ndarray) -> np.ndarray:
        """X_WM of object `name`'s model frame, given its cloud frame's pose X_WO."""
        return X_WO @ self.X_OM.get(name, np.eye(4))

    def PlannedPoses(self, plan: Plan) -> dict[str, np.ndarray]:
        """X_WO (cloud frame) of every placed object of `plan`, resolving piles bottom up."""
        placements = {p.object: p for p in plan.placements}
        poses: dict[str, np.ndarray] = {}

        def resolve(name: str, depth: int = 0) -> np.ndarray:
            if name in poses:
                return poses[name]
            if depth > len(placements):
                raise ValueError(f"plan stacks objects in a cycle through '{name}'")
            p = placements[name]
            if p.base_kind == "area":
                X = self.X_WO_direct[p.candidate]
            else:
                if p.base not in placements:
                    raise ValueError(f"plan stacks '{name}' on '{p.base}', which is not placed")
                X = resolve(p.base, depth + 1) @ self.X_BO_stacked[p.candidate]
            poses[name] = X
            return X

        for name in placements:
            resolve(name)
        return poses

    def WithPoses(self, plan: Plan) -> Plan:
        """`plan` with every placement's X_WO (the object's model frame M in W) filled in."""
        poses = self.PlannedPoses(plan)
        placements = tuple(
            dataclasses.replace(p, X_WO=self.ModelPose(p.object, poses[p.object]))
            for p in plan.placements
        )
        return dataclasses.replace(plan, placements=placements)
