"""The known-model mode: perceived objects registered to their models and replaced by them,
areas replaced by the station's models at their welded poses."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from drake_place.cloud import Cloud
from drake_place.perception.known_models import (
    KnownClouds,
    KnownModelConfig,
    KnownModels,
    KnownModelsOfStation,
    RegisterObject,
)
from drake_place.perception.model_points import SampleModelSurface

MUG = "package://drake_place/models/objects/mug_1.sdf"
RACK = "package://drake_place/models/areas/dish_rack_spikes_1.sdf"
X_TRUE = RigidTransform(RollPitchYaw(0.0, 0.0, np.deg2rad(35.0)), [0.4, -0.3, 0.75])


def _Seen(url: str, X_WM: RigidTransform, seed: int = 0) -> Cloud:
    """The model's surface at X_WM as a camera above sees it: no face looking down, 1 mm of
    noise."""
    cloud = SampleModelSurface(url, 0.004, seed)
    up = cloud.normals[:, 2] > -0.2
    xyz = X_WM.multiply(cloud.xyz[up].T).T
    xyz += np.random.default_rng(seed).normal(0.0, 0.001, xyz.shape)
    return Cloud(xyz)


def test_a_seen_mug_is_registered_to_its_model():
    """Position within 5 mm and the axis within 3 degrees. The yaw is not asserted: the
    multi-start ICP may turn a mug about its axis (its round body outweighs its handle), a
    limitation of the registration that the known-model mode inherits."""
    found = RegisterObject("mug_1", _Seen(MUG, X_TRUE), MUG, KnownModelConfig())
    X = RigidTransform(found.X_WM)
    assert np.linalg.norm(X.translation() - X_TRUE.translation()) < 0.005
    z, z_true = X.rotation().matrix()[:, 2], X_TRUE.rotation().matrix()[:, 2]
    assert np.degrees(np.arccos(np.clip(z @ z_true, -1.0, 1.0))) < 3.0
    assert found.fitness > 0.9


def test_known_clouds_replace_objects_and_areas_by_their_models():
    X_WA = np.eye(4)
    X_WA[:3, 3] = [0.1, 0.5, 0.74]
    known = KnownModels(objects={"mug_1": MUG}, areas={"dish_rack": (RACK, X_WA)})
    perceived = {"mug_1": _Seen(MUG, X_TRUE), "stranger": _Seen(MUG, X_TRUE, seed=1)}
    config = KnownModelConfig()
    objects, areas, registered = KnownClouds(
        perceived, ["dish_rack", "unknown_area"], known, config
    )
    mug, stranger = objects
    model = SampleModelSurface(MUG, config.object_spacing_m, config.seed)
    assert len(mug.cloud_O) == len(model) and mug.cloud_O.normals is not None
    # The model frame where it was registered: X_WM = X_WO X_OM.
    np.testing.assert_allclose(mug.X_WO @ mug.X_OM, registered["mug_1"].X_WM, atol=1e-9)
    assert len(stranger.cloud_O) == len(perceived["stranger"])  # No model: kept as perceived.
    (rack,) = areas
    rack_model = SampleModelSurface(RACK, config.area_spacing_m, config.seed)
    np.testing.assert_allclose(rack.cloud_W.xyz, rack_model.xyz + X_WA[:3, 3], atol=1e-9)
    assert len(rack.fine_cloud_W) > 4 * len(rack.cloud_W)  # 2 mm against 5 mm samples.


def test_the_station_knows_its_models_and_where_its_areas_are():
    from station.builder import MakeStation
    from station.scenario import LoadScenario

    station = MakeStation(
        LoadScenario(name="kitchen_corner", scenario_text="{robot: {add_camera: false}}")
    )
    known = KnownModelsOfStation(station)
    assert set(known.objects) == set(station.object_names)
    assert set(known.areas) == {"table", "dish_rack", "stemware_holder"}
    url, X_WA = known.areas["stemware_holder"]
    assert url.endswith("stemware_holder_rails_1.sdf")
    np.testing.assert_allclose(X_WA[:3, 3], [0.57, 0.51, 0.741484], atol=1e-6)
    assert known.objects["mug_1"].endswith("mug_1.sdf")
