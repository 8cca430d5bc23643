"""The numbers of the results browser: everything its pages show, as plain JSON values.

Computed from the tables the results store's loaders return
(:func:`ippbench.figures.report.load_runs`) with the project's own functions, so the pages
only select and draw, never compute a statistic:

* ``overview``: :func:`ippbench.aggregate.aggregate` per mission cell (mean and std over
  seeds), accuracy ×100;
* ``pairs``: :func:`ippbench.aggregate.paired_difference` of every *ordered* pair of variants
  (label, formulation) of a cell and every metric of its feature
  (:data:`ippbench.tables.FEATURE_METRICS`), ×100 (``poi``, ``P(A > B)``, stays a
  probability). Ordered, because ``A − B`` and ``B − A`` resample different row orders, so
  the mirror of one is not exactly the other; a cell with more than
  :data:`MAX_COMPARED_VARIANTS` variants is compared among its first ones only (built-ins in
  the paper's order, then by label) and says which it left out;
* ``curves``: :func:`ippbench.figures.curves.cell_curves` (Unc. over budget with its
  bootstrap band);
* ``missions``: one row per finished mission with its metrics.
"""

from __future__ import annotations

import json
import math
import os
from concurrent.futures import ProcessPoolExecutor
from itertools import permutations

import numpy as np
import pandas as pd

from ippbench.aggregate import GROUP, METRICS, aggregate, paired_difference
from ippbench.figures.curves import cell_curves
from ippbench.figures.output import display_name
from ippbench.tables import DIRECTION, FEATURE_METRICS, PLANNER_ORDER, missions_in
from ippbench.threads import one_blas_thread

#: Most variants of one cell whose ordered pairs are compared: ``k (k − 1)`` comparisons
#: per metric, each two bootstraps of 2000 resamples (about 0.1–0.3 s at 300 pairs).
MAX_COMPARED_VARIANTS = 10
#: The fields of :func:`~ippbench.aggregate.paired_difference` shown, and whether each is
#: in the metric's unit (scaled ×100 like the tables) rather than a count or probability.
PAIR_FIELDS = {"mean": True, "lo": True, "hi": True, "n": False, "n_seeds": False,
               "seed_std": True, "n_unscored": False, "poi": False, "poi_lo": False,
               "poi_hi": False}
#: Columns of a mission row (beside its variant's key) on the Missions page.
MISSION_COLUMNS = ("mission", "protocol", "seed", "mission_index", "label", "formulation",
                   "planner", "ii", "unc", "rmse", "mll", "miou", "f1",
                   "replan_time_median_s", "n_steps", "roi_cells")
#: Metric names as the tables print them.
METRIC_NAMES = {"ii": "II", "unc": "Unc.", "rmse": "RMSE", "mll": "MLL", "miou": "mIoU",
                "f1": "F1", "replan_time_median_s": "replanning time [s]"}


def variant_key(label: str, formulation: str) -> str:
    """The key of a variant on the pages: ``label (formulation)``."""
    return f"{label} ({formulation})"


def _clean(value):
    """A JSON value: NaN and infinities as ``null``, numpy scalars as Python ones."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def cell_variants(cell: pd.DataFrame) -> list[dict]:
    """The variants of one cell in the tables' order (built-in planners as the paper
    orders them, then by label, then formulation)."""
    rank = {p: i for i, p in enumerate(PLANNER_ORDER)}
    v = cell[["label", "planner", "formulation"]].drop_duplicates()
    rows = sorted(v.itertuples(index=False),
                  key=lambda r: (rank.get(r.label, 99), str(r.label), str(r.formulation)))
    return [{"key": variant_key(r.label, r.formulation), "label": r.label,
             "formulation": r.formulation, "planner": r.planner,
             "name": display_name(r.label, r.planner, r.formulation)} for r in rows]


def overview_rows(cell: pd.DataFrame) -> list[dict]:
    """:func:`~ippbench.aggregate.aggregate` of one cell: per variant ``n_seeds``,
    ``n_missions`` (per seed, the minimum), ``n_empty_roi`` and ``<metric>_mean``/``_std``
    in report units (accuracy ×100, times in seconds)."""
    agg = aggregate(cell)
    out = []
    for _, r in agg.iterrows():
        row = {"key": variant_key(r["label"], r["formulation"]), "label": r["label"],
               "formulation": r["formulation"], "n_seeds": int(r["n_seeds"]),
               "n_missions": int(r["n_missions"]), "n_empty_roi": int(r["n_empty_roi"])}
        for m, scaled in METRICS.items():
            if f"{m}_mean" in r:
                f = 100.0 if scaled else 1.0
                row[f"{m}_mean"] = float(r[f"{m}_mean"]) * f
                row[f"{m}_std"] = float(r[f"{m}_std"]) * f
        out.append(row)
    return out


def report_pair(result: dict) -> dict:
    """A :func:`~ippbench.aggregate.paired_difference` result in report units (the
    :data:`PAIR_FIELDS`, those in the metric's unit ×100)."""
    return {k: (float(result[k]) * 100.0 if scaled else result[k])
            for k, scaled in PAIR_FIELDS.items()}


def _pair_task(task: tuple[pd.DataFrame, str, dict, dict]) -> dict:
    cell, metric, a, b = task
    with one_blas_thread():
        return report_pair(paired_difference(cell, metric, a, b))


def cell_pair_tasks(cell: pd.DataFrame, variants: list[dict], metrics: list[str]
                    ) -> tuple[list[tuple[str, str, str]], list[tuple], list[str]]:
    """The comparisons of one cell: ``(keys, tasks, left_out)``, ``keys[i] = (A, B,
    metric)`` for ``tasks[i]``, the variants past :data:`MAX_COMPARED_VARIANTS` left out."""
    compared, left_out = variants[:MAX_COMPARED_VARIANTS], variants[MAX_COMPARED_VARIANTS:]
    cols = list(dict.fromkeys(["mission", "mission_hash", "protocol", "seed",
                               "mission_index", "label", "formulation", *metrics]))
    slim = cell[cols]
    keys, tasks = [], []
    for va, vb in permutations(compared, 2):
        sel_a = {"label": va["label"], "formulation": va["formulation"]}
        sel_b = {"label": vb["label"], "formulation": vb["formulation"]}
        for m in metrics:
            keys.append((va["key"], vb["key"], m))
            tasks.append((slim, m, sel_a, sel_b))
    return keys, tasks, [v["key"] for v in left_out]


def run_tasks(fn, tasks: list, workers: int) -> list:
    """``[fn(t) for t in tasks]``, in ``workers`` processes when more than one."""
    if workers <= 1 or len(tasks) < 8:
        return [fn(t) for t in tasks]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(fn, tasks, chunksize=max(1, len(tasks) // (4 * workers))))


def default_workers() -> int:
    """Processes for the comparisons and panels: every core this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
        else (os.cpu_count() or 1)


def mission_rows(episodes: pd.DataFrame) -> dict:
    """The Missions page's table: ``{"columns": [...], "rows": [[...], ...]}`` (metrics as
    recorded, in ``[0, 1]``; the page scales them)."""
    cols = [c for c in MISSION_COLUMNS if c in episodes]
    df = episodes[cols].sort_values(["mission", "protocol", "seed", "mission_index", "label",
                                     "formulation"], kind="stable")
    return {"columns": cols, "rows": _clean(df.to_numpy(dtype=object).tolist())}


def build_data(episodes: pd.DataFrame, steps: pd.DataFrame, workers: int = 1) -> dict:
    """Everything the pages show except the panels and provenance.

    Args:
        episodes: Finished missions (:func:`ippbench.figures.report.load_runs`), of one
            variant per :data:`ippbench.aggregate.GROUP`.
        steps: Their steps (``ippbench.figures.curves.STEP_COLUMNS``).
        workers: Processes for the paired comparisons.

    Returns:
        ``{"metrics", "cells", "missions"}``, JSON-ready; each cell has ``mission``,
        ``protocol``, ``feature``, ``metrics``, ``variants``, ``overview``, ``pairs``
        (``pairs[A][B][metric]``: :func:`report_pair`), ``left_out`` and ``curves``.
    """
    cells, keys, tasks, spans = [], [], [], []
    for mission, feature in missions_in(episodes):
        for protocol in sorted(set(episodes.loc[episodes["mission"] == mission,
                                                "protocol"])):
            cell = episodes[(episodes["mission"] == mission)
                            & (episodes["protocol"] == protocol)]
            variants = cell_variants(cell)
            metrics = [m for m in FEATURE_METRICS.get(feature, ("ii", "unc"))
                       if m in cell and cell[m].notna().any()]
            k, t, left_out = cell_pair_tasks(cell, variants, metrics)
            spans.append((len(keys), len(keys) + len(k)))
            keys += k
            tasks += t
            st = steps[(steps["mission"] == mission) & (steps["protocol"] == protocol)]
            curves = [{"key": variant_key(c.label, c.formulation),
                       "name": display_name(c.label, c.planner, c.formulation),
                       "budget_s": c.budget_s.tolist(), "mean": c.mean.tolist(),
                       "lo": c.lo.tolist(), "hi": c.hi.tolist(), "n": c.n_missions}
                      for c in cell_curves(st)]
            cells.append({"id": f"{mission}/{protocol}", "mission": mission,
                          "protocol": protocol, "feature": feature, "metrics": metrics,
                          "variants": variants, "overview": overview_rows(cell),
                          "left_out": left_out, "curves": curves})
    results = run_tasks(_pair_task, tasks, workers)
    for cell, (lo, hi) in zip(cells, spans, strict=True):
        pairs: dict = {}
        for (a, b, m), res in zip(keys[lo:hi], results[lo:hi], strict=True):
            pairs.setdefault(a, {}).setdefault(b, {})[m] = res
        cell["pairs"] = pairs
    metric_info = {m: {"name": METRIC_NAMES[m], "scaled": scaled,
                       "direction": DIRECTION.get(m, 1)} for m, scaled in METRICS.items()}
    return _clean({"metrics": metric_info, "group": GROUP, "cells": cells,
                   "missions": mission_rows(episodes)})


def to_js(name: str, data: dict) -> bytes:
    """``data`` as a script that sets ``window[name]``: a page opened from ``file://`` may
    load a script but not fetch a JSON file beside it (Chromium refuses)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=False)
    # "</" inside a string would end an inline script; escaping it costs nothing here
    text = text.replace("</", "<\\/")
    return f"window.{name} = {text};\n".encode()

