"""Robust aggregates and bootstrap confidence intervals over missions (beyond the paper).

The paper reports mean (std over three seeds). These add the statistics rliable
(Agarwal et al., "Deep RL at the Edge of the Statistical Precipice", NeurIPS 2021) made
customary, computed on the *paired* missions of this harness (common random numbers: two
planners fly the same terrain, start and sensor noise):

* :func:`interquartile_mean` — the mean of the middle 50 % of the scores (rliable's IQM).
* :func:`probability_of_improvement` — ``P(A > B)`` over paired missions, ties counted ½.
* :func:`stratified_bootstrap` — a percentile-bootstrap interval of any such statistic in
  which missions are resampled *within* their stratum (a root seed, or a mission cell), each
  stratum keeping its size, and everything recorded for one mission (both planners' scores,
  a whole Unc. curve) is resampled together.

The resampling is :func:`scipy.stats.bootstrap`: each stratum is one of its independent
samples, so scipy resamples the strata independently, each with its own size. rliable 1.2.0
itself is not used: it pins ``arch < 8``, whose 7.x releases do not import under pandas 3
(this project's pandas), and its stratified bootstrap draws from numpy's global random state,
which nothing in ippbench may touch.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.stats

#: A statistic over missions: reduces the last axis of an array ``(..., n)`` to ``(...)``,
#: element-wise over the leading axes (which may include a batch axis of resamples).
Statistic = Callable[[np.ndarray], np.ndarray]

#: Resampled values held in memory at once (float64: about 160 MB); larger problems are
#: resampled in batches.
_BATCH_VALUES = 20_000_000


def interquartile_mean(x: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """Interquartile mean: the mean after cutting ``⌊n/4⌋`` values from each end.

    The 25 % trimmed mean of :func:`scipy.stats.trim_mean`, the definition of rliable's
    ``aggregate_iqm``: ``[1, …, 8]`` keeps ``3, 4, 5, 6`` (mean 4.5).

    Args:
        x: Scores, shape ``(..., n)`` (``n >= 1``) along ``axis``.
        axis: The axis of the missions.

    Returns:
        The IQM, shape of ``x`` without ``axis`` (a float for 1-D input).
    """
    return scipy.stats.trim_mean(np.asarray(x, float), 0.25, axis=axis)


def probability_of_improvement(a: np.ndarray, b: np.ndarray, axis: int = -1
                               ) -> np.ndarray | float:
    """``P(A > B)`` on paired missions: the share of missions on which ``a`` beats ``b``,
    a tie counting ½ (the Mann–Whitney convention rliable uses, but between the two scores
    of the *same* mission rather than between all pairs of runs).

    Args:
        a, b: Scores of A and B on the same missions, equal shapes ``(..., n)``.
        axis: The axis of the missions.

    Returns:
        ``mean(1[a > b] + ½·1[a = b])`` along ``axis``, in ``[0, 1]``; higher is better for
        A when the metric is (for a lower-is-better metric, ``1 −`` this is ``P(A better)``).
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        raise ValueError(f"paired scores need equal shapes, got {a.shape} and {b.shape}")
    return np.mean((a > b) + 0.5 * (a == b), axis=axis)


def stratified_bootstrap(values: np.ndarray, statistic: Statistic,
                         strata: np.ndarray | None = None, *, n_boot: int = 2000,
                         confidence: float = 0.95,
                         seed: int | np.random.SeedSequence = 0
                         ) -> tuple[np.ndarray | float, np.ndarray | float,
                                    np.ndarray | float]:
    """``statistic`` of ``values`` and its percentile-bootstrap confidence interval.

    A resample draws, within every stratum, as many missions as the stratum holds, with
    replacement (:func:`scipy.stats.bootstrap` with one independent sample per stratum); a
    mission's whole slice ``values[..., i]`` travels together, so the two sides of a paired
    comparison (``values[0]``, ``values[1]``) or the points of one mission's curve stay
    paired. A stratum of one mission resamples to itself: it enters every resample as it is.

    Args:
        values: Shape ``(..., n)``: the last axis the ``n >= 1`` missions.
        statistic: Reduces the last axis, element-wise over the leading ones (e.g.
            ``lambda x: x[0].mean(-1) - x[1].mean(-1)``); it is called on ``values`` and on
            resamples of shape ``(..., batch, n)``.
        strata: Stratum label of every mission, shape ``(n,)``; ``None``: one stratum.
        n_boot: Number of bootstrap resamples (>= 1).
        confidence: Coverage of the interval, in ``(0, 1)``.
        seed: Seed of the resampling (the same seed gives the same interval).

    Returns:
        ``(estimate, lo, hi)``, each of the statistic's shape (floats for a scalar
        statistic). Without any stratum of two or more missions, ``lo = hi = estimate``.
    """
    values = np.asarray(values, float)
    n = values.shape[-1]
    if n < 1:
        raise ValueError("stratified_bootstrap needs at least one mission")
    labels = np.zeros(n, int) if strata is None else np.asarray(strata)
    if labels.shape != (n,):
        raise ValueError(f"strata must have shape ({n},), got {labels.shape}")
    groups = [values[..., labels == s] for s in np.unique(labels)]
    fixed = [g for g in groups if g.shape[-1] < 2]
    free = tuple(g for g in groups if g.shape[-1] >= 2)
    estimate = statistic(values)
    if not free:
        return _out(estimate), _out(estimate), _out(estimate)

    def joined(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        lead = samples[0].shape[:-1]
        # a resample carries a batch axis before the missions' one; the fixed missions
        # (one-mission strata) are the same in every resample of the batch
        extra = [np.broadcast_to(f if f.ndim == len(lead) + 1 else f[..., None, :],
                                 (*lead, f.shape[-1])) for f in fixed]
        return statistic(np.concatenate([*samples, *extra], axis=-1))

    batch = max(1, _BATCH_VALUES // max(values.size, 1))
    res = scipy.stats.bootstrap(free, joined, n_resamples=int(n_boot), batch=batch,
                                vectorized=True, paired=False, axis=-1,
                                confidence_level=confidence, method="percentile",
                                rng=np.random.default_rng(seed))
    ci = res.confidence_interval
    return _out(estimate), _out(ci.low), _out(ci.high)


def _out(x: np.ndarray | float) -> np.ndarray | float:
    x = np.asarray(x, float)
    return float(x) if x.ndim == 0 else x


def paired_statistics(a: np.ndarray, b: np.ndarray, strata: np.ndarray | None = None, *,
                      n_boot: int = 2000, seed: int = 0) -> dict[str, float]:
    """Robust paired comparison of A and B on the same missions, with bootstrap intervals.

    Args:
        a, b: Scores of A and B, shape ``(n,)``, paired by position (``n >= 1``).
        strata: Stratum of every mission (e.g. its root seed), shape ``(n,)``.
        n_boot, seed: As :func:`stratified_bootstrap`.

    Returns:
        ``iqm_a``, ``iqm_b`` (:func:`interquartile_mean` of each side); ``iqm_diff`` =
        ``iqm_a − iqm_b`` with its 95 % interval ``iqm_lo``, ``iqm_hi``; ``poi``
        (:func:`probability_of_improvement` ``P(A > B)``) with ``poi_lo``, ``poi_hi``. Both
        sides of a mission are resampled together.
    """
    pairs = np.stack([np.asarray(a, float), np.asarray(b, float)])

    def both(x: np.ndarray) -> np.ndarray:  # (2, ..., n) -> (2, ...): one resampling for both
        iqm = interquartile_mean(x)
        return np.stack([iqm[0] - iqm[1], probability_of_improvement(x[0], x[1])])

    est, lo, hi = stratified_bootstrap(pairs, both, strata, n_boot=n_boot, seed=seed)
    iqm = interquartile_mean(pairs)
    return {"iqm_a": float(iqm[0]), "iqm_b": float(iqm[1]),
            "iqm_diff": float(est[0]), "iqm_lo": float(lo[0]), "iqm_hi": float(hi[0]),
            "poi": float(est[1]), "poi_lo": float(lo[1]), "poi_hi": float(hi[1])}


__all__ = ["interquartile_mean", "paired_statistics", "probability_of_improvement",
           "stratified_bootstrap"]
