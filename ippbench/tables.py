"""LaTeX tables shaped like the paper's Tables I–III, generated from episode tables.

Every number comes from results (mean over missions per seed, then mean and std over seeds,
accuracy ×100); nothing is typed in. Rows are row labels (``label``: ``planner.label``, by
default the planner's name; the built-in planners' default labels print as the paper's
names, e.g. ``RL-Ours``, any other label as itself, LaTeX-escaped), one block per mission
name; two variants under one label are refused (:func:`ippbench.aggregate.check_variants`).
Marking follows the paper: the best mean of a column block is **bold**; the second best is
underlined if the two standard-deviation intervals overlap (``|m1 − m2| <= s1 + s2``).
:func:`comparison_markdown` puts measured numbers next to the paper's reference numbers
(``paper_tables/paper_reference.csv``, data, not results).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ippbench.aggregate import aggregate, paired_difference
from ippbench.resources import paper_reference_csv

#: +1: higher is better, −1: lower is better.
DIRECTION = {"ii": 1, "unc": -1, "rmse": -1, "mll": -1, "miou": 1, "f1": 1,
             "replan_time_median_s": -1}
FEATURE_METRICS = {"continuous": ("ii", "unc", "mll", "rmse"),
                   "discrete": ("ii", "unc", "miou", "f1")}
METRIC_TEX = {"ii": r"II$\uparrow$", "unc": r"Unc.$\downarrow$", "mll": r"MLL$\downarrow$",
              "rmse": r"RMSE$\downarrow$", "miou": r"mIoU$\uparrow$", "f1": r"F1$\uparrow$"}
PLANNER_TEX = {"rl_ours": "RL-Ours", "rl_base_c": "RL-Base-C", "rl_base_d": "RL-Base-D",
               "mcts": "MCTS", "cmaes": "CMA-ES", "greedy": "Greedy", "coverage": "Coverage"}
PLANNER_ORDER = ("rl_ours", "rl_base_c", "rl_base_d", "mcts", "cmaes", "greedy", "coverage")
#: Table III's order (the paper's): the online planners, then any other by label.
TABLE3_ORDER = ("greedy", "mcts", "cmaes")
#: Table III's formulation rows (as results record them): the map-specific baseline, eq. 6
#: as printed, and eq. 6 normalised by the prior's uncertainty ``H_0``
#: (``formulation=ours formulation.normalise=prior``).
TABLE3_FORMULATIONS = ("prev", "ours", "ours-H0")
FORMULATION_TEX = {"ours": "ours", "ours-H0": r"ours ($H_0$)"}
#: Table II's metrics per mission column (the paper's).
TABLE2_METRICS = ("ii", "unc")
#: Planners whose plan is fixed before the flight: no replanning time is reported.
NO_REPLANNING = ("coverage",)
#: Mission names listed first (the synthetic missions), then any other in sorted order.
MISSION_ORDER = ("continuous", "discrete")
_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                "^": r"\textasciicircum{}"}


def tex_escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped (``random_walk`` ->
    ``random\\_walk``), so any label renders as itself."""
    return "".join(_TEX_SPECIAL.get(ch, ch) for ch in str(text))


def display_label(label: str, planner: str) -> str:
    """A row's LaTeX name: the paper's name for a built-in planner under its default
    label, else the escaped label."""
    return PLANNER_TEX[label] if label == planner and label in PLANNER_TEX \
        else tex_escape(label)


def missions_in(episodes: pd.DataFrame) -> list[tuple[str, str]]:
    """``(mission, feature)`` blocks in table order: continuous before discrete, the
    synthetic missions first."""
    pairs = set(zip(episodes["mission"], episodes["feature"], strict=True))
    rank = {m: i for i, m in enumerate(MISSION_ORDER)}
    return sorted(pairs, key=lambda mf: (mf[1] != "continuous", rank.get(mf[0], 99), mf[0]))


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
    """``25.8 {\\scriptsize(0.17)}`` with ``\\textbf``/``\\underline`` for the marks."""
    if not np.isfinite(mean):
        return "-"
    m = f"{mean:.{digits}f}"
    m = {"best": rf"\textbf{{{m}}}", "second": rf"\underline{{{m}}}"}.get(mark, m)
    return rf"{m} {{\scriptsize({std:.2f})}}"


def _rows(agg: pd.DataFrame, mission: str) -> list[tuple[str, str]]:
    """``(label, formulation)`` rows of a mission block, built-in planners in the paper's
    order, then by label."""
    sub = agg[agg["mission"] == mission]
    planner_of = dict(zip(sub["label"], sub["planner"], strict=True))
    pairs = {(lab, f) for lab, f in zip(sub["label"], sub["formulation"], strict=True)}
    rank = {p: i for i, p in enumerate(PLANNER_ORDER)}
    return sorted(pairs, key=lambda lf: (rank.get(planner_of[lf[0]], 99), lf[0], lf[1]))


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
    """``(label, formulation, tex)`` rows of Table I; a formulation-blind variant once."""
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
            out += [(lab, f, f"{name} ({tex_escape(f)})") for f in forms]
    return out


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
    lines = [r"\begin{tabular}{@{}llcccccccc c@{}}", r"\toprule",
             r" & & \multicolumn{4}{c}{Static $\mathcal{H}$} & \multicolumn{4}{c}{Varying "
             r"$\mathcal{H}$} & Replanning \\"]
    for mission, feature in missions_in(episodes):
        rows = _table1_rows(episodes, agg, mission)
        metrics = FEATURE_METRICS[feature]
        head = " & ".join(METRIC_TEX[m] for m in metrics)
        lines += [r"\midrule", rf"{mission_title(mission)} & Approach & {head} & {head} & "
                  r"time [s]$\downarrow$ \\", r"\midrule"]
        body: dict[tuple[str, str], list[str]] = {(lab, f): [] for lab, f, _ in rows}
        for protocol in ("static", "varying"):
            for m in metrics:
                stats = [_lookup(agg, mission=mission, protocol=protocol, label=lab,
                                 formulation=f) for lab, f, _ in rows]
                means = [s[f"{m}_mean"] * 100 if s is not None else np.nan for s in stats]
                stds = [s[f"{m}_std"] * 100 if s is not None else np.nan for s in stats]
                for (lab, f, _), mean, std, mk in zip(rows, means, stds,
                                                       marks(means, stds, DIRECTION[m]),
                                                       strict=True):
                    body[(lab, f)].append(cell(mean, std, mk, 2 if m == "rmse" else 1))
        for lab, f, tex in rows:
            sel = episodes[(episodes["mission"] == mission) & (episodes["label"] == lab)
                           & (episodes["formulation"] == f)]
            t = float(sel["replan_time_median_s"].mean())
            fixed_plan = sel["planner"].iloc[0] in NO_REPLANNING
            lines.append(f" & {tex} & " + " & ".join(body[(lab, f)]) +
                         (r" & - \\" if fixed_plan else f" & {t:.3f} \\\\"))
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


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
    return [lab for lab, p in sorted(out, key=lambda lp: (rank.get(lp[1], 99), lp[0]))]


def render_table3(episodes: pd.DataFrame, protocol: str = "varying") -> str:
    """Table III: ``prev`` vs ``ours`` (and ``ours-H0`` where it ran) per online planner
    (marks within each planner)."""
    agg = _agg(episodes)
    lines = [r"\begin{tabular}{@{}lllcccc@{}}", r"\toprule"]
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
                means = [st[f"{m}_mean"] * 100 if st is not None else np.nan
                         for st in stats.values()]
                stds = [st[f"{m}_std"] * 100 if st is not None else np.nan
                        for st in stats.values()]
                for f, mean, std, mk in zip(stats, means, stds,
                                            marks(means, stds, DIRECTION[m]), strict=True):
                    cols[f].append(cell(mean, std, mk, 2 if m == "rmse" else 1))
            planner = agg.loc[agg["label"] == lab, "planner"].iloc[0]
            for f in stats:
                name = display_label(lab, planner) if f == "prev" else ""
                ipp = variant if f == "prev" else FORMULATION_TEX[f]
                lines.append(f" & {name} & {ipp} & " + " & ".join(cols[f]) + r" \\")
            lines.append(r"\cmidrule(l){2-7}" if lab != labels[-1] else r"\midrule")
    lines[-1] = r"\bottomrule"
    lines.append(r"\end{tabular}")
    return "\n".join(lines) + "\n"


def _table2_rows(episodes: pd.DataFrame) -> list[tuple[str, list[tuple[str, str]]]]:
    """Table II's rows: ``(tex name, [(label, formulation), ...])`` in the paper's order.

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
                f" ({FORMULATION_TEX.get(form, tex_escape(form))})" if n_forms > 1 else "")
        rows.setdefault(name, []).append((lab, form))
        order[name] = (rank.get(planner, 99), name)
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
    lines = [r"\begin{tabular}{@{}l" + "cc" * len(missions) + r" c@{}}", r"\toprule",
             rf"Approach & {head} & Replanning \\", rf" & {sub} & time [s]$\downarrow$ \\",
             r"\midrule"]
    body: dict[str, list[str]] = {name: [] for name, _ in rows}
    for mission in missions:
        for m in TABLE2_METRICS:
            stats = []
            for _, members in rows:
                hit = [_lookup(agg, mission=mission, label=lab, formulation=f)
                       for lab, f in members]
                stats.append(next((h for h in hit if h is not None), None))
            means = [st[f"{m}_mean"] * 100 if st is not None else np.nan for st in stats]
            stds = [st[f"{m}_std"] * 100 if st is not None else np.nan for st in stats]
            for (name, _), mean, std, mk in zip(rows, means, stds,
                                                marks(means, stds, DIRECTION[m]), strict=True):
                body[name].append(cell(mean, std, mk) if np.isfinite(mean) else "-")
    for name, members in rows:
        sel = episodes[pd.concat([(episodes["label"] == lab) & (episodes["formulation"] == f)
                                  for lab, f in members], axis=1).any(axis=1)]
        fixed_plan = sel["planner"].iloc[0] in NO_REPLANNING
        t = float(sel["replan_time_median_s"].mean())
        lines.append(f"{name} & " + " & ".join(body[name]) +
                     (r" & - \\" if fixed_plan else f" & {t:.3f} \\\\"))
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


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
    (("greedy", "ours"), ("greedy", "prev")), (("mcts", "ours"), ("mcts", "prev")),
    (("cmaes", "ours"), ("cmaes", "prev")),
    # ours ≥ prev with eq. 6's reward normalised by the prior (Table III's third row)
    (("greedy", "ours-H0"), ("greedy", "prev")), (("mcts", "ours-H0"), ("mcts", "prev")),
    (("cmaes", "ours-H0"), ("cmaes", "prev")),
)


def paired_markdown(episodes: pd.DataFrame, metric: str = "ii") -> str:
    """Markdown table of :data:`PAIRED_COMPARISONS` (as ``(label, formulation)``) per mission
    and protocol: mean of ``A − B`` over paired missions with its 95 % bootstrap interval and
    the std over seeds of the per-seed mean difference (×100), beside each side's mean (std
    over seeds); then the robust statistics (:func:`ippbench.statistics.paired_statistics`):
    each side's interquartile mean, the difference of the IQMs with its 95 % interval, and
    the probability that A scores better than B on a mission (ties ½; "better" follows the
    metric's direction) with its 95 % interval. Every interval resamples missions within
    their root seed, both sides of a mission together."""
    agg = _agg(episodes)
    out = [f"| A − B ({metric} ×100) | mission | protocol | pairs | seeds | A mean (std) | "
           "B mean (std) | A − B [95 % CI] | seed std of A − B | IQM A, B | "
           "IQM A − IQM B [95 % CI] | P(A better) [95 % CI] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (pa, fa), (pb, fb), mission, protocol, res in paired_results(episodes, metric):
        cell_ = {"mission": mission, "protocol": protocol}
        sa = _lookup(agg, **cell_, label=pa, formulation=fa)
        sb = _lookup(agg, **cell_, label=pb, formulation=fb)
        side = [f"{s[f'{metric}_mean'] * 100:.2f} ({s[f'{metric}_std'] * 100:.2f})"
                for s in (sa, sb)]
        pairs = f"{res['n']}" + (f" (+{res['n_unscored']} empty ROI)"
                                 if res.get("n_unscored") else "")
        out.append(f"| {pa} ({fa}) − {pb} ({fb}) | {mission} | {protocol} | "
                   f"{pairs} | {res['n_seeds']} | {side[0]} | {side[1]} | "
                   f"{res['mean'] * 100:+.2f} [{res['lo'] * 100:+.2f}, "
                   f"{res['hi'] * 100:+.2f}] | {res['seed_std'] * 100:.2f} | "
                   f"{robust_cells(res, DIRECTION.get(metric, 1))}")
    return "\n".join(out) + "\n"


def paired_results(episodes: pd.DataFrame, metric: str = "ii"
                   ) -> list[tuple[tuple[str, str], tuple[str, str], str, str, dict]]:
    """:func:`~ippbench.aggregate.paired_difference` of every one of
    :data:`PAIRED_COMPARISONS` in every mission and protocol where both sides ran on the same
    missions: ``(A, B, mission, protocol, result)`` with ``A``, ``B`` as ``(label,
    formulation)``, in the order of the comparisons, then of :func:`missions_in`."""
    out = []
    for (pa, fa), (pb, fb) in PAIRED_COMPARISONS:
        for mission, _feature in missions_in(episodes):
            for protocol in ("static", "varying"):
                cell_ = {"mission": mission, "protocol": protocol}
                res = paired_difference(episodes, metric, {**cell_, "label": pa,
                                                           "formulation": fa},
                                        {**cell_, "label": pb, "formulation": fb})
                if res["n"]:
                    out.append(((pa, fa), (pb, fb), mission, protocol, res))
    return out


def robust_cells(res: dict, direction: int) -> str:
    """The IQM and probability-of-improvement cells of a :func:`paired_difference` result
    (IQMs ×100; ``P(A better)`` is ``P(A > B)`` for a higher-is-better metric, ``1 −`` it,
    interval mirrored, for a lower-is-better one)."""
    poi, lo, hi = res["poi"], res["poi_lo"], res["poi_hi"]
    if direction < 0:
        poi, lo, hi = 1 - poi, 1 - hi, 1 - lo
    return (f"{res['iqm_a'] * 100:.2f}, {res['iqm_b'] * 100:.2f} | "
            f"{res['iqm_diff'] * 100:+.2f} [{res['iqm_lo'] * 100:+.2f}, "
            f"{res['iqm_hi'] * 100:+.2f}] | {poi:.2f} [{lo:.2f}, {hi:.2f}] |")


def write_tables(episodes: pd.DataFrame, out_dir: Path) -> list[Path]:
    """Write ``table1.tex``, ``table3.tex``, ``comparison.md`` and ``paired.md`` into
    ``out_dir``."""
    from ippbench.atomic import atomic_write_bytes

    out_dir = Path(out_dir)
    files = {"table1.tex": render_table1(episodes), "table3.tex": render_table3(episodes),
             "comparison.md": comparison_markdown(episodes),
             "paired.md": paired_markdown(episodes)}
    paths = []
    for name, text in files.items():
        p = out_dir / name
        atomic_write_bytes(p, text.encode())
        paths.append(p)
    return paths
