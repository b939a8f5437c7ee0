"""Candidate placements of an object on a base (an area, or another object when stacking),
before any scoring. Read in this order:

- `sampling`: `SamplePlacements`, orientations x locations lowered until the object touches.
- `lowering_kernel`: the compiled (numba) grid lowering and penetration test it uses.
- `naive_sampling`: the same candidates the way they were first computed, as a test reference.
- `hanging_placements`: placements with part of the object below what holds it (a mug on a
  hook, a glass in a stemware slot), for known models (`SampleHangingPlacements`), from:
  - `base_overhangs`: where the base can hold something (its overhangs and their tops).
  - `voxel_solids`: the solids of the oriented clouds on voxel grids.
  - `object_seats`: what the object can hang by (its seats), per configuration.
  - `layer_correlation`: the FFT correlation of voxel layers over all XY shifts.
  - `hanging_search`: the valid shifts of one configuration and the checks of each candidate.
"""

from drake_place import LazyExports

# Public name -> (module, attribute), imported on first use.
_EXPORTS = {
    "CubeRotations": ("drake_place.candidates.sampling", "CubeRotations"),
    "DistinctConfigurations": ("drake_place.candidates.sampling", "DistinctConfigurations"),
    "SampleHangingPlacements": (
        "drake_place.candidates.hanging_placements",
        "SampleHangingPlacements",
    ),
    "NUM_CONFIGURATIONS": ("drake_place.candidates.sampling", "NUM_CONFIGURATIONS"),
    "SampleLocations": ("drake_place.candidates.sampling", "SampleLocations"),
    "SamplePlacements": ("drake_place.candidates.sampling", "SamplePlacements"),
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = LazyExports(__name__, _EXPORTS)
