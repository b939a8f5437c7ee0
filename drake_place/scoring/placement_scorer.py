"""Scoring candidate placements with a learnt model, as a function and as a Drake system.

`ScorePlacements` samples candidates of every object on every area (and, for piles, on every
other object), computes their stability features (Sec. V-A) and the pair's semantic features
(Sec. VII-B), and scores them with the model's two log-potentials, log psi_s and log psi_p; a
placement's total is their sum (stable AND preferred). The result, `RankedPlacements`, is what the
placement program (optimization.placement_planner_system.PlacementPlanner) takes.

`PlacementScorer` is the same as a LeafSystem between perception and the planner.
"""

import dataclasses
import logging
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numba
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RotationMatrix
from pydrake.systems.framework import LeafSystem, ValueProducer
from tqdm import tqdm

from drake_place.candidates.pile_support import CarriesPile, ProbePoints
from drake_place.candidates.sampling import (
    BaseSurface,
    CheckedConfigurations,
    DistinctConfigurations,
    SettlePoses,
    SettleSurface,
)
from drake_place.cloud import Cloud
from drake_place.features.stability_features import (
    StabilityFeatureComputer,
    StabilityParams,
)
from drake_place.perception.known_models import KnownClouds
from drake_place.perception.perception_system import PerceivedScene
from drake_place.perception.preprocessing import VoxelDownsample
from drake_place.perception.segmentation import AREA, OBJECT
from drake_place.pipeline.task_runner import TaskRunner
from drake_place.scoring.config_parameter import ConfigInContext
from drake_place.scoring.location_search import CoarseToFine, GridIndices, LocationSearch
from drake_place.scoring.pile_scoring import OnPileArea, PileAreas, ScoreStacks
from drake_place.scoring.potentials import (
    ConcatenateRows,
    SemanticPotential,
    StabilityPotential,
)
from drake_place.scoring.scene_candidates import (
    AreaCloud,
    AreaLocations,
    AreaOutline,
    ConfigurationFootprints,
    DirectCandidateSet,
    ObjectCloud,
    SampleDirect,
)
from optimization.pair_pricing import PriceObjects
from optimization.placement_problem import (
    DirectCandidates,
    PlacementObject,
    PlacementProblem,
    PlacingArea,
    StackedCandidates,
)
from optimization.placement_program import ProgramOptions
from optimization.ranked_placements import RankedPlacements

_LOG = logging.getLogger(__name__)

# A kept pose is settled onto its base by at most this much (m); farther, what holds it up was
# not seen.
SETTLE_MAX_SHIFT_M = 0.02
# Per (object, area) pair, the best this many kept candidates (by stability) are settled.
SETTLED_PER_PAIR = 200


@dataclass
class ScorerConfig:
    """How candidates are sampled and which are kept."""

    # Spacing (m) of the locations k over each area (the paper: about one per 10 cm x 10 cm).
    location_spacing_m: float = 0.10
    # Configurations j tried (indices into CubeRotations); None: all 24.
    configurations: list[int] | None = None
    # Candidates kept per (object, area) pair, best first (None: all).
    keep_per_pair: int | None = 200
    # Piles: sample objects on other objects, and test which placements on areas could carry
    # one (`carries_pile`; without piles, and for a lone object, none does).
    stacking: bool = True
    # For each object, the configurations t of another object it may go on: that object's best
    # this many configurations on areas that support stacking.
    stack_base_configurations: int = 2
    # For each object, how many other objects (the closest larger ones) are tried as bases.
    stack_bases_per_object: int = 3
    # Configurations j of the object on top: its best this many on areas.
    stack_top_configurations: int = 3
    # Spacing (m) of the locations on a base object's top.
    stack_spacing_m: float = 0.03
    # Seed of the sampling.
    seed: int = 0
    # A fixed-base robot's workspace: candidates whose object frame origin, raised by
    # `workspace_lift_m` (where the wrist must get to), is farther than `workspace_radius_m`
    # from `workspace_centre_W` (m, in W) are dropped before scoring. None: no limit.
    workspace_centre_W: list[float] | None = None
    workspace_radius_m: float | None = None
    workspace_lift_m: float = 0.12
    # Also hanging candidates (drake_place.candidates.hanging_placements: a glass upside down in a
    # stemware holder's slot, a mug on a bar by its handle) where both clouds carry outward
    # normals of whole surfaces (model clouds); perceived clouds give none.
    hanging: bool = False
    # Score only one of the configurations whose rotated clouds coincide (symmetric shapes:
    # sampling.DistinctConfigurations, within this tolerance, m; e.g. 0.004 with 5 mm clouds).
    # Off (0) by default: the duplicates differ by sensor noise, and the best of them can be
    # the one dropped.
    symmetry_tolerance_m: float = 0.0
    # Which candidates of a pair are scored (location_search.LocationSearch): by default all
    # of them, as the paper does; with factor > 1, a coarse sub-grid of large areas' locations,
    # the best configurations everywhere, and a climb from the best.
    location_search: LocationSearch = field(default_factory=LocationSearch)
    # Where the scorer is told the program that will be solved (ScorePlacements' `pricing`, as
    # `drake-place solve` and the scene experiments do), score only the (object, area) pairs
    # that can matter to it (optimization.pair_pricing); False: every pair.
    price_pairs: bool = True

    def __post_init__(self) -> None:
        if not self.location_spacing_m > 0 or not self.stack_spacing_m > 0:
            raise ValueError("location_spacing_m and stack_spacing_m must be positive")
        if self.keep_per_pair is not None and self.keep_per_pair < 1:
            raise ValueError(f"keep_per_pair must be >= 1 or None, got {self.keep_per_pair}")
        # Constructed anew, so that its checks run when YAML set its fields one by one.
        self.location_search = dataclasses.replace(self.location_search)


@dataclass(frozen=True, eq=False)
class ScoringResult:
    """`RankedPlacements` for the planner, and the seconds each step took."""

    ranked: RankedPlacements
    seconds: dict[str, float] = field(default_factory=dict)
    num_scored: int = 0  # Candidates whose features were computed.
    # Known-model mode: each object's registration to its model (perception.known_models).
    registrations: dict = field(default_factory=dict)
    # (object, area) pairs whose candidates were scored (all of them without pricing), and in
    # how many rounds.
    pairs_scored: int = 0
    pricing_rounds: int = 1


def _Scores(model, computer: StabilityFeatureComputer, X_WO: np.ndarray, seconds: dict):
    """rows -> log psi_s of the candidates X_WO[rows] (features by `computer`), adding the
    seconds of features and scoring to `seconds`."""

    def scores(rows: np.ndarray) -> np.ndarray:
        start = time.perf_counter()
        F = computer.Compute(X_WO[rows])
        seconds["features"] += time.perf_counter() - start
        start = time.perf_counter()
        value = StabilityPotential(model, F)
        seconds["score"] += time.perf_counter() - start
        return value

    return scores


def _SemanticExtractor(model):
    """The model's semantic feature extractor (with its FPFH vocabulary), or None when the model
    has no semantic part (then log psi_p = 0)."""
    if getattr(model, "vocabulary", None) is not None:
        return model.semantic_params.Extractor(model.vocabulary)
    if hasattr(model, "SemanticExtractor"):
        return model.SemanticExtractor()
    return None


def _AreaKey(area: AreaCloud) -> str:
    """The semantic cache's key of an area's cloud."""
    return f"area '{area.name}'"


def _ObjectKey(obj: ObjectCloud) -> str:
    """The semantic cache's key of an object's cloud."""
    return f"object '{obj.name}'"


class _SemanticCache:
    """Per-cloud semantic features, computed once per object and per area."""

    def __init__(self, model, cache: dict[str, np.ndarray] | None = None):
        self._extractor = _SemanticExtractor(model)
        self._cloud: dict[str, np.ndarray] = {} if cache is None else cache

    @property
    def cache(self) -> dict[str, np.ndarray]:
        """Cloud key -> its semantic features, as computed so far."""
        return self._cloud

    def Area(self, area: AreaCloud) -> None:
        """Computes the area's cloud features now (areas are shared by every object)."""
        if self._extractor is not None:
            self._features(_AreaKey(area), area.cloud_W)

    def _features(self, key: str, cloud: Cloud) -> np.ndarray:
        if key not in self._cloud:
            self._cloud[key] = self._extractor.CloudFeatures(cloud, key)
        return self._cloud[key]

    def Pair(self, obj: ObjectCloud, base_key: str, base_cloud: Cloud, is_area: bool):
        """The pair's 801 semantic features, or None without a semantic model."""
        if self._extractor is None:
            return None
        return self._extractor.Combine(
            self._features(_ObjectKey(obj), obj.cloud_O),
            self._features(base_key, base_cloud),
            self._extractor.BaseHeight(base_cloud, is_area),
        )


def ScorePlacements(
    objects: Sequence[ObjectCloud],
    areas: Sequence[AreaCloud],
    model,
    config: ScorerConfig | None = None,
    *,
    progress: bool = False,
    workers: int = 1,
    scheduler: str | None = None,
    pricing: ProgramOptions | None = None,
) -> ScoringResult:
    """Samples and scores the candidates of every object on every area (and on every other
    object when `config.stacking`), returning them as the placement program's input.

    `model` gives `StabilityLogPotential(F (n, D)) -> (n,)`, `SemanticLogPotential(F (n, 801))
    -> (n,)`, its semantic feature extractor (`semantic_params.Extractor(vocabulary)`, or
    `SemanticExtractor()`) and `stability_feature_kind` (drake_place.learning's PlacementModel).
    Objects that land on no area keep no direct candidate (the program then
    names them as unplaceable). With `workers` > 1 (local processes) or a dask `scheduler`
    (tcp://HOST:PORT), the objects' candidates on the areas are scored in parallel, a share of
    the objects per task; the result is the same as in one process.

    With `pricing` (the options of the program that will be solved) and a model whose stability
    log-potential is calibrated (so at most 0), only the (object, area) pairs that can matter to
    that program are scored (optimization.pair_pricing): first each object's pairs within
    INITIAL_PAIR_MARGIN of its best semantic log-potential, then, round by round, every pair
    whose semantic log-potential exceeds its object's price in the LP relaxation of the
    candidates scored so far. The program's LP optimum is that of scoring every pair, and no
    integer plan better than the LP method's needs a pair left out. The result then holds only
    the scored pairs' candidates. (Objects on piles take the preference of their base's pile
    area from every pair's log psi_p, scored or not: `PilePreference`.)"""
    config = config or ScorerConfig()
    seconds = {"sample": 0.0, "features": 0.0, "score": 0.0, "semantic": 0.0, "pricing": 0.0}
    semantic = _SemanticCache(model)
    footprints = [ConfigurationFootprints(o.cloud_O) for o in objects]
    locations = [AreaLocations(a, config.location_spacing_m, config.seed) for a in areas]
    parallel = (workers > 1 or bool(scheduler)) and len(objects) > 1
    runner = TaskRunner(workers, scheduler) if parallel else None
    scoring = _Scoring(objects, areas, locations, footprints, model, config, semantic, seconds)
    try:
        # The clouds' semantic features once, here (a cloud per task), for every task, and from
        # them every pair's preference (pricing and piles need them before any pair is scored).
        start = time.perf_counter()
        _SemanticOfClouds(model, areas, objects, semantic, runner)
        scoring.preferences = _PairPreferences(model, objects, areas, semantic)
        seconds["semantic"] += time.perf_counter() - start
        # A bound of every candidate's weight per pair: its log psi_p plus the stability's, 0
        # for a calibrated log-potential (log sigma(.) <= 0); none for raw decision values.
        calibrated = getattr(model, "stability_calibration", None) is not None
        bound = scoring.preferences if pricing and calibrated else None
        todo = np.ones((len(objects), len(areas)), dtype=bool)
        if bound is not None:
            todo = bound >= bound.max(axis=1, keepdims=True, initial=-np.inf) - INITIAL_PAIR_MARGIN
        while True:
            scoring.Direct(todo, progress, runner, workers, scheduled=bool(scheduler))
            problem = scoring.Problem(progress)
            if bound is None or scoring.scored.all():
                break
            start = time.perf_counter()
            prices = PriceObjects(problem, pricing)
            seconds["pricing"] += time.perf_counter() - start
            todo = ~scoring.scored & (bound > prices.threshold[:, None] + PRICE_TOLERANCE)
            _LOG.info(
                "pair pricing: %d of %d pairs scored, %d more can matter",
                scoring.scored.sum(),
                scoring.scored.size,
                todo.sum(),
            )
            if not todo.any():
                break
    finally:
        if runner is not None:
            runner.close()
    ranked = RankedPlacements(
        problem=problem,
        X_WO_direct=scoring.direct["X_WO"],
        X_BO_stacked=scoring.stacked["X_WO"],
        X_OM={o.name: o.X_OM for o in objects},
    )
    return ScoringResult(
        ranked,
        seconds,
        scoring.num_scored,
        pairs_scored=int(scoring.scored.sum()),
        pricing_rounds=scoring.rounds,
    )


# Pricing (ScorePlacements): the first pairs scored are each object's within this much (log-
# potential) of its best semantic log-potential; and a pair must beat its object's threshold by
# more than PRICE_TOLERANCE (the LP's accuracy) to be scored.
INITIAL_PAIR_MARGIN = 1.0
PRICE_TOLERANCE = 1e-6


def _PairPreferences(model, objects, areas, semantic: _SemanticCache) -> np.ndarray:
    """(n_objects, n_areas): each (object, area) pair's log psi_p (0 without a semantic
    model)."""
    table = np.zeros((len(objects), len(areas)))
    for k, obj in enumerate(objects):
        for r, area in enumerate(areas):
            f_p = semantic.Pair(obj, _AreaKey(area), area.cloud_W, area.is_area)
            table[k, r] = SemanticPotential(model, f_p)
    return table


class _Scoring:
    """The candidates of ScorePlacements as its pricing rounds score more pairs: the direct rows
    of each scored (object, area) pair, and the stacked candidates made from them (their
    scored jobs kept from round to round)."""

    def __init__(self, objects, areas, locations, footprints, model, config, semantic, seconds):
        self.objects, self.areas, self.locations = objects, areas, locations
        self.footprints, self.model = footprints, model
        # A lone object has no pile to carry.
        self.config = config if len(objects) > 1 else dataclasses.replace(config, stacking=False)
        self.semantic, self.seconds = semantic, seconds
        self.scored = np.zeros((len(objects), len(areas)), dtype=bool)
        self.num_scored = 0
        self.rounds = 0
        self._rows: list[dict] = []
        self._stack_jobs: dict = {}
        self.preferences: np.ndarray | None = None  # (n_objects, n_areas) log psi_p
        self.direct: dict = {}
        self.stacked: dict = {}

    def Direct(self, todo: np.ndarray, progress, runner, workers, scheduled) -> None:
        """Scores the pairs `todo` (bool (n_objects, n_areas)) not scored yet."""
        todo = todo & ~self.scored
        self.rounds += 1
        rows, n = _ScoreDirectInParallel(
            self.objects,
            self.areas,
            self.locations,
            self.model,
            self.config,
            self.semantic,
            self.seconds,
            progress,
            runner,
            workers,
            scheduled=scheduled,
            pairs=todo,
        )
        self.scored |= todo
        self.num_scored += n
        self._rows += rows
        # The same order however the pairs were dealt out: by object, then area.
        self._rows.sort(key=lambda row: (int(row["object"][0]), int(row["area"][0])))

    def Problem(self, progress) -> PlacementProblem:
        """The placement problem of the pairs scored so far, with the stacked candidates."""
        objects, config = self.objects, self.config
        direct = ConcatenateRows(
            self._rows, ("object", "configuration", "area", "location"), ("carries_pile",)
        )
        pile_areas = PileAreas(direct)
        direct["carries_pile"] = direct["carries_pile"] & OnPileArea(direct, pile_areas)
        stacked = {}
        if config.stacking and len(objects) > 1:
            kind = getattr(self.model, "stability_feature_kind", "single")
            stacked, stack_seconds, stack_scored = ScoreStacks(
                objects,
                self.footprints,
                direct,
                pile_areas,
                self.model,
                self.semantic,
                kind,
                config,
                progress,
                jobs_done=self._stack_jobs,
                preferences=self.preferences,
            )
            self.num_scored += stack_scored
            _AddSeconds(self.seconds, stack_seconds)
        stacked = stacked or ConcatenateRows(
            [], ("object", "configuration", "base", "base_config"), ("carries_pile",)
        )
        self.direct, self.stacked = direct, stacked
        return PlacementProblem(
            objects=tuple(
                PlacementObject(o.name, self.footprints[i]) for i, o in enumerate(objects)
            ),
            areas=tuple(
                PlacingArea(a.name, tuple(map(tuple, self.locations[r])))
                for r, a in enumerate(self.areas)
            ),
            direct=DirectCandidates(
                object_index=direct["object"],
                configuration=direct["configuration"],
                area_index=direct["area"],
                location=direct["location"],
                stability=direct["stability"],
                preference=direct["preference"],
                carries_pile=direct["carries_pile"],
            ),
            stacked=StackedCandidates(
                object_index=stacked["object"],
                configuration=stacked["configuration"],
                base_object=stacked["base"],
                base_configuration=stacked["base_config"],
                location=stacked["location"],
                stability=stacked["stability"],
                preference=stacked["preference"],
                carries_pile=stacked["carries_pile"],
            ),
        )


def _CloudFeatures(model, key: str, cloud: Cloud) -> np.ndarray:
    """The semantic features of one cloud (a task of `_SemanticOfClouds`)."""
    return _SemanticExtractor(model).CloudFeatures(cloud, key)


def _SemanticOfClouds(
    model, areas, objects, semantic: _SemanticCache, runner: TaskRunner | None
) -> None:
    """The semantic features of each area's cloud and of each object's into `semantic`'s cache:
    in this process, or a cloud per task on `runner`'s workers (largest first)."""
    if _SemanticExtractor(model) is None:
        return
    clouds = [(_AreaKey(a), a.cloud_W) for a in areas]
    clouds += [(_ObjectKey(o), o.cloud_O) for o in objects]
    clouds = [(key, cloud) for key, cloud in clouds if key not in semantic.cache]
    if runner is None or len(clouds) < 2:
        for key, cloud in clouds:
            semantic.cache[key] = _CloudFeatures(model, key, cloud)
        return
    order = sorted(range(len(clouds)), key=lambda c: -len(clouds[c][1]))
    tasks = [(model, *clouds[c]) for c in order]
    for k, features in runner.map(_CloudFeatures, tasks):
        semantic.cache[clouds[order[k]][0]] = features


def _ScoreDirectInParallel(
    objects,
    areas,
    locations,
    model,
    config,
    semantic,
    seconds,
    progress,
    runner,
    workers,
    scheduled=False,
    pairs: np.ndarray | None = None,
) -> tuple[list[dict], int]:
    """`_ScoreDirect` of all objects on the areas of `pairs` (bool (n_objects, n_areas); None:
    every pair): in this process (no `runner`), or a share of the objects per task on `runner`
    (TaskRunner of `workers` local processes or of a dask scheduler). Adds each task's seconds
    to `seconds`."""
    if pairs is None:
        pairs = np.ones((len(objects), len(areas)), dtype=bool)
    indices = [i for i in range(len(objects)) if pairs[i].any()]
    if runner is None or len(indices) < 2:
        rows, task_seconds, n = _ScoreDirect(
            [objects[i] for i in indices],
            indices,
            areas,
            locations,
            model,
            config,
            semantic.cache,
            progress,
            [np.flatnonzero(pairs[i]) for i in indices],
        )
        _AddSeconds(seconds, task_seconds)
        return rows, n
    # Local workers: one task each (a task builds the areas' surfaces, outlines and bucketed
    # copies anew, so more tasks cost more), the objects dealt out by decreasing work (points
    # times pairs) so that the shares even out. A dask cluster of unknown size: several tasks a
    # worker.
    n_tasks = min(len(indices), workers if not scheduled else 4 * max(workers, 2))
    order = sorted(indices, key=lambda i: -len(objects[i].cloud_O) * int(pairs[i].sum()))
    shares = [order[k::n_tasks] for k in range(n_tasks)]
    results: dict[int, tuple] = {}
    tasks = [
        (
            [objects[i] for i in share],
            share,
            areas,
            locations,
            model,
            config,
            semantic.cache,
            False,
            [np.flatnonzero(pairs[i]) for i in share],
        )
        for share in shares
    ]
    # Each local worker's compiled kernels get their share of the cores, not all of them: two
    # workers on two cores would otherwise run four kernel threads and go no faster than one.
    threads = max(1, (os.cpu_count() or 1) // max(workers, 1))
    tasks = [(threads, *task) for task in tasks]
    bar = tqdm(total=len(indices), desc="scoring on areas", disable=not progress, unit="obj")
    for k, result in runner.map(_ScoreDirectTask, tasks):
        results[k] = result
        bar.update(len(shares[k]))
    bar.close()
    rows, n = [], 0
    for k in range(n_tasks):
        task_rows, task_seconds, task_n = results[k]
        rows += task_rows
        n += task_n
        _AddSeconds(seconds, task_seconds)
    return rows, n


def _ScoreDirectTask(threads: int, *arguments):
    """`_ScoreDirect(*arguments)` with the compiled kernels on `threads` threads (a worker's
    share of the machine's cores)."""
    previous = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        return _ScoreDirect(*arguments)
    finally:
        numba.set_num_threads(previous)


def _AddSeconds(seconds: dict[str, float], more: Mapping[str, float]) -> None:
    for key, value in more.items():
        seconds[key] = seconds.get(key, 0.0) + value


def _ScoreDirect(
    objects: Sequence[ObjectCloud],
    indices: Sequence[int],
    areas: Sequence[AreaCloud],
    locations: Sequence[np.ndarray],
    model,
    config: ScorerConfig,
    semantic_cache: dict,
    progress: bool = False,
    area_lists: Sequence[Sequence[int]] | None = None,
) -> tuple[list[dict], dict[str, float], int]:
    """The kept direct candidates of `objects` (numbered `indices` in the problem) on every
    area (object k on the areas `area_lists[k]` only, when given), as rows for
    `ConcatenateRows`, with the seconds of each step and how many candidates were scored.
    `semantic_cache` holds the clouds' semantic features computed so far."""
    seconds = {"sample": 0.0, "features": 0.0, "score": 0.0, "semantic": 0.0}
    params = StabilityParams.ForKind(getattr(model, "stability_feature_kind", "single"))
    semantic = _SemanticCache(model, semantic_cache)
    if area_lists is None:
        area_lists = [range(len(areas)) for _ in objects]
    # Computed once per area (that some pair needs) and per object, shared by all their pairs.
    surfaces, outlines, settle = {}, {}, {}
    for r in sorted({int(r) for areas_k in area_lists for r in areas_k}):
        surfaces[r] = BaseSurface.Make(areas[r].cloud_W)
        outlines[r] = AreaOutline.Of(areas[r].cloud_W)
        settle[r] = SettleSurface(areas[r].settle_W) if areas[r].settle_W is not None else None
    area_caches: list[dict] = [{} for _ in areas]
    grids = [GridIndices(loc, config.location_spacing_m) for loc in locations]
    rows: list[dict] = []
    num_scored = 0
    start = time.perf_counter()
    distinct = [_DistinctConfigurations(o, config) for o in objects]
    seconds["sample"] += time.perf_counter() - start
    object_caches: list[dict] = [{} for _ in objects]
    pairs = [(k, int(r)) for k in range(len(objects)) for r in area_lists[k]]
    for k, r in tqdm(pairs, desc="scoring on areas", disable=not progress, unit="pair"):
        obj, area, i = objects[k], areas[r], indices[k]
        start = time.perf_counter()
        sampled = SampleDirect(
            obj,
            area,
            locations[r],
            spacing_m=config.location_spacing_m,
            seed=config.seed,
            configurations=distinct[k],
            hanging=config.hanging,
            surface=surfaces[r],
            outline=outlines[r],
        )
        seconds["sample"] += time.perf_counter() - start
        if sampled is None:
            continue
        sampled = _InWorkspace(sampled, config)
        if sampled is None:
            continue
        start = time.perf_counter()
        f_p = semantic.Pair(obj, _AreaKey(area), area.cloud_W, area.is_area)
        seconds["semantic"] += time.perf_counter() - start
        computer = StabilityFeatureComputer(
            obj.solid_O, area.cloud_W, params, object_caches[k], area_caches[r]
        )
        scored, s = CoarseToFine(
            grids[r],
            sampled.location,
            sampled.candidates.configuration,
            _Scores(model, computer, sampled.candidates.X_WO, seconds),
            config.location_search,
        )
        start = time.perf_counter()
        p = SemanticPotential(model, f_p)
        seconds["score"] += time.perf_counter() - start
        c = sampled.candidates.select(scored)
        location = sampled.location[scored]
        num_scored += len(c)
        keep = np.argsort(-s, kind="stable")[: config.keep_per_pair]
        X_WO = c.X_WO[keep]
        if settle[r] is not None or obj.settle_O is not None:
            # The best SETTLED_PER_PAIR (those a plan or a ranking uses); the rest as lowered.
            start = time.perf_counter()
            best = slice(0, SETTLED_PER_PAIR)
            X_WO[best] = _Settled(obj, area, settle[r], X_WO[best])
            seconds["sample"] += time.perf_counter() - start
        if config.stacking:
            start = time.perf_counter()
            if "pile_probe" not in object_caches[k]:
                object_caches[k]["pile_probe"] = ProbePoints(obj.solid_O.xyz)
            carries = CarriesPile(object_caches[k]["pile_probe"], X_WO, surfaces[r])
            seconds["sample"] += time.perf_counter() - start
        else:  # No piles are scored: nothing will rest on these placements.
            carries = np.zeros(len(keep), dtype=bool)
        rows.append(
            {
                "object": np.full(len(keep), i),
                "configuration": c.configuration[keep],
                "area": np.full(len(keep), r),
                "location": location[keep],
                "stability": s[keep],
                "preference": np.full(len(keep), p),
                "X_WO": X_WO,
                "carries_pile": carries,
            }
        )
    return rows, seconds, num_scored


def _Settled(obj: ObjectCloud, area: AreaCloud, surface, X_WO: np.ndarray) -> np.ndarray:
    """The kept poses settled onto the area, both clouds without their depth noise (perceived
    ones; exact ones as they are): the candidates were lowered and scored on the clouds as
    seen, whose noise's extremes hold an object a few millimetres up."""
    points = obj.settle_O if obj.settle_O is not None else obj.solid_O.xyz
    surface = surface if surface is not None else SettleSurface(area.cloud_W)
    return SettlePoses(points, X_WO, surface, max_shift_m=SETTLE_MAX_SHIFT_M)


def _DistinctConfigurations(obj: ObjectCloud, config: ScorerConfig) -> list[int]:
    """The configurations of `config` to score for `obj`: one of each symmetric set."""
    if config.symmetry_tolerance_m <= 0:
        return CheckedConfigurations(config.configurations)
    return DistinctConfigurations(obj.cloud_O, config.configurations, config.symmetry_tolerance_m)


def _InWorkspace(sampled: DirectCandidateSet, config: ScorerConfig) -> DirectCandidateSet | None:
    """The candidates within the robot's workspace (all without one); None if none is."""
    if config.workspace_centre_W is None or config.workspace_radius_m is None:
        return sampled
    p = sampled.candidates.X_WO[:, :3, 3] + [0.0, 0.0, config.workspace_lift_m]
    keep = np.flatnonzero(
        np.linalg.norm(p - np.asarray(config.workspace_centre_W), axis=1)
        <= config.workspace_radius_m
    )
    if not len(keep):
        return None
    return DirectCandidateSet(sampled.candidates.select(keep), sampled.location[keep])


def TopPlacements(ranked: RankedPlacements, object_name: str, n: int = 5) -> list[dict]:
    """The `n` best direct placements of one object over all areas, best first: dicts with
    object, base, rank, score (total log-potential), stability, semantic, translation and
    quaternion_wxyz of the object's model frame in W, and configuration."""
    problem = ranked.problem
    i = problem.object_names.index(object_name)
    rows = np.flatnonzero(problem.direct.object_index == i)
    weight = problem.direct.weight[rows]
    order = rows[np.argsort(-weight, kind="stable")][:n]
    out = []
    for rank, c in enumerate(order, start=1):
        X_WM = ranked.ModelPose(object_name, ranked.X_WO_direct[c])
        q = RotationMatrix(X_WM[:3, :3]).ToQuaternion()
        out.append(
            {
                "object": object_name,
                "base": problem.areas[problem.direct.area_index[c]].name,
                "rank": rank,
                "score": float(problem.direct.weight[c]),
                "stability": float(problem.direct.stability[c]),
                "semantic": float(problem.direct.preference[c]),
                "configuration": int(problem.direct.configuration[c]),
                "translation": [float(v) for v in X_WM[:3, 3]],
                "quaternion_wxyz": [float(q.w()), float(q.x()), float(q.y()), float(q.z())],
            }
        )
    return out


@dataclass
class ScoringReport:
    """What one scoring did: the seconds each step took, candidates scored, and (known-model
    mode) each object's registration to its model (perception.known_models)."""

    seconds: dict[str, float] = field(default_factory=dict)
    num_scored: int = 0
    registrations: dict = field(default_factory=dict)


class PlacementScorer(ConfigInContext, LeafSystem):
    """Scores candidate placements of perceived objects on perceived areas (Sec. V, VII).

    Input ports:
      `object_clouds` (abstract PerceivedScene): segments; those of kind "object" are placed.
      `area_clouds` (abstract PerceivedScene): segments; those of kind "area" are placing areas.
      (Both may be connected to the same perception output.)
    Output ports:
      `ranked_placements` (abstract RankedPlacements): the placement problem with every
      candidate's pose and log-potentials (stability, semantic; the total is their sum), for
      the PlacementPlanner.
      `scoring_report` (abstract ScoringReport): seconds per step, candidates scored, the
      known-model registrations.
    Both come from one cache entry whose prerequisites are the two input ports and the
    parameters: scoring runs once per change of the clouds or of the configuration.

    Parameter: the ScorerConfig (abstract; `SetConfig` / `SetSeed` change it in a Context), so
    that two Contexts of one diagram score with their own seeds and never share a result.

    Constructor: the learnt `model` (drake_place.learning.PlacementModel), the default
    ScorerConfig, optionally `X_WM_start` (object name -> 4x4 pose of its model frame now), so
    that planned poses are reported for the model frames rather than the clouds' centroid
    frames, and `voxel_m`, a voxel (m) object clouds are down-sampled to first (the training
    clouds' density, 5 mm, bounds the scoring time). With `known_models`
    (perception.known_models.KnownModels) the paper's known-model mode: objects registered to
    their models and replaced by them, areas by theirs (`known_config`: a KnownModelConfig),
    hanging placements sampled too.
    """

    def __init__(
        self,
        model,
        config: ScorerConfig | None = None,
        X_WM_start: Mapping[str, np.ndarray] | None = None,
        voxel_m: float | None = None,
        known_models=None,
        known_config=None,
    ):
        super().__init__()

        # Read-only after construction: the model, the known models and the start poses.
        self._voxel_m = voxel_m
        self._known = known_models
        self._known_config = known_config
        self._model = model
        self._X_WM_start = {k: np.asarray(v) for k, v in (X_WM_start or {}).items()}
        self._DeclareConfig(config or ScorerConfig())
        self._objects_port = self.DeclareAbstractInputPort(
            name="object_clouds", model_value=AbstractValue.Make(PerceivedScene())
        )
        self._areas_port = self.DeclareAbstractInputPort(
            name="area_clouds", model_value=AbstractValue.Make(PerceivedScene())
        )
        self._scoring = self.DeclareCacheEntry(
            description="scoring",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make(ScoringResult(RankedPlacements())).Clone,
                calc=self._CalcScoring,
            ),
            prerequisites_of_calc={
                self._objects_port.ticket(),
                self._areas_port.ticket(),
                self.all_parameters_ticket(),
            },
        )
        ticket = {self._scoring.ticket()}
        self.DeclareAbstractOutputPort(
            name="ranked_placements",
            alloc=lambda: AbstractValue.Make(RankedPlacements()),
            calc=lambda context, out: out.set_value(self._scoring.Eval(context).ranked),
            prerequisites_of_calc=ticket,
        )
        self.DeclareAbstractOutputPort(
            name="scoring_report",
            alloc=lambda: AbstractValue.Make(ScoringReport()),
            calc=lambda context, out: out.set_value(self._Report(context)),
            prerequisites_of_calc=ticket,
        )

    def _Report(self, context) -> ScoringReport:
        result = self._scoring.Eval(context)
        return ScoringReport(dict(result.seconds), result.num_scored, dict(result.registrations))

    def _CalcScoring(self, context, value) -> None:
        object_segments = self._objects_port.Eval(context).segments
        area_segments = self._areas_port.Eval(context).segments
        config = self.GetConfig(context)
        registrations = {}
        if self._known is not None:
            objects, areas, registrations = KnownClouds(
                {s.name: s.cloud for s in object_segments if s.kind == OBJECT},
                [s.name for s in area_segments if s.kind == AREA],
                self._known,
                self._known_config,
            )
            config = dataclasses.replace(config, hanging=True)
        else:
            objects = [
                ObjectCloud.FromWorldCloud(
                    s.name,
                    VoxelDownsample(s.cloud, self._voxel_m) if self._voxel_m else s.cloud,
                    self._X_WM_start.get(s.name),
                )
                for s in object_segments
                if s.kind == OBJECT
            ]
            areas = [AreaCloud.Perceived(s.name, s.cloud) for s in area_segments if s.kind == AREA]
        if not objects:
            value.set_value(ScoringResult(RankedPlacements(), registrations=registrations))
            return
        result = ScorePlacements(objects, areas, self._model, config)
        value.set_value(dataclasses.replace(result, registrations=registrations))
