"""Evaluation metrics: pure functions over arrays, computed against the TRUE terrain.

Uncertainty, RMSE and MLL are computed on the TRUE area of interest; mIoU and F1 on every
valid cell, for the interesting classes (so false positives outside it count).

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


def _confusion_counts(pred: np.ndarray, truth: np.ndarray, scored: np.ndarray,
                      n_classes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p, t = np.asarray(pred)[scored], np.asarray(truth)[scored]
    cm = np.bincount(t * n_classes + p, minlength=n_classes**2).reshape(n_classes, n_classes)
    tp = np.diag(cm).astype(float)
    return tp, cm.sum(axis=0) - tp, cm.sum(axis=1) - tp  # tp, fp, fn per class


def _macro(num: np.ndarray, den: np.ndarray) -> float:
    """Mean of ``num / den`` over the classes with ``den > 0``; NaN if there are none.

    A class with no true and no predicted cell has an undefined score (0/0): it is left out
    of the mean rather than counted as 0 (a class absent from a terrain would cap every map's
    score) or as 1 (a map would gain from a class it never had to find).
    """
    defined = den > 0
    if not defined.any():
        return float("nan")
    return float(np.mean(num[defined] / den[defined]))


def miou(pred: np.ndarray, truth: np.ndarray, scored: np.ndarray, n_classes: int,
         labels: np.ndarray) -> float:
    """Macro IoU of the interesting classes ``labels`` (``F_I``) over the cells ``scored``.

    ``scored`` is every valid cell of the terrain, not the true ROI: true positives, false
    positives and false negatives are counted everywhere, so calling a cell interesting
    outside the ROI costs (a map that labels every cell with an interesting class does not
    score 1). Per class ``IoU_c = TP_c / (TP_c + FP_c + FN_c)``; the mean runs over the
    classes of ``labels`` whose denominator is non-zero (:func:`_macro`). Equals
    scikit-learn's ``jaccard_score(truth[scored], pred[scored], labels=sorted(F_I),
    average="macro", zero_division=np.nan)`` up to that convention. ``pred`` is the arg-max
    class map, shape ``(n,)``; NaN if no cell is scored.
    """
    if not np.any(scored):
        return float("nan")
    tp, fp, fn = _confusion_counts(pred, truth, scored, n_classes)
    lab = np.asarray(labels, dtype=np.int64)
    return _macro(tp[lab], (tp + fp + fn)[lab])


def f1(pred: np.ndarray, truth: np.ndarray, scored: np.ndarray, n_classes: int,
       labels: np.ndarray) -> float:
    """Macro F1 of the interesting classes ``labels`` over the cells ``scored`` (see
    :func:`miou`): ``F1_c = 2 TP_c / (2 TP_c + FP_c + FN_c)``."""
    if not np.any(scored):
        return float("nan")
    tp, fp, fn = _confusion_counts(pred, truth, scored, n_classes)
    lab = np.asarray(labels, dtype=np.int64)
    return _macro(2 * tp[lab], (2 * tp + fp + fn)[lab])
