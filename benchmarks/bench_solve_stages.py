"""The stages of `drake-place solve` (issue 20), each as a throughput, on model clouds of four
library objects (a book, a shoe, a plate, a mug; 5 mm samples) on two areas as a Kinect sees
them at 5 mm voxels: the top of a 1.2 m x 0.8 m table (1 mm noise) and the model cloud of a
spike dish rack; a location per 10 cm, all 24 configurations, one core.

- `solve_stage_sampling` (candidates/s): `SamplePlacements` with one `BaseSurface` per area;
  baseline: the sampler as it was before (`naive_sampling.NaivePlacements`: every object point
  looked up at every location, penetration tested a candidate at a time with a k-d tree).
- `solve_stage_features` (candidates/s): stability features with the object's rotations and
  the area's buckets shared by all pairs (as `ScorePlacements` does); baseline: a fresh
  computer per pair.
- `solve_stage_scoring` (candidates/s): `ScorePlacements` of the four objects on a 2.4 m x 2.4 m
  floor (5 mm, 1 mm noise): sampled candidates per second with the coarse-to-fine location
  search (`scoring.location_search`, `factor` 3); baseline: every candidate scored (`factor` 1,
  the default). Records how many were scored and the largest loss of a pair's best stability
  (`best_gap`, 0: none).
- `solve_stage_semantic` (pairs/s): the pairs' 801 semantic features, each cloud's computed once;
  baseline: both clouds' features recomputed for every pair.
- `solve_stage_verification` (tests/s): the verifier's simulated stability test of the plate's
  candidates on the rack (`StabilityTester`); no baseline.
- `solve_stage_program` (pairs/s): object-area pairs of a seeded apt-1-sized problem
  (optimization.synthetic: 51 objects, 13 areas) through the LP method (build, Clp, rounding);
  no baseline (`placement_*` rows have the details).
Process CPU time, so other work on the machine counts little.
"""

from __future__ import annotations

import time
from functools import lru_cache

import numpy as np
from threadpoolctl import threadpool_limits

from drake_place.cloud import Cloud

OBJECTS = ("book_1", "shoe_1", "plate_3", "mug_1")
AREAS = ("table", "dish_rack_spikes_1")


@lru_cache(maxsize=1)
def _clouds():
    from drake_place.perception.model_points import SampleModelSurface
    from drake_place.scoring.scene_candidates import ObjectFromModelCloud
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    objects = [
        ObjectFromModelCloud(n, SampleModelSurface(library.objects[n].file, 0.005, 0))
        for n in OBJECTS
    ]
    rng = np.random.default_rng(0)
    x, y = np.meshgrid(np.arange(-0.6, 0.6, 0.005), np.arange(-0.4, 0.4, 0.005))
    table = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.75)])
    areas = [
        Cloud(table + rng.normal(0, 0.001, table.shape)),
        SampleModelSurface(library.areas[AREAS[1]].file, 0.005, 1),
    ]
    return objects, areas


def _timed(fn):
    with threadpool_limits(limits=1):
        start = time.process_time()
        value = fn()
        return value, time.process_time() - start


def _row(name, value, unit, baseline=None, **extra) -> dict:
    return {"name": name, "value": value, "unit": unit, "baseline": baseline, **extra}


def bench_solve_stage_sampling() -> list[dict]:
    from drake_place.candidates.naive_sampling import NaivePlacements
    from drake_place.candidates.sampling import BaseSurface, SampleLocations, SamplePlacements

    objects, areas = _clouds()

    def fast():
        surfaces = [BaseSurface.Make(a) for a in areas]
        return sum(
            len(SamplePlacements(o.cloud_O, a, seed=0, spacing_m=0.1, jitter=False, surface=s))
            for o in objects
            for a, s in zip(areas, surfaces, strict=True)
        )

    def naive():
        return sum(
            len(
                NaivePlacements(
                    o.cloud_O, a, SampleLocations(a, spacing_m=0.1, jitter=False, seed=0)
                )
            )
            for o in objects
            for a in areas
        )

    n, seconds = _timed(fast)
    n_naive, naive_seconds = _timed(naive)
    return [
        _row(
            "solve_stage_sampling",
            n / seconds,
            "candidates/s",
            n_naive / naive_seconds,
            candidates=n,
            same_count=n == n_naive,
        )
    ]


def _poses():
    from drake_place.candidates.sampling import SamplePlacements

    objects, areas = _clouds()
    return [
        [SamplePlacements(o.cloud_O, a, seed=0, spacing_m=0.1, jitter=False).X_WO for a in areas]
        for o in objects
    ]


def bench_solve_stage_features() -> list[dict]:
    from drake_place.features.stability_features import StabilityFeatureComputer, StabilityParams

    objects, areas = _clouds()
    poses = _poses()
    params = StabilityParams.ForKind("single")
    n = sum(len(X) for row in poses for X in row)

    def shared():
        base_caches = [{} for _ in areas]
        for o, row in zip(objects, poses, strict=True):
            object_cache: dict = {}
            for a, cache, X in zip(areas, base_caches, row, strict=True):
                StabilityFeatureComputer(o.cloud_O, a, params, object_cache, cache).Compute(X)

    def fresh():
        for o, row in zip(objects, poses, strict=True):
            for a, X in zip(areas, row, strict=True):
                StabilityFeatureComputer(o.cloud_O, a, params).Compute(X)

    _, seconds = _timed(shared)
    _, fresh_seconds = _timed(fresh)
    return [
        _row("solve_stage_features", n / seconds, "candidates/s", n / fresh_seconds, candidates=n)
    ]


def _floor_scene():
    """The four objects and a 2.4 m x 2.4 m floor as a Kinect sees it (5 mm, 1 mm noise)."""
    from drake_place.scoring.scene_candidates import AreaCloud

    objects, _ = _clouds()
    rng = np.random.default_rng(0)
    x, y = np.meshgrid(np.arange(-1.2, 1.2, 0.005), np.arange(-1.2, 1.2, 0.005))
    floor = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    return objects, [AreaCloud("floor", Cloud(floor + rng.normal(0, 0.001, floor.shape)))]


def bench_solve_stage_scoring() -> list[dict]:
    """Candidates of one object on a 2.4 m floor scored per second by `ScorePlacements` (the
    stability features of those the coarse-to-fine location search picks); baseline: every
    candidate scored (`LocationSearch(factor=1)`, the paper's exhaustive search). Also whether
    each pair's best stability is the same."""
    from drake_place.learning import DefaultModelPath, LoadPlacementModel
    from drake_place.scoring.location_search import LocationSearch
    from drake_place.scoring.placement_scorer import ScorePlacements, ScorerConfig

    if not DefaultModelPath().is_file():
        return [_row("solve_stage_scoring", None, "candidates/s", note="no model")]
    model = LoadPlacementModel(DefaultModelPath())
    objects, areas = _floor_scene()
    runs = {}
    for name, search in (("search", LocationSearch(factor=3)), ("all", LocationSearch(factor=1))):
        config = ScorerConfig(stacking=False, location_search=search)
        runs[name] = _timed(lambda c=config: ScorePlacements(objects, areas, model, c))
    candidates = runs["all"][0].num_scored

    def best(result):
        direct = result.ranked.problem.direct
        return [float(direct.stability[direct.object_index == i].max()) for i in range(4)]

    return [
        _row(
            "solve_stage_scoring",
            candidates / runs["search"][1],
            "candidates/s",
            candidates / runs["all"][1],
            candidates=candidates,
            scored=runs["search"][0].num_scored,
            best_gap=float(np.max(np.subtract(best(runs["all"][0]), best(runs["search"][0])))),
        )
    ]


def bench_solve_stage_semantic() -> list[dict]:
    from drake_place.learning import DefaultModelPath, LoadPlacementModel
    from drake_place.scoring.placement_scorer import _AreaKey, _SemanticCache
    from drake_place.scoring.scene_candidates import AreaCloud

    if not DefaultModelPath().is_file():
        return [_row("solve_stage_semantic", None, "pairs/s", note="no model")]
    model = LoadPlacementModel(DefaultModelPath())
    objects, clouds = _clouds()
    areas = [AreaCloud(n, c) for n, c in zip(AREAS, clouds, strict=True)]
    pairs = [(o, a) for o in objects for a in areas]

    def cached():
        semantic = _SemanticCache(model)
        for o, a in pairs:
            semantic.Pair(o, _AreaKey(a), a.cloud_W, True)

    def uncached():
        for o, a in pairs:
            _SemanticCache(model).Pair(o, _AreaKey(a), a.cloud_W, True)

    _, seconds = _timed(cached)
    _, uncached_seconds = _timed(uncached)
    return [
        _row("solve_stage_semantic", len(pairs) / seconds, "pairs/s", len(pairs) / uncached_seconds)
    ]


def bench_solve_stage_verification() -> list[dict]:
    from drake_place.labeling.stability_test import StabilityTester, WeldedModel
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    plate, rack = library.objects["plate_3"], library.areas["dish_rack_spikes_1"]
    X_OM = _clouds()[0][OBJECTS.index("plate_3")].X_OM
    X_WO = _poses()[OBJECTS.index("plate_3")][AREAS.index("dish_rack_spikes_1")]
    X_WM = X_WO[np.linspace(0, len(X_WO) - 1, 20).astype(int)] @ X_OM
    extent = float(np.linalg.norm(np.subtract(plate.bbox_max, plate.bbox_min)))
    tester = StabilityTester(
        plate.file, [WeldedModel(rack.file, np.eye(4))], object_extent_m=extent
    )
    start = time.perf_counter()
    for X in X_WM:
        tester.Test(X)
    seconds = time.perf_counter() - start
    return [_row("solve_stage_verification", len(X_WM) / seconds, "tests/s", tests=len(X_WM))]


def bench_solve_stage_program() -> list[dict]:
    from optimization.solve_placement import SolvePlacement
    from optimization.synthetic import MakeApt1Problem

    problem = MakeApt1Problem(seed=0)
    start = time.perf_counter()
    plan = SolvePlacement(problem, solver="lp", top_k=10)
    seconds = time.perf_counter() - start
    return [
        _row(
            "solve_stage_program",
            51 * 13 / seconds,
            "pairs/s",
            build_seconds=plan.build_seconds,
            solve_seconds=plan.solve_seconds,
        )
    ]


BENCHMARKS = [
    bench_solve_stage_sampling,
    bench_solve_stage_features,
    bench_solve_stage_scoring,
    bench_solve_stage_semantic,
    bench_solve_stage_verification,
    bench_solve_stage_program,
]
