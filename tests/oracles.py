"""Independent reference implementations the tests and benchmarks check the library against.

:class:`DenseKalmanBelief` is the textbook grid Kalman filter (``P ← P − P Hᵀ S⁻¹ H P`` with
fresh arrays and an explicit symmetrising pass); the library's
:class:`~ippbench.maps.KalmanBelief` updates ``P`` in place with one BLAS call and must agree
with it to round-off. :func:`dense_lookahead_variance` runs a look-ahead as sequential dense
covariance updates, the reference for the low-rank :class:`~ippbench.maps.GaussianView`.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_solve

from ippbench.maps.gaussian import JITTER, MIN_VAR, KalmanBelief, cholesky, matern32
from ippbench.sensors import Measurement, Sites


class DenseKalmanBelief(KalmanBelief):
    """The ``kf`` map with the dense textbook update (``O(n² m)`` with ``n×n`` temporaries)."""

    def __init__(self, centres, lengthscale, signal_var=1.0, prior_mean=0.5, f_th=0.5) -> None:
        super().__init__(centres, lengthscale, signal_var, prior_mean, f_th)
        self._P = matern32(self.centres, self.centres, self.lengthscale, self.signal_var)

    def update(self, measurement: Measurement) -> None:
        idx = measurement.sites.cells
        S = self._P[np.ix_(idx, idx)] + np.diag(measurement.sites.noise_var + JITTER)
        PH = self._P[:, idx]
        factor = (cholesky(S, lower=True), True)
        self._mu = self._mu + PH @ cho_solve(factor, measurement.values - self._mu[idx])
        self._P = self._P - PH @ cho_solve(factor, PH.T)
        self._P = 0.5 * (self._P + self._P.T)
        self.version += 1


def dense_lookahead_variance(P: np.ndarray, batches: list[Sites]) -> np.ndarray:
    """Reference look-ahead: sequential dense Kalman covariance updates, shape ``(n,)``.

    ``O(n² m)`` per batch; used by tests and benchmarks to check :class:`GaussianView`.
    """
    P = np.array(P, dtype=float, copy=True)
    for s in batches:
        idx = s.cells
        S = P[np.ix_(idx, idx)] + np.diag(s.noise_var + JITTER)
        PH = P[:, idx]
        P = P - PH @ cho_solve((cholesky(S, lower=True), True), PH.T)
    return np.maximum(np.diag(P), MIN_VAR)
