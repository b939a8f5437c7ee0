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
from optimization.placement_problem import (
    DirectCandidates,
    PlacementObject,
    PlacementProblem,
    PlacingArea,
    StackedCandidates,
)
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
    # Piles: sample objects on other objects.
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
            self._features(f"object '{obj.name}'", obj.cloud_O),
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
) -> ScoringResult:
    """Samples and scores the candidates of every object on every area (and on every other
    object when `config.stacking`), returning them as the placement program's input.

    `model` gives `StabilityLogPotential(F (n, D)) -> (n,)`, `SemanticLogPotential(F (n, 801))
    -> (n,)`, its semantic feature extractor (`semantic_params.Extractor(vocabulary)`, or
    `SemanticExtractor()`) and `stability_feature_kind` (drake_place.learning's PlacementModel).
    Objects that land on no area keep no direct candidate (the program then
    names them as unplaceable). With `workers` > 1 (local processes) or a dask `scheduler`
    (tcp://HOST:PORT), the objects' candidates on the areas are scored in parallel, a share of
    the objects per task; the result is the same as in one process."""
    config = config or ScorerConfig()
    seconds = {"sample": 0.0, "features": 0.0, "score": 0.0, "semantic": 0.0}
    kind = getattr(model, "stability_feature_kind", "single")
    semantic = _SemanticCache(model)
    footprints = [ConfigurationFootprints(o.cloud_O) for o in objects]
    locations = [AreaLocations(a, config.location_spacing_m, config.seed) for a in areas]
    parallel = (workers > 1 or bool(scheduler)) and len(objects) > 1
    runner = TaskRunner(workers, scheduler) if parallel else None
    try:
        # The areas' semantic features once, here (an area per task), for every task.
        start = time.perf_counter()
        _SemanticOfAreas(model, areas, semantic, runner)
        seconds["semantic"] += time.perf_counter() - start
        direct_rows, num_scored = _ScoreDirectInParallel(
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
            scheduled=bool(scheduler),
        )
    finally:
        if runner is not None:
            runner.close()
    direct = ConcatenateRows(
        direct_rows, ("object", "configuration", "area", "location"), ("carries_pile",)
    )
    pile_areas = PileAreas(direct)
    direct["carries_pile"] = direct["carries_pile"] & OnPileArea(direct, pile_areas)
    stacked = {}
    if config.stacking and len(objects) > 1:
        stacked, stack_seconds, stack_scored = ScoreStacks(
            objects, footprints, direct, pile_areas, model, semantic, kind, config, progress
        )
        num_scored += stack_scored
        for key, value in stack_seconds.items():
            seconds[key] += value
    stacked = stacked or ConcatenateRows(
        [], ("object", "configuration", "base", "base_config"), ("carries_pile",)
    )
    problem = PlacementProblem(
        objects=tuple(PlacementObject(o.name, footprints[i]) for i, o in enumerate(objects)),
        areas=tuple(
            PlacingArea(a.name, tuple(map(tuple, locations[r]))) for r, a in enumerate(areas)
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
    ranked = RankedPlacements(
        problem=problem,
        X_WO_direct=direct["X_WO"],
        X_BO_stacked=stacked["X_WO"],
        X_OM={o.name: o.X_OM for o in objects},
    )
    return ScoringResult(ranked, seconds, num_scored)


def _AreaFeatures(model, area: AreaCloud) -> np.ndarray:
    """The semantic features of an area's cloud (a task of `_SemanticOfAreas`)."""
    return _SemanticExtractor(model).CloudFeatures(area.cloud_W, _AreaKey(area))


def _SemanticOfAreas(model, areas, semantic: _SemanticCache, runner: TaskRunner | None) -> None:
    """Each area's semantic features into `semantic`'s cache: in this process, or an area per
    task on `runner`'s workers (largest first)."""
    if runner is None or _SemanticExtractor(model) is None or len(areas) < 2:
        for area in areas:
            semantic.Area(area)
        return
    order = sorted(range(len(areas)), key=lambda r: -len(areas[r].cloud_W))
    for k, features in runner.map(_AreaFeatures, [(model, areas[r]) for r in order]):
        semantic.cache[_AreaKey(areas[order[k]])] = features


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
) -> tuple[list[dict], int]:
    """`_ScoreDirect` of all objects: in this process (no `runner`), or a share of the objects
    per task on `runner` (TaskRunner of `workers` local processes or of a dask scheduler). Adds
    each task's seconds to `seconds`."""
    indices = list(range(len(objects)))
    if runner is None:
        rows, task_seconds, n = _ScoreDirect(
            objects, indices, areas, locations, model, config, semantic.cache, progress
        )
        _AddSeconds(seconds, task_seconds)
        return rows, n
    # Local workers: one task each (a task builds the areas' surfaces, outlines and bucketed
    # copies anew, so more tasks cost more), the objects dealt out largest first so that the
    # shares even out. A dask cluster of unknown size: several tasks a worker.
    n_tasks = min(len(objects), workers if not scheduled else 4 * max(workers, 2))
    order = sorted(indices, key=lambda i: -len(objects[i].cloud_O))
    shares = [order[k::n_tasks] for k in range(n_tasks)]
    results: dict[int, tuple] = {}
    tasks = [
        ([objects[i] for i in share], share, areas, locations, model, config, semantic.cache)
        for share in shares
    ]
    # Each local worker's compiled kernels get their share of the cores, not all of them: two
    # workers on two cores would otherwise run four kernel threads and go no faster than one.
    threads = max(1, (os.cpu_count() or 1) // max(workers, 1))
    tasks = [(threads, *task) for task in tasks]
    bar = tqdm(total=len(objects), desc="scoring on areas", disable=not progress, unit="obj")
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
    # The same order as in one process: by object, then area.
    rows.sort(key=lambda row: (int(row["object"][0]), int(row["area"][0])))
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
) -> tuple[list[dict], dict[str, float], int]:
    """The kept direct candidates of `objects` (numbered `indices` in the problem) on every
    area, as rows for `_concatenate`, with the seconds of each step and how many candidates
    were scored. `semantic_cache` holds the clouds' semantic features computed so far."""
    seconds = {"sample": 0.0, "features": 0.0, "score": 0.0, "semantic": 0.0}
    params = StabilityParams.ForKind(getattr(model, "stability_feature_kind", "single"))
    semantic = _SemanticCache(model, semantic_cache)
    # Computed once per area and per object, shared by all their pairs.
    surfaces = [BaseSurface.Make(a.cloud_W) for a in areas]
    outlines = [AreaOutline.Of(a.cloud_W) for a in areas]
    settle = [SettleSurface(a.settle_W) if a.settle_W is not None else None for a in areas]
    area_caches: list[dict] = [{} for _ in areas]
    grids = [GridIndices(loc, config.location_spacing_m) for loc in locations]
    rows: list[dict] = []
    num_scored = 0
    start = time.perf_counter()
    distinct = [_DistinctConfigurations(o, config) for o in objects]
    seconds["sample"] += time.perf_counter() - start
    object_caches: list[dict] = [{} for _ in objects]
    pairs = [(k, r) for k in range(len(objects)) for r in range(len(areas))]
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
        start = time.perf_counter()
        if "pile_probe" not in object_caches[k]:
            object_caches[k]["pile_probe"] = ProbePoints(obj.solid_O.xyz)
        carries = CarriesPile(object_caches[k]["pile_probe"], X_WO, surfaces[r])
        seconds["sample"] += time.perf_counter() - start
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
