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
  median z), which separates the cloud's shape from where the area stands;
- `perceived_object`: the perceived object on the exact area (its training height), and
  `perceived_area`: the exact object on the perceived area (its perceived height), which tell
  which of the two clouds' perception breaks the scores.

Per scene: the AUC of each column against "semantically correct" (grade >= 2), the fraction of
objects whose best-scoring area is correct, and the fraction whose best area is graded 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from sklearn.metrics import roc_auc_score

from drake_place.io.json_output import RunRecord
from drake_place.learning import DefaultModelPath
from drake_place.learning.semantic_data import CloudFeatures, LoadSemanticClouds, PairFeatures
from drake_place.perception.perceive import PerceiveScenario
from drake_place.perception.preprocessing import VoxelDownsample
from drake_place.perception.segmentation import AREA, OBJECT
from drake_place.pipeline.planning import OBJECT_SCORING_VOXEL_M
from drake_place.scoring.model_loading import LoadPlacementModelForUser
from drake_place.visualization.scene_view import LoadUserScenario
from station.generators.library import LoadLibrary

COLUMNS = ("perceived", "exact", "exact_scene_height", "perceived_object", "perceived_area")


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


def AuditScene(
    scene: str, models: dict[str, object], semantic_dataset: Path, seed: int = 0
) -> list[dict]:
    """One row per (object, area) pair of `scene` (a shipped name or a YAML path): its grade
    and, per model (`models`: label -> PlacementModel), the log-potentials of COLUMNS under
    row["models"][label]. The scene is perceived once for all models."""
    library = LoadLibrary()
    scenario, source = LoadUserScenario(scene)
    object_assets, area_assets = SceneAssets(scenario)
    perception = PerceiveScenario(scenario, seed=seed, source=source, progress=False)
    clouds = {}
    for s in perception.segments:
        if s.kind == OBJECT:
            clouds[s.name] = VoxelDownsample(s.cloud, OBJECT_SCORING_VOXEL_M)
        elif s.kind == AREA:
            clouds[s.name] = s.cloud
    rows = {
        (obj, area): {
            "scene": scene,
            "object": obj,
            "category": library.objects[obj_asset].category,
            "area": area,
            "kind": scenario.area_kinds[area],
            "grade": int(
                library.grade(library.objects[obj_asset].category, scenario.area_kinds[area])
            ),
            "models": {},
        }
        for obj, obj_asset in object_assets.items()
        for area in area_assets
    }
    for label, model in models.items():
        extractor = model.semantic_params.Extractor(model.vocabulary)
        perceived = {name: extractor.CloudFeatures(c, name) for name, c in clouds.items()}
        heights = {a: extractor.BaseHeight(clouds[a]) for a in area_assets if a in clouds}
        _, exact_clouds = LoadSemanticClouds(semantic_dataset, seed=0, params=model.semantic_params)
        exact = {
            asset: CloudFeatures(exact_clouds, model.vocabulary, asset, model.semantic_params)
            for asset in {*object_assets.values(), *area_assets.values()}
        }
        for (obj, area), row in rows.items():
            values = dict.fromkeys(COLUMNS)
            if obj in perceived and area in perceived:
                x = extractor.Combine(perceived[obj], perceived[area], heights[area])
                values["perceived"] = float(model.SemanticLogPotential(x)[0])
            x = PairFeatures(
                exact_clouds,
                model.vocabulary,
                [object_assets[obj]],
                [area_assets[area]],
                model.semantic_params,
            )
            values["exact"] = float(model.SemanticLogPotential(x)[0])
            exact_object, exact_area = exact[object_assets[obj]], exact[area_assets[area]]
            if obj in perceived:
                x_mixed = extractor.Combine(perceived[obj], exact_area, x[0, -1])
                values["perceived_object"] = float(model.SemanticLogPotential(x_mixed[None])[0])
            if area in heights:
                x_mixed = extractor.Combine(exact_object, perceived[area], heights[area])
                values["perceived_area"] = float(model.SemanticLogPotential(x_mixed[None])[0])
                x[0, -1] = heights[area]
                values["exact_scene_height"] = float(model.SemanticLogPotential(x)[0])
            row["models"][label] = values
    return list(rows.values())


def Summarise(rows: Sequence[dict], label: str) -> dict[str, dict]:
    """Per column of model `label`: AUC (correct = grade >= 2), the fraction of objects whose
    best-scoring area is correct and the fraction whose best area is graded 0, over the pairs
    it scored."""
    out = {}
    for column in COLUMNS:
        scored = [(r, r["models"][label].get(column)) for r in rows]
        scored = [(r, v) for r, v in scored if v is not None]
        correct = np.array([r["grade"] >= 2 for r, _ in scored])
        values = np.array([v for _, v in scored])
        by_object: dict[str, list[tuple[dict, float]]] = {}
        for r, v in scored:
            by_object.setdefault(r["object"], []).append((r, v))
        best = [max(group, key=lambda rv: rv[1])[0] for group in by_object.values()]
        out[column] = {
            "pairs": len(scored),
            "auc": float(roc_auc_score(correct, values)) if len(set(correct)) == 2 else None,
            "best_area_correct": float(np.mean([b["grade"] >= 2 for b in best])) if best else None,
            "best_area_grade_0": float(np.mean([b["grade"] == 0 for b in best])) if best else None,
        }
    return out


def RunSemanticAudit(
    scenes: Sequence[str],
    model_paths: dict[str, Path | None],
    semantic_dataset: Path,
    seed: int = 0,
) -> dict:
    """The audit's JSON: rows, and a summary per model, per scene and over all scenes.
    `model_paths`: label -> model file (None: the shipped default)."""
    paths = {k: Path(p) if p is not None else DefaultModelPath() for k, p in model_paths.items()}
    models = {k: LoadPlacementModelForUser(p) for k, p in paths.items()}
    rows = []
    for scene in scenes:
        rows += AuditScene(scene, models, semantic_dataset, seed)
    summary = {
        label: {
            **{s: Summarise([r for r in rows if r["scene"] == s], label) for s in scenes},
            "all": Summarise(rows, label),
        }
        for label in models
    }
    return {
        "model_files": {k: str(p) for k, p in paths.items()},
        "semantic_dataset": str(semantic_dataset),
        "seed": seed,
        "scenes": list(scenes),
        "run": RunRecord(),
        "summary": summary,
        "rows": rows,
    }


def AuditMarkdown(result: dict, worst: int = 15) -> str:
    """The audit's page: the summary table per model, then each model's highest-scoring wrong
    pairs."""

    def cell(value, percent=False):
        if value is None:
            return "–"
        return f"{100 * value:.0f} %" if percent else f"{value:.2f}"

    models = ", ".join(f"`{k}` = `{v}`" for k, v in result["model_files"].items())
    lines = [
        "## Semantic audit: perceived clouds, exact clouds, preference grades",
        "",
        f"Models {models}; seed {result['seed']}; exact clouds from "
        f"`{result['semantic_dataset']}`.",
        "",
        "| model | scene | column | pairs | AUC | best area correct | best area graded 0 |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, scenes in result["summary"].items():
        for scene, columns in scenes.items():
            for column, s in columns.items():
                lines.append(
                    f"| {label} | {scene} | {column} | {s['pairs']} | {cell(s['auc'])} | "
                    f"{cell(s['best_area_correct'], True)} | "
                    f"{cell(s['best_area_grade_0'], True)} |"
                )
    for label in result["summary"]:
        scored = [r for r in result["rows"] if r["models"][label]["perceived"] is not None]
        wrong = sorted(
            (r for r in scored if r["grade"] == 0), key=lambda r: -r["models"][label]["perceived"]
        )[:worst]
        lines += [
            "",
            f"`{label}`: the {len(wrong)} highest-scoring perceived pairs graded 0 (wrong):",
            "",
            "| scene | object | area (kind) | perceived | exact | exact, scene height |",
            "|---|---|---|---|---|---|",
        ]
        for r in wrong:
            v = r["models"][label]
            lines.append(
                f"| {r['scene']} | {r['object']} | {r['area']} ({r['kind']}) | "
                f"{cell(v['perceived'])} | {cell(v['exact'])} | "
                f"{cell(v['exact_scene_height'])} |"
            )
    return "\n".join(lines) + "\n"
