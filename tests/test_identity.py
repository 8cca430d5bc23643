"""Every row says which variant made it; summaries and tables never pool two variants under
one label, and a swapped policy file is a different run (issue #13, item 1)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ippbench.aggregate import aggregate, paired_difference
from ippbench.errors import IppbenchError
from ippbench.runner import run_hash, run_inputs
from ippbench.tables import render_table1, render_table3, tex_escape

from cli_helpers import SMALL, assert_user_error, cli, run_dirs, tiny_policy_writer

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]



def run(capsys, results: Path, *extra: str) -> tuple[int, str, str]:
    return cli(capsys, "run", f"results_dir={results}", *SMALL, "n_missions=2", *extra)


def run_ok(capsys, results: Path, *extra: str) -> str:
    code, _, err = run(capsys, results, *extra)
    assert code == 0, err
    return err


# --- rows carry their identity ---------------------------------------------------------------
def test_rows_carry_config_hash_params_and_mission(capsys, tmp_path):
    run_ok(capsys, tmp_path, "formulation=prev", "formulation.beta=0.5")
    (d,) = run_dirs(tmp_path)
    ep = pd.read_parquet(d / "episodes.parquet")
    st = pd.read_parquet(d / "steps.parquet")
    for df in (ep, st):
        assert (df["config_hash"] == d.name.split("-")[-1]).all()  # the directory's hash
        assert (df["label"] == "greedy").all()
        assert (df["checkpoint_sha256"] == "").all()
    params = json.loads(ep["planner_params"].iloc[0])
    assert params == {"per_cost": True}
    assert json.loads(ep["formulation_params"].iloc[0]) == {"beta": 0.5,
                                                            "undecided_margin": 0.05}
    assert ep["mission_hash"].nunique() == 1 and len(ep["mission_hash"].iloc[0]) == 8


def test_two_greedy_variants_are_two_rows(capsys, tmp_path):
    """The issue's case: greedy with per_cost=true and =false were averaged into one row.
    Now the summary refuses and says how to label them; relabelling one (a resume that
    recomputes nothing) or running the variant config gives two rows."""
    run_ok(capsys, tmp_path)
    run_ok(capsys, tmp_path, "planner.params.per_cost=false")
    code, _, err = cli(capsys, "summarize", str(tmp_path))
    assert_user_error(code, err, "label='greedy'")
    assert "stands for 2 different variants" in err
    # the order follows the run directories' names (their hashes)
    assert ("planner.params.per_cost: true vs false" in err
            or "planner.params.per_cost: false vs true" in err)
    assert "planner.label=NAME" in err

    err = run_ok(capsys, tmp_path, "planner.params.per_cost=false", "planner.label=greedy-raw")
    assert "relabelled" in err and "2 missions done, 0 to run" in err
    code, out, err = cli(capsys, "summarize", str(tmp_path))
    assert code == 0, err
    rows = [line.split() for line in out.splitlines()[2:]]
    assert sorted(r[2] for r in rows) == ["greedy", "greedy-raw"]

    # the variant config conf/planner/greedy_raw.yaml is the same run under that label
    err = run_ok(capsys, tmp_path, "planner=greedy_raw")
    assert "2 missions done, 0 to run" in err and "relabelled" not in err
    assert len(run_dirs(tmp_path)) == 2


def test_one_mission_name_for_two_mission_configs_is_refused(capsys, tmp_path):
    run_ok(capsys, tmp_path)
    run_ok(capsys, tmp_path, "mission.sensor.noise_std=0.2")
    code, _, err = cli(capsys, "summarize", str(tmp_path))
    assert_user_error(code, err, "mission/protocol config")
    assert "own mission.name" in err


def test_swapped_checkpoint_is_a_different_run_identity(tmp_path):
    """Replacing the policy file at the same path changes the run's hash (and so its
    directory); the file's checksum is what the rows record."""
    a = tmp_path / "policy.pt"
    a.write_bytes(b"policy one")
    config = {"planner": {"name": "rl_base_c", "params": {"checkpoint": str(a)}},
              "seed": 0, "n_missions": 3}
    sha1 = run_inputs(config).checkpoint_sha256
    h1 = run_hash(config)
    a.write_bytes(b"policy two")
    sha2 = run_inputs(config).checkpoint_sha256
    assert sha1 != sha2 and run_hash(config) != h1
    assert run_inputs({"planner": {"name": "greedy", "params": {}}}).checkpoint_sha256 == ""
    # the label and n_missions are no part of it
    relabelled = {**config, "n_missions": 9,
                  "planner": {**config["planner"], "label": "x"}}
    assert run_hash(relabelled) == run_hash(config)


def test_a_changed_planner_version_is_a_different_run_identity(monkeypatch):
    """A planner whose version moved on runs into a new directory: its id is part of the
    hash, like its code."""
    from ippbench.registry import registry

    config = {"planner": {"name": "greedy", "params": {}}, "seed": 0}
    unchanged = run_hash(config)
    monkeypatch.setattr(registry.get("greedy"), "version", 7)
    assert run_inputs(config).planner.id == "greedy-v7"
    assert run_hash(config) != unchanged


def test_swapped_checkpoint_in_an_explicit_directory_is_refused(capsys, tmp_path):
    pytest.importorskip("torch")
    path = tmp_path / "p.pt"
    policy = tiny_policy_writer(path)

    d = tmp_path / "run"
    args = ["run", f"hydra.run.dir={d}", f"results_dir={tmp_path}", *SMALL, "n_missions=1",
            "planner=rl_base_c", "formulation=prev", f"planner.params.checkpoint={path}"]
    policy(0)
    code, _, err = cli(capsys, *args)
    assert code == 0, err
    ep = pd.read_parquet(d / "episodes.parquet")
    assert len(ep["checkpoint_sha256"].iloc[0]) == 64
    policy(1)
    code, _, err = cli(capsys, *args[:-2], "n_missions=2", *args[-2:])
    assert_user_error(code, err, "the policy file has changed")
    assert len(pd.read_parquet(d / "episodes.parquet")) == 1
    # without hydra.run.dir, each policy gets a directory of its own
    derived = [a for a in args if not a.startswith(("hydra.run.dir", "results_dir"))]
    for seed in (0, 1):
        policy(seed)
        code, _, err = cli(capsys, *derived, f"results_dir={tmp_path / 'derived'}")
        assert code == 0, err
    assert len(run_dirs(tmp_path / "derived")) == 2


# --- aggregation and tables key on the identity ----------------------------------------------
CODE = '{"code_sha256":"' + "c" * 64 + '","distribution":"ippbench","distribution_version":"0.1.0"}'


def episodes(**variant) -> pd.DataFrame:
    """Two seeds x two missions of one variant (values by formula)."""
    rows = [{"mission": "continuous", "mission_hash": "m1", "feature": "continuous",
             "protocol": "static", "planner": "greedy", "label": "greedy",
             "planner_id": "greedy-v1", "planner_params": '{"per_cost":true}',
             "planner_code": CODE, "checkpoint_sha256": "", "terrain_sha256": "",
             "formulation": "ours", "formulation_id": "ours-v1",
             "formulation_params": '{"normalise":"step"}', "seed": s, "mission_index": i,
             "ii": 0.2 + 0.01 * s + 0.001 * i, "unc": 0.7, "rmse": 0.1, "mll": -0.2,
             "miou": np.nan, "f1": np.nan, "replan_time_median_s": 0.01, "roi_cells": 10,
             **variant} for s in (0, 1) for i in (0, 1)]
    return pd.DataFrame(rows)


def test_aggregate_refuses_two_variants_under_one_label():
    both = pd.concat([episodes(), episodes(planner_params='{"per_cost":false}')])
    with pytest.raises(IppbenchError, match=r"planner\.params\.per_cost: true vs false"):
        aggregate(both)
    with pytest.raises(IppbenchError, match="the policy file"):
        aggregate(pd.concat([episodes(checkpoint_sha256="a" * 64),
                             episodes(checkpoint_sha256="b" * 64)]))
    with pytest.raises(IppbenchError, match=r"formulation\.normalise"):
        render_table1(pd.concat([episodes(), episodes(formulation_params=
                                                      '{"normalise":"prior"}')]))
    labelled = pd.concat([episodes(), episodes(planner_params='{"per_cost":false}',
                                               label="greedy-raw")])
    agg = aggregate(labelled)
    assert sorted(agg["label"]) == ["greedy", "greedy-raw"]


def test_paired_difference_pairs_only_the_same_missions():
    """Paired on the mission config too: the same mission name and index under another
    mission config is not the same terrain; a side holding two variants is refused."""
    a = episodes(label="a")
    b = episodes(label="b", ii=0.1)
    res = paired_difference(pd.concat([a, b]), "ii", {"label": "a"}, {"label": "b"})
    assert res["n"] == 4
    other = episodes(label="b", ii=0.1, mission_hash="m2")
    assert paired_difference(pd.concat([a, other]), "ii", {"label": "a"},
                             {"label": "b"})["n"] == 0
    with pytest.raises(IppbenchError, match="several rows for one mission"):
        paired_difference(pd.concat([a, b, b]), "ii", {"label": "a"}, {"planner": "greedy"})


def test_aggregate_needs_identity_columns():
    with pytest.raises(IppbenchError, match=r"lack the columns .*mission_hash"):
        aggregate(episodes().drop(columns=["mission_hash"]))


def test_labels_are_latex_escaped():
    assert tex_escape("random_walk 50% & #1 {x}") == r"random\_walk 50\% \& \#1 \{x\}"
    walk = episodes(planner="random_walk", label="random_walk", planner_id="random_walk-v1")
    tex = render_table1(pd.concat([episodes(), walk]))
    assert r"random\_walk$^\dagger$ (unified)" in tex and "random_walk" not in tex
    assert "Greedy (unified)" in tex  # a built-in planner under its default label


def test_table3_is_not_tied_to_planner_names():
    """Any planner run under both formulations is compared in Table III, under its label."""
    rows = [episodes(planner="my_planner", label="mine", planner_id="my_planner-v1",
                     protocol="varying", formulation=f, formulation_id=f"{f}-v1",
                     ii=ii) for f, ii in (("ours", 0.3), ("prev", 0.2))]
    tex = render_table3(pd.concat(rows))
    assert r" & mine$^\dagger$ & prev-C & 20.0 " in tex and r"\textbf{30.0}" in tex


# --- results of older versions -----------------------------------------------------------------
def test_results_of_an_older_format_are_refused_with_the_fix(capsys, tmp_path):
    """Rows written before the identity followed the code (no planner_code column, no
    results_format in provenance.json) are not read through shims: summarize and a resume
    into the pinned directory each refuse in one line saying what to do; nothing is written."""
    from cli_helpers import files_of

    d = tmp_path / "run"
    run_ok(capsys, tmp_path, f"hydra.run.dir={d}")
    prov = json.loads((d / "provenance.json").read_text())
    assert prov["results_format"] == 2
    assert prov["planner"]["distribution"] == "ippbench"
    assert len(prov["planner"]["code_sha256"]) == 64
    assert prov["planner_distributions"]["ippbench"] == prov["ippbench"]
    for name in ("episodes.parquet", "steps.parquet"):  # as an older ippbench wrote them
        df = pd.read_parquet(d / name)
        df.drop(columns=["planner_code", "terrain_sha256"]).to_parquet(d / name, index=False)
    del prov["results_format"]
    (d / "provenance.json").write_text(json.dumps(prov))
    before = files_of(d)
    code, _, err = cli(capsys, "summarize", str(tmp_path))
    assert_user_error(code, err, "was written by an older ippbench")
    assert "lack planner_code, terrain_sha256" in err and "re-run the config" in err
    code, _, err = run(capsys, tmp_path, f"hydra.run.dir={d}", "n_missions=3")
    assert_user_error(code, err, "holds results format 1")
    assert "this version writes format 2" in err and "without hydra.run.dir" in err
    assert files_of(d) == before
    # without the pinned directory the config runs afresh, into a directory of its own
    run_ok(capsys, tmp_path / "new")
    (new,) = run_dirs(tmp_path / "new")
    assert len(pd.read_parquet(new / "episodes.parquet")) == 2
