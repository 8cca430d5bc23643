"""A forest plot of the paired comparisons behind the paper's claims.

One row per comparison of :data:`ippbench.tables.PAIRED_COMPARISONS` and mission cell where
both sides ran on the same missions (:func:`ippbench.tables.paired_results`, the numbers of
``paired.md``). Left: the mean paired difference ``A − B`` of the metric (×100) with its 95 %
interval (missions resampled within their root seed), a line at 0. Right: the probability
that A scores better than B on a mission (ties ½) with its interval, a line at ½. A claim
"A ≥ B" is supported where the left interval lies right of 0 and the right one right of ½.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ippbench.figures.output import display_name, new_figure
from ippbench.tables import DIRECTION, paired_results


def forest_rows(episodes: pd.DataFrame, metric: str = "ii") -> list[dict]:
    """The rows of the forest plot, top to bottom.

    Returns:
        One dict per comparison and cell: ``name`` (``"MCTS (ours) − Greedy (ours) ·
        continuous/static"``: the built-in labels under the paper's names),
        ``mean``, ``lo``, ``hi`` (×100), ``p_better``, ``p_lo``, ``p_hi`` and ``n`` (pairs).
    """
    rows = []
    direction = DIRECTION.get(metric, 1)
    for (pa, fa), (pb, fb), mission, protocol, res in paired_results(episodes, metric):
        p, p_lo, p_hi = res["poi"], res["poi_lo"], res["poi_hi"]
        if direction < 0:  # "better" is lower: P(A better) = 1 − P(A > B)
            p, p_lo, p_hi = 1 - p, 1 - p_hi, 1 - p_lo
        name = f"{display_name(pa, pa, fa)} − {display_name(pb, pb, fb)}"
        rows.append({"name": f"{name} · {mission}/{protocol}",
                     "mean": res["mean"] * 100, "lo": res["lo"] * 100,
                     "hi": res["hi"] * 100, "p_better": p, "p_lo": p_lo, "p_hi": p_hi,
                     "n": res["n"]})
    return rows


def plot_forest(rows: list[dict], metric: str = "ii") -> Figure:
    """The forest plot of ``rows`` (:func:`forest_rows`); the error bars of the left panel
    carry ``gid="difference"``, those of the right ``gid="p_better"``."""
    n = max(len(rows), 1)
    fig = new_figure(11.0, max(2.6, 1.2 + 0.32 * n))
    left, right = fig.subplots(1, 2, sharey=True, width_ratios=(3, 2))
    y = np.arange(len(rows))[::-1]
    if rows:
        mean = np.array([r["mean"] for r in rows])
        err = np.array([[r["mean"] - r["lo"], r["hi"] - r["mean"]] for r in rows]).T
        left.errorbar(mean, y, xerr=err, fmt="o", color="C0", capsize=3, gid="difference")
        p = np.array([r["p_better"] for r in rows])
        perr = np.array([[r["p_better"] - r["p_lo"], r["p_hi"] - r["p_better"]]
                         for r in rows]).T
        right.errorbar(p, y, xerr=perr, fmt="s", color="C1", capsize=3, gid="p_better")
    left.axvline(0.0, color="grey", lw=1)
    right.axvline(0.5, color="grey", lw=1)
    left.set_yticks(y, [f"{r['name']} (n={r['n']})" for r in rows], fontsize="small")
    arrow = "↑" if DIRECTION.get(metric, 1) > 0 else "↓"
    left.set_xlabel(f"A − B of {metric}{arrow} (×100), mean [95 % CI]")
    right.set_xlabel("P(A better than B on a mission) [95 % CI]")
    right.set_xlim(-0.02, 1.02)
    for ax in (left, right):
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle("paired comparisons on the same missions")
    return fig
