"""The model's two log-potentials of candidates (Sec. VI and VII of the paper), and the
candidate rows the scorer builds from them."""

from collections.abc import Sequence

import numpy as np

from drake_place.learning.placement_model import SoftSaturate

# |log psi_p| is softly saturated at this value (SVM margins; +-1 is the margin itself): see
# placement_model.SoftSaturate.
SEMANTIC_CLIP = 2.0


def StabilityPotential(model, stability_features: np.ndarray) -> np.ndarray:
    """log psi_s (n,) of candidates with `stability_features` (n, D)."""
    return np.asarray(model.StabilityLogPotential(stability_features), dtype=np.float64)


def SemanticPotential(model, semantic_features: np.ndarray | None) -> float:
    """log psi_p of a pair with `semantic_features` (801,); 0 without (no semantic part)."""
    if semantic_features is None:
        return 0.0
    p = float(np.asarray(model.SemanticLogPotential(semantic_features[None]))[0])
    # An SVM margin beyond a few units is extrapolation, not confidence (the polynomial kernel
    # grows without bound away from the training clouds): saturate it, keeping the order.
    return float(SoftSaturate(p, -SEMANTIC_CLIP, SEMANTIC_CLIP))


def ConcatenateRows(
    rows: list[dict], int_keys: Sequence[str], flag_keys: Sequence[str] = ()
) -> dict[str, np.ndarray]:
    """Candidate rows (dicts of arrays: `int_keys`, location, stability, preference, X_WO and
    `flag_keys`) joined into one dict of arrays; empty arrays of each when there are none."""
    keys = (*int_keys, "location", "stability", "preference", "X_WO", *flag_keys)
    if not rows:
        empty = {k: np.zeros(0, dtype=np.int64) for k in (*int_keys, "location")}
        return (
            empty
            | {
                "stability": np.zeros(0),
                "preference": np.zeros(0),
                "X_WO": np.zeros((0, 4, 4)),
            }
            | {k: np.zeros(0, dtype=bool) for k in flag_keys}
        )
    return {k: np.concatenate([r[k] for r in rows]) for k in keys}
