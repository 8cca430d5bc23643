"""Belief states as plain arrays: frozen snapshots and batches of look-ahead states.

:class:`BeliefArrays` answers the read-only part of the belief interface (``mean``,
``variance``, ``probs``, ``uncertainty(measure)``, ``interest_probability()``) from arrays
with optional leading batch dimensions ``(...)``. Two uses:

* a frozen snapshot of a live belief (:meth:`BeliefArrays.of`), so the reward of a real
  step can compare the belief before the update with the one after it;
* the states along a batch of look-ahead paths (``simulate_paths`` of the Gaussian and
  categorical maps), shape ``(B, H + 1, n)``: index ``[:, 0]`` is the current belief and
  ``[:, j]`` the state after a path's first ``j`` segments, so a formulation's
  :meth:`~ippbench.formulations.Formulation.pair_rewards` scores all segments of all paths
  in one array expression.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtr

from ippbench.maps.entropy import uncertainty_of


class BeliefArrays:
    """Read-only belief state(s) over ``n`` cells, held as arrays (see the module docstring).

    Args:
        feature: ``"continuous"`` or ``"discrete"``.
        f_th: Threshold of the unified belief (continuous maps): the snapshotted belief's.
        mean: Posterior means, shape ``(..., n)`` (continuous).
        variance: Posterior variances, shape ``(..., n)`` (continuous).
        probs: Class probabilities, shape ``(..., n, K)`` (discrete).
        interesting: Indices of the interesting classes (discrete).
    """

    def __init__(self, feature: str, *, f_th: float | None = None,
                 mean: np.ndarray | None = None, variance: np.ndarray | None = None,
                 probs: np.ndarray | None = None, interesting: np.ndarray | None = None) -> None:
        self.feature = feature
        self.f_th = f_th
        self._mean, self._var, self._probs = mean, variance, probs
        self.interesting = interesting
        self.n_classes = None if probs is None else probs.shape[-1]
        self._p_i: np.ndarray | None = None

    @classmethod
    def of(cls, belief) -> BeliefArrays:
        """A frozen copy of what a reward needs from ``belief`` (a few ``(n,)`` arrays; a
        ``copy.deepcopy`` of a ``kf`` belief would copy its ``n×n`` covariance)."""
        if belief.feature == "continuous":
            out = cls("continuous", f_th=belief.f_th, mean=_frozen(belief.mean),
                      variance=_frozen(belief.variance))
        else:
            out = cls("discrete", probs=_frozen(belief.probs), interesting=belief.interesting)
        out._p_i = _frozen(belief.interest_probability())
        return out

    @property
    def mean(self) -> np.ndarray:
        return self._mean

    @property
    def variance(self) -> np.ndarray:
        return self._var

    @property
    def probs(self) -> np.ndarray:
        return self._probs

    def uncertainty(self, measure: str | None = None) -> np.ndarray:
        """Per-cell uncertainty, shape ``(..., n)``: the variance, or the ``entropy`` /
        ``exp_entropy`` of the class probabilities."""
        if self.feature == "continuous":
            if measure not in (None, "variance"):
                raise ValueError(f"Gaussian maps measure uncertainty as 'variance', "
                                 f"not {measure!r}")
            return self._var
        return uncertainty_of(self._probs, measure or "entropy")

    def interest_probability(self) -> np.ndarray:
        """Unified belief ``p_I`` per cell (eq. 5 / eq. 4), shape ``(..., n)``."""
        if self._p_i is None:
            if self.feature == "continuous":
                self._p_i = ndtr((self._mean - self.f_th) / np.sqrt(self._var))
            else:
                self._p_i = self._probs[..., self.interesting].sum(axis=-1)
        return self._p_i

    def step(self, j: slice | int) -> BeliefArrays:
        """The states at path positions ``j`` of a ``(B, H + 1, …)`` batch."""
        out = BeliefArrays(self.feature, f_th=self.f_th, interesting=self.interesting,
                           mean=self._mean, variance=_take(self._var, j),
                           probs=self._probs)
        out._p_i = _take(self._p_i, j) if self._p_i is not None and self._p_i.ndim > 1 \
            else self._p_i
        return out


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a, copy=True)
    out.flags.writeable = False
    return out


def _take(a: np.ndarray | None, j: slice | int) -> np.ndarray | None:
    return None if a is None else a[:, j]
