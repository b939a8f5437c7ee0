"""Preference labels of placements, from the object metadata and the preference table.

A placement is *preferred* when its (settled) orientation is within `tolerance_deg` (15) of one of
the object's preferred orientations for the area's kind, and *semantically correct* when the
(category, area kind) grade of the preference table is at least "good" (2). As in the paper, a
stable placement that is not preferred is a negative example: `label = stable and preferred`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from station.generators.library import Library


@dataclass(frozen=True)
class PreferenceLabel:
    preferred: bool
    correct: bool
    grade: int


def LabelPreference(
    library: Library,
    object_name: str,
    area_kind: str,
    R_WO: np.ndarray,
    tolerance_deg: float = 15.0,
) -> PreferenceLabel:
    """The preference label of object `object_name` placed with orientation R_WO on `area_kind`."""
    asset = library.objects[object_name]
    grade = library.grade(asset.category, area_kind)
    return PreferenceLabel(
        preferred=asset.is_preferred(R_WO, area_kind, tolerance_deg),
        correct=grade >= 2,
        grade=grade,
    )


def PositiveLabel(stable: bool, preference: PreferenceLabel) -> bool:
    """The training label: stable AND preferred."""
    return bool(stable and preference.preferred)
