r"""LaTeX tables shaped like the paper's Tables I–III, generated from episode tables.

Every number comes from results (mean over missions per seed, then mean and std over seeds,
accuracy ×100, replanning time in ms, as the headers say); nothing is typed in. Rows are
row labels (``label``: ``planner.label``, by default the planner's name; the built-in
planners' default labels print as the paper's names, e.g. ``RL-Ours``, any other label as
itself, LaTeX-escaped, after the reference rows, behind a ``\midrule`` and marked
``$^\dagger$``), one block per mission name; two variants under one label are refused
(:func:`ippbench.aggregate.check_variants`). The formulation ``ours`` (eq. 6) prints as
``unified``. A std over seeds that one seed cannot give prints as ``--`` with a note.
:func:`latex_float` wraps a tabular into a complete ``table`` float (booktabs rules: the
document needs ``\usepackage{booktabs}``).
Marking follows the paper: the best mean of a column block is **bold**; the second best is
underlined if the two standard-deviation intervals overlap (``|m1 − m2| <= s1 + s2``).
:func:`comparison_markdown` puts measured numbers next to the paper's reference numbers
(``paper_tables/paper_reference.csv``, data, not results).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ippbench.aggregate import aggregate
from ippbench.comparisons import (
    DIRECTION,
    MISSION_ORDER,
    PLANNER_NAMES,
    Comparison,
    Side,
    compare,
    fmt,
    formulation_name,
    is_reference,
    missions_in,
)
from ippbench.resources import paper_reference_csv

FEATURE_METRICS = {"continuous": ("ii", "unc", "mll", "rmse"),
                   "discrete": ("ii", "unc", "miou", "f1")}
METRIC_TEX = {"ii": r"II$\uparrow$", "unc": r"Unc.$\downarrow$", "mll": r"MLL$\downarrow$",
              "rmse": r"RMSE$\downarrow$", "miou": r"mIoU$\uparrow$", "f1": r"F1$\uparrow$"}
PLANNER_TEX = PLANNER_NAMES
PLANNER_ORDER = ("rl_ours", "rl_ours_residual", "rl_base_c", "rl_base_d", "mcts", "cmaes",
                 "greedy", "coverage")
#: Table III's order (the paper's): the online planners, then any other by label.
TABLE3_ORDER = ("greedy", "mcts", "cmaes")
#: Table III's formulation rows (as results record them): the map-specific baseline, eq. 6
#: as printed, and eq. 6 normalised by the prior's uncertainty ``H_0``
#: (``formulation=ours formulation.normalise=prior``).
TABLE3_FORMULATIONS = ("prev", "ours", "ours-H0")
FORMULATION_TEX = {"ours": "unified", "ours-H0": r"unified ($H_0$)"}
#: Table II's metrics per mission column (the paper's).
TABLE2_METRICS = ("ii", "unc")
#: Planners whose plan is fixed before the flight: no replanning time is reported.
NO_REPLANNING = ("coverage",)
#: The notes a table may need under its rules, by key.
NOTES = {"user": r"$^\dagger$ not a reference planner of the paper",
         "one_seed": r"--: one root seed, no std over seeds"}
_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                "^": r"\textasciicircum{}"}


def tex_escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped (``random_walk`` ->
    ``random\\_walk``), so any label renders as itself."""
    return "".join(_TEX_SPECIAL.get(ch, ch) for ch in str(text))


def display_label(label: str, planner: str) -> str:
    r"""A row's LaTeX name: the paper's name for a built-in planner under its default
    label, else the escaped label marked ``$^\dagger$`` (a user's row)."""
    return PLANNER_TEX[label] if is_reference(label, planner) \
        else tex_escape(label) + r"$^\dagger$"


def formulation_tex(formulation: str) -> str:
    """A formulation's LaTeX name (``ours`` -> ``unified``)."""
    return FORMULATION_TEX.get(formulation, tex_escape(formulation_name(formulation)))


def _stat(st: pd.Series | None, metric: str, notes: set[str]) -> tuple[float, float]:
    """Mean and std over seeds of ``metric`` ×100 in an :func:`_agg` row (NaN, NaN where
    there is none; std NaN, noted, where one seed ran)."""
    if st is None:
        return np.nan, np.nan
    if int(st["n_seeds"]) < 2:
        notes.add("one_seed")
        return st[f"{metric}_mean"] * 100, np.nan
    return st[f"{metric}_mean"] * 100, st[f"{metric}_std"] * 100


def _close(lines: list[str], n_cols: int, notes: set[str]) -> str:
    """End a tabular: ``\bottomrule``, one row of notes when any is needed, and
    ``\\end{tabular}``."""
    lines.append(r"\bottomrule")
    if notes:
        text = "; ".join(NOTES[k] for k in NOTES if k in notes)
        lines.append(rf"\multicolumn{{{n_cols}}}{{@{{}}l}}{{\footnotesize {text}}} \\")
    lines.append(r"\end{tabular}")
    return "\n".join(lines) + "\n"


def _time_cell(sel: pd.DataFrame) -> str:
    """Median replanning time, mean over the rows ``sel``, in ms (``-`` for a planner that
    does not replan)."""
    if sel["planner"].iloc[0] in NO_REPLANNING:
        return "-"
    return f"{float(sel['replan_time_median_s'].mean()) * 1000:.1f}"


def mission_title(mission: str) -> str:
    """``Continuous`` / ``Discrete`` for the synthetic missions (the paper's block titles);
    any other mission name (a raster's, e.g. ``dem_jacksboro``) verbatim, LaTeX-escaped."""
    return tex_escape(mission.capitalize() if mission in MISSION_ORDER else mission)


REFERENCE_CSV = paper_reference_csv()


def marks(means: list[float], stds: list[float], direction: int) -> list[str]:
    """``"best"``, ``"second"`` or ``""`` per entry by the paper's rule (NaNs ignored)."""
    vals = np.array([direction * m if np.isfinite(m) else -np.inf for m in means])
    out = [""] * len(means)
    order = [i for i in np.argsort(-vals, kind="stable") if np.isfinite(vals[i])]
    if not order:
        return out
    out[order[0]] = "best"
    if len(order) > 1:
        a, b = order[0], order[1]
        if abs(means[a] - means[b]) <= stds[a] + stds[b]:
            out[b] = "second"
    return out


def cell(mean: float, std: float, mark: str, digits: int = 1) -> str:
    """``25.8 {\\scriptsize(0.17)}`` with ``\\textbf``/``\\underline`` for the marks;
    an undefined std (one seed) as ``(--)``."""
    if not np.isfinite(mean):
        return "-"
    m = f"{mean:.{digits}f}"
    m = {"best": rf"\textbf{{{m}}}", "second": rf"\underline{{{m}}}"}.get(mark, m)
    return rf"{m} {{\scriptsize({fmt(std, '.2f', '--')})}}"


def _rows(agg: pd.DataFrame, mission: str) -> list[tuple[str, str]]:
    """``(label, formulation)`` rows of a mission block, built-in planners in the paper's
    order, then by label; a user's rows (:func:`~ippbench.comparisons.is_reference`) last."""
    sub = agg[agg["mission"] == mission]
    planner_of = dict(zip(sub["label"], sub["planner"], strict=True))
    pairs = {(lab, f) for lab, f in zip(sub["label"], sub["formulation"], strict=True)}
    rank = {p: i for i, p in enumerate(PLANNER_ORDER)}
    return sorted(pairs, key=lambda lf: (not is_reference(lf[0], planner_of[lf[0]]),
                                         rank.get(planner_of[lf[0]], 99), lf[0], lf[1]))


def formulation_blind(episodes: pd.DataFrame, mission: str, label: str,
                      formulations: list[str]) -> bool:
    """True when the variant ``label`` scored exactly the same on the same missions under
    every one of ``formulations`` (a planner that ignores the belief, such as
    ``coverage``): its rows would repeat one result, and marking both copies would count it
    twice."""
    if len(formulations) < 2:
        return False
    key = ["protocol", "seed", "mission_index"]
    sel = episodes[(episodes["mission"] == mission) & (episodes["label"] == label)]
    cols = list(FEATURE_METRICS[sel["feature"].iloc[0]])
    frames = [sel[sel["formulation"] == f].set_index(key)[cols].sort_index()
              for f in formulations]
    first = frames[0]
    return all(fr.index.equals(first.index) and
               np.array_equal(fr.to_numpy(), first.to_numpy(), equal_nan=True)
               for fr in frames[1:])


def _table1_rows(episodes: pd.DataFrame, agg: pd.DataFrame, mission: str
                 ) -> list[tuple[str, str, str]]:
    """``(label, formulation, tex)`` rows of Table I; a formulation-blind variant once; a
    user's row's ``tex`` starts with ``\\midrule`` where it follows a reference row."""
    rows = _rows(agg, mission)
    sub = agg[agg["mission"] == mission]
    planner_of = dict(zip(sub["label"], sub["planner"], strict=True))
    out: list[tuple[str, str, str]] = []
    for lab in dict.fromkeys(lab for lab, _ in rows):
        forms = [f for q, f in rows if q == lab]
        name = display_label(lab, planner_of[lab])
        if formulation_blind(episodes, mission, lab, forms):
            out.append((lab, forms[0], f"{name} (any)"))
        else:
            out += [(lab, f, f"{name} ({formulation_tex(f)})") for f in forms]
    return out


def _user_rule(rows: list[tuple[str, str]], planner_of: dict[str, str]) -> int | None:
    """Index of the first user row of ``rows`` (``(label, ...)``) that follows a reference
    row: a ``\\midrule`` goes before it."""
    ref = [is_reference(r[0], planner_of[r[0]]) for r in rows]
    first = next((i for i, x in enumerate(ref) if not x), None)
    return first if first and any(ref[:first]) else None


#: The grouping of every table: one row per variant label and formulation, per mission.
TABLE_GROUP = ["mission", "feature", "protocol", "label", "formulation"]


def _agg(episodes: pd.DataFrame) -> pd.DataFrame:
    """:func:`aggregate` per :data:`TABLE_GROUP`, with each group's planner name beside it
    (one per group: :func:`~ippbench.aggregate.check_variants` refuses more)."""
    agg = aggregate(episodes, TABLE_GROUP)
    planners = episodes[[*TABLE_GROUP, "planner"]].drop_duplicates(TABLE_GROUP)
    return agg.merge(planners, on=TABLE_GROUP, how="left")


def _lookup(agg: pd.DataFrame, **keys) -> pd.Series | None:
    m = np.ones(len(agg), bool)
    for k, v in keys.items():
        m &= (agg[k] == v).to_numpy()
    return agg[m].iloc[0] if m.any() else None


def render_table1(episodes: pd.DataFrame) -> str:
    """Table I: variants × {Static, Varying} × metrics, per mission, + replanning time."""
    agg = _agg(episodes)
    notes: set[str] = set()
    lines = [r"\begin{tabular}{@{}llcccccccc c@{}}", r"\toprule",
             r"\multicolumn{2}{@{}l}{metrics $\times 100$} & \multicolumn{4}{c}{Static "
             r"$\mathcal{H}$} & \multicolumn{4}{c}{Varying $\mathcal{H}$} & Replanning \\"]
    for mission, feature in missions_in(episodes):
        rows = _table1_rows(episodes, agg, mission)
        metrics = FEATURE_METRICS[feature]
        head = " & ".join(METRIC_TEX[m] for m in metrics)
        lines += [r"\midrule", rf"{mission_title(mission)} & Approach & {head} & {head} & "
                  r"time [ms]$\downarrow$ \\", r"\midrule"]
        body: dict[tuple[str, str], list[str]] = {(lab, f): [] for lab, f, _ in rows}
        for protocol in ("static", "varying"):
            for m in metrics:
                stats = [_stat(_lookup(agg, mission=mission, protocol=protocol, label=lab,
                                       formulation=f), m, notes) for lab, f, _ in rows]
                means, stds = [s[0] for s in stats], [s[1] for s in stats]
                for (lab, f, _), mean, std, mk in zip(rows, means, stds,
                                                       marks(means, stds, DIRECTION[m]),
                                                       strict=True):
                    body[(lab, f)].append(cell(mean, std, mk, 2 if m == "rmse" else 1))
        planner_of = dict(zip(agg["label"], agg["planner"], strict=False))
        rule = _user_rule(rows, planner_of)
        for i, (lab, f, tex) in enumerate(rows):
            sel = episodes[(episodes["mission"] == mission) & (episodes["label"] == lab)
                           & (episodes["formulation"] == f)]
            if not is_reference(lab, planner_of[lab]):
                notes.add("user")
            if i == rule:
                lines.append(r"\midrule")
            lines.append(f" & {tex} & " + " & ".join(body[(lab, f)]) +
                         f" & {_time_cell(sel)} \\\\")
    return _close(lines, 11, notes)


def table3_labels(episodes: pd.DataFrame, agg: pd.DataFrame, mission: str,
                  protocol: str) -> list[str]:
    """Labels compared in Table III's block of ``mission``: the variants with a result
    there whose planner ran under both ``ours`` and ``prev`` somewhere in ``episodes``
    (the online planners; a learned policy is trained for one), except a formulation-blind
    one, in the paper's order (:data:`TABLE3_ORDER`)."""
    sub = agg[(agg["mission"] == mission) & (agg["protocol"] == protocol)]
    both = {p for p, fs in episodes.groupby("planner")["formulation"]
            if {"ours", "prev"} <= set(fs)}
    out = []
    for lab in dict.fromkeys(lab for lab, _ in _rows(sub, mission)):
        rows = sub[sub["label"] == lab]
        if rows["planner"].iloc[0] in both and not formulation_blind(
                episodes, mission, lab, sorted(set(rows["formulation"]))):
            out.append((lab, rows["planner"].iloc[0]))
    rank = {p: i for i, p in enumerate(TABLE3_ORDER)}
    return [lab for lab, p in sorted(out, key=lambda lp: (not is_reference(*lp),
                                                          rank.get(lp[1], 99), lp[0]))]


def render_table3(episodes: pd.DataFrame, protocol: str = "varying") -> str:
    """Table III: ``prev`` vs ``ours`` (and ``ours-H0`` where it ran) per online planner
    (marks within each planner)."""
    agg = _agg(episodes)
    notes: set[str] = set()
    lines = [r"\begin{tabular}{@{}lllcccc@{}}", r"\toprule",
             r" & & & \multicolumn{4}{c}{metrics $\times 100$} \\"]
    for mission, feature in missions_in(episodes):
        metrics = FEATURE_METRICS[feature]
        labels = table3_labels(episodes, agg, mission, protocol)
        if not labels:
            continue
        variant = "prev-C" if feature == "continuous" else "prev-D"
        lines += [rf"{mission_title(mission)} & Policy & IPP & " +
                  " & ".join(METRIC_TEX[m] for m in metrics) + r" \\", r"\midrule"]
        for lab in labels:
            stats = {f: _lookup(agg, mission=mission, protocol=protocol, label=lab,
                                formulation=f) for f in TABLE3_FORMULATIONS}
            stats = {f: st for f, st in stats.items() if st is not None or f != "ours-H0"}
            cols: dict[str, list[str]] = {f: [] for f in stats}
            for m in metrics:
                pairs = [_stat(st, m, notes) for st in stats.values()]
                means, stds = [p[0] for p in pairs], [p[1] for p in pairs]
                for f, mean, std, mk in zip(stats, means, stds,
                                            marks(means, stds, DIRECTION[m]), strict=True):
                    cols[f].append(cell(mean, std, mk, 2 if m == "rmse" else 1))
            planner = agg.loc[agg["label"] == lab, "planner"].iloc[0]
            if not is_reference(lab, planner):
                notes.add("user")
            for f in stats:
                name = display_label(lab, planner) if f == "prev" else ""
                ipp = variant if f == "prev" else FORMULATION_TEX[f]
                lines.append(f" & {name} & {ipp} & " + " & ".join(cols[f]) + r" \\")
            lines.append(r"\cmidrule(l){2-7}" if lab != labels[-1] else r"\midrule")
    lines.pop()  # the last block's closing rule: \bottomrule replaces it
    return _close(lines, 7, notes)


def _table2_rows(episodes: pd.DataFrame) -> list[tuple[str, list[tuple[str, str]]]]:
    """Table II's rows: ``(tex name, [(label, formulation), ...])`` in the paper's order,
    a user's rows last.

    ``rl_base_c`` and ``rl_base_d`` share the row ``RL-Base`` (each serves its own feature
    type); a label run under several formulations gets one row per formulation."""
    pairs = episodes[["label", "planner", "formulation"]].drop_duplicates()
    rank = {p: i for i, p in enumerate(PLANNER_ORDER)}
    rows: dict[str, list[tuple[str, str]]] = {}
    order: dict[str, tuple] = {}
    for lab, planner, form in pairs.itertuples(index=False):
        n_forms = pairs[pairs["label"] == lab]["formulation"].nunique()
        if planner in ("rl_base_c", "rl_base_d") and lab == planner:
            name = "RL-Base"
        else:
            name = display_label(lab, planner) + (
                f" ({formulation_tex(form)})" if n_forms > 1 else "")
        rows.setdefault(name, []).append((lab, form))
        order[name] = (not is_reference(lab, planner), rank.get(planner, 99), name)
    return [(name, rows[name]) for name in sorted(rows, key=order.get)]


def render_table2(episodes: pd.DataFrame, protocol: str = "static") -> str:
    """Table II: approaches × missions (the real-terrain missions), II and Unc. per mission
    (marks within each mission's column), + median replanning time."""
    episodes = episodes[episodes["protocol"] == protocol]
    agg = _agg(episodes)
    missions = [m for m, _ in missions_in(episodes)]
    rows = _table2_rows(episodes)
    head = " & ".join(rf"\multicolumn{{2}}{{c}}{{{mission_title(m)}}}" for m in missions)
    sub = " & ".join(" & ".join(METRIC_TEX[k] for k in TABLE2_METRICS) for _ in missions)
    notes: set[str] = set()
    lines = [r"\begin{tabular}{@{}l" + "cc" * len(missions) + r" c@{}}", r"\toprule",
             rf"Approach & {head} & Replanning \\",
             rf"metrics $\times 100$ & {sub} & time [ms]$\downarrow$ \\", r"\midrule"]
    body: dict[str, list[str]] = {name: [] for name, _ in rows}
    for mission in missions:
        for m in TABLE2_METRICS:
            stats = []
            for _, members in rows:
                hit = [_lookup(agg, mission=mission, label=lab, formulation=f)
                       for lab, f in members]
                stats.append(next((h for h in hit if h is not None), None))
            pairs = [_stat(st, m, notes) for st in stats]
            means, stds = [p[0] for p in pairs], [p[1] for p in pairs]
            for (name, _), mean, std, mk in zip(rows, means, stds,
                                                marks(means, stds, DIRECTION[m]), strict=True):
                body[name].append(cell(mean, std, mk) if np.isfinite(mean) else "-")
    planner_of = dict(zip(episodes["label"], episodes["planner"], strict=False))
    user = [not all(is_reference(lab, planner_of[lab]) for lab, _ in m) for _, m in rows]
    for i, (name, members) in enumerate(rows):
        sel = episodes[pd.concat([(episodes["label"] == lab) & (episodes["formulation"] == f)
                                  for lab, f in members], axis=1).any(axis=1)]
        if user[i]:
            notes.add("user")
            if i and not user[i - 1]:
                lines.append(r"\midrule")
        lines.append(f"{name} & " + " & ".join(body[name]) + f" & {_time_cell(sel)} \\\\")
    return _close(lines, 2 + 2 * len(missions), notes)


#: The renderer of each table of the paper.
TABLE_RENDERERS = {"table1": render_table1, "table2": render_table2, "table3": render_table3}


def render_table(name: str, episodes: pd.DataFrame) -> str:
    """The LaTeX tabular of the paper's table ``name`` (``table1`` | ``table2`` | ``table3``)."""
    return TABLE_RENDERERS[name](episodes)


def comparison_markdown(episodes: pd.DataFrame, reference: Path = REFERENCE_CSV) -> str:
    """Markdown table: measured mean (std over seeds) beside the paper's Table I/III value.

    A row is compared with the paper only on a synthetic mission (``continuous`` /
    ``discrete``) and under a built-in planner's default label: a relabelled variant or a
    raster mission is not what the paper measured.
    """
    agg = _agg(episodes)
    ref = pd.read_csv(reference, comment="#")
    out = ["| mission | protocol | label | formulation | metric | ippbench | paper (table) |",
           "|---|---|---|---|---|---|---|"]
    for _, r in agg.sort_values(["feature", "mission", "protocol", "label",
                                 "formulation"]).iterrows():
        for m in FEATURE_METRICS[r["feature"]]:
            comparable = r["mission"] == r["feature"] and r["label"] == r["planner"]
            hit = ref[(ref["feature"] == r["feature"]) & (ref["protocol"] == r["protocol"])
                      & (ref["approach"] == r["planner"]) & (ref["formulation"] ==
                                                              r["formulation"])
                      & (ref["metric"] == m)] if comparable else ref.iloc[:0]
            paper = "; ".join(f"{x.mean} ({x.std}) [{x.table}]" for x in hit.itertuples()) \
                or "-"
            mine = f"{r[f'{m}_mean'] * 100:.2f} ({r[f'{m}_std'] * 100:.2f})"
            out.append(f"| {r['mission']} | {r['protocol']} | {r['label']} | "
                       f"{r['formulation']} | {m} | {mine} | {paper} |")
    return "\n".join(out) + "\n"


#: The paired comparisons ``(A, B)`` behind the paper's claims, as ``(label, formulation)``
#: (the built-in planners' default labels);
#: :func:`paired_markdown` reports each wherever both sides ran on the same missions.
PAIRED_COMPARISONS = (
    (("mcts", "ours"), ("greedy", "ours")), (("mcts", "prev"), ("greedy", "prev")),
    (("greedy", "ours"), ("coverage", "ours")), (("greedy", "prev"), ("coverage", "prev")),
    (("rl_ours", "ours"), ("greedy", "ours")), (("rl_ours", "ours"), ("rl_base_c", "prev")),
    (("rl_ours", "ours"), ("rl_base_d", "prev")),
    # the learned policy against the search planners it replaces at inference
    (("rl_ours", "ours"), ("greedy", "prev")), (("rl_ours", "ours"), ("mcts", "prev")),
    # the named variant that searches one step at inference, against the pure policy
    (("rl_ours_residual", "ours"), ("rl_ours", "ours")),
    (("greedy", "ours"), ("greedy", "prev")), (("mcts", "ours"), ("mcts", "prev")),
    (("cmaes", "ours"), ("cmaes", "prev")),
    # ours ≥ prev with eq. 6's reward normalised by the prior (Table III's third row)
    (("greedy", "ours-H0"), ("greedy", "prev")), (("mcts", "ours-H0"), ("mcts", "prev")),
    (("cmaes", "ours-H0"), ("cmaes", "prev")),
)


#: The default comparisons as :class:`~ippbench.comparisons.Comparison` objects.
DEFAULT_COMPARISONS = tuple(Comparison(Side(*a), Side(*b)) for a, b in PAIRED_COMPARISONS)


def paired_results(episodes: pd.DataFrame, metric: str = "ii",
                   comparisons: list[Comparison] | None = None
                   ) -> tuple[list[dict], list[str]]:
    """:func:`ippbench.comparisons.compare` of ``comparisons`` in report units: ``(results,
    missing)``. Chosen comparisons report a cell where either side ran without its partner;
    the default ones (:data:`DEFAULT_COMPARISONS`, claims "A ≥ B") only a cell where A ran
    without B (e.g. ``rl_ours`` beside no ``greedy (ours)``)."""
    if comparisons is None:
        return compare(episodes, list(DEFAULT_COMPARISONS), metric, missing_when="a")
    return compare(episodes, list(comparisons), metric)


def paired_markdown(episodes: pd.DataFrame, metric: str = "ii",
                    comparisons: list[Comparison] | None = None) -> str:
    """Markdown table of ``comparisons`` (default :data:`PAIRED_COMPARISONS`) per mission
    and protocol: mean of ``A − B`` over paired missions with its 95 % bootstrap interval and
    the std over seeds of the per-seed mean difference (in the metric's report unit:
    accuracy ×100, time ms), beside each side's mean (std over seeds); then the robust
    statistics (:func:`ippbench.statistics.paired_statistics`): each side's interquartile
    mean, the difference of the IQMs with its 95 % interval, and the probability that A
    scores better than B on a mission (ties ½; "better" follows the metric's direction) with
    its 95 % interval. Every interval resamples missions within their root seed, both sides
    of a mission together. A value that is undefined (the seed std of one seed) is ``–``;
    the ``flags`` column marks fewer than 10 pairs and a single seed; below the table, one
    line per cell where a side ran without its partner."""
    agg = _agg(episodes)
    results, missing = paired_results(episodes, metric, comparisons)
    unit = results[0]["unit"] if results else ""
    out = [f"| A − B ({metric} {unit}) | mission | protocol | pairs | seeds | A mean (std) | "
           "B mean (std) | A − B [95 % CI] | seed std of A − B | IQM A, B | "
           "IQM A − IQM B [95 % CI] | P(A better) [95 % CI] | flags |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for res in results:
        cell_ = {"mission": res["mission"], "protocol": res["protocol"]}
        sides = [_lookup(agg, **cell_, label=lab, formulation=f) for lab, f in
                 (_side_keys(res, "a"), _side_keys(res, "b"))]
        side = []
        for st in sides:
            mean, std = st[f"{metric}_mean"] * res["scale"], st[f"{metric}_std"] * res["scale"]
            side.append(f"{mean:.2f} ({fmt(std if st['n_seeds'] > 1 else np.nan)})")
        pairs = f"{res['n']}" + (f" (+{res['n_unscored']} empty ROI)"
                                 if res.get("n_unscored") else "")
        out.append(f"| {res['comparison']} | {res['mission']} | {res['protocol']} | "
                   f"{pairs} | {res['n_seeds']} | {side[0]} | {side[1]} | "
                   f"{_interval(res, 'mean', 'lo', 'hi')} | {fmt(res['seed_std'])} | "
                   f"{robust_cells(res, DIRECTION.get(metric, 1))} {res['flags'] or '–'} |")
    if missing:
        out += ["", "Not compared:", *(f"- {line}" for line in missing)]
    return "\n".join(out) + "\n"


def _side_keys(res: dict, side: str) -> tuple[str, str]:
    """``(label, formulation)`` of side ``a`` or ``b`` of a :func:`paired_results` row."""
    return res[f"{side}_label"], res[f"{side}_formulation"]


def _interval(res: dict, est: str, lo: str, hi: str, sign: str = "+") -> str:
    """``+2.00 [+1.50, +2.50]``; the interval ``–`` where one pair cannot give one."""
    spec = f"{sign}.2f"
    ci = f"[{res[lo]:{spec}}, {res[hi]:{spec}}]" if res["n"] > 1 else "[–]"
    return f"{res[est]:{spec}} {ci}"


def robust_cells(res: dict, direction: int) -> str:
    """The IQM and probability-of-improvement cells of a :func:`paired_results` row (in
    its report unit; ``P(A better)`` is ``P(A > B)`` for a higher-is-better metric, ``1 −``
    it, interval mirrored, for a lower-is-better one)."""
    poi, lo, hi = res["poi"], res["poi_lo"], res["poi_hi"]
    if direction < 0:
        poi, lo, hi = 1 - poi, 1 - hi, 1 - lo
    p = {"n": res["n"], "p": poi, "lo": lo, "hi": hi}
    return (f"{res['iqm_a']:.2f}, {res['iqm_b']:.2f} | "
            f"{_interval(res, 'iqm_diff', 'iqm_lo', 'iqm_hi')} | "
            f"{_interval(p, 'p', 'lo', 'hi', '')} |")


#: Default captions of the floats (what each table holds, with its units).
CAPTIONS = {"table1": "Planners on the synthetic missions, Static and Varying "
                      r"$\mathcal{H}$: mean (std over seeds) of the metrics $\times 100$ and "
                      "the median replanning time in ms.",
            "table2": "Planners on the real-terrain missions: II and Unc. $\\times 100$, "
                      "mean (std over seeds), and the median replanning time in ms.",
            "table3": "The map-specific formulation (prev) against the unified one: mean "
                      r"(std over seeds) of the metrics $\times 100$."}


def latex_float(tabular: str, caption: str, label: str, placement: str = "t") -> str:
    """``tabular`` as a complete ``table`` float: centred, with ``caption`` (LaTeX, used as
    it is) above and ``\\label{label}``. The rules are booktabs' (``\\toprule``,
    ``\\midrule``, ``\\bottomrule``): the document needs ``\\usepackage{booktabs}``.

    Raises:
        IppbenchError: A label with characters LaTeX's ``\\label`` cannot hold (braces,
            ``\\``, ``%``, ``#``, whitespace).
    """
    from ippbench.errors import IppbenchError

    if not label or any(ch in label for ch in "{}\\%#~^$&") or any(c.isspace() for c in label):
        raise IppbenchError(f"--label {label!r} is not a LaTeX label; use letters, digits "
                            "and : - _ . (e.g. tab:table1)")
    return (f"\\begin{{table}}[{placement}]\n\\centering\n\\caption{{{caption}}}\n"
            f"\\label{{{label}}}\n{tabular}\\end{{table}}\n")


def write_tables(episodes: pd.DataFrame, out_dir: Path,
                 comparisons: list[Comparison] | None = None, metric: str = "ii",
                 latex_float_caption: str | None = None, label_prefix: str | None = None
                 ) -> list[Path]:
    """Write ``table1.tex``, ``table3.tex``, ``comparison.md`` and ``paired.md`` into
    ``out_dir``.

    Args:
        episodes: Episode rows.
        out_dir: The output folder.
        comparisons: The paired comparisons of ``paired.md`` (default
            :data:`PAIRED_COMPARISONS`).
        metric: The metric of ``paired.md``.
        latex_float_caption: With ``label_prefix``: write each table as a complete float
            (:func:`latex_float`); ``""`` for the default caption of each table
            (:data:`CAPTIONS`), any other text for the caption of both.
        label_prefix: The float's ``\\label`` is ``<label_prefix>-table1`` etc.
    """
    from ippbench.atomic import atomic_write_bytes

    out_dir = Path(out_dir)
    tex = {"table1": render_table1(episodes), "table3": render_table3(episodes)}
    if label_prefix is not None:
        tex = {name: latex_float(t, latex_float_caption or CAPTIONS[name],
                                 f"{label_prefix}-{name}") for name, t in tex.items()}
    files = {**{f"{name}.tex": t for name, t in tex.items()},
             "comparison.md": comparison_markdown(episodes),
             "paired.md": paired_markdown(episodes, metric, comparisons)}
    paths = []
    for name, text in files.items():
        p = out_dir / name
        atomic_write_bytes(p, text.encode())
        paths.append(p)
    return paths
