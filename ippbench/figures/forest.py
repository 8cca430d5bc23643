"""A forest plot of paired comparisons: the paper's claims, or the ones a user chooses.

One row per comparison (by default :data:`ippbench.tables.PAIRED_COMPARISONS`; or those of
``ippbench plot --baseline/--compare``, :mod:`ippbench.comparisons`) and mission cell where
both sides ran on the same missions (:func:`ippbench.tables.paired_results`, the numbers of
``paired.md``). Left: the mean paired difference ``A − B`` of the metric (accuracy ×100,
time in ms) with its 95 %
interval (missions resampled within their root seed), a line at 0. Right: the probability
that A scores better than B on a mission (ties ½) with its interval, a line at ½. A claim
"A ≥ B" is supported where the left interval lies right of 0 and the right one right of ½.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ippbench.comparisons import Comparison
from ippbench.figures.output import display_name, new_figure
from ippbench.tables import DIRECTION, paired_results


def forest_rows(episodes: pd.DataFrame, metric: str = "ii",
                comparisons: list[Comparison] | None = None) -> list[dict]:
    """The rows of the forest plot, top to bottom.

    Returns:
        One dict per comparison and cell: ``name`` (``"MCTS (unified) − Greedy (unified) ·
        continuous/static"``: the built-in labels under the paper's names), ``mean``,
        ``lo``, ``hi`` (in ``unit``: ×100 or ms), ``p_better``, ``p_lo``, ``p_hi``, ``n``
        (pairs) and ``flags`` (:func:`ippbench.comparisons.flags`).
    """
    rows = []
    direction = DIRECTION.get(metric, 1)
    planner_of = dict(zip(episodes["label"], episodes["planner"], strict=False))
    results, _missing = paired_results(episodes, metric, comparisons)
    for res in results:
        p, p_lo, p_hi = res["poi"], res["poi_lo"], res["poi_hi"]
        if direction < 0:  # "better" is lower: P(A better) = 1 − P(A > B)
            p, p_lo, p_hi = 1 - p, 1 - p_hi, 1 - p_lo
        la, lb = res["a_label"], res["b_label"]
        name = (f"{display_name(la, planner_of[la], res['a_formulation'])} − "
                f"{display_name(lb, planner_of[lb], res['b_formulation'])}")
        rows.append({"name": f"{name} · {res['mission']}/{res['protocol']}",
                     "mean": res["mean"], "lo": res["lo"], "hi": res["hi"],
                     "unit": res["unit"], "p_better": p, "p_lo": p_lo, "p_hi": p_hi,
                     "n": res["n"], "flags": res["flags"]})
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
    # a comparison of fewer than 10 pairs or one seed carries a dagger, its reason below
    left.set_yticks(y, [f"{r['name']} (n={r['n']}){' †' if r.get('flags') else ''}"
                        for r in rows], fontsize="small")
    arrow = "↑" if DIRECTION.get(metric, 1) > 0 else "↓"
    unit = rows[0].get("unit", "×100") if rows else "×100"
    left.set_xlabel(f"A − B of {metric}{arrow} ({unit}), mean [95 % CI]")
    if any(r.get("flags") for r in rows):
        fig.supxlabel("† " + "; ".join(sorted({f for r in rows for f in
                                              r.get("flags", "").split("; ") if f}))
                      + ": read the interval with care", fontsize="small")
    right.set_xlabel("P(A better than B on a mission) [95 % CI]")
    right.set_xlim(-0.02, 1.02)
    for ax in (left, right):
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle("paired comparisons on the same missions")
    return fig
