"""Comparisons chosen by label (``--baseline``, ``--compare``), their flags and units, and
the paper-ready LaTeX float; expected numbers are worked out by hand from the synthetic
episodes of ``test_tables`` (each II is ``base + shift + 0.01·seed + 0.002·index``)."""

from __future__ import annotations

import json
import math
from io import StringIO

import numpy as np
import pandas as pd
import pytest
from test_tables import synthetic_episodes, with_identity

from ippbench.aggregate import paired_difference
from ippbench.comparisons import Comparison, Side, baseline_comparisons, compare, parse_side
from ippbench.errors import IppbenchError
from ippbench.tables import latex_float, paired_markdown, render_table1

from cli_helpers import SMALL, cli

pytestmark = pytest.mark.unit


def test_sides_are_named_as_rows_show_them():
    eps = synthetic_episodes()
    assert parse_side("greedy", eps) == Side("greedy")
    assert parse_side("greedy (prev)", eps) == Side("greedy", "prev")
    assert parse_side(" greedy (unified) ", eps) == Side("greedy", "ours")  # displayed name
    assert parse_side("greedy (ours)", eps) == Side("greedy", "ours")  # config value
    assert parse_side("Greedy", eps) == Side("greedy")  # the paper's name
    assert str(Side("greedy", "ours")) == "greedy (unified)"
    with pytest.raises(IppbenchError, match=r"unknown label 'gredy'.*Did you mean 'greedy'"):
        parse_side("gredy", eps)
    with pytest.raises(IppbenchError, match=r"no rows of formulation 'ours-H0'; it ran under "
                                            r"greedy \(ours\), greedy \(prev\)"):
        parse_side("greedy (ours-H0)", eps)
    with pytest.raises(IppbenchError, match="names no label"):
        parse_side(" (prev)", eps)


def test_compare_by_hand_in_report_units():
    """mcts (ours) − greedy (prev) on continuous: (0.23 − 0.20) on every pair -> +3.00 ×100
    over 4 pairs of 2 seeds; on discrete greedy never ran prev: a missing partner."""
    eps = synthetic_episodes()
    comp = Comparison(parse_side("mcts", eps), parse_side("greedy (prev)", eps))
    results, missing = compare(eps, [comp])
    assert [(r["mission"], r["protocol"]) for r in results] == [("continuous", "static"),
                                                                ("continuous", "varying")]
    r = results[0]
    assert r["comparison"] == "mcts (unified) − greedy (prev)" and r["unit"] == "×100"
    assert r["n"] == 4 and r["n_seeds"] == 2 and r["scale"] == 100
    assert r["mean"] == pytest.approx(3.0) and r["lo"] == pytest.approx(3.0)
    assert r["flags"] == "few pairs (n<10)"
    assert missing == [f"mcts (prev) − greedy (prev) on discrete/{p}: no rows of greedy (prev) "
                       "there (missing partner; not compared)" for p in ("static", "varying")]
    # the unit is explicit: the default is the metric's own (a fraction), scale=100 the ×100
    sel_a = {"label": "mcts", "mission": "continuous", "protocol": "static"}
    sel_b = {"label": "greedy", "formulation": "prev", "mission": "continuous",
             "protocol": "static"}
    frac = paired_difference(eps, "ii", sel_a, sel_b)
    pct = paired_difference(eps, "ii", sel_a, sel_b, scale=100)
    assert frac["scale"] == 1.0 and frac["mean"] == pytest.approx(0.03)
    assert pct["mean"] == pytest.approx(100 * frac["mean"])
    assert pct["iqm_diff"] == pytest.approx(100 * frac["iqm_diff"])
    assert pct["poi"] == frac["poi"] == 1.0  # a probability is never scaled


def test_an_ambiguous_label_is_refused_with_the_names_to_write():
    eps = synthetic_episodes()
    comp = Comparison(Side("mcts"), Side("greedy"))  # greedy ran ours and prev on continuous
    with pytest.raises(IppbenchError, match=r"'greedy' ran under 2 formulations in "
                                            r"continuous/static; name one: 'greedy \(unified\)', "
                                            r"'greedy \(prev\)'"):
        compare(eps, [comp])


def test_baseline_compares_every_other_row():
    eps = synthetic_episodes()
    comps = baseline_comparisons(eps, parse_side("greedy (ours)", eps))
    assert [str(c) for c in comps] == [
        "coverage (unified) − greedy (unified)", "greedy (prev) − greedy (unified)",
        "mcts (unified) − greedy (unified)", "mcts (prev) − greedy (unified)"]
    results, _ = compare(eps, comps)
    # coverage − greedy on continuous/static: 0.15 − 0.21 -> −6.00; discrete has no coverage
    cov = next(r for r in results if r["a"] == "coverage (unified)")
    assert (cov["mission"], cov["protocol"]) == ("continuous", "static")
    assert cov["mean"] == pytest.approx(-6.0)
    # mcts (prev) − greedy (ours) on discrete/static: 0.31 − 0.30 -> +1.00
    mp = next(r for r in results if r["a"] == "mcts (prev)")
    assert mp["mission"] == "discrete" and mp["mean"] == pytest.approx(1.0)


def test_paired_md_names_the_missing_partner_of_rl_ours():
    """RL-Ours is paired with greedy (ours), which Tables I/II never run: the row is not
    dropped silently, a line names the missing partner."""
    eps = synthetic_episodes()
    eps = eps[~((eps["planner"] == "greedy") & (eps["formulation"] == "ours"))]
    rl = eps[(eps["planner"] == "mcts") & (eps["mission"] == "continuous")]
    rl = with_identity(rl.assign(planner="rl_ours"))
    md = paired_markdown(pd.concat([eps, rl], ignore_index=True))
    assert ("- rl_ours (unified) − greedy (unified) on continuous/static: no rows of greedy "
            "(unified) there (missing partner; not compared)") in md
    # a claim whose A never ran is no news: greedy (ours-H0) is nowhere, nothing said
    assert "ours-H0" not in md and "unified-H0" not in md


def test_one_seed_and_few_pairs_are_flagged_never_nan():
    """One seed, one mission: the seed std and the intervals are undefined: `–`, flagged."""
    eps = synthetic_episodes()
    one = eps[(eps["seed"] == 0) & (eps["mission_index"] == 0)]
    md = paired_markdown(one)
    row = next(line for line in md.splitlines()
               if line.startswith("| mcts (unified) − greedy (unified) | continuous | static"))
    # mcts 0.23, greedy 0.21 on the one mission: +2.00, no interval, no seed std
    assert row == ("| mcts (unified) − greedy (unified) | continuous | static | 1 | 1 | "
                   "23.00 (–) | 21.00 (–) | +2.00 [–] | – | 23.00, 21.00 | +2.00 [–] | "
                   "1.00 [–] | few pairs (n<10); one seed |")
    assert "nan" not in md and "(0.00)" not in md
    tex = render_table1(eps[eps["seed"] == 0])
    assert r"{\scriptsize(--)}" in tex and r"{\scriptsize(0.00)}" not in tex
    assert "--: one root seed, no std over seeds" in tex
    assert "--: one root seed" not in render_table1(eps)  # two seeds: a std, no note


def test_user_rows_come_last_behind_a_rule_and_a_dagger():
    eps = synthetic_episodes()
    mine = eps[(eps["planner"] == "greedy") & (eps["formulation"] == "ours")
               & (eps["mission"] == "continuous")]
    mine = with_identity(mine.assign(planner="my_planner", ii=mine["ii"] + 0.05),
                         label="mine")
    tex = render_table1(pd.concat([eps, mine], ignore_index=True))
    lines = tex.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith(r" & mine$^\dagger$"))
    assert lines[i - 1] == r"\midrule" and lines[i - 2].startswith(" & Coverage (unified)")
    assert r"mine$^\dagger$ (unified) & \textbf{26.6}" in lines[i]  # best: 0.216 + 0.05
    assert r"$^\dagger$ not a reference planner of the paper" in lines[-2]
    assert r"\dagger" not in render_table1(eps)


def test_latex_float_is_complete():
    tab = render_table1(synthetic_episodes())
    tex = latex_float(tab, "My caption", "tab:mine")
    assert tex.startswith("\\begin{table}[t]\n\\centering\n\\caption{My caption}\n"
                          "\\label{tab:mine}\n\\begin{tabular}")
    assert tex.endswith("\\end{tabular}\n\\end{table}\n")
    assert all(rule in tex for rule in (r"\toprule", r"\midrule", r"\bottomrule"))
    assert r"metrics $\times 100$" in tex and r"time [ms]" in tex
    for bad in ("tab x", "tab{x}", "", "50%"):
        with pytest.raises(IppbenchError, match="is not a LaTeX label"):
            latex_float(tab, "c", bad)


# --- the command line ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Greedy and coverage on the same 3 small continuous missions (one seed)."""
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra

    from ippbench.cli import main

    root = tmp_path_factory.mktemp("cmp") / "results"
    repo = ConfigStore.instance().repo
    before = set(repo)
    for planner in ("greedy", "coverage"):
        GlobalHydra.instance().clear()
        main(["run", f"results_dir={root}", f"planner={planner}", "n_missions=3", *SMALL])
    GlobalHydra.instance().clear()
    # a module-scoped fixture runs outside conftest's per-test cleanup: drop the run CLI's
    # config groups here, or the train CLI's plain planner=... would parse as a group
    for key in set(repo) - before - {"hydra"}:
        del repo[key]
    return root


def _by_hand(root, metric: str = "ii") -> np.ndarray:
    """greedy − coverage ``metric`` on each mission, read straight from the parquet
    files."""
    ii = {}
    for planner in ("greedy", "coverage"):
        (f,) = root.rglob(f"{planner}-ours/*/episodes.parquet")
        ii[planner] = pd.read_parquet(f).set_index("mission_index")[metric].sort_index()
    return (ii["greedy"] - ii["coverage"]).to_numpy()


def test_summarize_compare_in_every_format(runs, capsys):
    d = _by_hand(runs)
    code, out, err = cli(capsys, "summarize", str(runs), "--compare", "greedy", "coverage",
                         "--format", "json")
    assert code == 0, err
    data = json.loads(out)
    (c,) = data["comparisons"]
    assert (c["a"], c["b"], c["n"], c["n_seeds"]) == ("greedy (unified)",
                                                      "coverage (unified)", 3, 1)
    assert c["mean"] == pytest.approx(100 * d.mean())
    assert c["p_better"] == pytest.approx(np.mean((d > 0) + 0.5 * (d == 0)))
    assert c["seed_std"] is None and c["flags"] == "few pairs (n<10); one seed"
    assert {r["label"] for r in data["summary"]} == {"greedy", "coverage"}
    # Unc. is lower-is-better: A is better on a mission where its Unc. is lower
    du = _by_hand(runs, "unc")
    _, out, _ = cli(capsys, "summarize", str(runs), "--compare", "greedy", "coverage",
                    "--format", "json", "--metric", "unc")
    (c,) = json.loads(out)["comparisons"]
    assert c["mean"] == pytest.approx(100 * du.mean())
    assert c["p_better"] == pytest.approx(np.mean((du < 0) + 0.5 * (du == 0)))
    assert all(r["ii_std"] is None and r["flags"] == "one seed" for r in data["summary"])

    code, out, _ = cli(capsys, "summarize", str(runs), "--baseline", "coverage",
                       "--format", "csv")
    (row,) = pd.read_csv(StringIO(out)).to_dict("records")
    assert row["a"] == "greedy (unified)" and row["mean"] == pytest.approx(100 * d.mean())
    assert math.isnan(row["seed_std"])  # an empty field, not a number

    code, out, _ = cli(capsys, "summarize", str(runs), "--compare", "Greedy", "coverage",
                       "--format", "md")
    assert code == 0 and "nan" not in out and "(0.00)" not in out
    assert f"| greedy (unified) | coverage (unified) | continuous | static | ii | ×100 | 3 | " \
           f"1 | {100 * d.mean():.2f} |" in out
    assert "one root seed" in out
    code, out, _ = cli(capsys, "summarize", str(runs))
    assert code == 0 and "one root seed" in out.splitlines()[0] and "(–)" in out


def test_tables_and_plot_take_comparisons(runs, capsys, tmp_path):
    code, _, err = cli(capsys, "tables", str(runs), "--out", str(tmp_path / "t"),
                         "--compare", "greedy", "coverage", "--latex-float",
                         "--caption", "Mine", "--label", "tab:mine")
    assert code == 0, err
    paired = (tmp_path / "t" / "paired.md").read_text()
    assert "| greedy (unified) − coverage (unified) | continuous | static | 3 | 1 |" in paired
    tex = (tmp_path / "t" / "table1.tex").read_text()
    assert tex.startswith("\\begin{table}") and "\\label{tab:mine-table1}" in tex
    assert "\\caption{Mine}" in tex
    code, _out, err = cli(capsys, "plot", str(runs), "--out", str(tmp_path / "f"),
                         "--baseline", "greedy", "--metric", "unc")
    assert code == 0, err
    assert (tmp_path / "f" / "forest_unc.png").is_file()


@pytest.mark.parametrize("args, message", [
    (["summarize", "{runs}", "--compare", "greedy", "nosuch"],
     "unknown label 'nosuch'; known: coverage, greedy"),
    (["tables", "{runs}", "--baseline", "greedy", "--metric", "iii"], "unknown metric 'iii'"),
    (["tables", "{runs}", "--caption", "x"], "add --latex-float"),
    (["tables", "{runs}", "--latex-float", "--label", "a b"], "is not a LaTeX label"),
    (["summarize", "{runs}", "--format", "xml"], "invalid choice: 'xml'"),
    (["plot", "{runs}", "--compare", "greedy"], "expected 2 arguments"),
])
def test_bad_comparison_arguments_are_one_line_errors(runs, capsys, tmp_path, args, message):
    before = sorted(runs.rglob("*"))
    code, out, err = cli(capsys, *(a.format(runs=runs) for a in args))
    assert code == 2 and out == ""
    assert err.startswith("ippbench: error: ") and err.count("\n") == 1 and message in err
    assert sorted(runs.rglob("*")) == before  # nothing written


@pytest.mark.parametrize("command", ["summarize", "tables", "plot"])
def test_help_is_the_commands_own(capsys, command):
    code, out, _ = cli(capsys, command, "--help")
    assert code == 0 and out.startswith(f"usage: ippbench {command}")
    assert "--compare A B" in out and "--baseline LABEL" in out


def test_table2_puts_a_user_row_last_behind_a_rule():
    from test_reproduce import table2_episodes

    from ippbench.tables import render_table2

    eps = table2_episodes()
    mine = eps[eps["planner"] == "greedy"].assign(planner="my_planner", label="mine",
                                                  planner_id="my_planner-v1")
    lines = render_table2(pd.concat([mine, eps], ignore_index=True)).splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith(r"mine$^\dagger$ & "))
    assert lines[i - 1] == r"\midrule" and lines[i - 2].startswith("Greedy & ")
    assert lines[i + 1] == r"\bottomrule" and r"not a reference planner" in lines[i + 2]


def test_forest_rows_of_chosen_comparisons_carry_their_flags():
    from ippbench.figures.forest import forest_rows

    eps = synthetic_episodes()
    rows = forest_rows(eps, "ii", [Comparison(Side("mcts"), Side("greedy", "prev"))])
    assert [r["name"] for r in rows] == [f"MCTS (unified) − Greedy (prev) · continuous/{p}"
                                         for p in ("static", "varying")]
    assert rows[0]["mean"] == pytest.approx(3.0) and rows[0]["unit"] == "×100"
    assert rows[0]["flags"] == "few pairs (n<10)"
