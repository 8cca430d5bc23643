"""Unc. over the flight budget: one line per planner with a bootstrap band, per mission cell.

Each mission's recorded Unc. after every step (``steps.parquet``: ``budget_used_s``, ``unc``,
step 0 the prior at 0 s) is interpolated linearly onto a common budget grid and held at its
last value from the final step to the budget (the UAV stops when no move fits the rest). A
line is the mean over the cell's missions; its band the 95 % stratified bootstrap interval of
that mean (missions resampled within their root seed, a mission's whole curve together:
:func:`ippbench.statistics.stratified_bootstrap`). The II of the tables integrates the same
quantity, counting camera images from their capture time, so a discrete curve drawn between
steps is a slightly later picture of the same flight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ippbench.figures.output import display_name, new_figure
from ippbench.statistics import stratified_bootstrap
from ippbench.tables import PLANNER_ORDER

#: Points of the common budget grid.
GRID_POINTS = 101
#: Bootstrap resamples of a band (a figure needs fewer than a table's interval).
BAND_RESAMPLES = 1000
#: Columns a steps table needs for the curves.
STEP_COLUMNS = ("mission", "protocol", "label", "planner", "formulation", "seed",
                "mission_index", "step", "budget_used_s", "unc", "budget_s")


@dataclass(frozen=True)
class Curve:
    """The mean Unc. of one variant on one mission cell.

    Attributes:
        label, planner, formulation: The variant.
        budget_s: The budget grid in seconds, shape ``(P,)``.
        mean, lo, hi: Mean over missions and its 95 % interval, each ``(P,)``.
        n_missions: Missions averaged (those with a defined Unc.; an empty ROI has none).
    """

    label: str
    planner: str
    formulation: str
    budget_s: np.ndarray
    mean: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    n_missions: int


def mission_curves(steps: pd.DataFrame, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every mission's Unc. on ``grid``.

    Args:
        steps: Steps of one variant (:data:`STEP_COLUMNS`), any number of missions.
        grid: Budget points in seconds, shape ``(P,)``, increasing.

    Returns:
        ``(curves, seeds)``: shape ``(P, n)`` (a column per mission whose Unc. is defined at
        every step) and the root seed of each column, ``(n,)``.
    """
    cols, seeds = [], []
    for (seed, _), m in steps.sort_values("step").groupby(["seed", "mission_index"],
                                                         sort=True):
        unc = m["unc"].to_numpy(float)
        if np.isnan(unc).any():
            continue  # an empty ROI: no Unc. to draw
        cols.append(np.interp(grid, m["budget_used_s"].to_numpy(float), unc))
        seeds.append(seed)
    return (np.stack(cols, axis=1) if cols else np.zeros((len(grid), 0))), np.asarray(seeds)


def cell_curves(steps: pd.DataFrame, seed: int = 0) -> list[Curve]:
    """The curves of every variant (label, formulation) of one mission cell, built-in
    planners in the paper's order, then by label.

    Args:
        steps: Steps of one mission and protocol (:data:`STEP_COLUMNS`).
        seed: Seed of the bootstrap.
    """
    grid = np.linspace(0.0, float(steps["budget_s"].max()), GRID_POINTS)
    rank = {p: i for i, p in enumerate(PLANNER_ORDER)}
    variants = steps[["label", "planner", "formulation"]].drop_duplicates()
    variants = sorted(variants.itertuples(index=False),
                      key=lambda v: (rank.get(v.planner, 99), v.label, v.formulation))
    out = []
    for v in variants:
        sel = steps[(steps["label"] == v.label) & (steps["formulation"] == v.formulation)]
        curves, seeds = mission_curves(sel, grid)
        if not curves.shape[1]:
            continue
        mean, lo, hi = stratified_bootstrap(curves, lambda x: x.mean(axis=-1), seeds,
                                            n_boot=BAND_RESAMPLES, seed=seed)
        out.append(Curve(v.label, v.planner, v.formulation, grid, np.atleast_1d(mean),
                         np.atleast_1d(lo), np.atleast_1d(hi), curves.shape[1]))
    return out


def plot_unc_curves(curves: list[Curve], title: str) -> Figure:
    """One figure: every curve with its band (``gid`` of a line: ``"<label>/<formulation>"``).

    Args:
        curves: From :func:`cell_curves`.
        title: The figure's title (the mission cell).
    """
    fig = new_figure(6.4, 4.2)
    ax = fig.add_subplot()
    colours = [f"C{i}" for i in range(10)]
    for i, c in enumerate(curves):
        colour = colours[i % len(colours)]
        style = "-" if i < len(colours) else "--"
        ax.plot(c.budget_s, c.mean, style, color=colour, lw=1.6,
                gid=f"{c.label}/{c.formulation}",
                label=f"{display_name(c.label, c.planner, c.formulation)} (n={c.n_missions})")
        ax.fill_between(c.budget_s, c.lo, c.hi, color=colour, alpha=0.2, lw=0)
    ax.set_xlabel("budget used [s]")
    ax.set_ylabel("Unc. (normalised, lower is better)")
    ax.set_title(title)
    ax.set_xlim(0, max((float(c.budget_s[-1]) for c in curves), default=1.0))
    ax.grid(alpha=0.3)
    if curves:
        ax.legend(fontsize="small", frameon=False)
    return fig
