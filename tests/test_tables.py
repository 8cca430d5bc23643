"""Tables are generated and tested like code: golden files pin the rendering, and the
marking rule (bold best, underline the second when std intervals overlap) is checked."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ippbench.tables import comparison_markdown, marks, render_table1, render_table3

pytestmark = pytest.mark.golden
GOLDEN = Path(__file__).parent / "golden"


def synthetic_episodes() -> pd.DataFrame:
    """Two seeds × two missions for a few planner/formulation cells, values by formula."""
    rows = []
    cells = [("continuous", "greedy", "prev", 0.20), ("continuous", "greedy", "ours", 0.21),
             ("continuous", "mcts", "ours", 0.23), ("continuous", "coverage", "ours", 0.15),
             ("discrete", "greedy", "ours", 0.30), ("discrete", "mcts", "prev", 0.31)]
    for feature, planner, form, base in cells:
        for protocol, shift in (("static", 0.0), ("varying", -0.01)):
            for seed in (0, 1):
                for i in range(2):
                    ii = base + shift + 0.01 * seed + 0.002 * i
                    cont = feature == "continuous"
                    rows.append({"feature": feature, "planner": planner, "formulation": form,
                                 "protocol": protocol, "mission": feature, "seed": seed,
                                 "mission_index": i, "ii": ii, "unc": 1 - 1.5 * ii,
                                 "rmse": 0.1 - ii / 10 if cont else np.nan,
                                 "mll": -ii if cont else np.nan,
                                 "miou": np.nan if cont else ii / 2,
                                 "f1": np.nan if cont else ii / 1.5,
                                 "replan_time_median_s": 0.001 * (1 + len(planner))})
    return with_identity(pd.DataFrame(rows))


def with_identity(df: pd.DataFrame, **values) -> pd.DataFrame:
    """``df`` with the identity columns of one default variant per planner/formulation
    (overridden by ``values``)."""
    base = {"label": df["planner"], "planner_id": df["planner"] + "-v1",
            "planner_params": "{}", "planner_code": "{}", "checkpoint_sha256": "",
            "formulation_id": df["formulation"] + "-v1", "formulation_params": "{}",
            "mission_hash": "m-" + df["mission"]}
    return df.assign(**{**base, **values})


def check_golden(name: str, text: str) -> None:
    path = GOLDEN / name
    if os.environ.get("UPDATE_GOLDEN"):
        path.write_text(text)
    assert path.exists(), f"golden file {path} missing; run with UPDATE_GOLDEN=1 once"
    assert text == path.read_text()


def test_table1_golden():
    check_golden("table1.tex", render_table1(synthetic_episodes()))


def test_table3_golden():
    check_golden("table3.tex", render_table3(synthetic_episodes()))


def test_comparison_lists_paper_reference():
    md = comparison_markdown(synthetic_episodes())
    # greedy/prev continuous varying exists in the paper's Table I and III: 25.2 (0.66)
    assert "| continuous | varying | greedy | prev | ii |" in md
    assert "25.2 (0.66) [I]; 25.2 (0.66) [III]" in md


def test_marks_rule():
    # higher is better: 3.0 best; 2.5 second and underlined since |3.0-2.5| <= 0.3+0.3
    assert marks([3.0, 2.5, 1.0], [0.3, 0.3, 0.1], 1) == ["best", "second", ""]
    # no overlap (|3.0-2.0| = 1.0 > 0.2+0.2): the second best is not underlined
    assert marks([3.0, 2.0], [0.2, 0.2], 1) == ["best", ""]
    # lower is better; NaN entries are ignored
    assert marks([0.5, np.nan, 0.4], [0.1, 0.0, 0.1], -1) == ["second", "", "best"]


def test_formulation_blind_planner_gets_one_row():
    """Coverage ignores the belief: identical ours/prev results render as one row, so the
    marking does not count one result twice; a planner whose results differ keeps both."""
    eps = synthetic_episodes()
    cov = eps[eps["planner"] == "coverage"].assign(formulation="prev")
    both = pd.concat([eps, cov], ignore_index=True)
    tex = render_table1(both)
    assert tex.count("Coverage (any)") == 1 and "Coverage (unified)" not in tex
    assert "Coverage (prev)" not in tex
    changed = cov.assign(ii=cov["ii"] + np.where(cov["mission_index"] == 1, 1e-9, 0.0))
    tex = render_table1(pd.concat([eps, changed], ignore_index=True))
    assert "Coverage (unified)" in tex and "Coverage (prev)" in tex and "(any)" not in tex
    # a missing mission under one formulation is not "the same result" either
    tex = render_table1(pd.concat([eps, cov.iloc[1:]], ignore_index=True))
    assert "Coverage (unified)" in tex and "Coverage (prev)" in tex


def test_paired_markdown_by_hand():
    """mcts − greedy (continuous, ours) is 0.02 on every synthetic pair; adding 0.01·seed to
    mcts makes the per-seed differences 2.0 and 3.0 (×100): mean 2.5, seed std 1/√2."""
    from ippbench.aggregate import paired_difference
    from ippbench.tables import paired_markdown

    eps = synthetic_episodes()
    md = paired_markdown(eps)
    assert ("| mcts (unified) − greedy (unified) | continuous | static | 4 | 2 | 23.60 (0.71) | "
            "21.60 (0.71) | +2.00 [+2.00, +2.00] | 0.00 |") in md
    assert "rl_ours" not in md  # no such runs: no row
    bumped = eps.copy()
    sel = bumped["planner"] == "mcts"
    bumped.loc[sel, "ii"] += 0.01 * bumped.loc[sel, "seed"]
    res = paired_difference(bumped, "ii", {"planner": "mcts", "protocol": "static"},
                            {"planner": "greedy", "formulation": "ours", "protocol": "static",
                             "feature": "continuous"})
    assert res["n"] == 4 and res["n_seeds"] == 2
    assert res["mean"] == pytest.approx(0.025) and res["seed_std"] == pytest.approx(0.01 / 2**0.5)
    one_seed = paired_difference(eps[eps["seed"] == 0], "ii", {"planner": "mcts"},
                                 {"planner": "greedy", "formulation": "ours",
                                  "feature": "continuous"})
    assert one_seed["n_seeds"] == 1 and np.isnan(one_seed["seed_std"])


def test_paired_difference_leaves_out_and_counts_unscored_missions():
    # two planners on 3 paired missions; mission 2 has an empty ROI (NaN on both sides):
    # differences 0.1 and 0.3 -> mean 0.2, n = 2, one unscored pair
    from ippbench.aggregate import PAIR_KEYS, paired_difference

    base = {k: 0 for k in PAIR_KEYS}
    rows = []
    for lab, iis in (("a", [0.5, 0.6, np.nan]), ("b", [0.4, 0.3, np.nan])):
        for i, v in enumerate(iis):
            rows.append({**base, "mission": "m", "mission_index": i, "label": lab, "ii": v})
    res = paired_difference(pd.DataFrame(rows), "ii", {"label": "a"}, {"label": "b"})
    assert res["n"] == 2 and res["n_unscored"] == 1
    assert res["mean"] == pytest.approx(0.2)


def test_paired_markdown_robust_columns_by_hand():
    """mcts beats greedy (continuous, ours) by 0.02 on every pair: each side's IQM is its
    mean here (IQM of 0.236, 0.238, 0.246, 0.248 keeps the middle two: 0.242; greedy 0.222
    -> "24.20, 22.20"), the IQM difference is +2.00 with a point interval, and A is better
    on every mission: P = 1. Unc. (= 1 − 1.5·II) is lower-is-better, so the same missions
    make mcts better there too: P(A better) = 1, not P(A > B) = 0."""
    from ippbench.tables import paired_markdown

    eps = synthetic_episodes()
    row = next(line for line in paired_markdown(eps).splitlines()
               if line.startswith("| mcts (unified) − greedy (unified) | continuous | static"))
    assert row.endswith("| 23.60, 21.60 | +2.00 [+2.00, +2.00] | 1.00 [1.00, 1.00] | "
                        "few pairs (n<10) |")
    unc = next(line for line in paired_markdown(eps, "unc").splitlines()
               if line.startswith("| mcts (unified) − greedy (unified) | continuous | static"))
    assert unc.endswith("| -3.00 [-3.00, -3.00] | 1.00 [1.00, 1.00] | few pairs (n<10) |")
    # a tie on every mission: P = ½ exactly
    tied = eps.assign(ii=0.25)
    row = next(line for line in paired_markdown(tied).splitlines()
               if line.startswith("| mcts (unified) − greedy (unified) | continuous | static"))
    assert row.endswith("| 0.50 [0.50, 0.50] | few pairs (n<10) |")
