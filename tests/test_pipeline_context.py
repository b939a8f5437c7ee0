"""The pipeline keeps every result and setting in its Context (issue 22): one diagram, several
Contexts, each with its own seed, never sharing a result."""

import numpy as np
import pytest

from drake_place.learning.placement_model import DefaultModelPath, LoadPlacementModel
from drake_place.pipeline.config import PipelineConfig
from drake_place.pipeline.diagram import BuildPipeline
from drake_place.scoring.placement_scorer import ScoringReport
from station.scenario import LoadScenario


@pytest.fixture(scope="module")
def pipeline():
    scenario = LoadScenario(name="starter")
    config = PipelineConfig(verification=None, scan_views=1)
    return BuildPipeline(scenario, LoadPlacementModel(DefaultModelPath()), config)


def _Ranked(pipeline, seed: int):
    context = pipeline.diagram.CreateDefaultContext()
    pipeline.SetSeed(context, seed)
    return context, pipeline.diagram.GetOutputPort("ranked_placements").Eval(context)


def _Same(a, b) -> bool:
    return (
        a.problem.object_names == b.problem.object_names
        and a.X_WO_direct.shape == b.X_WO_direct.shape
        and np.array_equal(a.X_WO_direct, b.X_WO_direct)
        and np.array_equal(a.problem.direct.weight, b.problem.direct.weight)
    )


def test_two_contexts_with_two_seeds_keep_their_own_results(pipeline):
    context_1, ranked_1 = _Ranked(pipeline, 1)
    context_2, ranked_2 = _Ranked(pipeline, 2)
    assert len(ranked_1.problem.direct) > 0 and len(ranked_2.problem.direct) > 0
    # Another seed: other sensor noise, so other clouds and other candidates.
    assert not _Same(ranked_1, ranked_2)
    # Evaluating the second Context left the first one's result as it was.
    again = pipeline.diagram.GetOutputPort("ranked_placements").Eval(context_1)
    assert _Same(again, ranked_1)
    # A fresh Context with the first seed computes the same result from nothing.
    _, fresh = _Ranked(pipeline, 1)
    assert _Same(fresh, ranked_1)
    # What was read from Python members before is an output port now.
    report = pipeline.diagram.GetOutputPort("scoring_report").Eval(context_2)
    assert isinstance(report, ScoringReport)
    assert report.num_scored > 0 and sum(report.seconds.values()) > 0


def test_the_seeds_are_parameters_of_the_context(pipeline):
    context = pipeline.diagram.CreateDefaultContext()
    pipeline.SetSeed(context, 7)
    scorer = pipeline.scorer.GetMyContextFromRoot(context)
    assert pipeline.scorer.GetConfig(scorer).seed == 7
    default = pipeline.diagram.CreateDefaultContext()
    assert pipeline.scorer.GetConfig(pipeline.scorer.GetMyContextFromRoot(default)).seed == 0
    clone = context.Clone()
    assert pipeline.scorer.GetConfig(pipeline.scorer.GetMyContextFromRoot(clone)).seed == 7
