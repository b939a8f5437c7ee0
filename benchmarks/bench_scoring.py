"""Scoring latency (issue 7): one object over one area, all 24 configurations, 2 cm grid, with the
shipped default model.

- `scoring_latency[plate_1 on dish_rack_spikes_1]` (s): `ScorePlacements` for the pair, from
  clouds to ranked candidates (sampling, stability features, the pair's semantic features, both
  log-potentials); baseline: sampling and stability features alone, measured in the same run, so
  the ratio is the cost of everything else (mostly the per-cloud semantic features).
- `scoring_throughput[...]` (candidates/s): candidates scored per second of the above.

Process CPU time on one thread (BLAS/OpenMP limited), so other work on the machine does not count.
"""

from __future__ import annotations

import time

from threadpoolctl import threadpool_limits

PAIR = ("plate_1", "dish_rack_spikes_1")


def bench_scoring_latency() -> list[dict]:
    from drake_place.candidates.sampling import SamplePlacements
    from drake_place.features.stability_features import ComputeStabilityFeatures
    from drake_place.learning import DefaultModelPath, LoadPlacementModel
    from drake_place.perception.model_points import SampleModelSurface
    from drake_place.scoring.placement_scorer import ScorePlacements, ScorerConfig
    from drake_place.scoring.scene_candidates import AreaCloud, ObjectFromModelCloud
    from station.generators.library import LoadLibrary

    if not DefaultModelPath().is_file():
        return [{"name": "scoring_latency", "value": None, "unit": "s", "note": "no model"}]
    model = LoadPlacementModel(DefaultModelPath())
    library = LoadLibrary()
    obj = ObjectFromModelCloud(PAIR[0], SampleModelSurface(library.objects[PAIR[0]].file, 0.005, 0))
    area = AreaCloud(PAIR[1], SampleModelSurface(library.areas[PAIR[1]].file, 0.005, 1))
    config = ScorerConfig(location_spacing_m=0.02, keep_per_pair=None, stacking=False)
    name = f"{PAIR[0]} on {PAIR[1]}"
    with threadpool_limits(limits=1):
        start = time.process_time()
        result = ScorePlacements([obj], [area], model, config)
        total = time.process_time() - start
        start = time.process_time()
        candidates = SamplePlacements(
            obj.cloud_O, area.cloud_W, seed=0, spacing_m=0.02, jitter=False
        )
        ComputeStabilityFeatures(obj.cloud_O, area.cloud_W, candidates.X_WO)
        baseline = time.process_time() - start
    return [
        {"name": f"scoring_latency[{name}]", "value": total, "unit": "s", "baseline": baseline},
        {
            "name": f"scoring_throughput[{name}]",
            "value": result.num_scored / total,
            "unit": "candidates/s/core",
            "baseline": result.num_scored / baseline,
        },
    ]


BENCHMARKS = [bench_scoring_latency]
