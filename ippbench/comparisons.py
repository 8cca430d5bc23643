"""Paired comparisons chosen by name: which rows are compared, in which mission cells.

A *side* of a comparison names rows the way tables and ``ippbench summarize`` show them:

* ``LABEL`` — every row of that label (the ``label`` column: ``planner.label``, by default
  the planner's name, e.g. ``greedy``, ``my_planner``); a built-in planner's paper name
  (``RL-Ours``, ``Greedy``) stands for its default label;
* ``LABEL (FORMULATION)`` — only the rows of that formulation, written as the config value
  (``greedy (ours)``, ``greedy (prev)``, ``mcts (ours-H0)``) or as tables and figures
  display it (``greedy (unified)``, ``mcts (unified-H0)``).

An unqualified label is enough wherever it ran under one formulation in a mission cell;
where it ran under several, the comparison is refused with the qualified names to write.
Every comparison is made within each mission cell (mission, protocol) on the missions both
sides flew (:func:`ippbench.aggregate.paired_difference`); a cell where only one side ran is
reported as a *missing partner*, never dropped silently.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ippbench.aggregate import METRICS, paired_difference
from ippbench.errors import IppbenchError, unknown_name_error

#: Mission names listed first (the synthetic missions), then any other in sorted order.
MISSION_ORDER = ("continuous", "discrete")
#: The paper's names of the built-in planners under their default labels.
PLANNER_NAMES = {"rl_ours": "RL-Ours", "rl_ours_residual": "RL-Ours-Residual",
                 "rl_base_c": "RL-Base-C", "rl_base_d": "RL-Base-D",
                 "mcts": "MCTS", "cmaes": "CMA-ES", "greedy": "Greedy",
                 "coverage": "Coverage"}
#: How tables and figures display a formulation (config value -> shown name); ``ours`` is
#: the paper's unified formulation (eq. 6), ``prev`` the map-specific baseline.
FORMULATION_NAMES = {"ours": "unified", "ours-H0": "unified-H0"}
#: +1: higher is better, −1: lower is better.
DIRECTION = {"ii": 1, "unc": -1, "rmse": -1, "mll": -1, "miou": 1, "f1": 1,
             "replan_time_median_s": -1}
#: Below this many paired missions a comparison is flagged (its interval is unreliable).
MIN_PAIRS = 10
#: Each metric's factor and unit in reports: accuracy metrics ×100, times in ms.
METRIC_UNITS = {m: (100.0, "×100") if scaled else (1000.0, "ms")
                for m, scaled in METRICS.items()}


def formulation_name(formulation: str) -> str:
    """The displayed name of a formulation (``ours`` -> ``unified``; others as they are)."""
    return FORMULATION_NAMES.get(formulation, formulation)


def is_reference(label: str, planner: str) -> bool:
    """Whether a row is one of the built-in reference planners under its default label
    (any other row is a user's: another planner, or a relabelled variant)."""
    return label == planner and label in PLANNER_NAMES


def missions_in(episodes: pd.DataFrame) -> list[tuple[str, str]]:
    """``(mission, feature)`` blocks in table order: continuous before discrete, the
    synthetic missions first."""
    pairs = set(zip(episodes["mission"], episodes["feature"], strict=True))
    rank = {m: i for i, m in enumerate(MISSION_ORDER)}
    return sorted(pairs, key=lambda mf: (mf[1] != "continuous", rank.get(mf[0], 99), mf[0]))


def cells_in(episodes: pd.DataFrame) -> list[tuple[str, str]]:
    """``(mission, protocol)`` cells in table order."""
    out = []
    for mission, _ in missions_in(episodes):
        protocols = set(episodes.loc[episodes["mission"] == mission, "protocol"])
        out += [(mission, p) for p in ("static", "varying") if p in protocols]
        out += [(mission, p) for p in sorted(protocols - {"static", "varying"})]
    return out


@dataclass(frozen=True)
class Side:
    """One side of a comparison: a label, and a formulation (config value) or ``None``."""

    label: str
    formulation: str | None = None

    def __str__(self) -> str:
        return self.label if self.formulation is None else \
            f"{self.label} ({formulation_name(self.formulation)})"


@dataclass(frozen=True)
class Comparison:
    """``a − b``."""

    a: Side
    b: Side

    def __str__(self) -> str:
        return f"{self.a} − {self.b}"


_SIDE = re.compile(r"\s*(?P<label>.*?)\s*(?:\((?P<form>[^()]*)\))?\s*")


def parse_side(text: str, episodes: pd.DataFrame) -> Side:
    """The :class:`Side` named by ``text`` (syntax in the module docstring), checked
    against the labels and formulations present in ``episodes``.

    Raises:
        IppbenchError: An empty name, a label not present (with the labels present and the
            closest one), or a formulation that label never ran under.
    """
    m = _SIDE.fullmatch(str(text))
    label = m.group("label") if m else ""
    form = m.group("form").strip() if m and m.group("form") is not None else None
    if not label:
        raise IppbenchError(f"comparison side {text!r} names no label; write LABEL or "
                            "'LABEL (FORMULATION)', e.g. greedy or 'greedy (prev)'")
    labels = sorted(map(str, episodes["label"].unique()))
    if label not in labels:
        by_paper = {PLANNER_NAMES[p]: p for p in labels if p in PLANNER_NAMES}
        if label not in by_paper:
            raise unknown_name_error("label", label, labels)
        label = by_paper[label]
    ran = sorted(map(str, episodes.loc[episodes["label"] == label, "formulation"].unique()))
    if form is not None:
        shown = {formulation_name(f): f for f in ran}
        if form not in ran and form not in shown:
            raise IppbenchError(f"label {label!r} has no rows of formulation {form!r}; it ran "
                                f"under {', '.join(f'{label} ({f})' for f in ran)}")
        form = shown.get(form, form)
    return Side(label, form)


def baseline_comparisons(episodes: pd.DataFrame, baseline: Side) -> list[Comparison]:
    """Every other row of ``episodes`` (label and formulation) against ``baseline``."""
    rows = episodes[["label", "formulation"]].drop_duplicates()
    out = []
    for lab, form in sorted(rows.itertuples(index=False, name=None)):
        if lab == baseline.label and baseline.formulation in (None, form):
            continue
        out.append(Comparison(Side(lab, form), baseline))
    return out


def _rows_of(cell: pd.DataFrame, side: Side, where: str) -> dict | None:
    """The selection of ``side`` in one cell, or ``None`` where it has no rows there."""
    sel = cell[cell["label"] == side.label]
    if side.formulation is not None:
        sel = sel[sel["formulation"] == side.formulation]
    forms = sorted(map(str, sel["formulation"].unique()))
    if not forms:
        return None
    if len(forms) > 1:
        raise IppbenchError(f"{side.label!r} ran under {len(forms)} formulations in {where}; "
                            "name one: " + ", ".join(f"'{side.label} ({formulation_name(f)})'"
                                                     for f in forms))
    return {"label": side.label, "formulation": forms[0]}


def compare(episodes: pd.DataFrame, comparisons: list[Comparison], metric: str = "ii",
            n_boot: int = 2000, seed: int = 0, missing_when: str = "either"
            ) -> tuple[list[dict], list[str]]:
    """Paired differences of ``comparisons`` in every mission cell, in report units.

    Args:
        episodes: Episode rows (:func:`ippbench.results.load_episodes`).
        comparisons: What to compare, in order.
        metric: A metric of :data:`ippbench.aggregate.METRICS`.
        n_boot, seed: As :func:`ippbench.aggregate.paired_difference`.
        missing_when: ``"either"``: report every cell where one side ran and its partner
            did not; ``"a"``: only where side A ran (a default claim "A ≥ B" whose A did not
            run is no news).

    Returns:
        ``(results, missing)``: one dict per comparison and cell where both sides flew
        paired missions, with ``comparison``, ``a``, ``b`` (as :class:`Side` strings, each
        qualified by the formulation it ran under; ``a_label``, ``a_formulation``,
        ``b_label``, ``b_formulation`` apart), ``mission``, ``protocol``, ``metric``,
        ``unit`` and every key of :func:`~ippbench.aggregate.paired_difference` scaled by
        :data:`METRIC_UNITS` (``poi`` = ``P(A > B)`` unscaled), ``p_better`` (with
        ``p_better_lo``, ``p_better_hi``): ``P(A better)``, which is ``poi`` for a
        higher-is-better metric (:data:`DIRECTION`) and ``1 − poi`` (interval mirrored)
        for a lower-is-better one, plus ``flags`` (:func:`flags`); and one
        line per cell where a side's partner is missing or no mission was flown by both.

    Raises:
        IppbenchError: An unknown metric, or an ambiguous unqualified side.
    """
    if metric not in METRICS:
        raise unknown_name_error("metric", metric, list(METRICS))
    scale, unit = METRIC_UNITS[metric]
    results, missing = [], []
    for comp in comparisons:
        for mission, protocol in cells_in(episodes):
            cell = episodes[(episodes["mission"] == mission)
                            & (episodes["protocol"] == protocol)]
            where = f"{mission}/{protocol}"
            sa, sb = _rows_of(cell, comp.a, where), _rows_of(cell, comp.b, where)
            if sa is None and sb is None:
                continue
            if sa is None or sb is None:
                if missing_when == "either" or sa is not None:
                    # the side that ran is named as it ran (its formulation), the other
                    # as it was asked for
                    a = comp.a if sa is None else Side(sa["label"], sa["formulation"])
                    b = comp.b if sb is None else Side(sb["label"], sb["formulation"])
                    missing.append(f"{a} − {b} on {where}: no rows of "
                                   f"{comp.a if sa is None else comp.b} there "
                                   "(missing partner; not compared)")
                continue
            base = {"mission": mission, "protocol": protocol}
            res = paired_difference(cell, metric, {**base, **sa}, {**base, **sb},
                                    n_boot=n_boot, seed=seed, scale=scale)
            a = Side(sa["label"], sa["formulation"])
            b = Side(sb["label"], sb["formulation"])
            if not res["n"]:
                missing.append(f"{a} − {b} on {where}: no mission flown by both "
                                   "(different seeds or mission configs; not compared)")
                continue
            results.append({"comparison": f"{a} − {b}", "a": str(a), "b": str(b),
                            "mission": mission, "protocol": protocol, "metric": metric,
                            "unit": unit, "a_label": a.label, "a_formulation": a.formulation,
                            "b_label": b.label, "b_formulation": b.formulation, **res,
                            **_p_better(res, DIRECTION[metric]), "flags": flags(res)})
    return results, missing


def _p_better(res: dict, direction: int) -> dict[str, float]:
    """``P(A better)`` and its interval from ``P(A > B)`` (ties ½ either way)."""
    if direction > 0:
        return {"p_better": res["poi"], "p_better_lo": res["poi_lo"],
                "p_better_hi": res["poi_hi"]}
    return {"p_better": 1 - res["poi"], "p_better_lo": 1 - res["poi_hi"],
            "p_better_hi": 1 - res["poi_lo"]}


def flags(res: dict) -> str:
    """What makes a paired result less reliable, as a short note (``""`` for none): fewer
    than :data:`MIN_PAIRS` pairs, a single root seed (no spread over seeds), missions left
    out for an empty ROI."""
    out = []
    if res["n"] < MIN_PAIRS:
        out.append(f"few pairs (n<{MIN_PAIRS})")
    if res["n_seeds"] < 2:
        out.append("one seed")
    if res.get("n_unscored"):
        out.append(f"{res['n_unscored']} empty-ROI pairs left out")
    return "; ".join(out)


def fmt(value: float, spec: str = ".2f", dash: str = "–") -> str:
    """``value`` formatted by ``spec``, or ``dash`` where it is undefined (NaN)."""
    return dash if value is None or not np.isfinite(value) else format(value, spec)


__all__ = ["Comparison", "Side", "baseline_comparisons", "cells_in", "compare", "flags",
           "fmt", "formulation_name", "is_reference", "missions_in", "parse_side"]
