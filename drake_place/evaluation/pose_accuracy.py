"""How well the top placement's pose puts the real object on its base (issue 20).

For each (object, area) pair of the library: the object is scanned by the simulated Kinect
(five noisy views, `asset_views.PerceiveObjectViews`) and the area seen by its survey Kinect
(`asset_views.PerceiveAreaViews`), both as a scene's cameras see them. The scorer ranks
candidates on those clouds (the `place` command's settings for one object) and its best one
gives X_WM, the pose of the object's model frame. The object's exact model (its collision
geometry, which the simulation and the arm use) is then put at X_WM beside the area's exact
model, and Drake's signed distance between them decides the pose's vertical error: when they
overlap, minus the penetration depth (the shortest move that separates them, which for a pin
through a plate is sideways); otherwise how far the object moves straight down until
it touches the area (conservative advancement: each step is the current clearance, so it never
passes through a thin pin or wire). Positive errors float (the object would fall that far),
negative ones penetrate. A hanging object touching its hook, or a plate leaning on a rack's
ridge, is in contact (error 0).
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_place.io.json_output import RunRecord
from drake_place.perception.asset_views import PerceiveAreaViews, PerceiveObjectViews
from drake_place.scoring.placement_scorer import ScorePlacements, ScorerConfig, TopPlacements
from drake_place.scoring.scene_candidates import AreaCloud, ObjectCloud

# Contact within this clearance (m); an object moving down further than FALL_LIMIT_M without
# touching the area is not over it.
CONTACT_M = 2e-4
FALL_LIMIT_M = 0.3
# The bounds: in contact within 5 mm, never more than 2 mm inside.
FLOAT_BOUND_M = 0.005
PENETRATION_BOUND_M = 0.002


@dataclass(frozen=True)
class PoseAccuracyConfig:
    location_spacing_m: float = 0.02  # The `place` command's spacing for one object.
    seed: int = 0


def _Pose(translation, quaternion_wxyz) -> np.ndarray:
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RigidTransform

    return RigidTransform(Quaternion(np.asarray(quaternion_wxyz)), translation).GetAsMatrix4()


class ExactPair:
    """The exact collision geometry of one object (a free body) beside one area (welded at the
    origin), in a MultibodyPlant and SceneGraph of their own, for signed-distance queries."""

    def __init__(self, object_file: str, area_file: str):
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder

        from station.parsing import MakeParser

        builder = DiagramBuilder()
        self._plant, self._scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        parser = MakeParser(self._plant)
        (area,) = parser.AddModels(url=area_file)
        self._plant.WeldFrames(self._plant.world_frame(), self._plant.GetFrameByName("base", area))
        (obj,) = parser.AddModels(url=object_file)
        self._body = self._plant.GetBodyByName("body", obj)
        self._plant.Finalize()
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()

    def Clearance(self, X_WM: np.ndarray, max_distance_m: float) -> float | None:
        """(m) The least signed distance between the object at X_WM and the area (< 0 when
        they overlap: minus the penetration depth); None when nothing is within
        `max_distance_m`."""
        from pydrake.math import RigidTransform

        plant_context = self._plant.GetMyContextFromRoot(self._context)
        self._plant.SetFreeBodyPose(plant_context, self._body, RigidTransform(X_WM))
        query = self._scene_graph.get_query_output_port().Eval(
            self._scene_graph.GetMyContextFromRoot(self._context)
        )
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(max_distance_m)
        return min((p.distance for p in pairs), default=None)


def VerticalError(object_file: str, area_file: str, X_WM: np.ndarray) -> float | None:
    """(m) The exact object at X_WM against the exact area (area model at the origin): minus
    the penetration depth when they overlap; else how far the object moves straight down
    until it touches (within CONTACT_M); None when it falls FALL_LIMIT_M without touching."""
    pair = ExactPair(object_file, area_file)
    X = np.array(X_WM, dtype=float)
    clearance = pair.Clearance(X, FALL_LIMIT_M)
    fallen = 0.0
    while clearance is not None and clearance > CONTACT_M:
        fallen += clearance
        if fallen > FALL_LIMIT_M:
            return None
        X[2, 3] = X_WM[2, 3] - fallen
        clearance = pair.Clearance(X, FALL_LIMIT_M - fallen + CONTACT_M)
    if clearance is None:
        return None
    return clearance if fallen == 0.0 and clearance < 0 else fallen


def PairPoseError(obj, area, model, config: PoseAccuracyConfig) -> dict:
    """One pair's row: the top placement's pose and vertical error (library assets)."""
    row = {"object": obj.name, "area": area.name, "error_m": None, "reason": None}
    objects = {n: c for n, _, c in PerceiveObjectViews([obj], 1, config.seed)}
    areas = {n: c for n, _, c in PerceiveAreaViews([area], 1, config.seed)}
    if obj.name not in objects or area.name not in areas:
        row["reason"] = "not perceived"
        return row
    cloud = ObjectCloud.FromWorldCloud(obj.name, objects[obj.name], np.eye(4))
    scorer = ScorerConfig(
        location_spacing_m=config.location_spacing_m,
        keep_per_pair=None,
        stacking=False,
        seed=config.seed,
    )
    area_cloud = AreaCloud.Perceived(area.name, areas[area.name])
    ranked = ScorePlacements([cloud], [area_cloud], model, scorer)
    top = TopPlacements(ranked.ranked, obj.name, 1)
    if not top:
        row["reason"] = "no candidate"
        return row
    X_WM = _Pose(top[0]["translation"], top[0]["quaternion_wxyz"])
    row["configuration"] = top[0]["configuration"]
    row["translation"] = top[0]["translation"]
    row["error_m"] = VerticalError(obj.file, area.file, X_WM)
    if row["error_m"] is None:
        row["reason"] = "no area under it"
    return row


def RunPoseAccuracy(
    pairs: Sequence[tuple[str, str]], model, library, config: PoseAccuracyConfig, progress=True
) -> dict:
    """The rows of `pairs` (object, area names) and their summary: the fraction within
    FLOAT_BOUND_M above and PENETRATION_BOUND_M below, and the errors' quantiles (mm)."""
    from tqdm import tqdm

    rows = [
        PairPoseError(library.objects[o], library.areas[a], model, config)
        for o, a in tqdm(pairs, desc="pose accuracy", disable=not progress, unit="pair")
    ]
    errors = np.array([r["error_m"] for r in rows if r["error_m"] is not None])
    within = (errors <= FLOAT_BOUND_M) & (errors >= -PENETRATION_BOUND_M)
    summary = {
        "pairs": len(rows),
        "measured": len(errors),
        "within_bounds": float(np.mean(within)) if len(errors) else None,
        "quantiles_mm": {
            f"{q}": float(1e3 * np.quantile(errors, q / 100)) for q in (0, 5, 50, 95, 100)
        }
        if len(errors)
        else {},
    }
    return {"config": vars(config), "run": RunRecord(), "summary": summary, "rows": rows}
