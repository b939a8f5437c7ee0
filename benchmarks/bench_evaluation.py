"""Evaluation benchmark: test cases scored per second (R0, P@5 and AUC of one (object, area)
pair's 300 candidates, the single-object dataset's test half), with exact expectations over
tied scores; its baseline is estimating those expectations by shuffling the ties (200 random
orders per case), what a metric without the closed form would need to be deterministic-ish.
Timed in process CPU time."""

from __future__ import annotations

import time

import numpy as np

from drake_place.evaluation.metrics import CaseMetricsOf, FirstValidRank, PrecisionAtK

N_CASES = 40
N_CANDIDATES = 300
SHUFFLES = 200


def _cases(seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Cases like a baseline's: scores with many ties (24 orientations), 15 % valid."""
    rng = np.random.default_rng(seed)
    return [
        (rng.integers(0, 24, N_CANDIDATES).astype(float), rng.random(N_CANDIDATES) < 0.15)
        for _ in range(N_CASES)
    ]


def _shuffled(scores: np.ndarray, valid: np.ndarray, rng: np.random.Generator) -> tuple:
    r0, p5 = [], []
    for _ in range(SHUFFLES):
        strict = scores + 1e-6 * rng.random(len(scores))
        r0.append(FirstValidRank(strict, valid))
        p5.append(PrecisionAtK(strict, valid))
    return float(np.mean(r0)), float(np.mean(p5))


def bench_evaluation_metrics() -> list[dict]:
    cases = _cases()
    CaseMetricsOf(*cases[0])  # Imports sklearn outside the timing.
    start = time.process_time()
    for scores, valid in cases:
        CaseMetricsOf(scores, valid)
    exact = len(cases) / (time.process_time() - start)
    rng = np.random.default_rng(0)
    subset = cases[:4]
    start = time.process_time()
    for scores, valid in subset:
        _shuffled(scores, valid, rng)
    shuffled = len(subset) / (time.process_time() - start)
    return [
        {
            "name": "evaluation_metrics",
            "value": exact,
            "unit": "cases/s",
            "baseline": shuffled,
        }
    ]


BENCHMARKS = [bench_evaluation_metrics]
