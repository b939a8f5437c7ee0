"""The paper's "object model known" mode (Sec. VI-D): the perceived clouds replaced by models.

Each perceived object cloud is registered to its model (ICP, `registration.RegisterToModel`;
the segment's label names the model instance, so only the pose is estimated) and replaced by the
model's surface samples at the registered pose; each area, furniture the station knows where it
is welded, is replaced by its model's surface at that pose. The scorer then samples and scores
whole surfaces with outward normals, as the training clouds were (5 mm), and can find hanging
placements (`hanging_placements`, on finer area samples).

Frames: a model's samples are in its body frame M; X_WM places them in W.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from drake_place.cloud import Cloud, CloudError
from drake_place.perception.model_points import SampleModelSurface
from drake_place.perception.registration import RegisterToModel, RegistrationConfig
from drake_place.scoring.scene_candidates import AreaCloud, ObjectCloud, ObjectFromModelCloud


@dataclass(frozen=True)
class KnownModels:
    """The station's models: object instance -> model URL, area instance -> (model URL, X_WA
    4x4, the pose of the area's body frame in W)."""

    objects: Mapping[str, str] = field(default_factory=dict)
    areas: Mapping[str, tuple[str, np.ndarray]] = field(default_factory=dict)


@dataclass(frozen=True)
class KnownModelConfig:
    """Sample spacings (m) of the model surfaces, and the registration's parameters."""

    object_spacing_m: float = 0.005  # The training clouds' density.
    area_spacing_m: float = 0.005
    fine_area_spacing_m: float = 0.002  # For hanging placements (a stem in a 12 mm slot).
    registration: RegistrationConfig = field(default_factory=RegistrationConfig)
    seed: int = 0


def KnownModelsOfStation(station) -> KnownModels:
    """The object and area models of a built station (station.builder.Station): objects from the
    scenario, areas from its directives with their welded poses in the default context."""
    scenario = station.scenario
    plant = station.plant
    context = plant.CreateDefaultContext()
    objects = {o.name: o.file for o in scenario.objects}
    areas = {}
    for directive in scenario.directives:
        model = directive.add_model
        if model is None or model.name not in station.area_names:
            continue
        instance = plant.GetModelInstanceByName(model.name)
        body = plant.get_body(plant.GetBodyIndices(instance)[0])
        areas[model.name] = (model.file, body.EvalPoseInWorld(context).GetAsMatrix4())
    return KnownModels(objects, areas)


@lru_cache(maxsize=64)
def _ModelSurface(url: str, spacing_m: float, seed: int) -> Cloud:
    return SampleModelSurface(url, spacing_m, seed)


@dataclass(frozen=True)
class KnownObject:
    """A perceived object replaced by its registered model."""

    name: str
    cloud_M: Cloud  # The model's surface samples, in M.
    X_WM: np.ndarray  # The registered pose (4x4).
    fitness: float
    coverage: float


def RegisterObject(name: str, observed_W: Cloud, url: str, config: KnownModelConfig) -> KnownObject:
    """Registers the perceived cloud of object `name` to its model at `url` (ICP from
    deterministic starts); raises CloudError when the cloud is too small to register."""
    model = _ModelSurface(url, config.object_spacing_m, config.seed)
    match = RegisterToModel(observed_W, model, name, config.registration)
    return KnownObject(name, model, match.X_WM.GetAsMatrix4(), match.fitness, match.coverage)


def AreaSurface(url: str, X_WA: np.ndarray, spacing_m: float, seed: int = 0) -> Cloud:
    """The area model's surface samples (with normals) placed at X_WA, in W."""
    return _ModelSurface(url, spacing_m, seed).transformed(np.asarray(X_WA, dtype=float))


def KnownClouds(
    objects_W: Mapping[str, Cloud],
    area_names: Sequence[str],
    known: KnownModels,
    config: KnownModelConfig | None = None,
):
    """(ObjectClouds from the registered models, AreaClouds from the area models, and the
    registrations) for the perceived objects `objects_W` (name -> cloud in W) and the perceived
    areas `area_names`; an object without a known model, or too small a cloud to register,
    keeps its perceived cloud."""
    config = config or KnownModelConfig()
    objects, registered = [], {}
    for name, cloud in objects_W.items():
        url = known.objects.get(name)
        try:
            if url is None:
                raise CloudError(f"no model of {name}")
            found = RegisterObject(name, cloud, url, config)
        except CloudError:
            objects.append(ObjectCloud.FromWorldCloud(name, cloud))
            continue
        registered[name] = found
        objects.append(ObjectFromModelCloud(name, found.cloud_M, found.X_WM))
    areas = []
    for name in area_names:
        if name not in known.areas:
            continue
        url, X_WA = known.areas[name]
        areas.append(
            AreaCloud(
                name,
                AreaSurface(url, X_WA, config.area_spacing_m, config.seed),
                fine_cloud_W=AreaSurface(url, X_WA, config.fine_area_spacing_m, config.seed),
            )
        )
    return objects, areas, registered
