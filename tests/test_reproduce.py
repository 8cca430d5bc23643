"""``ippbench reproduce``: experiment configs, selection by identity, a run end to end, and
the Table II renderer."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from ippbench import reproduce as rp
from ippbench.errors import IppbenchError
from ippbench.missions.sampler import load_mission_config, load_protocol_config
from ippbench.registry import registry
from ippbench.tables import render_table2

from cli_helpers import SMALL


@pytest.mark.parametrize("name", ["table1", "table2", "table3"])
def test_shipped_experiments_name_runnable_jobs(name):
    """Every job of every shipped experiment names a registered planner that flies its
    mission's feature type under its formulation, an existing mission and protocol; the
    quick profile is a subset of the full one's seeds."""
    exp = rp.load_experiment(name)
    assert exp.tables == [name]
    assert set(exp.quick.seeds) <= set(exp.full.seeds) and exp.quick.n_missions < 10
    assert exp.full.seeds == [3, 4, 5] and exp.full.n_missions == 100  # the paper's protocol
    for job in rp.jobs(exp):
        cls = registry.get(job["planner"])
        mission = load_mission_config(job["mission"])
        load_protocol_config(job["protocol"])
        assert mission.feature in cls.feature_types, job
        if cls.needs_checkpoint:  # a learned policy serves its own formulation only
            assert job["formulation"] == (next(iter(cls.formulations)))
            assert len(cls.formulations) == 1


def test_table1_jobs_are_the_papers_cells():
    """4 search planners x 2 features x 2 protocols + rl_ours and rl_ours_residual (4 cells
    each) + the baselines on their own feature (2 cells each) = 16 + 8 + 4 = 28 jobs per
    seed."""
    jobs = rp.jobs(rp.load_experiment("table1"))
    assert len(jobs) == 28
    assert {(j["planner"], j["formulation"]) for j in jobs if j["planner"] == "greedy"} == \
        {("greedy", "prev")}


def test_unknown_experiment_and_bad_job_keys(tmp_path, monkeypatch):
    with pytest.raises(IppbenchError, match=r"unknown experiment 'tabel1'.*table1"):
        rp.load_experiment("tabel1")
    (tmp_path / "experiment").mkdir()
    (tmp_path / "experiment" / "bad.yaml").write_text(
        "title: t\ntables: [table1]\nruns:\n  - {planner: greedy, seed: '1,2'}\n")
    (tmp_path / "experiment" / "broken.yaml").write_text("title: t\n")
    (tmp_path / "experiment" / "table9.yaml").write_text(
        "title: t\ntables: [table9]\nruns: []\n")
    (tmp_path / "experiment" / "notyaml.yaml").write_text("title: [t\n")
    monkeypatch.setattr(rp, "conf_dir", lambda: tmp_path)
    with pytest.raises(IppbenchError, match="a job cannot set 'seed'"):
        rp.load_experiment("bad")
    with pytest.raises(IppbenchError, match=r"broken\.yaml' is malformed"):
        rp.load_experiment("broken")
    with pytest.raises(IppbenchError, match="unknown table 'table9'"):
        rp.load_experiment("table9")
    with pytest.raises(IppbenchError, match=r"notyaml\.yaml' is malformed \(ParserError"):
        rp.load_experiment("notyaml")


def test_cli_usage_errors(capsys):
    from cli_helpers import cli

    code, _, err = cli(capsys, "reproduce", "table9")
    assert code == 2 and "unknown experiment 'table9'" in err
    code, _, err = cli(capsys, "reproduce", "table1", "--quick", "notanoverride")
    assert code == 2 and "'notanoverride' is not a Hydra override" in err


def episodes_of(rows: list[dict]) -> pd.DataFrame:
    base = {"mission": "continuous", "protocol": "varying", "seed": 3, "mission_index": 0,
            "formulation_params": json.dumps({"normalise": "step"}),
            "planner_params": json.dumps({"per_cost": True})}
    out = []
    for r in rows:
        row = {**base, **r}
        row.setdefault("label", row["planner"])
        row.setdefault("planner_id", f"{row['planner']}-v{registry.get(row['planner']).version}")
        out.append(row)
    return pd.DataFrame(out)


def test_select_by_identity_not_by_folder():
    """A job selects its own variant: default parameters unless it overrides them, the
    planner's default label unless it sets one, its seeds and its first n missions."""
    exp = rp.Experiment(name="t", title="t", tables=["table3"], runs=[
        {"planner": "greedy", "formulation": "prev,ours", "mission": "continuous",
         "protocol": "varying"},
        {"planner": "greedy", "formulation": "ours", "formulation.normalise": "prior",
         "mission": "continuous", "protocol": "varying"}],
        quick=rp.Profile(seeds=[3], n_missions=2))
    prev = json.dumps({"beta": 1.0, "undecided_margin": 0.05})
    eps = episodes_of([
        {"planner": "greedy", "formulation": "prev", "formulation_params": prev},  # in
        {"planner": "greedy", "formulation": "ours"},  # in
        {"planner": "greedy", "formulation": "ours-H0",  # in (the second sweep)
         "formulation_params": json.dumps({"normalise": "prior"})},
        {"planner": "greedy", "formulation": "prev",  # another beta: out
         "formulation_params": json.dumps({"beta": 0.5, "undecided_margin": 0.05})},
        {"planner": "greedy", "formulation": "ours", "label": "greedy-raw",  # a label: out
         "planner_params": json.dumps({"per_cost": False})},
        {"planner": "greedy", "formulation": "ours",  # other params, default label: out
         "planner_params": json.dumps({"per_cost": False})},
        {"planner": "greedy", "formulation": "ours", "seed": 4},  # not a quick seed: out
        {"planner": "greedy", "formulation": "ours", "mission_index": 2},  # beyond n: out
        {"planner": "greedy", "formulation": "ours", "protocol": "static"},  # out
        {"planner": "mcts", "formulation": "ours",  # another planner: out
         "planner_params": "{}"},
        {"planner": "greedy", "formulation": "ours",  # an older version of greedy: out
         "planner_id": "greedy-v0"},
    ])
    got = rp.select(eps, exp, quick=True)
    assert sorted(got["formulation"]) == ["ours", "ours-H0", "prev"]
    assert (got["label"] == "greedy").all() and (got["seed"] == 3).all()
    missing = rp.missing_cells(got, exp, quick=True)
    assert len(missing) == 3 and all("1/2 missions" in m for m in missing)


def test_sweep_commands_default_to_joblib_on_every_core(tmp_path):
    exp = rp.load_experiment("table3")
    cmds = rp.sweep_commands(exp, True, tmp_path, [])
    assert len(cmds) == 2
    first = cmds[0]
    assert first[3:5] == ["run", "-m"] and "seed=3" in first and "n_missions=2" in first
    assert "hydra/launcher=joblib" in first and f"results_dir={tmp_path}" in first
    slurm = rp.sweep_commands(exp, False, tmp_path, ["hydra/launcher=submitit_slurm"])
    assert "hydra/launcher=joblib" not in slurm[0] and "seed=3,4,5" in slurm[0]
    assert slurm[0][-1] == "hydra/launcher=submitit_slurm"


def tiny_experiment(tmp_path, monkeypatch) -> None:
    conf = tmp_path / "conf"
    (conf / "experiment").mkdir(parents=True)
    (conf / "experiment" / "tiny.yaml").write_text(
        "title: tiny\ntables: [table1]\nruns:\n"
        "  - {planner: 'coverage,greedy', formulation: prev, mission: continuous, "
        "protocol: static}\nquick: {seeds: [3], n_missions: 1}\n")
    monkeypatch.setattr(rp, "conf_dir", lambda: conf)


def test_render_only_selects_and_renders_what_is_there(tmp_path, monkeypatch, capsys):
    """Results made by plain `ippbench run` (one of them twice as long as asked, one a
    labelled variant) render as the experiment's: its missions only, no variant."""
    from cli_helpers import cli

    tiny_experiment(tmp_path, monkeypatch)
    results = tmp_path / "out" / "results"
    for extra in (["planner=coverage", "n_missions=2"], ["planner=greedy", "n_missions=1"],
                  ["planner=greedy", "n_missions=1", "planner.params.per_cost=false",
                   "planner.label=greedy-raw"]):
        code, _, err = cli(capsys, "run", *SMALL, *extra, "formulation=prev", "seed=3",
                           f"results_dir={results}")
        assert code == 0, err
    with pytest.raises(IppbenchError, match="results are incomplete"):
        rp.reproduce(["tiny", "--out", str(tmp_path / "out"), "--render-only"])  # full
    rp.reproduce(["tiny", "--quick", "--out", str(tmp_path / "out"), "--render-only"])
    tex = (tmp_path / "out" / "tiny" / "table1.tex").read_text()
    assert "Greedy (prev)" in tex and "Coverage" in tex and "greedy-raw" not in tex
    assert "1 missions per seed" in (tmp_path / "out" / "tiny" / "README.md").read_text()
    assert (tmp_path / "out" / "tiny" / "figures" / "forest_ii.png").is_file()


@pytest.mark.slow
def test_reproduce_runs_renders_and_resumes(tmp_path, monkeypatch, capsys):
    """A tiny experiment end to end: sweeps through `ippbench run -m`, tables, comparison,
    figures and README; a second invocation recomputes nothing (the episodes files are
    untouched) and --render-only renders from what is there."""
    tiny_experiment(tmp_path, monkeypatch)
    out = tmp_path / "out"
    args = ["tiny", "--quick", "--out", str(out), *SMALL[1:], "hydra.launcher.n_jobs=2"]
    rp.reproduce(args)
    printed = capsys.readouterr().out.split()
    for name in ("table1.tex", "comparison.md", "paired.md", "README.md"):
        assert str(out / "tiny" / name) in printed
    tex = (out / "tiny" / "table1.tex").read_text()
    assert "Greedy (prev)" in tex and "Coverage" in tex
    figures = sorted(p.name for p in (out / "tiny" / "figures").iterdir())
    assert "unc_curves_continuous_static.png" in figures
    assert any(f.startswith("panel_") and f.endswith(".pdf") for f in figures)
    readme = (out / "tiny" / "README.md").read_text()
    assert "ippbench reproduce tiny --quick" in readme and "root seeds [3]" in readme
    files = sorted((out / "results").rglob("episodes.parquet"))
    assert len(files) == 2
    stamps = [f.stat().st_mtime_ns for f in files]
    rp.reproduce(args)  # resumes: every mission is there
    assert [f.stat().st_mtime_ns for f in files] == stamps
    rp.reproduce([*args[:4], "--render-only"])
    with pytest.raises(IppbenchError, match="no results under"):
        rp.reproduce(["tiny", "--quick", "--out", str(tmp_path / "empty"), "--render-only"])


def table2_episodes() -> pd.DataFrame:
    rows = []
    cells = [("dem", "continuous", "rl_ours", "ours", 0.30), ("dem", "continuous",
             "rl_base_c", "prev", 0.28), ("dem", "continuous", "greedy", "prev", 0.29),
             ("soil", "discrete", "rl_ours", "ours", 0.20), ("soil", "discrete",
             "rl_base_d", "prev", 0.22), ("soil", "discrete", "greedy", "prev", 0.21)]
    for mission, feature, planner, form, base in cells:
        for seed in (3, 4):
            for i in range(2):
                ii = base + 0.001 * seed + 0.0001 * i
                rows.append({"mission": mission, "feature": feature, "planner": planner,
                             "formulation": form, "protocol": "static", "seed": seed,
                             "mission_index": i, "ii": ii, "unc": 1 - ii, "rmse": np.nan,
                             "mll": np.nan, "miou": np.nan, "f1": np.nan, "label": planner,
                             "planner_id": planner + "-v1", "planner_params": "{}",
                             "planner_code": "{}", "checkpoint_sha256": "",
                             "formulation_id": form + "-v1",
                             "formulation_params": "{}", "mission_hash": "m-" + mission,
                             "replan_time_median_s": 0.01})
    return pd.DataFrame(rows)


def test_table2_merges_the_baselines_and_marks_each_column():
    """RL-Base-C serves the continuous column and RL-Base-D the discrete one, in one row
    ``RL-Base``; each mission's column is marked on its own (II: rl_ours best on dem at
    30.35, rl_base_d best on soil at 22.35)."""
    tex = render_table2(table2_episodes())
    rows = {line.split(" & ")[0]: line for line in tex.splitlines() if " & " in line}
    assert list(rows)[2:] == ["RL-Ours", "RL-Base", "Greedy"]
    assert rows["RL-Ours"].split(" & ")[1] == r"\textbf{30.4} {\scriptsize(0.07)}"
    assert rows["RL-Base"].split(" & ")[1].startswith("28.4")  # rl_base_c on dem
    assert rows["RL-Base"].split(" & ")[3].startswith(r"\textbf{22.4}")  # rl_base_d on soil
    assert r"\multicolumn{2}{c}{dem} & \multicolumn{2}{c}{soil}" in tex


def test_a_learned_planner_is_selected_by_its_policy_file():
    """Two runs of rl_base_d with different policy files in one folder: the job without a
    checkpoint override selects the shipped policy's rows (by SHA-256) only."""
    shipped = registry.make("rl_base_d").checkpoint_sha256()
    params = json.dumps({"checkpoint": None, "deterministic": True})
    prev = json.dumps({"beta": 1.0, "undecided_margin": 0.05})
    eps = episodes_of([{"planner": "rl_base_d", "formulation": "prev", "mission": "discrete",
                        "protocol": "static", "planner_params": params,
                        "formulation_params": prev, "checkpoint_sha256": sha}
                       for sha in (shipped, "0" * 64)])
    exp = rp.Experiment(name="t", title="t", tables=["table1"], runs=[
        {"planner": "rl_base_d", "formulation": "prev", "mission": "discrete",
         "protocol": "static"}], quick=rp.Profile(seeds=[3], n_missions=1))
    got = rp.select(eps, exp, quick=True)
    assert got["checkpoint_sha256"].tolist() == [shipped]


def test_an_experiment_given_to_run_points_to_reproduce(capsys):
    from cli_helpers import cli

    for arg in ("+experiment=table1", "experiment=table1"):
        code, _, err = cli(capsys, "run", arg)
        assert code == 2 and "run it with `ippbench reproduce table1`" in err
