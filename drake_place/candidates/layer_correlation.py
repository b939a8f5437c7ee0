"""FFT cross-correlation of voxel layers over all XY shifts at once (step 4 of
`hanging_placements`' method): supports (seat voxels on top voxels) and collisions (object solid on
base solid), the latter from the object's layer changes and the base's suffix sums of layers, run
by run (`_BaseLayers.Collisions`).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from scipy import fft as scipy_fft


def _Spectra(stack: np.ndarray, fft_shape: tuple[int, int]) -> np.ndarray:
    """rfft2 of the zero-padded layers of a stack (..., nx, ny) to `fft_shape`, transforming
    the short axis before padding the other."""
    stack = np.asarray(stack, dtype=np.float32)
    half = scipy_fft.rfft(stack, n=fft_shape[1], axis=-1, workers=1)
    return scipy_fft.fft(half, n=fft_shape[0], axis=-2, workers=1)


class _BaseLayers:
    """The base's solid as FFT spectra of its layers' suffix sums Q_j = sum_{j' >= j} B_j'
    (B_j: layer j of the base grid; Q_j = 0 above the grid), from its runs of identical layers:
    one transform per run."""

    def __init__(self, solid: np.ndarray, fft_shape: tuple[int, int]):
        self.fft_shape = fft_shape
        nz = solid.shape[2]
        changed = np.any(solid[:, :, 1:] != solid[:, :, :-1], axis=(0, 1))
        start = np.concatenate([[0], 1 + np.nonzero(changed)[0]])
        end = np.append(start[1:], nz)
        run = np.repeat(np.arange(len(start)), end - start)
        footprints = np.moveaxis(solid[:, :, start], 2, 0).astype(np.float32)
        spectra = _Spectra(footprints, fft_shape)
        totals = spectra * (end - start).astype(np.float32)[:, None, None]
        self.spectra = spectra
        # after[p]: sum of F_q len_q over the runs q > p.
        self.after = np.cumsum(totals[::-1], axis=0)[::-1] - totals
        self.run, self.end, self.nz = run, end, nz

    def Turned(self, phase: np.ndarray) -> _BaseLayers:
        """The same for the solid reversed along x and y, whose transforms are the conjugates
        times `phase`."""
        out = copy.copy(self)
        out.spectra = phase * np.conj(self.spectra)
        out.after = phase * np.conj(self.after)
        return out

    def Layer(self, j: int) -> np.ndarray:
        """The spectrum of layer j (0 <= j < nz)."""
        return self.spectra[self.run[j]]

    def Collisions(self, changes: _LayerChanges, m: int, shapes) -> np.ndarray:
        """sum_k O_k * B_{k+m} over all XY shifts (see _Correlate), from the object's layer
        changes D_a = O_a - O_{a-1}: sum_a D_a * Q_{a+m}, with Q_j = F_p (end_p - j) + after_p
        in base run p, summed run by run from prefix sums of the object's spectra."""
        total = np.zeros(changes.first.shape[1:], dtype=np.complex64)
        layers = changes.layers
        below = np.searchsorted(layers, -m)  # Layers a + m < 0 see Q_0.
        if below > 0:
            total += changes.first[below] * (self.spectra[0] * np.float32(self.end[0]))
            total += changes.first[below] * self.after[0]
        starts = np.append(0, self.end[:-1])
        for p in range(len(self.end)):
            lo = max(int(np.searchsorted(layers, starts[p] - m)), below)
            hi = int(np.searchsorted(layers, self.end[p] - m))
            if lo >= hi:
                continue
            w1 = changes.first[hi] - changes.first[lo]
            w2 = changes.second[hi] - changes.second[lo]
            weight = np.float32(self.end[p] - m - changes.middle)
            total += self.spectra[p] * (weight * w1 - w2) + self.after[p] * w1
        return _Inverse(total, shapes, self.fft_shape)


@dataclass(frozen=True)
class _LayerChanges:
    """The object's layer changes D_a = O_a - O_{a-1} at the layers a where there are some,
    as prefix sums over them of conj(FFT D_a) (first) and of (a - middle) conj(FFT D_a)."""

    layers: np.ndarray  # (L,) sorted.
    first: np.ndarray  # (L + 1, ...) complex64; first[i] sums the layers before layers[i].
    second: np.ndarray
    middle: float

    @staticmethod
    def Of(solid: np.ndarray, fft_shape) -> _LayerChanges:
        change = np.diff(solid.astype(np.int8), axis=2, prepend=0, append=0)
        layers = np.nonzero(change.any(axis=(0, 1)))[0]
        spectra = np.conj(_Spectra(np.moveaxis(change[:, :, layers], 2, 0), fft_shape))
        middle = float(np.mean(layers))
        zero = np.zeros_like(spectra[:1])
        weighted = spectra * (layers - middle).astype(np.float32)[:, None, None]
        return _LayerChanges(
            layers,
            np.concatenate([zero, np.cumsum(spectra, axis=0)]),
            np.concatenate([zero, np.cumsum(weighted, axis=0)]),
            middle,
        )


def _Inverse(total: np.ndarray, shapes, fft_shape) -> np.ndarray:
    """The correlation sum_x a(x) b(x + s) from the product conj(A) B of the spectra, for the
    shifts s in [-(na - 1), nb - 1] per axis (shapes: ((na_x, na_y), (nb_x, nb_y))), indexed
    by s + na - 1."""
    c = scipy_fft.irfft2(total, s=fft_shape, workers=1)
    (na_x, na_y), (nb_x, nb_y) = shapes
    c = np.roll(c, (na_x - 1, na_y - 1), axis=(0, 1))
    return c[: na_x + nb_x - 1, : na_y + nb_y - 1]


def _Correlate(conj_a: np.ndarray, spectra_b: np.ndarray, shapes, fft_shape) -> np.ndarray:
    """sum_l sum_x a_l(x) b_l(x + s) over XY shifts s (see _Inverse), from the conjugated
    spectra of the a_l and the spectra of the b_l."""
    return _Inverse(np.einsum("lij,lij->ij", conj_a, spectra_b), shapes, fft_shape)
