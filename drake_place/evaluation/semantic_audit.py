"""Where the semantic choices of whole scenes break (issue 21): for every (object, area) pair
of some scenes, the semantic log-potential log psi_p of a model on the clouds the scene's
cameras see, beside the same on the library models' exact clouds (those the semantic model was
trained on), beside the preference grade.

Columns per pair:
- `perceived`: the object cloud as the scorer sees it (perceived on its staging table, at the
  scorer's 5 mm voxels) on the area as the survey cameras see it, with the area's perceived
  height above the ground;
- `exact`: both library models' clouds from the semantic dataset's cache (the training
  clouds: each model sampled on its own, at its own origin), with the model-frame base height
  the training pairs have;
- `exact_scene_height`: the exact clouds with the area's height in the scene (its perceived
  median z), which separates the cloud's shape from where the area stands.

Per scene: the AUC of each column against "semantically correct" (grade >= 2), the fraction of
objects whose best-scoring area is correct, and the fraction whose best area is graded 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

COLUMNS = ("perceived", "exact", "exact_scene_height")


def _AssetOf(file_url: str) -> str:
    return Path(file_url).stem


def SceneAssets(scenario) -> tuple[dict[str, str], dict[str, str]]:
    """({object instance: library asset}, {area instance: library asset}) of a scenario."""
    objects = {o.name: _AssetOf(o.file) for o in scenario.objects}
    areas = {}
    for directive in scenario.directives:
        model = directive.add_model
        if model is not None and model.name in scenario.area_kinds:
            areas[model.name] = _AssetOf(model.file)
    return objects, areas


def AuditScene(scene: str, model, semantic_dataset: Path, seed: int = 0) -> list[dict]:
    """One row per (object, area) pair of `scene` (a shipped name or a YAML path): its grade
    and the three log-potentials of COLUMNS."""
    from drake_place.learning.semantic_data import LoadSemanticClouds, PairFeatures
    from drake_place.perception.perceive import PerceiveScenario
    from drake_place.perception.preprocessing import VoxelDownsample
    from drake_place.perception.segmentation import AREA, OBJECT
    from drake_place.planning import OBJECT_SCORING_VOXEL_M
    from drake_place.scene_view import LoadUserScenario
    from station.library import LoadLibrary

    library = LoadLibrary()
    scenario, source = LoadUserScenario(scene)
    object_assets, area_assets = SceneAssets(scenario)
    perception = PerceiveScenario(scenario, seed=seed, source=source, progress=False)
    extractor = model.semantic_params.Extractor(model.vocabulary)
    perceived, heights = {}, {}
    for s in perception.segments:
        if s.kind == OBJECT:
            perceived[s.name] = extractor.CloudFeatures(
                VoxelDownsample(s.cloud, OBJECT_SCORING_VOXEL_M), s.name
            )
        elif s.kind == AREA:
            perceived[s.name] = extractor.CloudFeatures(s.cloud, s.name)
            heights[s.name] = extractor.BaseHeight(s.cloud)
    _, clouds = LoadSemanticClouds(semantic_dataset, seed=0, params=model.semantic_params)
    rows = []
    for obj, obj_asset in object_assets.items():
        category = library.objects[obj_asset].category
        for area, area_asset in area_assets.items():
            kind = scenario.area_kinds[area]
            row = {
                "scene": scene,
                "object": obj,
                "category": category,
                "area": area,
                "kind": kind,
                "grade": int(library.grade(category, kind)),
                "perceived": None,
                "exact": None,
                "exact_scene_height": None,
            }
            if obj in perceived and area in perceived:
                x = extractor.Combine(perceived[obj], perceived[area], heights[area])
                row["perceived"] = float(model.SemanticLogPotential(x)[0])
            x = PairFeatures(
                clouds, model.vocabulary, [obj_asset], [area_asset], model.semantic_params
            )
            row["exact"] = float(model.SemanticLogPotential(x)[0])
            if area in heights:
                x[0, -1] = heights[area]
                row["exact_scene_height"] = float(model.SemanticLogPotential(x)[0])
            rows.append(row)
    return rows


def Summarise(rows: Sequence[dict]) -> dict[str, dict]:
    """Per column: AUC (correct = grade >= 2), the fraction of objects whose best-scoring area
    is correct and the fraction whose best area is graded 0, over the pairs it scored."""
    from sklearn.metrics import roc_auc_score

    out = {}
    for column in COLUMNS:
        scored = [r for r in rows if r[column] is not None]
        correct = np.array([r["grade"] >= 2 for r in scored])
        values = np.array([r[column] for r in scored])
        by_object: dict[str, list[dict]] = {}
        for r in scored:
            by_object.setdefault(r["object"], []).append(r)
        best = [max(group, key=lambda r: r[column]) for group in by_object.values()]
        out[column] = {
            "pairs": len(scored),
            "auc": float(roc_auc_score(correct, values)) if len(set(correct)) == 2 else None,
            "best_area_correct": float(np.mean([b["grade"] >= 2 for b in best])) if best else None,
            "best_area_grade_0": float(np.mean([b["grade"] == 0 for b in best])) if best else None,
        }
    return out


def RunSemanticAudit(
    scenes: Sequence[str], model_path: Path | None, semantic_dataset: Path, seed: int = 0
) -> dict:
    """The audit's JSON: rows, and a summary per scene and over all scenes."""
    from drake_place.json_output import RunRecord
    from drake_place.learning import DefaultModelPath
    from drake_place.scoring.model_loading import LoadPlacementModelForUser

    path = Path(model_path) if model_path is not None else DefaultModelPath()
    model = LoadPlacementModelForUser(path)
    rows = []
    for scene in scenes:
        rows += AuditScene(scene, model, semantic_dataset, seed)
    summary = {scene: Summarise([r for r in rows if r["scene"] == scene]) for scene in scenes}
    summary["all"] = Summarise(rows)
    return {
        "model_file": str(path),
        "semantic_dataset": str(semantic_dataset),
        "seed": seed,
        "scenes": list(scenes),
        "run": RunRecord(),
        "summary": summary,
        "rows": rows,
    }


def AuditMarkdown(result: dict, worst: int = 15) -> str:
    """The audit's page: the summary table, then the highest-scoring wrong pairs."""

    def cell(value, percent=False):
        if value is None:
            return "–"
        return f"{100 * value:.0f} %" if percent else f"{value:.2f}"

    lines = [
        "## Semantic audit: perceived clouds, exact clouds, preference grades",
        "",
        f"Model `{result['model_file']}`, seed {result['seed']}; exact clouds from "
        f"`{result['semantic_dataset']}`.",
        "",
        "| scene | column | pairs | AUC | best area correct | best area graded 0 |",
        "|---|---|---|---|---|---|",
    ]
    for scene, columns in result["summary"].items():
        for column, s in columns.items():
            lines.append(
                f"| {scene} | {column} | {s['pairs']} | {cell(s['auc'])} | "
                f"{cell(s['best_area_correct'], True)} | {cell(s['best_area_grade_0'], True)} |"
            )
    wrong = sorted(
        (r for r in result["rows"] if r["grade"] == 0 and r["perceived"] is not None),
        key=lambda r: -r["perceived"],
    )[:worst]
    lines += [
        "",
        f"The {len(wrong)} highest-scoring perceived pairs graded 0 (wrong):",
        "",
        "| scene | object | area (kind) | perceived | exact | exact, scene height |",
        "|---|---|---|---|---|---|",
    ]
    for r in wrong:
        lines.append(
            f"| {r['scene']} | {r['object']} | {r['area']} ({r['kind']}) | "
            f"{cell(r['perceived'])} | {cell(r['exact'])} | {cell(r['exact_scene_height'])} |"
        )
    return "\n".join(lines) + "\n"
