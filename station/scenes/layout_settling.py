"""Whether a planned layout stands: every placed object put at its planned pose in the
scenario's scene (its areas and furniture, no robot), released together and simulated.

This is how the end-to-end scenes (Table VII) and the multi-object loading tasks are judged
without an arm: an object is stable when, after `settle_s`, it is still (moved less than
STILL_M and turned less than STILL_DEG over the last `window_s`), has stayed within
`max_translation_m` horizontally and `max_rotation_deg` of its planned pose, and touches what
it was planned on (an area, or the object under it). Settling down onto its base from a planned
pose a little above it (up to `max_drop_m`) is not a failure; falling off it is.
Objects of the scenario that the plan leaves out are not simulated. Groups of objects that
cannot touch (e.g. those on different areas) can be simulated apart (`groups`), so that one
object's failed simulation does not spoil the others. Poses are 4x4 (m), X_WO = pose of the
object's model frame O in W.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from station.parsing import MakeParser
from station.scenario import Scenario

STILL_M = 0.01
STILL_DEG = 5.0


@dataclass(frozen=True)
class LayoutCheckParams:
    """Lengths in m, angles in degrees, times in s."""

    settle_s: float = 2.0
    window_s: float = 0.5
    clearance_m: float = 0.002  # Released this far above the planned pose.
    max_translation_m: float = 0.03  # Horizontally.
    max_drop_m: float = 0.05  # Settling down onto the base from this far above at most.
    max_rotation_deg: float = 15.0


@dataclass(frozen=True)
class SettledObject:
    """One object of a layout after the simulation."""

    name: str
    base: str
    final_X_WO: np.ndarray  # 4x4
    translation_m: float  # From the planned pose.
    horizontal_m: float  # The horizontal part of it.
    drop_m: float  # How far it went down (planned height - final height).
    rotation_deg: float
    still: bool
    supported: bool  # Touches its planned base at the end.
    stable: bool
    simulated: bool = True  # False: its group's simulation failed (raised, or went NaN).

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "base": self.base,
            "translation_m": self.translation_m,
            "horizontal_m": self.horizontal_m,
            "drop_m": self.drop_m,
            "rotation_deg": self.rotation_deg,
            "still": self.still,
            "supported": self.supported,
            "stable": self.stable,
            "final_X_WO": np.asarray(self.final_X_WO).tolist(),
        }


def _angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    cos = (np.trace(np.asarray(R_a).T @ np.asarray(R_b)) - 1.0) / 2.0
    return float(np.rad2deg(np.arccos(np.clip(cos, -1.0, 1.0))))


def SettleLayout(
    scenario: Scenario,
    X_WO: Mapping[str, np.ndarray],
    bases: Mapping[str, str],
    params: LayoutCheckParams | None = None,
    groups: Sequence[Sequence[str]] | None = None,
) -> list[SettledObject]:
    """Simulates the objects `X_WO` (name -> planned 4x4 pose) of `scenario` released together
    in its scene (each of `groups` in a simulation of its own; default: one group); `bases`
    names what each was planned on. One SettledObject per name of X_WO, in its order. A
    simulation that fails (NaN) marks every object of its group unstable."""
    params = params or LayoutCheckParams()
    files = {o.name: o.file for o in scenario.objects}
    unknown = sorted(set(X_WO) - set(files))
    if unknown:
        raise ValueError(f"SettleLayout: {unknown} are not objects of the scenario")
    groups = [list(X_WO)] if groups is None else [list(g) for g in groups]
    grouped = [n for g in groups for n in g]
    if sorted(grouped) != sorted(X_WO):
        raise ValueError("SettleLayout: the groups must hold every object of X_WO once")
    settled = {}
    for group in groups:
        if group:
            poses = {n: X_WO[n] for n in group}
            settled |= {s.name: s for s in _SettleGroup(scenario, poses, bases, params, files)}
    return [settled[n] for n in X_WO]


def Piles(names: Sequence[str], bases: Mapping[str, str]) -> list[list[str]]:
    """`names` split into piles: each object with whatever it stands on, down to the bottom."""

    def bottom(name: str) -> str:
        seen = set()
        while bases.get(name, "") in names and name not in seen:
            seen.add(name)
            name = bases[name]
        return name

    piles: dict[str, list[str]] = {}
    for name in names:
        piles.setdefault(bottom(name), []).append(name)
    return list(piles.values())


def _SettleGroup(scenario, X_WO, bases, params, files) -> list[SettledObject]:
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(scenario.plant_config, builder)
    parser = MakeParser(plant)
    ProcessModelDirectives(ModelDirectives(directives=scenario.directives), plant, parser)
    bodies = {}
    for name in X_WO:
        url = files[name]
        (model,) = parser.AddModels(url=url) if "://" in url else parser.AddModels(file_name=url)
        plant.RenameModelInstance(model, name)
        body = plant.get_body(plant.GetBodyIndices(model)[0])
        X = np.array(X_WO[name], dtype=float)
        X[2, 3] += params.clearance_m
        plant.SetDefaultFloatingBaseBodyPose(body, RigidTransform(X))
        bodies[name] = body
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    failed = False
    try:
        simulator.AdvanceTo(max(params.settle_s - params.window_s, 0.0))
        before = {n: b.EvalPoseInWorld(plant_context).GetAsMatrix4() for n, b in bodies.items()}
        simulator.AdvanceTo(params.settle_s)
        failed = not all(
            np.all(np.isfinite(b.EvalPoseInWorld(plant_context).GetAsMatrix4()))
            for b in bodies.values()
        )
    except RuntimeError:
        failed = True
        before = {n: np.full((4, 4), np.nan) for n in bodies}
    contacts = plant.get_contact_results_output_port().Eval(plant_context)
    touching: set[tuple[int, int]] = set()
    for i in range(contacts.num_point_pair_contacts()):
        info = contacts.point_pair_contact_info(i)
        a, b = int(info.bodyA_index()), int(info.bodyB_index())
        touching |= {(a, b), (b, a)}
    out = []
    for name, body in bodies.items():
        X_final = body.EvalPoseInWorld(plant_context).GetAsMatrix4()
        X_planned = np.asarray(X_WO[name], dtype=float)
        finite = not failed and bool(np.all(np.isfinite(X_final)))
        moved = float(np.linalg.norm(X_final[:3, 3] - before[name][:3, 3]))
        turned = _angle_deg(before[name][:3, :3], X_final[:3, :3]) if finite else np.inf
        still = finite and moved < STILL_M and turned < STILL_DEG
        base = bases.get(name, "")
        supported = False
        if base and plant.HasModelInstanceNamed(base):
            base_bodies = plant.GetBodyIndices(plant.GetModelInstanceByName(base))
            supported = any((int(body.index()), int(b)) in touching for b in base_bodies)
        translation = float(np.linalg.norm(X_final[:3, 3] - X_planned[:3, 3]))
        horizontal = float(np.linalg.norm(X_final[:2, 3] - X_planned[:2, 3]))
        drop = float(X_planned[2, 3] - X_final[2, 3])
        rotation = _angle_deg(X_planned[:3, :3], X_final[:3, :3]) if finite else np.inf
        stable = bool(
            still
            and supported
            and horizontal <= params.max_translation_m
            and drop <= params.max_drop_m
            and rotation <= params.max_rotation_deg
        )
        out.append(
            SettledObject(
                name,
                base,
                X_final,
                translation,
                horizontal,
                drop,
                rotation,
                still,
                supported,
                stable,
                simulated=not failed,
            )
        )
    return out
