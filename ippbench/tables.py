"""LaTeX tables shaped like the paper's Tables I and III, generated from episode tables.

Every number comes from results (mean over missions per seed, then mean and std over seeds,
accuracy ×100); nothing is typed in. Marking follows the paper: the best mean of a column
block is **bold**; the second best is underlined if the two standard-deviation intervals
overlap (``|m1 − m2| <= s1 + s2``). :func:`comparison_markdown` puts measured numbers next
to the paper's reference numbers (``paper_tables/paper_reference.csv``, data, not results).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ippbench.aggregate import aggregate, paired_difference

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
REFERENCE_CSV = Path(__file__).resolve().parents[1] / "paper_tables" / "paper_reference.csv"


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


def _rows(agg: pd.DataFrame, feature: str) -> list[tuple[str, str]]:
    sub = agg[agg["feature"] == feature]
    pairs = {(p, f) for p, f in zip(sub["planner"], sub["formulation"], strict=True)}
    rank = {p: i for i, p in enumerate(PLANNER_ORDER)}
    return sorted(pairs, key=lambda pf: (rank.get(pf[0], 99), pf[0], pf[1]))


def formulation_blind(episodes: pd.DataFrame, feature: str, planner: str,
                      formulations: list[str]) -> bool:
    """True when ``planner`` scored exactly the same on the same missions under every one of
    ``formulations`` (a planner that ignores the belief, such as ``coverage``): its rows would
    repeat one result, and marking both copies would count it twice."""
    if len(formulations) < 2:
        return False
    key = ["protocol", "seed", "mission_index"]
    cols = list(FEATURE_METRICS[feature])
    sel = episodes[(episodes["feature"] == feature) & (episodes["planner"] == planner)]
    frames = [sel[sel["formulation"] == f].set_index(key)[cols].sort_index()
              for f in formulations]
    first = frames[0]
    return all(fr.index.equals(first.index) and
               np.array_equal(fr.to_numpy(), first.to_numpy(), equal_nan=True)
               for fr in frames[1:])


def _table1_rows(episodes: pd.DataFrame, agg: pd.DataFrame, feature: str
                 ) -> list[tuple[str, str, str]]:
    """``(planner, formulation, label)`` rows of Table I; a formulation-blind planner once."""
    rows = _rows(agg, feature)
    out: list[tuple[str, str, str]] = []
    for p in dict.fromkeys(p for p, _ in rows):
        forms = [f for q, f in rows if q == p]
        name = PLANNER_TEX.get(p, p)
        if formulation_blind(episodes, feature, p, forms):
            out.append((p, forms[0], f"{name} (any)"))
        else:
            out += [(p, f, f"{name} ({f})") for f in forms]
    return out


def _agg(episodes: pd.DataFrame) -> pd.DataFrame:
    return aggregate(episodes, ["feature", "protocol", "planner", "formulation"])


def _lookup(agg: pd.DataFrame, **keys) -> pd.Series | None:
    m = np.ones(len(agg), bool)
    for k, v in keys.items():
        m &= (agg[k] == v).to_numpy()
    return agg[m].iloc[0] if m.any() else None


def render_table1(episodes: pd.DataFrame) -> str:
    """Table I: planners × {Static, Varying} × metrics, per feature type, + replanning time."""
    agg = _agg(episodes)
    lines = [r"\begin{tabular}{@{}llcccccccc c@{}}", r"\toprule",
             r" & & \multicolumn{4}{c}{Static $\mathcal{H}$} & \multicolumn{4}{c}{Varying "
             r"$\mathcal{H}$} & Replanning \\"]
    for feature in ("continuous", "discrete"):
        rows = _table1_rows(episodes, agg, feature)
        if not rows:
            continue
        metrics = FEATURE_METRICS[feature]
        head = " & ".join(METRIC_TEX[m] for m in metrics)
        lines += [r"\midrule", rf"{feature.capitalize()} & Approach & {head} & {head} & "
                  r"time [s]$\downarrow$ \\", r"\midrule"]
        body: dict[tuple[str, str], list[str]] = {(p, f): [] for p, f, _ in rows}
        for protocol in ("static", "varying"):
            for m in metrics:
                stats = [_lookup(agg, feature=feature, protocol=protocol, planner=p,
                                 formulation=f) for p, f, _ in rows]
                means = [s[f"{m}_mean"] * 100 if s is not None else np.nan for s in stats]
                stds = [s[f"{m}_std"] * 100 if s is not None else np.nan for s in stats]
                for (p, f, _), mean, std, mk in zip(rows, means, stds,
                                                     marks(means, stds, DIRECTION[m]),
                                                     strict=True):
                    body[(p, f)].append(cell(mean, std, mk, 2 if m == "rmse" else 1))
        for p, f, label in rows:
            sel = episodes[(episodes["feature"] == feature) & (episodes["planner"] == p)
                           & (episodes["formulation"] == f)]
            t = float(sel["replan_time_median_s"].mean())
            lines.append(f" & {label} & " + " & ".join(body[(p, f)]) +
                         f" & {t:.3f} \\\\" if p != "coverage" else
                         f" & {label} & " + " & ".join(body[(p, f)]) + r" & - \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def render_table3(episodes: pd.DataFrame, protocol: str = "varying") -> str:
    """Table III: ``ours`` vs ``prev`` per online planner (marks within each planner)."""
    agg = _agg(episodes)
    lines = [r"\begin{tabular}{@{}lllcccc@{}}", r"\toprule"]
    for feature in ("continuous", "discrete"):
        metrics = FEATURE_METRICS[feature]
        planners = [p for p in ("greedy", "mcts", "cmaes")
                    if _lookup(agg, feature=feature, protocol=protocol, planner=p) is not None]
        if not planners:
            continue
        variant = "prev-C" if feature == "continuous" else "prev-D"
        lines += [rf"{feature.capitalize()} & Policy & IPP & " +
                  " & ".join(METRIC_TEX[m] for m in metrics) + r" \\", r"\midrule"]
        for p in planners:
            stats = {f: _lookup(agg, feature=feature, protocol=protocol, planner=p,
                                formulation=f) for f in ("prev", "ours")}
            cols = {f: [] for f in stats}
            for m in metrics:
                means = [s[f"{m}_mean"] * 100 if s is not None else np.nan
                         for s in stats.values()]
                stds = [s[f"{m}_std"] * 100 if s is not None else np.nan
                        for s in stats.values()]
                for f, mean, std, mk in zip(stats, means, stds,
                                            marks(means, stds, DIRECTION[m]), strict=True):
                    cols[f].append(cell(mean, std, mk, 2 if m == "rmse" else 1))
            for f in ("prev", "ours"):
                name = PLANNER_TEX[p] if f == "prev" else ""
                lines.append(f" & {name} & {variant if f == 'prev' else 'ours'} & " +
                             " & ".join(cols[f]) + r" \\")
            lines.append(r"\cmidrule(l){2-7}" if p != planners[-1] else r"\midrule")
    lines[-1] = r"\bottomrule"
    lines.append(r"\end{tabular}")
    return "\n".join(lines) + "\n"


def comparison_markdown(episodes: pd.DataFrame, reference: Path = REFERENCE_CSV) -> str:
    """Markdown table: measured mean (std over seeds) beside the paper's Table I/III value."""
    agg = _agg(episodes)
    ref = pd.read_csv(reference, comment="#")
    out = ["| feature | protocol | planner | formulation | metric | ippbench | paper (table) |",
           "|---|---|---|---|---|---|---|"]
    for _, r in agg.sort_values(["feature", "protocol", "planner", "formulation"]).iterrows():
        for m in FEATURE_METRICS[r["feature"]]:
            hit = ref[(ref["feature"] == r["feature"]) & (ref["protocol"] == r["protocol"])
                      & (ref["approach"] == r["planner"]) & (ref["formulation"] ==
                                                              r["formulation"])
                      & (ref["metric"] == m)]
            paper = "; ".join(f"{x.mean} ({x.std}) [{x.table}]" for x in hit.itertuples()) \
                or "-"
            mine = f"{r[f'{m}_mean'] * 100:.2f} ({r[f'{m}_std'] * 100:.2f})"
            out.append(f"| {r['feature']} | {r['protocol']} | {r['planner']} | "
                       f"{r['formulation']} | {m} | {mine} | {paper} |")
    return "\n".join(out) + "\n"


#: The paired comparisons ``(A, B)`` behind the paper's claims, as ``(planner, formulation)``;
#: :func:`paired_markdown` reports each wherever both sides ran on the same missions.
PAIRED_COMPARISONS = (
    (("mcts", "ours"), ("greedy", "ours")), (("mcts", "prev"), ("greedy", "prev")),
    (("greedy", "ours"), ("coverage", "ours")), (("greedy", "prev"), ("coverage", "prev")),
    (("rl_ours", "ours"), ("greedy", "ours")), (("rl_ours", "ours"), ("rl_base_c", "prev")),
    (("rl_ours", "ours"), ("rl_base_d", "prev")),
    (("greedy", "ours"), ("greedy", "prev")), (("mcts", "ours"), ("mcts", "prev")),
    (("cmaes", "ours"), ("cmaes", "prev")),
)


def paired_markdown(episodes: pd.DataFrame, metric: str = "ii") -> str:
    """Markdown table of :data:`PAIRED_COMPARISONS` per feature type and protocol: mean of
    ``A − B`` over paired missions with its 95 % bootstrap interval and the std over seeds of
    the per-seed mean difference (×100), beside each side's mean (std over seeds)."""
    agg = _agg(episodes)
    out = [f"| A − B ({metric} ×100) | feature | protocol | pairs | seeds | A mean (std) | "
           "B mean (std) | A − B [95 % CI] | seed std of A − B |",
           "|---|---|---|---|---|---|---|---|---|"]
    for (pa, fa), (pb, fb) in PAIRED_COMPARISONS:
        for feature in ("continuous", "discrete"):
            for protocol in ("static", "varying"):
                cell_ = {"feature": feature, "protocol": protocol}
                res = paired_difference(episodes, metric, {**cell_, "planner": pa,
                                                           "formulation": fa},
                                        {**cell_, "planner": pb, "formulation": fb})
                if res["n"] == 0:
                    continue
                sa = _lookup(agg, **cell_, planner=pa, formulation=fa)
                sb = _lookup(agg, **cell_, planner=pb, formulation=fb)
                side = [f"{s[f'{metric}_mean'] * 100:.2f} ({s[f'{metric}_std'] * 100:.2f})"
                        for s in (sa, sb)]
                out.append(f"| {pa} ({fa}) − {pb} ({fb}) | {feature} | {protocol} | "
                           f"{res['n']} | {res['n_seeds']} | {side[0]} | {side[1]} | "
                           f"{res['mean'] * 100:+.2f} [{res['lo'] * 100:+.2f}, "
                           f"{res['hi'] * 100:+.2f}] | {res['seed_std'] * 100:.2f} |")
    return "\n".join(out) + "\n"


def write_tables(episodes: pd.DataFrame, out_dir: Path) -> list[Path]:
    """Write ``table1.tex``, ``table3.tex``, ``comparison.md`` and ``paired.md`` into
    ``out_dir``."""
    from ippbench.results import atomic_write_bytes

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
