"""How well the top placement's pose puts the real object on its base (issue 20).

For each (object, area) pair of the library: the object is scanned by the simulated Kinect
(five noisy views, `asset_views.PerceiveObjectViews`) and the area seen by its survey Kinect
(`asset_views.PerceiveAreaViews`), both as a scene's cameras see them. The scorer ranks
candidates on those clouds (the `place` command's settings for one object) and its best one
gives X_WM, the pose of the object's model frame. The object's exact model surface is then put
at X_WM over the area's exact model surface, and moved straight down (or up) until it touches
(height maps of `COLUMN_M` columns): that shift is the pose's vertical error, positive when the
object floats (it would fall that far), negative when it penetrates the base.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_place.candidates.sampling import LowerPoses
from drake_place.io.json_output import RunRecord
from drake_place.perception.asset_views import PerceiveAreaViews, PerceiveObjectViews
from drake_place.perception.model_points import SampleModelSurface
from drake_place.scoring.placement_scorer import ScorePlacements, ScorerConfig, TopPlacements
from drake_place.scoring.scene_candidates import AreaCloud, ObjectCloud

# Height-map columns (m) and surface sample spacing (m) of the exact check.
COLUMN_M = 0.002
EXACT_SPACING_M = 0.002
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


def VerticalError(object_file: str, area_file: str, X_WM: np.ndarray) -> float | None:
    """(m) How far the exact object at X_WM moves down until it rests on the exact area (area
    model at the origin): > 0 floating, < 0 penetrating; None when no area is under it."""
    p_M = SampleModelSurface(object_file, EXACT_SPACING_M, 0)
    base = SampleModelSurface(area_file, EXACT_SPACING_M, 0)
    lowered = LowerPoses(p_M, X_WM[None], base, column_size_m=COLUMN_M)[0]
    shift = float(X_WM[2, 3] - lowered[2, 3])
    return None if shift == 0.0 and not _Over(p_M, X_WM, base) else shift


def _Over(p_M, X_WM, base) -> bool:
    p_W = p_M.xyz @ X_WM[:3, :3].T + X_WM[:3, 3]
    lo, hi = base.xyz[:, :2].min(axis=0), base.xyz[:, :2].max(axis=0)
    return bool(np.any(np.all((p_W[:, :2] >= lo) & (p_W[:, :2] <= hi), axis=1)))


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
