"""Semantic features (801, Sec. VII-B) of a semantic dataset's (object, area) pairs.

A semantic dataset (`drake-place dataset build semantic`) stores grades only; the features come
from the clouds of its objects and areas, computed here:

- Clouds: the library model's surface (`SampleModelSurface` at the spec's `cloud_spacing_m`),
  coloured with the model's diffuse material colour (`ModelCloud`; every library model has one
  colour), seeded per asset name: SeedSequence([seed, crc32(name)]).
- Per cloud, what does not depend on the vocabulary (Zernike, colour, curvature, shape; the
  base height for areas) and the FPFH signatures of at most `MAX_SIGNATURES` of its points
  (drawn with the cloud's seed) are cached on disk, one npz per cloud under
  `DATASET/semantic_cache/<digest of the parameters>/`, so a rerun takes seconds.
- The bag-of-words vocabulary is learnt by k-means on the signatures of the TRAINING clouds
  only (`FitVocabulary(clouds, names)`, sampling as `FpfhVocabulary.fit` does, but 500 per
  cloud and one k-means start by default: ~60k signatures, ~10 s per vocabulary), and each
  cloud's word histogram is computed from its cached signatures (for clouds of more than
  `MAX_SIGNATURES` points, a random sample of them estimates the histogram).

Perceived views (`perceived_views` V > 0, issue 21): every object and area is also seen as a
scene's cameras see it (`perception.asset_views`: areas through their survey Kinect from V robot
positions, objects scanned V times, each with its own noise), and each pair gains V rows, view v
of the object on view v of the area, graded as the exact pair. Their parts are cached beside the
exact ones (`perceived/[vN/]NAME@viewV.npz`, N > 1 the views' version in `asset_views`) and
their signatures join the vocabulary's k-means. The perceived clouds are named `NAME@viewV` in
`SemanticClouds`.

For leave-one-out evaluation call `SemanticFeatures(dir, train_objects=[...])` (or
`train_areas=[...]` when areas are held out) per fold: only the vocabulary is refitted, on the
training clouds, from the cache. `SemanticFeatures` with both None fits it on every object and
area.
"""

from __future__ import annotations

import hashlib
import json
import os
import zlib
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from pydrake.geometry import Role
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import cKDTree
from sklearn.cluster import KMeans
from tqdm import tqdm

from drake_place.cloud import Cloud
from drake_place.features.semantic_features import (
    FPFH_SIZE,
    ColourHistogram,
    CurvatureHistogram,
    Fpfh,
    FpfhVocabulary,
    GroupSizes,
    OverallShape,
    SemanticFeatureExtractor,
    _Centred,
)
from drake_place.features.zernike import DEFAULT_ORDER, ZernikeDescriptor
from drake_place.labeling.dataset_build import AtomicSavez, CheckDataset, LoadDataset
from drake_place.perception.model_points import SampleModelSurface
from station.parsing import MakeParser

CACHE_VERSION = 2  # 2: grey points spread over the hues (ColourHistogram).
# Signatures kept per cloud for its word histogram and for the vocabulary.
MAX_SIGNATURES = 20000


@dataclass(frozen=True)
class SemanticParams:
    """How the semantic features are computed (stored in model files)."""

    n_words: int = 100  # Vocabulary size.
    normal_radius_m: float = 0.01  # FPFH normals' search radius.
    feature_radius_m: float = 0.025  # FPFH signatures' search radius.
    max_points_per_cloud: int = 500  # Signatures per training cloud fed to k-means.
    kmeans_inits: int = 1  # k-means restarts (a fold's vocabulary takes ~10 s, not minutes).
    zernike_order: int = DEFAULT_ORDER
    zernike_grid_size: int = 64
    curvature_neighbours: int = 20
    ground_z_m: float = 0.0  # Height of the ground in the areas' frame.

    def Extractor(self, vocabulary: FpfhVocabulary) -> SemanticFeatureExtractor:
        return SemanticFeatureExtractor(
            vocabulary,
            zernike_order=self.zernike_order,
            zernike_grid_size=self.zernike_grid_size,
            curvature_neighbours=self.curvature_neighbours,
            ground_z_m=self.ground_z_m,
        )

    def Vocabulary(self, random_state: int) -> FpfhVocabulary:
        """An unfitted vocabulary with these parameters."""
        return FpfhVocabulary(
            self.n_words,
            normal_radius_m=self.normal_radius_m,
            feature_radius_m=self.feature_radius_m,
            max_points_per_cloud=self.max_points_per_cloud,
            random_state=random_state,
        )


@dataclass(frozen=True)
class SemanticClouds:
    """Per cloud (objects then areas of a dataset): the vocabulary-free features and the FPFH
    signatures."""

    names: list[str]
    is_area: np.ndarray  # (K,) bool.
    geometry: np.ndarray  # (K, 37 + 46 + 12 + 5): Zernike, colour, curvature, shape.
    base_height_m: np.ndarray  # (K,) median z above the ground for areas, 0 for objects.
    signatures: list[np.ndarray]  # K arrays (n_k, 33) float32.

    def Index(self, name: str) -> int:
        return self.names.index(name)


def CloudSeed(seed: int, name: str) -> int:
    """The seed of an asset's cloud: independent of which dataset the asset is in."""
    return int(np.random.SeedSequence([seed, zlib.crc32(name.encode())]).generate_state(1)[0])


def ModelColour(url: str) -> np.ndarray | None:
    """The diffuse colour (3,) uint8 of the model's perception geometries (the most common one
    when they differ), or None when they have none."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = MakeParser(plant, ())
    (model,) = parser.AddModels(url=url) if "://" in url else parser.AddModels(file_name=url)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    colours = []
    for body in plant.GetBodyIndices(model):
        frame_id = plant.GetBodyFrameIdOrThrow(body)
        for geometry_id in inspector.GetGeometries(frame_id, Role.kPerception):
            properties = inspector.GetPerceptionProperties(geometry_id)
            if properties is not None and properties.HasProperty("phong", "diffuse"):
                rgba = properties.GetProperty("phong", "diffuse")
                colours.append(tuple(np.round(np.array([rgba.r(), rgba.g(), rgba.b()]) * 255)))
    if not colours:
        return None
    values, counts = np.unique(np.array(colours), axis=0, return_counts=True)
    return values[np.argmax(counts)].astype(np.uint8)


def ModelCloud(url: str, spacing_m: float, seed: int) -> Cloud:
    """The model's surface samples, coloured with its diffuse colour (see `ModelColour`)."""
    cloud = SampleModelSurface(url, spacing_m, seed)
    colour = ModelColour(url)
    rgb = None if colour is None else np.tile(colour, (len(cloud), 1))
    return Cloud(cloud.xyz, rgb=rgb, normals=cloud.normals)


def CloudParts(
    cloud: Cloud, params: SemanticParams, *, is_area: bool, seed: int, what: str = "cloud"
) -> tuple[np.ndarray, float, np.ndarray]:
    """(geometry (100,), base height (m), signatures (<= MAX_SIGNATURES, 33) float32) of one
    cloud, computed as `SemanticFeatureExtractor.CloudFeatures` does."""
    xyz = _Centred(cloud, what)
    centred = Cloud(xyz, rgb=cloud.rgb)
    geometry = np.concatenate(
        [
            ZernikeDescriptor(centred, params.zernike_order, params.zernike_grid_size),
            ColourHistogram(centred),
            CurvatureHistogram(xyz, params.curvature_neighbours),
            OverallShape(xyz),
        ]
    )
    height = float(np.median(cloud.xyz[:, 2]) - params.ground_z_m) if is_area else 0.0
    signatures = Fpfh(
        centred, normal_radius_m=params.normal_radius_m, feature_radius_m=params.feature_radius_m
    )
    if len(signatures) > MAX_SIGNATURES:
        pick = np.random.default_rng(seed).choice(len(signatures), MAX_SIGNATURES, replace=False)
        signatures = signatures[np.sort(pick)]
    return geometry, height, signatures.astype(np.float32)


def _LoadParts(path: Path) -> tuple[np.ndarray, float, np.ndarray] | None:
    """A cloud's cached (geometry, base height, signatures), or None when the file is missing
    or unreadable (then it is computed again)."""
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            return data["geometry"], float(data["base_height_m"]), data["signatures"]
    except (OSError, KeyError, ValueError):
        return None


def _CacheDir(dataset_dir: Path, spacing_m: float, seed: int, params: SemanticParams) -> Path:
    """The cache folder of these cloud parameters (what the cached parts depend on)."""
    fields = (
        "normal_radius_m",
        "feature_radius_m",
        "zernike_order",
        "zernike_grid_size",
        "curvature_neighbours",
        "ground_z_m",
    )
    key = {
        "cache_version": CACHE_VERSION,
        "spacing_m": spacing_m,
        "seed": seed,
        "max_signatures": MAX_SIGNATURES,
        "params": {name: getattr(params, name) for name in fields},
    }
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:12]
    return Path(dataset_dir) / "semantic_cache" / digest


def LoadSemanticClouds(
    dataset_dir: Path,
    *,
    seed: int = 0,
    cache: bool = True,
    params: SemanticParams | None = None,
    progress: bool = False,
    perceived_views: int = 0,
) -> tuple[dict, SemanticClouds]:
    """The manifest of a semantic dataset and its clouds' cached parts (computed when missing),
    with `perceived_views` perceived views of every asset after the exact clouds."""
    from station.generators.library import LoadLibrary

    params = params or SemanticParams()
    dataset_dir = Path(dataset_dir)
    CheckDataset(dataset_dir)
    manifest = json.loads((dataset_dir / "manifest.json").read_text())
    spec = manifest["spec"]
    if spec["kind"] != "semantic":
        raise ValueError(f"{dataset_dir}: a {spec['kind']} dataset, expected a semantic one")
    if spec.get("cloud_source", "model") != "model":
        raise ValueError(f"{dataset_dir}: cloud_source '{spec['cloud_source']}': only model")
    spacing = float(spec.get("cloud_spacing_m", 0.005))
    library = LoadLibrary()
    assets = [(n, library.objects[n].file, False) for n in manifest["objects"]]
    assets += [(n, library.areas[n].file, True) for n in manifest["areas"]]
    cache_dir = _CacheDir(dataset_dir, spacing, seed, params)
    geometry, heights, signatures = [], [], []
    for name, url, is_area in tqdm(assets, desc="semantic clouds", disable=not progress):
        path = cache_dir / f"{name}.npz"
        parts = None
        if cache:
            parts = _LoadParts(path)
        if parts is None:
            cloud_seed = CloudSeed(seed, name)
            cloud = ModelCloud(url, spacing, cloud_seed)
            parts = CloudParts(cloud, params, is_area=is_area, seed=cloud_seed, what=name)
            if cache:
                AtomicSavez(path, geometry=parts[0], base_height_m=parts[1], signatures=parts[2])
        geometry.append(parts[0])
        heights.append(parts[1])
        signatures.append(parts[2])
    names = [a[0] for a in assets]
    is_area = [a[2] for a in assets]
    if perceived_views > 0:
        for name, area, parts in _PerceivedParts(
            manifest, cache_dir, params, seed, perceived_views, progress
        ):
            names.append(name)
            is_area.append(area)
            geometry.append(parts[0])
            heights.append(parts[1])
            signatures.append(parts[2])
    return manifest, SemanticClouds(
        names=names,
        is_area=np.array(is_area),
        geometry=np.array(geometry),
        base_height_m=np.array(heights),
        signatures=signatures,
    )


def PerceivedName(name: str, view: int) -> str:
    """The name of view `view` of asset `name` in SemanticClouds."""
    return f"{name}@view{view}"


# Assets perceived per worker process (each process ends after its chunk: the renderers of
# many stations in one process keep growing its memory).
ASSETS_PER_PROCESS = 8


def _PerceiveChunk(
    names: Sequence[str], is_area: bool, views: int, seed: int, params: SemanticParams
) -> list[tuple[str, int, tuple]]:
    """(name, view, parts) of every view of the library assets `names` (one worker's task)."""
    from drake_place.perception import asset_views
    from station.generators.library import LoadLibrary

    library = LoadLibrary()
    assets = [(library.areas if is_area else library.objects)[n] for n in names]
    perceive = asset_views.PerceiveAreaViews if is_area else asset_views.PerceiveObjectViews
    out = []
    for name, view, cloud in perceive(assets, views, seed):
        key = PerceivedName(name, view)
        parts = CloudParts(cloud, params, is_area=is_area, seed=CloudSeed(seed, key), what=key)
        out.append((name, view, parts))
    return out


def _PerceivedParts(manifest, cache_dir: Path, params, seed: int, views: int, progress):
    """(perceived name, is area, parts) of every view of the dataset's assets, from the cache
    or perceived now (the missing ones only), ASSETS_PER_PROCESS assets to a spawned process,
    up to two at once."""
    from drake_place.perception.asset_views import AREA_VIEWS_VERSION, OBJECT_VIEWS_VERSION

    # Views of version 1 stay where they were (perceived/), later ones in perceived/vN/.
    folders = {
        is_area: cache_dir / "perceived" / (f"v{version}" if version > 1 else "")
        for is_area, version in ((False, OBJECT_VIEWS_VERSION), (True, AREA_VIEWS_VERSION))
    }
    missed: dict[bool, set] = {}
    for is_area, folder in folders.items():
        folder.mkdir(parents=True, exist_ok=True)
        marker = folder / "missing.json"
        missed[is_area] = set(json.loads(marker.read_text())) if marker.is_file() else set()

    def cached(name: str, is_area: bool):
        return _LoadParts(folders[is_area] / f"{name}.npz")

    kinds = [("object", manifest["objects"], False), ("area", manifest["areas"], True)]
    tasks = []
    for _, names, is_area in kinds:
        todo = [
            n
            for n in names
            if any(
                PerceivedName(n, v) not in missed[is_area]
                and cached(PerceivedName(n, v), is_area) is None
                for v in range(views)
            )
        ]
        for first in range(0, len(todo), ASSETS_PER_PROCESS):
            tasks.append((todo[first : first + ASSETS_PER_PROCESS], is_area, views, seed, params))
    if tasks:
        total = sum(len(t[0]) for t in tasks)
        bar = tqdm(total=total, desc="perceived assets", disable=not progress)
        workers = min(2, os.cpu_count() or 1, len(tasks))
        with ProcessPoolExecutor(
            workers, mp_context=get_context("spawn"), max_tasks_per_child=1
        ) as pool:
            futures = {pool.submit(_PerceiveChunk, *task): task for task in tasks}
            for future in as_completed(futures):
                names, is_area = futures[future][:2]
                folder = folders[is_area]
                seen = set()
                for name, view, parts in future.result():
                    key = PerceivedName(name, view)
                    seen.add(key)
                    AtomicSavez(
                        folder / f"{key}.npz",
                        geometry=parts[0],
                        base_height_m=parts[1],
                        signatures=parts[2],
                    )
                views_of = {PerceivedName(n, v) for n in names for v in range(views)}
                missed[is_area] |= views_of - seen
                (folder / "missing.json").write_text(json.dumps(sorted(missed[is_area])))
                bar.update(len(names))
        bar.close()
    for _, names, is_area in kinds:
        for name in names:
            for view in range(views):
                parts = cached(PerceivedName(name, view), is_area)
                if parts is not None:
                    yield PerceivedName(name, view), is_area, parts


def FitVocabulary(
    clouds: SemanticClouds,
    names: Sequence[str],
    params: SemanticParams | None = None,
    *,
    random_state: int = 0,
) -> FpfhVocabulary:
    """The FPFH vocabulary learnt by k-means on the cached signatures of the clouds `names`,
    drawing up to `max_points_per_cloud` per cloud as `FpfhVocabulary.fit` does."""
    params = params or SemanticParams()
    if not len(names):
        raise ValueError("FitVocabulary: needs at least one training cloud")
    rng = np.random.default_rng(random_state)
    samples = []
    for name in names:
        signatures = clouds.signatures[clouds.Index(name)].astype(np.float64)
        if len(signatures) > params.max_points_per_cloud:
            pick = rng.choice(len(signatures), params.max_points_per_cloud, replace=False)
            signatures = signatures[np.sort(pick)]
        samples.append(signatures)
    samples = np.concatenate(samples)
    kmeans = KMeans(
        n_clusters=params.n_words, n_init=params.kmeans_inits, random_state=random_state
    )
    vocabulary = params.Vocabulary(random_state)
    vocabulary.cluster_centers_ = kmeans.fit(samples).cluster_centers_
    vocabulary.n_features_in_ = FPFH_SIZE
    return vocabulary


def _Histogram(signatures: np.ndarray, vocabulary: FpfhVocabulary) -> np.ndarray:
    centres = vocabulary.cluster_centers_
    words = cKDTree(centres).query(signatures.astype(np.float64))[1]
    return np.bincount(words, minlength=len(centres)) / len(words)


def CloudFeatures(
    clouds: SemanticClouds, vocabulary: FpfhVocabulary, name: str, params: SemanticParams
) -> np.ndarray:
    """The per-cloud semantic features (200 at the paper's sizes) of cloud `name`, as
    `SemanticFeatureExtractor.CloudFeatures` computes them, from its cached parts."""
    zernike = GroupSizes(params.zernike_order, params.n_words)["zernike"]
    k = clouds.Index(name)
    g = clouds.geometry[k]
    return np.concatenate([g[:zernike], _Histogram(clouds.signatures[k], vocabulary), g[zernike:]])


def PairFeatures(
    clouds: SemanticClouds,
    vocabulary: FpfhVocabulary,
    object_names: Sequence[str],
    area_names: Sequence[str],
    params: SemanticParams | None = None,
) -> np.ndarray:
    """The semantic features (n, 801) of placing object_names[i] on area_names[i]."""
    params = params or SemanticParams()
    extractor = params.Extractor(vocabulary)
    per_cloud = {
        name: CloudFeatures(clouds, vocabulary, name, params)
        for name in dict.fromkeys([*object_names, *area_names])
    }
    return np.array(
        [
            extractor.Combine(per_cloud[o], per_cloud[a], clouds.base_height_m[clouds.Index(a)])
            for o, a in zip(object_names, area_names, strict=True)
        ]
    ).reshape(len(object_names), -1)


@dataclass(frozen=True)
class SemanticData:
    """A semantic dataset's pairs with their features and the vocabulary they were made with."""

    X: np.ndarray  # (n, 801) semantic features.
    grade: np.ndarray  # (n,) 0 wrong .. 3 best.
    object_id: np.ndarray  # (n,) into manifest["objects"].
    area_id: np.ndarray  # (n,) into manifest["areas"].
    manifest: dict
    feature_names: list[str]
    vocabulary: FpfhVocabulary
    params: SemanticParams
    # (n,) -1 for the exact clouds' pair, else the perceived view of both clouds.
    view: np.ndarray | None = None

    @property
    def correct(self) -> np.ndarray:
        """(n,) semantically correct: grade >= 2 (the training label)."""
        return self.grade >= 2


def LoadSemanticData(
    dataset_dir: Path,
    *,
    seed: int = 0,
    cache: bool = True,
    train_objects: Sequence[str] | None = None,
    params: SemanticParams | None = None,
    progress: bool = False,
    train_areas: Sequence[str] | None = None,
    perceived_views: int = 0,
) -> SemanticData:
    """The features of a semantic dataset's pairs; see `SemanticFeatures`. With
    `perceived_views` V, also V perceived rows per pair (see the module's docstring)."""
    params = params or SemanticParams()
    manifest, clouds = LoadSemanticClouds(
        dataset_dir,
        seed=seed,
        cache=cache,
        params=params,
        progress=progress,
        perceived_views=perceived_views,
    )
    _, arrays = LoadDataset(dataset_dir)
    objects = manifest["objects"] if train_objects is None else list(train_objects)
    unknown = sorted(set(objects) - set(manifest["objects"]))
    if unknown:
        raise ValueError(f"train_objects: not objects of {dataset_dir}: {', '.join(unknown)}")
    areas = manifest["areas"] if train_areas is None else list(train_areas)
    unknown = sorted(set(areas) - set(manifest["areas"]))
    if unknown:
        raise ValueError(f"train_areas: not areas of {dataset_dir}: {', '.join(unknown)}")
    known = set(clouds.names)
    training = [*objects, *areas]
    training += [
        PerceivedName(n, v)
        for n in training
        for v in range(perceived_views)
        if PerceivedName(n, v) in known
    ]
    vocabulary = FitVocabulary(clouds, training, params, random_state=seed)
    object_id, area_id = np.asarray(arrays["object_id"]), np.asarray(arrays["area_id"])
    grade = np.asarray(arrays["grade"])
    rows = [np.arange(len(grade))]
    object_names = [manifest["objects"][i] for i in object_id]
    area_names = [manifest["areas"][i] for i in area_id]
    views = [np.full(len(grade), -1)]
    for v in range(perceived_views):
        both = [
            k
            for k in range(len(grade))
            if PerceivedName(object_names[k], v) in known
            and PerceivedName(area_names[k], v) in known
        ]
        rows.append(np.array(both, dtype=np.int64))
        views.append(np.full(len(both), v))
    rows, views = np.concatenate(rows), np.concatenate(views)
    names_o = [
        object_names[k] if v < 0 else PerceivedName(object_names[k], v)
        for k, v in zip(rows, views, strict=True)
    ]
    names_a = [
        area_names[k] if v < 0 else PerceivedName(area_names[k], v)
        for k, v in zip(rows, views, strict=True)
    ]
    X = PairFeatures(clouds, vocabulary, names_o, names_a, params)
    return SemanticData(
        X=X,
        grade=grade[rows],
        object_id=object_id[rows],
        area_id=area_id[rows],
        view=views,
        manifest=manifest,
        feature_names=params.Extractor(vocabulary).feature_names(),
        vocabulary=vocabulary,
        params=params,
    )


def SemanticFeatures(
    dataset_dir: Path,
    *,
    seed: int = 0,
    cache: bool = True,
    train_objects: Sequence[str] | None = None,
    params: SemanticParams | None = None,
    progress: bool = False,
    train_areas: Sequence[str] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict, list[str]]:
    """(X (n, 801), grade (n,), object_id (n,), area_id (n,), manifest, feature_names) of a
    semantic dataset's pairs. The vocabulary is learnt on the clouds of `train_objects` and
    `train_areas` (names; None: every object, every area). `seed` seeds the clouds and
    k-means."""
    data = LoadSemanticData(
        dataset_dir,
        seed=seed,
        cache=cache,
        train_objects=train_objects,
        params=params,
        progress=progress,
        train_areas=train_areas,
    )
    return data.X, data.grade, data.object_id, data.area_id, data.manifest, data.feature_names
