"""Dense ids of integer keys without a sort where the key range allows."""

from __future__ import annotations

import numpy as np


def DenseIds(key: np.ndarray, max_table_ratio: float = 4.0) -> np.ndarray:
    """np.unique(key, return_inverse=True)[1]: each key's rank among the distinct keys. For
    non-negative integer keys whose range is at most `max_table_ratio` x len(key), by a table
    over the range (no sort); otherwise by np.unique."""
    key = np.asarray(key).reshape(-1)
    if len(key) == 0:
        return np.zeros(0, dtype=np.int64)
    top = int(key.max()) + 1
    if (
        not np.issubdtype(key.dtype, np.integer)
        or key.min() < 0
        or top > max_table_ratio * len(key)
    ):
        return np.unique(key, return_inverse=True)[1].reshape(-1)
    present = np.zeros(top, dtype=bool)
    present[key] = True
    return (np.cumsum(present) - 1)[key]
