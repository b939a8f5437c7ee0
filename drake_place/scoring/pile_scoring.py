"""Piles: which objects may carry others, where a pile stands, and the scored candidates of
each object on the closest larger objects (the paper's stacking, Sec. VIII).

An object's piles stand on its *pile area*, the area of its best direct candidate that can
carry a pile (`candidates.pile_support`); only its candidates there may carry one
(`OnPileArea`), and an object on a pile gets the preference of that area (`PilePreference`).
"""

import time

import numpy as np
from tqdm import tqdm

from drake_place.candidates.pile_support import CarriesPile, ProbePoints
from drake_place.candidates.sampling import BaseSurface, CubeRotations
from drake_place.features.stability_features import ComputeStabilityFeatures
from drake_place.scoring.potentials import ConcatenateRows, StabilityPotential
from drake_place.scoring.scene_candidates import (
    AreaCloud,
    AreaLocations,
    AreaOutline,
    SampleDirect,
    StackBaseCloud,
)


def BestConfigurations(direct: dict, i: int, count: int) -> list[int]:
    """Object i's `count` configurations with the best total on any area."""
    rows = np.flatnonzero(direct["object"] == i)
    if not len(rows):
        return []
    total = direct["stability"][rows] + direct["preference"][rows]
    best: dict[int, float] = {}
    for j, w in zip(direct["configuration"][rows], total, strict=True):
        best[int(j)] = max(best.get(int(j), -np.inf), float(w))
    return sorted(best, key=lambda j: -best[j])[:count]


def PileAreas(direct: dict) -> dict[int, int]:
    """The area each object's piles stand on: that of its best direct candidate that can carry
    a pile (all of them when `carries_pile` is absent), per object that has one."""
    carries = direct.get("carries_pile")
    carries = np.ones(len(direct["object"]), dtype=bool) if carries is None else carries
    total = direct["stability"] + direct["preference"]
    out: dict[int, int] = {}
    rows = np.flatnonzero(carries)
    for r in np.unique(direct["object"][rows]):
        of_r = rows[direct["object"][rows] == r]
        out[int(r)] = int(direct["area"][of_r[int(np.argmax(total[of_r]))]])
    return out


def OnPileArea(direct: dict, pile_areas: dict[int, int] | None = None) -> np.ndarray:
    """(n,) whether each direct candidate is on its object's pile area (`pile_areas`, by
    default `PileAreas(direct)`): a pile is scored as standing there (`PilePreference`), so
    only those placements may carry one."""
    areas = PileAreas(direct) if pile_areas is None else pile_areas
    pile_area = np.array([areas.get(int(r), -1) for r in direct["object"]], dtype=np.int64)
    return direct["area"] == pile_area


def PilePreference(
    direct: dict,
    i: int,
    r: int,
    pile_areas: dict[int, int] | None = None,
    preferences: np.ndarray | None = None,
) -> float:
    """log psi_p of object i on a pile whose base is object r: that of i on r's pile area
    (`pile_areas`, by default `PileAreas(direct)`; only r's placements there carry piles), or
    i's worst over its areas when r has no pile area. `preferences` (n_objects, n_areas), when
    given, holds every pair's log psi_p, scored or not; without it they are read from the
    direct candidates (i's worst over the areas it has candidates on when it has none on the
    pile area, and 0 when it has no direct candidate)."""
    area = (PileAreas(direct) if pile_areas is None else pile_areas).get(r)
    if preferences is not None:
        return float(preferences[i, area] if area is not None else preferences[i].min())
    rows_i = np.flatnonzero(direct["object"] == i)
    if not len(rows_i):
        return 0.0
    if area is not None:
        there = rows_i[direct["area"][rows_i] == area]
        if len(there):
            return float(direct["preference"][there[0]])
    return float(direct["preference"][rows_i].min())


def ScoreStacks(
    objects,
    footprints,
    direct,
    pile_areas,
    model,
    semantic,
    kind,
    config,
    progress,
    jobs_done: dict | None = None,
    preferences: np.ndarray | None = None,
):
    """Stacked candidates: each object on the closest larger objects' stackable configurations,
    one candidate (the best location) per (object, configuration, base, base configuration);
    `pile_areas` is `PileAreas(direct)`. `jobs_done` (a dict the caller keeps) holds the
    candidates of each (object, its configurations, base, base configuration) scored before,
    which are then not scored again (only their preference, which depends on `direct`).
    `preferences`: every (object, area) pair's log psi_p (see PilePreference)."""
    jobs_done = {} if jobs_done is None else jobs_done
    seconds = {"sample": 0.0, "features": 0.0, "score": 0.0, "semantic": 0.0}
    area_of = [[c.projected_area_m2 for c in f] for f in footprints]
    bases_of: list[list[tuple[int, int]]] = []
    for r in range(len(objects)):
        best = BestConfigurations(direct, r, 24)
        carrying = set(direct["configuration"][(direct["object"] == r) & direct["carries_pile"]])
        stackable = [t for t in best if footprints[r][t].supports_stacking and t in carrying]
        bases_of.append([(r, t) for t in stackable[: config.stack_base_configurations]])
    jobs = []
    for i in range(len(objects)):
        tops = BestConfigurations(direct, i, config.stack_top_configurations)
        if not tops:
            continue
        smallest_top = min(area_of[i][j] for j in tops)
        larger = [
            (area_of[r][t], r, t)
            for r in range(len(objects))
            if r != i
            for r_, t in bases_of[r]
            if area_of[r][t] > smallest_top
        ]
        larger.sort()
        chosen_bases: list[int] = []
        for _, r, t in larger:
            if r not in chosen_bases:
                if len(chosen_bases) == config.stack_bases_per_object:
                    break
                chosen_bases.append(r)
            jobs.append((i, tops, r, t))
    rows: list[dict] = []
    num_scored = 0
    probes = {}
    for i, tops, r, t in tqdm(jobs, desc="scoring piles", disable=not progress, unit="pair"):
        tops = [j for j in tops if area_of[r][t] > area_of[i][j]]
        key = (i, tuple(tops), r, t)
        if key not in jobs_done:
            if i not in probes:
                probes[i] = ProbePoints(objects[i].solid_O.xyz)
            jobs_done[key] = _StackJob(
                objects[i], objects[r], tops, t, probes[i], kind, model, config, seconds
            )
            num_scored += jobs_done[key][1]
        # The semantic model was learnt on areas as bases only (the paper's semantic dataset):
        # an object on a pile is preferred as on the area the pile stands on, its base's pile
        # area (PilePreference; a pile free of preference would make any pile a way round
        # every semantic penalty: books on hangers in a closet).
        start = time.perf_counter()
        p = PilePreference(direct, i, r, pile_areas, preferences)
        seconds["score"] += time.perf_counter() - start
        for row in jobs_done[key][0]:
            rows.append(
                row | {"object": np.array([i]), "base": np.array([r]), "preference": np.array([p])}
            )
    keys = ("object", "configuration", "base", "base_config")
    return (
        ConcatenateRows(rows, keys, ("carries_pile",)) if rows else {},
        seconds,
        num_scored,
    )


def _StackJob(obj, base, tops, t, probe, kind, model, config, seconds) -> tuple[list[dict], int]:
    """The best candidate per configuration of `tops` of `obj` on `base` in configuration t,
    as rows (without object, base and preference), and how many candidates were scored."""
    start = time.perf_counter()
    base_cloud = StackBaseCloud(base, t)
    # Locations on the base's top: grid cells well inside its footprint (a cell centre at
    # the rim would put the object's centre beyond the base's edge).
    locations = AreaLocations(AreaCloud(base.name, base_cloud), config.stack_spacing_m, 0)
    lo = base_cloud.xyz[:, :2].min(axis=0) + 0.5 * config.stack_spacing_m
    hi = base_cloud.xyz[:, :2].max(axis=0) - 0.5 * config.stack_spacing_m
    inside = np.all((locations >= lo) & (locations <= hi), axis=1)
    locations = locations[inside] if inside.any() else base_cloud.xyz[:, :2].mean(0)[None]
    surface = BaseSurface.Make(base_cloud)
    sampled = SampleDirect(
        obj,
        AreaCloud(base.name, base_cloud, is_area=False),
        locations,
        spacing_m=config.stack_spacing_m,
        seed=config.seed,
        configurations=tops,
        surface=surface,
        outline=AreaOutline.Of(base_cloud),
    )
    seconds["sample"] += time.perf_counter() - start
    if sampled is None:
        return [], 0
    c = sampled.candidates
    start = time.perf_counter()
    F = ComputeStabilityFeatures(obj.solid_O, base_cloud, c.X_WO, kind=kind)
    seconds["features"] += time.perf_counter() - start
    start = time.perf_counter()
    s = StabilityPotential(model, F)
    seconds["score"] += time.perf_counter() - start
    # Sampled in the pile frame C (W's axes, O_base at the origin, the base rotated by
    # R_t); stored in the base's own frame B: X_BO = X_BC X_CO with X_CB = [R_t, 0].
    X_BC = np.eye(4)
    X_BC[:3, :3] = CubeRotations()[t].T
    X_BO = X_BC[None] @ c.X_WO
    rows = []
    for j in np.unique(c.configuration):
        in_j = np.flatnonzero(c.configuration == j)
        best = in_j[np.argmax(s[in_j])]
        rows.append(
            {
                "configuration": np.array([int(j)]),
                "base_config": np.array([t]),
                "location": np.array([int(sampled.location[best])]),
                "stability": s[[best]],
                "X_WO": X_BO[[best]],
                "carries_pile": CarriesPile(probe, c.X_WO[[best]], surface),
            }
        )
    return rows, len(c)
