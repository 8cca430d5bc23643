"""The Static and Varying evaluation protocols (paper §V-A).

Static: ``f_th = 0.4, l_GP = 0.35``. Varying: ``f_th ~ U[0, 0.8]``, ``l_GP ~ U[0.15, 0.55]``
per mission. Hyperparameters are drawn from the mission's ``hyper`` stream, so they are the
same for every planner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippbench.config import ProtocolConfig
from ippbench.errors import IppbenchError, check_positive, check_range

__all__ = ["MissionHyper", "ProtocolConfig", "check_protocol", "fixed_classes",
           "sample_hyperparameters"]


@dataclass(frozen=True)
class MissionHyper:
    """Drawn hyperparameters of one mission."""

    f_th: float
    l_gp: float
    interesting_classes: tuple[int, ...]


def _range(name: str, value, lo: float, hi: float) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise IppbenchError(f"protocol.{name} must be a pair [low, high], got {value!r}") from None
    check_range(f"protocol.{name}[0]", a, lo, hi)
    check_range(f"protocol.{name}[1]", b, lo, hi)
    if a > b:
        raise IppbenchError(f"protocol.{name} must have low <= high, got {value!r}")
    return a, b


def check_protocol(cfg: ProtocolConfig) -> None:
    """Raise :class:`IppbenchError` unless ``cfg`` fixes or ranges each hyperparameter once."""
    for name in ("f_th", "l_gp"):
        fixed, rng = getattr(cfg, name), getattr(cfg, f"{name}_range")
        if (fixed is None) == (rng is None):
            raise IppbenchError(f"protocol {cfg.name!r} must set exactly one of protocol.{name} "
                                f"and protocol.{name}_range (got {fixed!r} and {rng!r})")
    if cfg.f_th is not None:
        check_range("f_th", cfg.f_th, 0.0, 1.0)
    else:
        _range("f_th_range", cfg.f_th_range, 0.0, 1.0)
    if cfg.l_gp is not None:
        check_positive("l_gp", cfg.l_gp)
    else:
        _range("l_gp_range", cfg.l_gp_range, 1e-6, 100.0)


def fixed_classes(classes, n_classes: int) -> tuple[int, ...]:
    """``mission.interesting_classes`` checked: a non-empty set of ids in ``0..K-1``.

    Raises:
        IppbenchError: Naming the value and what is allowed.
    """
    try:
        ids = sorted({int(c) for c in classes})
        ok = bool(ids) and all(int(c) == c for c in classes)
    except (TypeError, ValueError):
        ok = False
    if not ok or ids[0] < 0 or ids[-1] >= n_classes:
        raise IppbenchError(f"mission.interesting_classes must be a non-empty list of class "
                            f"ids in 0..{n_classes - 1} (or null), got {classes!r}")
    return tuple(ids)


def sample_hyperparameters(cfg: ProtocolConfig, feature: str, n_classes: int,
                           rng: np.random.Generator,
                           interesting_classes=None) -> MissionHyper:
    """Draw (or take) ``f_th``, ``l_GP`` and, for discrete missions, ``F_I``.

    ``interesting_classes`` (discrete, the mission config's) fixes ``F_I`` instead of the
    draw from ``f_th``; ``f_th`` is then its encoding ``1 − |F_I|/K``. The stream is used
    the same way either way, so the other draws of the mission do not change.
    """
    check_protocol(cfg)
    # always draw both so the stream's use does not depend on which values are fixed
    u = rng.random(2)
    f_th = cfg.f_th if cfg.f_th is not None else cfg.f_th_range[0] + u[0] * (
        cfg.f_th_range[1] - cfg.f_th_range[0])
    l_gp = cfg.l_gp if cfg.l_gp is not None else cfg.l_gp_range[0] + u[1] * (
        cfg.l_gp_range[1] - cfg.l_gp_range[0])
    order = rng.permutation(n_classes)
    classes: tuple[int, ...] = ()
    if feature == "discrete":
        n_int = int(np.clip(np.round(n_classes * (1.0 - f_th)), 1, n_classes))
        classes = tuple(sorted(int(c) for c in order[:n_int]))
        if interesting_classes is not None:
            classes = fixed_classes(interesting_classes, n_classes)
        f_th = 1.0 - len(classes) / n_classes  # the encoding the unified state uses
    return MissionHyper(float(f_th), float(l_gp), classes)
