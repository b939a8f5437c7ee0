"""Feature benchmarks: stability-feature throughput and semantic-feature time per cloud.

`stability_features` is candidates per second on one core (BLAS and OpenMP pools limited to one
thread; timed in process CPU time, so that other work on the machine does not count against it)
for a 2,000-point object over a 20,000-point area, all 24 configurations on a dense
single-object grid, precomputation included; its baseline is the naive per-candidate k-d-tree
implementation (`naive_stability_features`) measured in the same run on a subset of the same
candidates. `stability_features[multi]` is the same for the 178 multi-object features.
`semantic_features_per_cloud` is the mean time of the per-cloud semantic features (Zernike,
FPFH words, colour, curvature, shape) over the object and the area, reported per cloud too.
"""

from __future__ import annotations

import time

import numpy as np
from threadpoolctl import threadpool_limits

from drake_place.candidates.sampling import SamplePlacements
from drake_place.cloud import Cloud
from drake_place.features.naive_stability_features import NaiveStabilityFeatures
from drake_place.features.semantic_features import FpfhVocabulary, SemanticFeatureExtractor
from drake_place.features.stability_features import ComputeStabilityFeatures

NAIVE_CANDIDATES = 240


def _Scene(seed: int = 0) -> tuple[Cloud, Cloud]:
    """A 2,000-point mug-sized box (8 x 6 x 10 cm) and a 20,000-point 0.8 m table holding
    three tins (noise 1 mm)."""
    rng = np.random.default_rng(seed)
    size = np.array([0.08, 0.06, 0.10])
    p = rng.uniform(-0.5, 0.5, (2000, 3)) * size
    face = rng.integers(0, 3, 2000)
    p[np.arange(2000), face] = np.sign(p[np.arange(2000), face]) * size[face] / 2
    obj = Cloud(p + rng.normal(0, 0.0005, p.shape), rgb=rng.integers(0, 256, (2000, 3)))
    n_tin = 1500
    table = np.column_stack(
        [rng.uniform(-0.4, 0.4, (20000 - 3 * n_tin, 2)), np.zeros(20000 - 3 * n_tin)]
    )
    tins = []
    for centre in ([0.2, 0.2], [-0.25, 0.1], [0.0, -0.25]):
        angle, z = rng.uniform(0, 2 * np.pi, n_tin), rng.uniform(0, 0.12, n_tin)
        tins.append(
            np.column_stack([centre[0] + 0.04 * np.cos(angle), centre[1] + 0.04 * np.sin(angle), z])
        )
    area = np.concatenate([table, *tins])
    area = area + rng.normal(0, 0.001, area.shape)
    return obj, Cloud(area, rgb=np.tile([140, 110, 80], (len(area), 1)))


def bench_stability_features() -> list[dict]:
    obj, area = _Scene()
    candidates = SamplePlacements(obj, area, seed=0, spacing_m=0.04, jitter=False)
    X_WO = candidates.X_WO
    subset = X_WO[np.linspace(0, len(X_WO) - 1, NAIVE_CANDIDATES).astype(int)]
    rows = []
    with threadpool_limits(limits=1):
        for kind, name in (
            ("single", "stability_features"),
            ("multi", "stability_features[multi]"),
        ):
            start = time.process_time()
            ComputeStabilityFeatures(obj, area, X_WO, kind=kind)
            fast = len(X_WO) / (time.process_time() - start)
            start = time.process_time()
            NaiveStabilityFeatures(obj, area, subset, kind=kind)
            naive = len(subset) / (time.process_time() - start)
            rows.append(
                {"name": name, "value": fast, "unit": "candidates/s/core", "baseline": naive}
            )
    return rows


def bench_semantic_features_per_cloud() -> list[dict]:
    obj, area = _Scene()
    vocabulary = FpfhVocabulary(max_points_per_cloud=1000, random_state=0).fit([obj, area])
    extractor = SemanticFeatureExtractor(vocabulary)
    rows, times = [], []
    with threadpool_limits(limits=1):
        for label, cloud in (("object", obj), ("area", area)):
            start = time.process_time()
            extractor.CloudFeatures(cloud)
            times.append(time.process_time() - start)
            rows.append(
                {
                    "name": f"semantic_features_per_cloud[{label}_{len(cloud)}_points]",
                    "value": times[-1],
                    "unit": "s",
                    "baseline": None,
                }
            )
    mean = {"name": "semantic_features_per_cloud", "value": float(np.mean(times)), "unit": "s"}
    return [{**mean, "baseline": None}, *rows]


BENCHMARKS = [bench_stability_features, bench_semantic_features_per_cloud]
