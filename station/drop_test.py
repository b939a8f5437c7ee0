"""Drops objects onto a table in simulation and reports how each comes to rest.

Used by the library's test (every object must come to rest without penetration or NaN) and
available to users checking their own models. Objects start in their rest pose, `clearance_m`
above a large table top, spaced on a grid, and are simulated together for `duration_s`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from station.generators.library import ObjectAsset
from station.parsing import MakeParser

FLOOR_URL = "package://drake_place/models/furniture/ground.sdf"


@dataclass(frozen=True)
class DropResult:
    name: str
    finite: bool
    speed_m_per_s: float  # Largest point speed proxy: |v| + |w| * extent at the end.
    penetration_m: float  # Deepest penetration into the table (or any other body) at the end.
    drift_m: float  # Horizontal distance moved from where it was dropped.
    height_m: float  # Height of the model frame above the table top at the end.


def DropObjects(
    assets: list[ObjectAsset],
    duration_s: float = 1.0,
    clearance_m: float = 0.005,
    spacing_m: float = 0.7,
    time_step_s: float = 0.002,
    contact_model: str = "point",
) -> list[DropResult]:
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=time_step_s, discrete_contact_approximation="sap", contact_model=contact_model
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    parser = MakeParser(plant)
    (floor,) = parser.AddModels(url=FLOOR_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", floor))
    cols = int(np.ceil(np.sqrt(len(assets))))
    starts = {}
    for i, asset in enumerate(assets):
        (model,) = parser.AddModels(url=asset.file)
        plant.RenameModelInstance(model, f"drop_{asset.name}")
        R = RollPitchYaw(np.deg2rad(asset.rest_rpy_deg)).ToRotationMatrix()
        corners = np.array(
            [
                [x, y, z]
                for x in (asset.bbox_min[0], asset.bbox_max[0])
                for y in (asset.bbox_min[1], asset.bbox_max[1])
                for z in (asset.bbox_min[2], asset.bbox_max[2])
            ]
        )
        rotated = corners @ R.matrix().T
        centre = (rotated.min(axis=0) + rotated.max(axis=0)) / 2  # Centred in its grid cell.
        p = [
            (i % cols - cols / 2) * spacing_m - centre[0],
            (i // cols - cols / 2) * spacing_m - centre[1],
            clearance_m - rotated[:, 2].min(),
        ]
        X = RigidTransform(R, p)
        plant.SetDefaultFloatingBaseBodyPose(plant.GetBodyByName("body", model), X)
        starts[asset.name] = (model, X)
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(duration_s)
    plant_context = plant.GetMyContextFromRoot(context)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    depth = {}
    inspector = query.inspector()
    for pair in query.ComputePointPairPenetration():
        for gid in (pair.id_A, pair.id_B):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            name = plant.GetModelInstanceName(body.model_instance())
            depth[name] = max(depth.get(name, 0.0), pair.depth)
    results = []
    for asset in assets:
        model, X0 = starts[asset.name]
        body = plant.GetBodyByName("body", model)
        X = body.EvalPoseInWorld(plant_context)
        V = body.EvalSpatialVelocityInWorld(plant_context)
        extent = float(np.linalg.norm(np.subtract(asset.bbox_max, asset.bbox_min)))
        finite = bool(np.all(np.isfinite(X.GetAsMatrix4())))
        results.append(
            DropResult(
                name=asset.name,
                finite=finite,
                speed_m_per_s=float(
                    np.linalg.norm(V.translational()) + np.linalg.norm(V.rotational()) * extent
                ),
                penetration_m=depth.get(f"drop_{asset.name}", 0.0),
                drift_m=float(np.linalg.norm(X.translation()[:2] - X0.translation()[:2])),
                height_m=float(X.translation()[2]),
            )
        )
    return results
