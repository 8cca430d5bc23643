"""Aggregation of episode tables, as in the paper, plus paired comparisons.

Paper rule: mean over missions per seed, then mean and standard deviation (``ddof=1``,
the sample std; 0 for a single seed) over seeds. Accuracy metrics are reported ×100.

Rows are pooled by their row label (``label``, the config's ``planner.label`` or the
planner's name), never by planner name alone, and only rows of one variant: a group
whose rows differ in any of :data:`VARIANT_KEYS` (planner, its version and resolved
parameters, policy checksum, formulation version and parameters, mission config) is an
error that says how to label the variants apart (:func:`check_variants`).

Results of one sweep may lie in several directories (its jobs split over machines, or one
config run twice): :func:`merge_by_identity` pools them by what each row is a result *of*,
its run's config hash and mission index, never by where it lies.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from ippbench.errors import IppbenchError
from ippbench.statistics import paired_statistics, stratified_bootstrap

#: Metrics and whether they are scaled ×100 in reports.
METRICS = {"ii": True, "unc": True, "rmse": True, "mll": True, "miou": True, "f1": True,
           "replan_time_median_s": False}
GROUP = ["mission", "protocol", "label", "formulation"]
#: Columns whose values together identify one variant (beside the group's own keys).
VARIANT_KEYS = ("planner", "planner_id", "planner_params", "planner_code", "checkpoint_sha256",
                "formulation", "formulation_id", "formulation_params", "mission_hash")
#: Columns identifying one mission (terrain, start, noise) across variants.
PAIR_KEYS = ["mission", "mission_hash", "protocol", "seed", "mission_index"]
#: Columns identifying one mission of one run: the same ``(config_hash, mission_index)`` is
#: the same mission flown by the same variant (the hash digests every config value that
#: changes results, the root seed included), wherever its row was written.
MISSION_IDENTITY = ["config_hash", "mission_index"]
#: Columns read off the wall clock: two runs of one config differ in them, so they are not
#: compared when two copies of a mission meet.
WALL_CLOCK_COLUMNS = ("replan_time_median_s", "replan_time_mean_s")
#: Relative tolerance between two copies' floats: the same config on another machine may
#: sum in another order (another BLAS kernel), which moves the last digits, not the ninth.
SAME_VALUE_RTOL = 1e-9


def merge_by_identity(tables: list[tuple[str, pd.DataFrame]]) -> pd.DataFrame:
    """Pool episode tables from several places into one table with each mission once.

    A mission is identified by :data:`MISSION_IDENTITY` (run config hash, mission index),
    not by the directory it was found in, so one sweep split over machines, a run copied
    elsewhere or the same config run twice pool into the same rows. A mission found in more
    than one place is kept once, from the place listed first, if every column agrees
    (floats to a relative :data:`SAME_VALUE_RTOL`, NaN equals NaN) except the
    :data:`WALL_CLOCK_COLUMNS`, whose values are that place's.

    Args:
        tables: ``(place, episodes)`` pairs, ``place`` naming where the rows were read
            (a file path), in order of preference.

    Returns:
        The rows of all tables, each mission once, in the order found.

    Raises:
        IppbenchError: If the identity columns are missing, or one mission has different
            values in two places (naming both places, the mission and the first differing
            columns).
    """
    frames = [df.assign(_place=place) for place, df in tables if len(df)]
    if not frames:
        return pd.concat([df for _, df in tables], ignore_index=True) if tables \
            else pd.DataFrame()
    rows = pd.concat(frames, ignore_index=True)
    missing = [c for c in MISSION_IDENTITY if c not in rows]
    if missing:
        raise IppbenchError(f"episode rows lack the identity columns {', '.join(missing)}; "
                            "read result files with ippbench.results.load_episodes")
    twice = rows.duplicated(MISSION_IDENTITY, keep=False)
    if twice.any():
        compared = [c for c in rows if c not in (*WALL_CLOCK_COLUMNS, "_place")]
        for _, copies in rows[twice].groupby(MISSION_IDENTITY, sort=False):
            first = copies.iloc[0]
            for _, other in copies.iloc[1:].iterrows():
                differ = [c for c in compared if not _same(first[c], other[c])]
                if differ:
                    raise _copies_differ(first, other, differ)
    kept = rows[~rows.duplicated(MISSION_IDENTITY, keep="first")]
    return kept.drop(columns="_place").reset_index(drop=True)


def _copies_differ(first: pd.Series, other: pd.Series, differ: list[str]) -> IppbenchError:
    """The error for one mission of one run found with different ``differ`` columns in
    two places."""
    shown = "; ".join(f"{c}: {_shown(first[c])} vs {_shown(other[c])}" for c in differ[:3])
    more = f" and {len(differ) - 3} more" if len(differ) > 3 else ""
    if differ == ["label"]:
        fix = ("give both copies one label (re-run one with planner.label=NAME: its rows are "
               "relabelled, not recomputed) or leave one place out")
    else:
        fix = ("one config gave two results, so the copies come from different code or "
               "libraries (compare their provenance.json) or one was altered; leave one "
               "place out")
    return IppbenchError(
        f"mission {int(first['mission_index'])} of run {first['config_hash']} (label "
        f"{first['label']!r}, seed {first['seed']}) is in both {first['_place']!r} and "
        f"{other['_place']!r} with different values ({shown}{more}); {fix}")


def _shown(value) -> str:
    """A cell as the message shows it: floats and integers as Python prints them."""
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if isinstance(value, np.integer):
        return str(int(value))
    return repr(value)


def _same(a, b) -> bool:
    """Equal values, floats to :data:`SAME_VALUE_RTOL`, NaN equal to NaN (a metric that
    does not apply is NaN in both)."""
    if pd.isna(a) or pd.isna(b):
        return bool(pd.isna(a) and pd.isna(b))
    if isinstance(a, float | np.floating) and isinstance(b, float | np.floating):
        return bool(np.isclose(a, b, rtol=SAME_VALUE_RTOL, atol=0.0))
    return bool(a == b)


def _variant_difference(a: pd.Series, b: pd.Series) -> list[str]:
    """Human-readable differences of two variant rows, e.g. ``planner.params.per_cost:
    true vs false``."""
    out = []
    for key in VARIANT_KEYS:
        if a[key] == b[key]:
            continue
        if key.endswith("_params"):
            pa, pb = json.loads(a[key]), json.loads(b[key])
            prefix = "planner.params" if key == "planner_params" else "formulation"
            out += [f"{prefix}.{k}: {json.dumps(pa.get(k))} vs {json.dumps(pb.get(k))}"
                    for k in sorted(set(pa) | set(pb)) if pa.get(k) != pb.get(k)]
        elif key == "mission_hash":
            out.append(f"the mission/protocol config (mission_hash {a[key]} vs {b[key]})")
        elif key == "planner_code":
            out.append(f"the planner's code ({_code(a[key])} vs {_code(b[key])})")
        elif key == "checkpoint_sha256":
            out.append(f"the policy file (sha256 {str(a[key])[:12]}… vs "
                       f"{str(b[key])[:12]}…)")
        else:
            out.append(f"{key}: {a[key]} vs {b[key]}")
    return out


def _code(planner_code: str) -> str:
    """A ``planner_code`` cell as a message shows it: ``dist version sha256 abcdef123456…``."""
    try:
        c = json.loads(planner_code)
        return (f"{c['distribution'] or '(no distribution)'} {c['distribution_version']} "
                f"sha256 {str(c['code_sha256'])[:12]}…")
    except (TypeError, ValueError, KeyError):
        return repr(planner_code)


def check_variants(episodes: pd.DataFrame, group: list[str] | None = None) -> None:
    """Refuse to pool rows of different variants into one group.

    Raises:
        IppbenchError: If the identity columns are missing, or some group of ``group``
            (default :data:`GROUP`) holds rows that differ in :data:`VARIANT_KEYS`; the
            message names the group, what differs, and how to label the variants apart.
    """
    group = GROUP if group is None else group
    missing = [c for c in dict.fromkeys((*group, *VARIANT_KEYS)) if c not in episodes]
    if missing:
        raise IppbenchError(f"episode rows lack the columns {', '.join(missing)} that say "
                            "which variant produced them; read result files with "
                            "ippbench.results.load_episodes")
    cols = list(dict.fromkeys((*group, *VARIANT_KEYS)))
    variants = episodes[cols].drop_duplicates()
    clash = variants[variants.duplicated(group, keep=False)]
    if not len(clash):
        return
    clash = clash.sort_values(group, kind="stable")
    same = (clash[group] == clash.iloc[0][group]).all(axis=1)
    a, b = clash[same].iloc[0], clash[same].iloc[1]
    n = int(same.sum())
    where = ", ".join(f"{k}={a[k]!r}" for k in group)
    diff = _variant_difference(a, b)
    if diff == [d for d in diff if d.startswith("the mission/protocol")]:
        fix = ("give each mission config its own mission.name (results are pooled by "
               "mission name)")
    else:
        fix = ("give each variant its own label: re-run one of them with "
               "planner.label=NAME (its finished missions are relabelled, not recomputed), "
               "or run it from a variant config (conf/planner/NAME.yaml with a label:)")
    raise IppbenchError(f"{where} stands for {n} different variants, which must not be "
                        f"averaged together; they differ in {'; '.join(diff)}; {fix}")


def per_seed_means(episodes: pd.DataFrame, group: list[str] | None = None) -> pd.DataFrame:
    """Mean of every metric over missions, per group and seed (NaN-aware)."""
    group = GROUP if group is None else group
    cols = [m for m in METRICS if m in episodes]
    return episodes.groupby([*group, "seed"], dropna=False)[cols].mean().reset_index()


def aggregate(episodes: pd.DataFrame, group: list[str] | None = None,
              std_over: str = "seeds") -> pd.DataFrame:
    """Mean and std over seeds of the per-seed means; columns ``<metric>_mean/_std``.

    With ``std_over="missions"`` the std is taken over individual missions instead (what a
    single-seed run can report). Also reports ``n_seeds`` and ``n_missions`` (missions per
    seed, minimum over seeds).

    Raises:
        IppbenchError: If a group holds rows of different variants (:func:`check_variants`).
    """
    group = GROUP if group is None else group
    check_variants(episodes, group)
    if std_over == "missions":
        cols = [m for m in METRICS if m in episodes]
        g = episodes.groupby(group, dropna=False)
        out = g[cols].mean().add_suffix("_mean").join(g[cols].std(ddof=1).fillna(0.0)
                                                      .add_suffix("_std"))
        out["n_seeds"] = g["seed"].nunique()
        out["n_missions"] = g.size()
        out = _count_empty_roi(episodes, group, out).reset_index()
        out.attrs["std_over"] = std_over
        return out
    per_seed = per_seed_means(episodes, group)
    cols = [m for m in METRICS if m in per_seed]
    g = per_seed.groupby(group, dropna=False)
    out = g[cols].mean().add_suffix("_mean").join(g[cols].std(ddof=1).fillna(0.0)
                                                  .add_suffix("_std"))
    out["n_seeds"] = g.size()
    counts = episodes.groupby([*group, "seed"], dropna=False).size().groupby(group).min()
    out["n_missions"] = counts
    out = _count_empty_roi(episodes, group, out).reset_index()
    out.attrs["std_over"] = std_over  # whether a single seed leaves the std undefined
    return out


def _count_empty_roi(episodes: pd.DataFrame, group: list[str], out: pd.DataFrame
                     ) -> pd.DataFrame:
    """Add ``n_empty_roi``: missions with no scored cell (a raster window entirely below
    ``f_th`` or outside the valid data). Their accuracy metrics are NaN and left out of the
    means, so the count is reported beside them instead of vanishing silently."""
    empty = (episodes["roi_cells"] == 0) if "roi_cells" in episodes \
        else pd.Series(False, index=episodes.index)
    out["n_empty_roi"] = empty.groupby([episodes[g] for g in group], dropna=False).sum()
    return out


def paired_difference(episodes: pd.DataFrame, metric: str, a: dict, b: dict,
                      n_boot: int = 2000, seed: int = 0, *, scale: float = 1.0
                      ) -> dict[str, float]:
    """Paired comparison of two configurations on the same (seed, mission) pairs.

    ``a`` and ``b`` select rows by column values (e.g. ``{"planner": "greedy"}``). Every
    value in the metric's units (differences, intervals, IQMs, ``seed_std``) is multiplied
    by ``scale`` and the result records it as ``scale``: the default ``1.0`` gives the
    metric's own units (fractions for the accuracy metrics, seconds for times), ``100`` the
    ×100 of the tables (``ippbench.comparisons.METRIC_UNITS`` holds each metric's report
    factor); ``poi`` is a probability and never scaled. Returns
    the mean difference ``a − b``, a 95 % bootstrap confidence interval over missions
    (``lo``, ``hi``), the number of pairs ``n`` (pairs whose metric is NaN on either side,
    e.g. an empty ROI, are left out and counted as ``n_unscored``), the number of root seeds
    ``n_seeds`` and
    ``seed_std``, the standard deviation over seeds (ddof 1; NaN below two seeds) of each
    seed's mean difference — the paired counterpart of the paper's "std over three seeds".
    Missions are paired by :data:`PAIR_KEYS` (mission name and config hash, protocol, seed,
    mission index), which identify the same terrain, start and noise (common random
    numbers). The interval is a bootstrap stratified by root seed (each seed's missions are
    resampled among themselves, :func:`ippbench.statistics.stratified_bootstrap`).

    Beside these, the robust statistics of :func:`ippbench.statistics.paired_statistics`
    with their intervals (same resampling): ``iqm_a``, ``iqm_b``, ``iqm_diff`` (``iqm_lo``,
    ``iqm_hi``) and ``poi`` = ``P(A > B)`` over the pairs, ties ½ (``poi_lo``, ``poi_hi``).

    Raises:
        IppbenchError: If ``a`` or ``b`` selects more than one row for one mission (two
            variants: select by ``label`` too).
    """
    keys = PAIR_KEYS

    def select(sel: dict) -> pd.DataFrame:
        mask = np.ones(len(episodes), bool)
        for k, v in sel.items():
            mask &= (episodes[k] == v).to_numpy()
        rows = episodes[mask]
        if rows.duplicated(keys).any():
            labels = sorted(map(str, rows["label"].unique())) if "label" in rows else []
            raise IppbenchError(f"the selection {sel} holds several rows for one mission "
                                f"(labels {labels}): add the label to the selection")
        return rows[[*keys, metric]]

    m = select(a).merge(select(b), on=keys, suffixes=("_a", "_b"))
    m[[f"{metric}_a", f"{metric}_b"]] = m[[f"{metric}_a", f"{metric}_b"]] * float(scale)
    # a mission whose metric is NaN on either side (an empty ROI scores nothing) has no
    # difference to average; it is left out and counted, never averaged in as NaN
    scored = m[f"{metric}_a"].notna() & m[f"{metric}_b"].notna()
    n_unscored = int((~scored).sum())
    m = m[scored]
    d = (m[f"{metric}_a"] - m[f"{metric}_b"]).to_numpy()
    if len(d) == 0:
        nan = float("nan")
        return {"mean": nan, "lo": nan, "hi": nan, "n": 0, "n_seeds": 0, "seed_std": nan,
                "n_unscored": n_unscored, "scale": float(scale),
                **dict.fromkeys(ROBUST_KEYS, nan)}
    seeds = m["seed"].to_numpy()
    lo, hi = bootstrap_mean_ci(d, n_boot, seed, strata=seeds)
    per_seed = pd.Series(d).groupby(seeds).mean()
    seed_std = float(per_seed.std(ddof=1)) if len(per_seed) > 1 else float("nan")
    robust = paired_statistics(m[f"{metric}_a"].to_numpy(), m[f"{metric}_b"].to_numpy(),
                               seeds, n_boot=n_boot, seed=seed)
    return {"mean": float(d.mean()), "lo": float(lo), "hi": float(hi), "n": len(d),
            "n_seeds": len(per_seed), "seed_std": seed_std, "n_unscored": n_unscored,
            "scale": float(scale), **robust}


#: The robust statistics :func:`paired_difference` reports beside the mean difference.
ROBUST_KEYS = ("iqm_a", "iqm_b", "iqm_diff", "iqm_lo", "iqm_hi", "poi", "poi_lo", "poi_hi")


def bootstrap_mean_ci(d: np.ndarray, n_boot: int = 2000, seed: int = 0,
                      strata: np.ndarray | None = None) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the mean of ``d`` (shape ``(n,)``, n >= 1),
    resampling within ``strata`` (shape ``(n,)``; ``None``: all of ``d`` is one stratum)
    by :func:`ippbench.statistics.stratified_bootstrap`."""
    _, lo, hi = stratified_bootstrap(np.asarray(d, float), lambda x: x.mean(axis=-1), strata,
                                     n_boot=n_boot, seed=seed)
    return float(lo), float(hi)


#: The note under a summary whose std over seeds is undefined for some row.
ONE_SEED_NOTE = "–: one root seed, so no std over seeds (run more seeds: seeds=[3,4,5])"


def summary_table(agg: pd.DataFrame) -> pd.DataFrame:
    """:func:`aggregate` output in report units, one row per group.

    Columns: the group keys; ``<metric>_mean`` and ``<metric>_std`` ×100 for every
    accuracy metric with a value; ``replan_time_median_ms`` (mean over seeds, ms);
    ``seeds``, ``missions``, ``empty_roi`` (missions left out of the accuracy means) and
    ``flags`` (``"one seed"`` where the std is over seeds and only one seed ran: its std is
    NaN, not 0).
    """
    over_seeds = agg.attrs.get("std_over", "seeds") == "seeds"
    rows = []
    for _, r in agg.iterrows():
        row = {k: r[k] for k in GROUP if k in r}
        one_seed = over_seeds and int(r["n_seeds"]) < 2
        for m, scaled in METRICS.items():
            if not scaled or f"{m}_mean" not in r or pd.isna(r[f"{m}_mean"]):
                continue
            row[f"{m}_mean"] = float(r[f"{m}_mean"]) * 100
            row[f"{m}_std"] = float("nan") if one_seed else float(r[f"{m}_std"]) * 100
        if "replan_time_median_s_mean" in r:
            row["replan_time_median_ms"] = float(r["replan_time_median_s_mean"]) * 1000
        row["seeds"] = int(r["n_seeds"])
        row["missions"] = int(r["n_missions"])
        row["empty_roi"] = int(r.get("n_empty_roi", 0))
        row["flags"] = "one seed" if one_seed else ""
        rows.append(row)
    return pd.DataFrame(rows)


def markdown_table(df: pd.DataFrame, floats: str = ".2f") -> str:
    """``df`` as a GitHub markdown table; NaN as ``–``, floats by ``floats``."""
    def shown(v) -> str:
        if isinstance(v, float | np.floating):
            return "–" if not np.isfinite(v) else format(float(v), floats)
        return str(v)

    lines = ["| " + " | ".join(map(str, df.columns)) + " |",
             "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(shown(v) for v in row) + " |"
              for row in df.itertuples(index=False, name=None)]
    return "\n".join(lines) + "\n"


def format_summary(agg: pd.DataFrame) -> str:
    """A plain-text table of :func:`aggregate` output (accuracy ×100, times in s); a std
    over seeds that one seed cannot give shows as ``–`` (:data:`ONE_SEED_NOTE` says why;
    the caller prints it above the table, whose lines stay one row each)."""
    over_seeds = agg.attrs.get("std_over", "seeds") == "seeds"
    rows = []
    for _, r in agg.iterrows():
        row = {k: r[k] for k in GROUP if k in r}
        one_seed = over_seeds and int(r["n_seeds"]) < 2
        for m, scaled in METRICS.items():
            if f"{m}_mean" not in r or pd.isna(r[f"{m}_mean"]):
                continue
            f = 100.0 if scaled else 1.0
            mean, std = r[f"{m}_mean"] * f, r[f"{m}_std"] * f
            spread = "–" if one_seed else f"{std:.2f}"
            row[m if scaled else "replan_s"] = (f"{mean:.2f} ({spread})" if scaled
                                                else f"{mean:.4f}")
        row["seeds"] = int(r["n_seeds"])
        row["missions"] = int(r["n_missions"])
        if r.get("n_empty_roi", 0) > 0:
            row["empty_roi"] = str(int(r["n_empty_roi"]))  # excluded from the accuracy means
        rows.append(row)
    df = pd.DataFrame(rows)
    order = [c for c in [*GROUP, *(m for m, sc in METRICS.items() if sc), "replan_s", "seeds",
                         "missions", "empty_roi"] if c in df]
    return df[order].fillna("-").to_string(index=False)
