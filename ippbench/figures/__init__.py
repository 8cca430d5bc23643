"""Figures of a benchmark's results (matplotlib, Agg canvas; every figure as PNG and PDF).

* :mod:`~ippbench.figures.curves` — Unc. over the flight budget, one line per planner with
  a bootstrap band, one figure per mission cell (``steps.parquet``).
* :mod:`~ippbench.figures.panel` — one mission like the paper's Fig. 3: ground truth, map
  mean or class map, unified belief ``p_I``, and the flown path with its measurement
  points, from a replay of the recorded flight (:mod:`ippbench.replay`).
* :mod:`~ippbench.figures.forest` — the paired differences behind the paper's claims, with
  their intervals, and the probability that A beats B on a mission.
* :mod:`~ippbench.figures.report` — :func:`make_figures`, what ``ippbench plot`` runs.

Figures are built on :class:`matplotlib.figure.Figure` with an Agg canvas, never through
``pyplot``: no global figure registry, no backend selection, nothing left open.
"""

from __future__ import annotations

from ippbench.figures.report import make_figures

__all__ = ["make_figures"]
