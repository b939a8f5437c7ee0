"""Learning benchmarks: training time of each stability model on the single-object dataset.

`training_time[MODEL_KERNEL]`: process CPU seconds (so other work on the machine does not count
against it; every solver here runs on one thread) to fit the model on the training half
(`half` 0) of the single-object dataset with 600 placements per pair (39 object-area tasks,
~11.5k rows x 145 features), tasks = pairs, default hyper-parameters (C = 1; shared:
lambda_s = 1, lambda_b = 10, all rows). Baseline: the joint linear SVM measured in the same run, so
`ratio` is how many times its training time a model takes. The dataset is the first of
DATASETS found (`make default-model` builds the first); without one the benchmark is skipped
with a message on stderr.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

DATASETS = (Path("out/datasets/single_object_600"), Path("/work/data/single_object_600"))
MODELS = (
    ("joint", "linear"),
    ("joint", "poly"),
    ("independent", "linear"),
    ("independent", "poly"),
    ("shared", "linear"),
)


def _Dataset() -> Path | None:
    return next((p for p in DATASETS if (p / "manifest.json").is_file()), None)


def bench_training_time() -> list[dict]:
    from drake_place.labeling.dataset_build import LoadDataset
    from drake_place.learning import MakeStabilityModel

    path = _Dataset()
    if path is None:
        print(
            "bench_learning: skipped, no single-object dataset at "
            + " or ".join(str(p) for p in DATASETS)
            + " (make default-model builds one)",
            file=sys.stderr,
        )
        return []
    _, arrays = LoadDataset(path)
    train = arrays["half"] == 0
    X = arrays["features"][train].astype(np.float64)
    y, tasks = arrays["label"][train], arrays["pair_id"][train]
    rows, baseline = [], None
    with threadpool_limits(limits=1):
        for model, kernel in MODELS:
            estimator = MakeStabilityModel(model, kernel, random_state=0)
            start = time.process_time()
            estimator.fit(X, y, tasks=tasks)
            seconds = time.process_time() - start
            if baseline is None:
                baseline = seconds
            rows.append(
                {
                    "name": f"training_time[{model}_{kernel}]",
                    "value": seconds,
                    "unit": "s",
                    "baseline": None if (model, kernel) == MODELS[0] else baseline,
                    "rows": int(len(y)),
                    "tasks": int(len(np.unique(tasks))),
                    "train_accuracy": float(estimator.score(X, y, tasks=tasks)),
                }
            )
    return rows


BENCHMARKS = [bench_training_time]
