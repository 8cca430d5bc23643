"""Uncertainty of categorical distributions: Shannon entropy and its exponential."""

from __future__ import annotations

import numpy as np

#: Probabilities are clipped to this floor before logs, so entropies stay finite.
P_FLOOR = 1e-12


def shannon_entropy(probs: np.ndarray) -> np.ndarray:
    """Shannon entropy in nats of each row of ``probs`` (shape ``(..., K)``) -> ``(...)``."""
    return -(probs * np.log(np.maximum(probs, P_FLOOR))).sum(axis=-1)


def uncertainty_of(probs: np.ndarray, measure: str) -> np.ndarray:
    """``entropy`` (nats) or ``exp_entropy`` (``exp`` of it, in ``[1, K]``) per row."""
    h = shannon_entropy(probs)
    if measure == "entropy":
        return h
    if measure == "exp_entropy":
        return np.exp(h)
    raise ValueError(f"categorical maps measure 'entropy' or 'exp_entropy', not {measure!r}")
