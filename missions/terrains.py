"""Synthetic ground-truth fields on the ``G×G`` map grid.

* :func:`gaussian_random_field`: spectral synthesis with power spectrum ``P(k) = k^(−α)``
  (DC removed), min–max normalised to ``[0, 1]``. Larger ``α`` means longer spatial
  correlation; missions draw ``α`` per mission so correlation varies (paper Fig. 3).
* :func:`continuous_field`: a GRF with a random exponent.
* :func:`discrete_field`: a GRF cut at random quantiles into ``K`` classes, so the
  classes' spatial extents vary from mission to mission; class ids are shuffled so that no
  class is always the "high" one.
"""

from __future__ import annotations

import numpy as np


def gaussian_random_field(size: int, alpha: float, rng: np.random.Generator) -> np.ndarray:
    """A ``(size, size)`` GRF with spectrum ``k^(−α)``, min–max normalised to ``[0, 1]``."""
    kx = np.fft.fftfreq(size) * size
    k = np.hypot(kx[:, None], kx[None, :])
    amp = np.zeros_like(k)
    amp[k > 0] = k[k > 0] ** (-alpha / 2.0)
    noise = np.fft.fft2(rng.standard_normal((size, size)))
    field = np.real(np.fft.ifft2(noise * amp))
    lo, hi = field.min(), field.max()
    return (field - lo) / (hi - lo)


def continuous_field(size: int, rng: np.random.Generator, alpha_range: tuple[float, float]
                     ) -> tuple[np.ndarray, str]:
    """A continuous field in ``[0, 1]`` and a description of how it was made."""
    alpha = float(rng.uniform(*alpha_range))
    return gaussian_random_field(size, alpha, rng), f"grf(alpha={alpha:.3f})"


def discrete_field(size: int, n_classes: int, rng: np.random.Generator,
                   alpha_range: tuple[float, float], min_fraction: float = 0.1
                   ) -> tuple[np.ndarray, str]:
    """A ``(size, size)`` int field of class ids ``0..K-1`` and its description.

    Class fractions are drawn from a Dirichlet(2, …, 2) and floored at ``min_fraction``
    (then renormalised), so every class is present with a varying extent.
    """
    alpha = float(rng.uniform(*alpha_range))
    base = gaussian_random_field(size, alpha, rng)
    frac = rng.dirichlet(np.full(n_classes, 2.0))
    frac = np.maximum(frac, min_fraction)
    frac /= frac.sum()
    cuts = np.quantile(base, np.cumsum(frac)[:-1])
    bands = np.searchsorted(cuts, base, side="right")  # 0..K-1 from low to high values
    perm = rng.permutation(n_classes)
    desc = f"grf_classes(alpha={alpha:.3f}, fractions={np.round(frac[np.argsort(perm)], 3)})"
    return perm[bands], desc
