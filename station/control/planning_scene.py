"""The planner's world: a copy of a station's plant and scene graph, in a context of its own.

The planner sets robot joint angles and object poses here, asks for signed distances, and solves
inverse kinematics, without touching the simulation. Collision filters decide which pairs count:

- the scene among itself never counts (areas, furniture and resting objects touch each other,
  whatever the robot does);
- the robot among itself never counts (the station already filters it);
- what is left is robot vs scene, plus, while an object is carried, the carried object vs the scene
  (it moves with the gripper; its contact with the hand does not count).

Frames: W world, G the gripper's `grasp` frame, O an object's body frame.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, QueryObject, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import Context

from station.builder import MakeStation, Station
from station.scenario import Scenario


@dataclass(frozen=True)
class Collision:
    """The closest pair of geometries found by a collision check: their bodies' scoped names
    (model instance::body) and their signed distance (m; negative when penetrating)."""

    body_A: str
    body_B: str
    distance_m: float


class PlanningScene:
    """A planning copy of `scenario`'s station (no cameras), with its own context.

    `robot_positions` are the arm's joint angles (rad), followed for POLAR by its base's x, y (m)
    and yaw (rad) when `with_base` is asked for."""

    def __init__(self, scenario: Scenario):
        scenario = copy.deepcopy(scenario)
        scenario.robot.add_camera = False
        scenario.cameras = {}
        self.station: Station = MakeStation(scenario)
        if self.station.robot is None:
            raise ValueError("a planning scene needs a robot (robot.kind panda or polar)")
        diagram = self.station.diagram
        self.plant: MultibodyPlant = self.station.plant
        self.scene_graph: SceneGraph = diagram.GetSubsystemByName("scene_graph")
        self.context: Context = diagram.CreateDefaultContext()
        self.plant_context: Context = self.plant.GetMyMutableContextFromRoot(self.context)
        self._sg_context = self.scene_graph.GetMyMutableContextFromRoot(self.context)
        robot = self.station.robot
        plant = self.plant
        self.robot = robot
        self.object_names: tuple[str, ...] = tuple(self.station.object_names)
        self.arm = plant.GetModelInstanceByName(robot.name)
        self.hand = plant.GetModelInstanceByName(robot.hand)
        self.base = plant.GetModelInstanceByName(robot.base) if robot.base else None
        self.gripper_frame = plant.GetFrameByName("grasp", self.hand)
        self.arm_indices = self._position_indices(self.arm)
        self.base_indices = self._position_indices(self.base) if self.base else np.zeros(0, int)
        self.hand_indices = self._position_indices(self.hand)
        robot_models = [self.arm, self.hand] + ([self.base] if self.base else [])
        if robot.base:  # POLAR's Kinect rides on the base: it is part of the robot.
            robot_models.append(plant.GetModelInstanceByName(robot.kinect))
        # Model instance names of the robot's parts (arm, hand, base, POLAR's Kinect).
        self.robot_model_names = frozenset(plant.GetModelInstanceName(m) for m in robot_models)
        robot_bodies = [b for m in robot_models for b in self._bodies(m)]
        self._robot_body_indices = {int(b.index()) for b in robot_bodies}
        self._robot_set = plant.CollectRegisteredGeometries(robot_bodies)
        self._hand_set = plant.CollectRegisteredGeometries(self._bodies(self.hand))
        self._scene_bodies = [
            b
            for b in (plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies()))
            if int(b.index()) not in self._robot_body_indices
        ]
        self._scene_set = plant.CollectRegisteredGeometries(self._scene_bodies)
        self._quaternion_starts = [
            plant.get_body(i).floating_positions_start() for i in plant.GetFloatingBaseBodies()
        ]
        self._filters = self.scene_graph.collision_filter_manager(self._sg_context)
        self._filters.Apply(CollisionFilterDeclaration().ExcludeWithin(self._scene_set))
        self._carried: tuple[str, RigidTransform] | None = None
        self._exclude_mounting_contacts()

    def _exclude_mounting_contacts(self) -> None:
        """The robot's contact with what it is mounted on (PANDA's arm stands on its pedestal)
        does not count: robot-vs-welded-scene pairs that touch in the start configuration."""
        query = self.query_object()
        inspector = query.inspector()
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=1e-3):
            bodies = [
                self.plant.GetBodyFromFrameId(inspector.GetFrameId(g))
                for g in (pair.id_A, pair.id_B)
            ]
            robot = [b for b in bodies if int(b.index()) in self._robot_body_indices]
            scene = [b for b in bodies if int(b.index()) not in self._robot_body_indices]
            if len(robot) != 1 or not self.plant.IsAnchored(scene[0]):
                continue
            self._filters.Apply(
                CollisionFilterDeclaration().ExcludeBetween(
                    self.plant.CollectRegisteredGeometries(robot),
                    self.plant.CollectRegisteredGeometries(scene),
                )
            )

    # ---- Model queries. ----

    def _bodies(self, model) -> list:
        return [self.plant.get_body(i) for i in self.plant.GetBodyIndices(model)]

    def _position_indices(self, model) -> np.ndarray:
        indices = []
        for i in self.plant.GetJointIndices(model):
            joint = self.plant.get_joint(i)
            indices += range(joint.position_start(), joint.position_start() + joint.num_positions())
        return np.asarray(indices, dtype=int)

    def object_body(self, name: str):
        """The rigid body of object (or area) model instance `name`."""
        model = self.plant.GetModelInstanceByName(name)
        return self._bodies(model)[0]

    def robot_indices(self, with_base: bool = False) -> np.ndarray:
        """Indices in the plant's positions of the arm's joints (then the base's, if asked)."""
        if with_base and self.base is not None:
            return np.concatenate([self.arm_indices, self.base_indices])
        return self.arm_indices

    # ---- State. ----

    def SyncFrom(self, plant: MultibodyPlant, plant_context: Context) -> None:
        """Copies every position (robot and objects) from a simulation's plant context; the plant
        must be built from the same scenario."""
        self.SetPositions(plant.GetPositions(plant_context))

    def positions(self) -> np.ndarray:
        return self.plant.GetPositions(self.plant_context).copy()

    def SetPositions(self, q: np.ndarray) -> None:
        """Sets all the plant's positions. Free bodies' quaternions are normalised and their
        components clipped to [-1, 1] (a simulated identity quaternion's w may be 1 + 1e-10,
        which inverse kinematics' bounds refuse)."""
        q = np.array(q, dtype=float)
        for i in self._quaternion_starts:
            quaternion = q[i : i + 4]
            q[i : i + 4] = np.clip(quaternion / np.linalg.norm(quaternion), -1.0, 1.0)
        self.plant.SetPositions(self.plant_context, q)

    def robot_positions(self, with_base: bool = False) -> np.ndarray:
        return self.positions()[self.robot_indices(with_base)]

    def SetRobotPositions(self, q_robot: np.ndarray, with_base: bool = False) -> None:
        """Sets the arm's (and the base's) positions; a carried object follows the gripper."""
        q = self.positions()
        q[self.robot_indices(with_base)] = q_robot
        self.plant.SetPositions(self.plant_context, q)  # Quaternions unchanged: no need to fix.
        if self._carried is not None:
            name, X_GO = self._carried
            self.SetObjectPose(name, self.X_WG() @ X_GO)

    def SetHandPositions(self, q_hand: np.ndarray) -> None:
        q = self.positions()
        q[self.hand_indices] = q_hand
        self.plant.SetPositions(self.plant_context, q)

    def SetObjectPose(self, name: str, X_WO: RigidTransform) -> None:
        self.plant.SetFreeBodyPose(self.plant_context, self.object_body(name), X_WO)

    def X_WO(self, name: str) -> RigidTransform:
        """Pose of object `name`'s body frame O in the world."""
        return self.object_body(name).EvalPoseInWorld(self.plant_context)

    def GeometryCorners(self, model_name: str) -> list[np.ndarray]:
        """The corners (8, 3) in W of each collision geometry's oriented bounding box, for model
        instance `model_name` at the scene's current positions (m)."""
        model = self.plant.GetModelInstanceByName(model_name)
        query = self.query_object()
        corners = []
        for body in self._bodies(model):
            for geometry_id in self.plant.GetCollisionGeometriesForBody(body):
                obb = query.ComputeObbInWorld(geometry_id)
                if obb is None:
                    continue
                signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
                X = obb.pose()
                corners.append(X.multiply((signs * obb.half_width()).T).T)
        return corners

    def p_WShoulder(self) -> np.ndarray:
        """Where the arm's shoulder (its link1 frame) is now (m, in W), for ranking grasps."""
        frame = self.plant.GetFrameByName("link1", self.arm)
        return frame.CalcPoseInWorld(self.plant_context).translation()

    def X_WG(self, q_robot: np.ndarray | None = None, with_base: bool = False) -> RigidTransform:
        """Pose of the gripper frame G in the world (at q_robot, when given)."""
        if q_robot is not None:
            self.SetRobotPositions(q_robot, with_base)
        return self.gripper_frame.CalcPoseInWorld(self.plant_context)

    # ---- Collision filters. ----

    def _set_of(self, names: Iterable[str]) -> GeometrySet:
        bodies = [self.object_body(n) for n in names]
        return self.plant.CollectRegisteredGeometries(bodies)

    @contextmanager
    def Ignoring(self, names: Iterable[str]) -> Iterator[None]:
        """Within the block, the hand's contact with objects or areas `names` does not count
        (the fingers touch the object they grasp and what it rests on); the arm's still does."""
        names = list(names)
        if not names:
            yield
            return
        declaration = CollisionFilterDeclaration().ExcludeBetween(
            self._hand_set, self._set_of(names)
        )
        filter_id = self._filters.ApplyTransient(declaration)
        try:
            yield
        finally:
            self._filters.RemoveDeclaration(filter_id)

    @contextmanager
    def _Counting(self, name: str, check: bool = True) -> Iterator[None]:
        """Within the block, object `name`'s contact with the hand does not count, and (when
        `check`) its distance to the rest of the scene does; with `check` False it does not count
        at all."""
        carried = self._set_of([name])
        declaration = CollisionFilterDeclaration().ExcludeBetween(self._robot_set, carried)
        if check:
            body = self.object_body(name)
            others = [b for b in self._scene_bodies if b.index() != body.index()]
            declaration.AllowBetween(carried, self.plant.CollectRegisteredGeometries(others))
        filter_id = self._filters.ApplyTransient(declaration)
        try:
            yield
        finally:
            self._filters.RemoveDeclaration(filter_id)

    @contextmanager
    def Carrying(self, name: str, X_GO: RigidTransform, check: bool = True) -> Iterator[None]:
        """Within the block, object `name` is held at X_GO in the gripper: it follows the gripper
        in `SetRobotPositions`, and (when `check`) its distance to the scene counts, not its
        contact with the hand. With `check` False it does not count at all (for inverse
        kinematics, whose decision variables cannot move it)."""
        previous = self._carried
        self._carried = (name, X_GO)
        try:
            with self._Counting(name, check):
                yield
        finally:
            self._carried = previous

    @contextmanager
    def CarriedUncounted(self) -> Iterator[None]:
        """Within the block, the carried object (if any) counts for nothing: for inverse
        kinematics inside a `Carrying` block, whose decision variables cannot move the object
        (it would be checked where it last stood)."""
        if self._carried is None:
            yield
            return
        carried = self._set_of([self._carried[0]])
        declaration = (
            CollisionFilterDeclaration()
            .ExcludeBetween(carried, self._robot_set)
            .ExcludeBetween(carried, self._scene_set)
        )
        filter_id = self._filters.ApplyTransient(declaration)
        try:
            yield
        finally:
            self._filters.RemoveDeclaration(filter_id)

    # ---- Distances. ----

    def Supports(self, name: str, within_m: float = 0.003) -> list[str]:
        """Model instances (areas, objects) other than the robot within `within_m` (m) of
        object `name`: what it rests on or leans against."""
        body = self.object_body(name)
        found = set()
        with self._Counting(name):
            query = self.query_object()
            inspector = query.inspector()
            for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=within_m):
                for a, b in ((pair.id_A, pair.id_B), (pair.id_B, pair.id_A)):
                    if self.plant.GetBodyFromFrameId(inspector.GetFrameId(a)).index() != (
                        body.index()
                    ):
                        continue
                    other = self.plant.GetBodyFromFrameId(inspector.GetFrameId(b))
                    found.add(self.plant.GetModelInstanceName(other.model_instance()))
        found.discard(name)
        return sorted(found)

    def query_object(self) -> QueryObject:
        return self.scene_graph.get_query_output_port().Eval(self._sg_context)

    def ClosestPair(self, max_distance_m: float) -> Collision | None:
        """The closest pair of counted geometries nearer than `max_distance_m` (m), or None."""
        query = self.query_object()
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(max_distance=max_distance_m)
        if not pairs:
            return None
        pair = min(pairs, key=lambda p: p.distance)
        inspector = query.inspector()
        names = []
        for geometry_id in (pair.id_A, pair.id_B):
            body = self.plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
            model = self.plant.GetModelInstanceName(body.model_instance())
            names.append(f"{model}::{body.name()}")
        return Collision(names[0], names[1], float(pair.distance))
