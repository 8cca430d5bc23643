"""Evaluation metrics: pure functions over arrays, computed on the TRUE area of interest.

``ξ_I = {x : F(x) >= f_th}`` (continuous) or ``{x : F(x) ∈ F_I}`` (discrete), taken from
ground truth, never from the belief. All arrays are flat over the ``n = G*G`` map cells.
Tables report accuracy metrics ×100 (as the paper does); these functions return raw
fractions. A metric that does not apply to a feature type, or whose ROI is empty, is NaN.
"""

from __future__ import annotations

import numpy as np


def roi_continuous(truth: np.ndarray, f_th: float) -> np.ndarray:
    """Boolean ROI mask ``F(x) >= f_th``; ``truth`` shape ``(n,)`` -> ``(n,)``."""
    return np.asarray(truth) >= f_th


def roi_discrete(truth: np.ndarray, interesting: np.ndarray) -> np.ndarray:
    """Boolean ROI mask ``F(x) ∈ F_I``; ``truth`` int shape ``(n,)`` -> ``(n,)``."""
    return np.isin(np.asarray(truth), np.asarray(interesting))


def unc_continuous(var_t: np.ndarray, var_0: np.ndarray, roi: np.ndarray) -> float:
    """Unc. = ``log(1 + tr Σ_t[ξ_I]) / log(1 + tr Σ_0[ξ_I])``.

    Args:
        var_t: Posterior variances, shape ``(n,)``.
        var_0: Prior variances, shape ``(n,)``.
        roi: ROI mask, shape ``(n,)``.
    """
    if not roi.any():
        return float("nan")
    return float(np.log1p(var_t[roi].sum()) / np.log1p(var_0[roi].sum()))


def unc_discrete(h_t: np.ndarray, h_0: np.ndarray, roi: np.ndarray) -> float:
    """Unc. = ``Σ_{ξ_I} H_t / Σ_{ξ_I} H_0`` with Shannon entropies ``H`` (shape ``(n,)``)."""
    if not roi.any():
        return float("nan")
    return float(h_t[roi].sum() / h_0[roi].sum())


def information_integral(budget_used_s: np.ndarray, unc: np.ndarray, budget_s: float,
                         step_s: float = 1.0, hold: bool = False) -> float:
    """II = ``1 − (1/B) ∫_0^B Unc(b) db``.

    The Unc. curve starts at ``(0, 1)`` and is held at its last value after the mission
    ends. Between records it is either linearly interpolated (``hold=False``: point samples
    arrive continuously along a segment) or held at the last record (``hold=True``: the
    records are camera captures, and an image counts from its capture time, not before).
    The curve is evaluated on a fixed grid of ``step_s`` seconds and integrated by the
    trapezoid rule, except that a held curve is integrated exactly (it is piecewise
    constant).

    Args:
        budget_used_s: Budget used at each record, non-decreasing, shape ``(T,)``.
        unc: Unc. at each record, shape ``(T,)``.
        budget_s: Mission budget ``B`` in seconds.
        step_s: Integration grid spacing in seconds (linear curves).
        hold: Step-hold instead of linear interpolation.
    """
    unc = np.asarray(unc, float)
    b_rec = np.asarray(budget_used_s, float)
    if np.isnan(unc).any():
        return float("nan")
    if hold:
        # piecewise constant: unc[i] holds on [b_i, b_{i+1}), the last one up to B
        edges = np.clip(np.append(b_rec, budget_s), 0.0, budget_s)
        area = float(np.sum(unc * np.diff(edges))) + float(b_rec[0]) * 1.0
        return float(1.0 - area / budget_s)
    n = int(np.ceil(budget_s / step_s - 1e-9))
    b = np.minimum(np.arange(n + 1) * step_s, budget_s)
    curve = np.interp(b, b_rec, unc)  # np.interp holds the end values
    return float(1.0 - np.trapezoid(curve, b) / budget_s)


def rmse(mean: np.ndarray, truth: np.ndarray, roi: np.ndarray) -> float:
    """``sqrt(mean_{ξ_I} (μ − F)²)``; shapes ``(n,)``."""
    if not roi.any():
        return float("nan")
    return float(np.sqrt(np.mean((mean[roi] - truth[roi]) ** 2)))


def mll(mean: np.ndarray, var: np.ndarray, truth: np.ndarray, roi: np.ndarray) -> float:
    """Mean Gaussian negative log predictive density over ``ξ_I``.

    ``mean(0.5 log(2π σ²) + (F − μ)² / (2 σ²))`` (a division, not the multiplication of a
    published reference implementation). Shapes ``(n,)``.
    """
    if not roi.any():
        return float("nan")
    v = var[roi]
    return float(np.mean(0.5 * np.log(2 * np.pi * v) + (truth[roi] - mean[roi]) ** 2 / (2 * v)))


def _confusion_counts(pred: np.ndarray, truth: np.ndarray, roi: np.ndarray,
                      n_classes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p, t = np.asarray(pred)[roi], np.asarray(truth)[roi]
    cm = np.bincount(t * n_classes + p, minlength=n_classes**2).reshape(n_classes, n_classes)
    tp = np.diag(cm).astype(float)
    return tp, cm.sum(axis=0) - tp, cm.sum(axis=1) - tp  # tp, fp, fn per class


def miou(pred: np.ndarray, truth: np.ndarray, roi: np.ndarray, n_classes: int,
         labels: np.ndarray) -> float:
    """Macro IoU over the classes ``labels`` on the ROI cells.

    The ROI holds only interesting classes, so ``labels`` is ``F_I``: averaging over all K
    classes would add a 0 for every class with no true cell there and cap the score at
    ``|F_I|/K``. Equals scikit-learn's ``jaccard_score(truth[roi], pred[roi],
    labels=sorted(F_I), average="macro", zero_division=0)``. ``pred`` is the arg-max class
    map, shape ``(n,)``.
    """
    if not roi.any():
        return float("nan")
    tp, fp, fn = _confusion_counts(pred, truth, roi, n_classes)
    lab = np.asarray(labels, dtype=np.int64)
    tp, den = tp[lab], (tp + fp + fn)[lab]
    return float(np.mean(np.divide(tp, den, out=np.zeros_like(tp), where=den > 0)))


def f1(pred: np.ndarray, truth: np.ndarray, roi: np.ndarray, n_classes: int,
       labels: np.ndarray) -> float:
    """Macro F1 over the classes ``labels`` (``F_I``) on the ROI cells (see :func:`miou`).

    Equals scikit-learn's ``f1_score(truth[roi], pred[roi], labels=sorted(F_I),
    average="macro", zero_division=0)``.
    """
    if not roi.any():
        return float("nan")
    tp, fp, fn = _confusion_counts(pred, truth, roi, n_classes)
    lab = np.asarray(labels, dtype=np.int64)
    tp, den = tp[lab], (2 * tp + fp + fn)[lab]
    return float(np.mean(np.divide(2 * tp, den, out=np.zeros_like(tp), where=den > 0)))
