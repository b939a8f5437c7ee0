"""What the motion system is asked to do: pick-and-place tasks, and what it reports back.

A task moves one object (its model instance name) to a placement: a target pose X_WO of the
object's body frame O in the world W, and the base it should rest on (an area, or an object for
stacking). Alternatives follow, best first: when a placement is unreachable the next is tried, as
the paper retried with the next-best placement.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pydrake.math import RigidTransform


@dataclass(frozen=True)
class Placement:
    """Where an object should end: X_WO of its body frame O, resting on model instance `base`
    (an area or another object; "" when unknown)."""

    X_WO: RigidTransform
    base: str = ""
    # The direction (unit, in W) the held object moves in along the last stretch into its place,
    # from the pre-place 0.1 m back: straight down by default; horizontal to slide a glass into a
    # slot. The retreat backs out along it. With `auto_approach`, straight down is tried first,
    # then horizontal moves along -y, +y, -x, +x of the base's frame (see `Approaches`).
    approach_W: tuple[float, float, float] = (0.0, 0.0, -1.0)
    auto_approach: bool = False
    # A grasp (by name) known to reach this placement, tried first; "" for the usual order.
    grasp_hint: str = ""


@dataclass(frozen=True)
class PickAndPlaceTask:
    """Move object `object_name` from where it is to the first reachable of `placements`."""

    object_name: str
    placements: tuple[Placement, ...]

    @staticmethod
    def To(object_name: str, X_WO: RigidTransform, base: str = "") -> PickAndPlaceTask:
        """A task with a single placement."""
        return PickAndPlaceTask(object_name, (Placement(X_WO, base),))


@dataclass
class TaskLog:
    """What happened to one task, in simulated seconds (t_*) and wall-clock seconds (*_wall_s).

    status: "pending", "placed" (released at its placement), "unreachable" (no placement could
    be planned), "dropped" (the object left the hand before the place), "failed" (planning the
    place from the measured grasp failed)."""

    object_name: str
    status: str = "pending"
    placement_index: int = -1  # Which of the task's placements was used.
    grasp: str = ""
    approach_W: list | None = None  # The direction the placement was entered along (W).
    ik_failures: list[str] = field(default_factory=list)
    trajectory_failures: list[str] = field(default_factory=list)
    plan_wall_s: float = 0.0
    ik_solves: int = 0
    t_start: float = 0.0
    t_grasped: float = -1.0
    t_released: float = -1.0
    t_done: float = -1.0
    # The random grasp offset (m, in G) of MotionSettings.grasp_offset_m, if any.
    grasp_offset_m: list | None = None
    # The object's pose in the gripper measured after the lift (4x4 as nested lists), or None.
    X_GO_measured: list | None = None
