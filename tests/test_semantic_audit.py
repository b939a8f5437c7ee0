"""The semantic audit's bookkeeping: scene assets, per-column summaries, the page."""

from __future__ import annotations

import pytest

from drake_place.evaluation.semantic_audit import AuditMarkdown, SceneAssets, Summarise


def test_scene_assets_name_the_library_models_of_every_object_and_area():
    from drake_place.visualization.scene_view import LoadUserScenario

    scenario, _ = LoadUserScenario("apt_1")
    objects, areas = SceneAssets(scenario)
    assert len(objects) == len(scenario.objects) == 51
    assert set(areas) == set(scenario.area_kinds)  # Not the staging tables, not the ground.
    assert areas["fridge"] == "fridge_shelves_2" and objects["mug_3"] == "mug_3"


def _row(obj, area, grade, perceived, exact):
    return {
        "scene": "s",
        "object": obj,
        "category": "c",
        "area": area,
        "kind": area,
        "grade": grade,
        "models": {"m": {"perceived": perceived, "exact": exact, "exact_scene_height": None}},
    }


def test_summary_counts_best_areas_and_auc_per_column():
    rows = [
        _row("a", "rack", 3, 2.0, -1.0),
        _row("a", "couch", 0, 1.0, 1.0),
        _row("b", "rack", 0, 0.5, 0.0),
        _row("b", "table", 2, -1.0, 2.0),
    ]
    summary = Summarise(rows, "m")
    # Perceived: a's best is the rack (correct), b's the rack (graded 0).
    assert summary["perceived"]["best_area_correct"] == pytest.approx(0.5)
    assert summary["perceived"]["best_area_grade_0"] == pytest.approx(0.5)
    assert summary["perceived"]["auc"] == pytest.approx(0.5)
    # Exact: a's best is the couch (0), b's the table (2).
    assert summary["exact"]["best_area_correct"] == pytest.approx(0.5)
    assert summary["exact"]["auc"] == pytest.approx(0.5)
    assert summary["exact_scene_height"]["pairs"] == 0
    assert summary["exact_scene_height"]["auc"] is None
    page = AuditMarkdown({"model_files": {"m": "f"}, "seed": 0, "semantic_dataset": "d",
                          "summary": {"m": {"s": summary}}, "rows": rows})  # fmt: skip
    assert "| m | s | perceived | 4 | 0.50 | 50 % | 50 % |" in page
    assert "| s | a | couch (couch) | 1.00 | 1.00 | – |" in page
