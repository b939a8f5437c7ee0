"""Hypothesis strategies of small placement problems, shared by the placement program's tests."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from optimization import (
    DirectCandidate,
    ObjectConfiguration,
    PlacementObject,
    PlacementProblem,
    PlacingArea,
    StackedCandidate,
)

HALF_EXTENTS = st.sampled_from([0.03, 0.05, 0.08])
YAWS = st.sampled_from([0.0, math.pi / 4, math.pi / 2])
WEIGHTS = st.integers(-3, 6).map(float) | st.floats(-3.0, 6.0, allow_nan=False)


@st.composite
def configurations(draw, max_configs=2, stackable=None):
    return tuple(
        ObjectConfiguration(
            half_extents_m=(draw(HALF_EXTENTS), draw(HALF_EXTENTS)),
            yaw_rad=draw(YAWS),
            supports_stacking=draw(st.booleans()) if stackable is None else stackable,
        )
        for _ in range(draw(st.integers(1, max_configs)))
    )


@st.composite
def tiny_problems(draw, max_objects=4, max_areas=2, spacing_m=0.1, stacking=True):
    """Up to 4 objects, 2 areas of up to 3 locations `spacing_m` apart, a few candidates each."""
    n = draw(st.integers(1, max_objects))
    objects = [PlacementObject(f"o{i}", draw(configurations())) for i in range(n)]
    areas = [
        PlacingArea(f"a{r}", tuple((spacing_m * k, 0.0) for k in range(draw(st.integers(1, 3)))))
        for r in range(draw(st.integers(1, max_areas)))
    ]
    direct, stacked = [], []
    for obj in objects:
        for _ in range(draw(st.integers(1, 4))):
            area = draw(st.sampled_from(areas))
            direct.append(
                DirectCandidate(
                    obj.name,
                    draw(st.integers(0, len(obj.configurations) - 1)),
                    area.name,
                    draw(st.integers(0, len(area.locations_xy_m) - 1)),
                    draw(WEIGHTS),
                    carries_pile=draw(st.booleans()),
                )
            )
        if not stacking or n < 2:
            continue
        for _ in range(draw(st.integers(0, 3))):
            base = draw(st.sampled_from([o for o in objects if o is not obj]))
            stacked.append(
                StackedCandidate(
                    obj.name,
                    draw(st.integers(0, len(obj.configurations) - 1)),
                    base.name,
                    draw(st.integers(0, len(base.configurations) - 1)),
                    draw(st.integers(0, 1)),
                    draw(WEIGHTS),
                    carries_pile=draw(st.booleans()),
                )
            )
    return PlacementProblem.FromRecords(objects, areas, direct, stacked)
