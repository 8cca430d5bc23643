"""End to end through the CLI: results store, resume, user errors (DESIGN.md §11)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ippbench.results import EPISODE_COLUMNS, STEP_COLUMNS

from cli_helpers import SMALL, assert_user_error, cli, run_dirs

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]


def run_ok(capsys, results: Path, *extra: str) -> tuple[Path, str]:
    code, _out, err = cli(capsys, "run", f"results_dir={results}", *SMALL, *extra)
    assert code == 0, err
    dirs = run_dirs(results)
    assert len(dirs) == 1, dirs
    return dirs[0], err


# --- results store ----------------------------------------------------------------------------
def test_continuous_run_writes_tables(capsys, tmp_path):
    run_dir, _ = run_ok(capsys, tmp_path, "n_missions=2", "planner=greedy")
    ep = pd.read_parquet(run_dir / "episodes.parquet")
    st = pd.read_parquet(run_dir / "steps.parquet")
    assert list(ep.columns) == list(EPISODE_COLUMNS)
    assert list(st.columns) == list(STEP_COLUMNS)
    assert (run_dir / "config.yaml").is_file() and (run_dir / "provenance.json").is_file()
    assert sorted(ep["mission_index"]) == [0, 1]
    assert (ep["feature"] == "continuous").all() and (ep["planner"] == "greedy").all()
    # metrics that apply are finite; the discrete ones are NaN (not 0)
    for col in ("ii", "unc", "rmse", "mll"):
        assert np.isfinite(ep[col]).all(), col
    assert ep["miou"].isna().all() and ep["f1"].isna().all()
    assert st["miou"].isna().all() and st["f1"].isna().all()
    assert (ep["budget_used_s"] <= 30.0 + 1e-9).all()
    # one step-0 row (the prior at budget 0, Unc = 1) per mission, plus n_steps rows each
    first = st[st["step"] == 0]
    assert len(first) == 2
    np.testing.assert_allclose(first["budget_used_s"], 0.0)
    np.testing.assert_allclose(first["unc"], 1.0)
    assert first["replan_time_s"].isna().all()
    assert len(st) == int(ep["n_steps"].sum()) + 2
    assert not st.duplicated(["mission_index", "step"]).any()


def test_discrete_run_nan_for_continuous_metrics(capsys, tmp_path):
    run_dir, _ = run_ok(capsys, tmp_path, "n_missions=2", "planner=coverage",
                        "mission=discrete")
    ep = pd.read_parquet(run_dir / "episodes.parquet")
    st = pd.read_parquet(run_dir / "steps.parquet")
    assert list(ep.columns) == list(EPISODE_COLUMNS)
    assert (ep["feature"] == "discrete").all()
    assert ep["rmse"].isna().all() and ep["mll"].isna().all()
    assert st["rmse"].isna().all() and st["mll"].isna().all()
    for col in ("ii", "unc", "miou", "f1"):
        assert np.isfinite(ep[col]).all(), col
    assert (ep["l_gp"] == 0.0).all()  # occupancy maps encode l_GP = 0


def test_resume_and_extend(capsys, tmp_path):
    run_dir, _ = run_ok(capsys, tmp_path, "n_missions=2")
    ep_path, st_path = run_dir / "episodes.parquet", run_dir / "steps.parquet"
    ep0, st0 = pd.read_parquet(ep_path), pd.read_parquet(st_path)
    bytes0 = ep_path.read_bytes()
    # the same command again: nothing to run, the file is left as it is
    again, err = run_ok(capsys, tmp_path, "n_missions=2")
    assert again == run_dir
    assert "2 missions done, 0 to run" in err
    assert ep_path.read_bytes() == bytes0
    pd.testing.assert_frame_equal(pd.read_parquet(ep_path), ep0)
    # more missions: only the new one is appended, the old rows unchanged
    again, err = run_ok(capsys, tmp_path, "n_missions=3")
    assert again == run_dir
    assert "2 missions done, 1 to run" in err
    ep1, st1 = pd.read_parquet(ep_path), pd.read_parquet(st_path)
    assert list(ep1["mission_index"]) == [0, 1, 2]
    cols = [c for c in EPISODE_COLUMNS if not c.startswith("replan_time")]
    pd.testing.assert_frame_equal(ep1.iloc[:2][cols].reset_index(drop=True), ep0[cols])
    assert not st1.duplicated(["mission_index", "step"]).any()
    pd.testing.assert_frame_equal(st1[st1["mission_index"] < 2].reset_index(drop=True), st0)


def test_resume_line_is_logged_once_on_stderr(capsys, tmp_path):
    """Library messages are log records; the command line shows each once, on stderr, in a
    fresh process as a user runs it (the dispatcher's logging and the Hydra job's are one
    configuration, ippbench.shell.LOGGING), and keeps stdout for the results."""
    _, err = run_ok(capsys, tmp_path, "n_missions=1")  # the first run, in-process
    assert "resuming" not in err
    cmd = [sys.executable, "-m", "ippbench.cli", "run", f"results_dir={tmp_path}", *SMALL,
           "n_missions=1"]
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert second.stderr.count("resuming") == 1, second.stderr
    assert f"resuming {run_dirs(tmp_path)[0]}: 1 missions done, 0 to run\n" in second.stderr
    assert "resuming" not in second.stdout and "results: " in second.stdout


def test_summarize(capsys, tmp_path):
    run_ok(capsys, tmp_path, "n_missions=2")
    code, out, _ = cli(capsys, "summarize", str(tmp_path))
    assert code == 0
    assert "greedy" in out and "continuous" in out
    (tmp_path / "empty").mkdir()
    code, _, err = cli(capsys, "summarize", str(tmp_path / "empty"))
    assert_user_error(code, err, "no episodes.parquet")


def test_summarize_missing_path_is_user_error(capsys, tmp_path):
    code, _, err = cli(capsys, "summarize", str(tmp_path / "typo"))
    assert_user_error(code, err, "typo")


# --- user errors ------------------------------------------------------------------------------
@pytest.mark.parametrize(("overrides", "pattern"), [
    (["planner=gredy"], "Did you mean 'greedy'"),
    (["mission=continous"], "unknown mission 'continous'"),
    (["protocol.f_th=1.7"], "f_th must be in [0.0, 1.0], got 1.7"),
    (["mission.budget_s=-5"], "mission.budget_s must be a finite number > 0"),
    (["mission.terrain.source=raster", "mission.terrain.path=/nonexistent.npy"],
     "'/nonexistent.npy' does not exist"),
], ids=["planner", "mission", "f_th", "budget", "raster"])
def test_user_errors_exit_2_without_traceback(capsys, tmp_path, overrides, pattern):
    results = tmp_path / "results"
    code, _, err = cli(capsys, "run", f"results_dir={results}", "n_missions=2", *SMALL,
                       *overrides)
    assert_user_error(code, err, pattern)
    # nothing was written
    files = [p for p in results.rglob("*") if p.is_file()] if results.exists() else []
    assert files == []


def test_rejected_config_leaves_no_empty_directories(capsys, tmp_path):
    results = tmp_path / "results"
    code, _, err = cli(capsys, "run", f"results_dir={results}", "n_missions=2", *SMALL,
                       "protocol.f_th=1.7")
    assert_user_error(code, err, "f_th")
    left = sorted(p.relative_to(tmp_path) for p in results.rglob("*")) \
        if results.exists() else []
    assert left == []


def test_unknown_mission_lists_known_options(capsys, tmp_path):
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path}", "mission=continous")
    assert_user_error(code, err, "Did you mean 'continuous'")
    assert "discrete" in err


def test_unknown_command(capsys):
    code, _, err = cli(capsys, "rnu")
    assert_user_error(code, err, "Did you mean 'run'")


@pytest.mark.parametrize("bad", [["protocol.f_th=1.7"], ["mission.budget_s=-5"], ["seed=1"]],
                         ids=["f_th", "budget", "other-config"])
def test_failing_invocation_leaves_existing_run_untouched(capsys, tmp_path, bad):
    run_dir = tmp_path / "run"
    code, _, err = cli(capsys, "run", f"hydra.run.dir={run_dir}", f"results_dir={tmp_path}",
                       "n_missions=2", *SMALL)
    assert code == 0, err
    files = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    assert "episodes.parquet" in files
    code, _, err = cli(capsys, "run", f"hydra.run.dir={run_dir}", f"results_dir={tmp_path}",
                       "n_missions=3", *SMALL, *bad)
    assert code == 2
    assert err.startswith("ippbench: error: ") and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == files


def test_version_and_planners(capsys):
    code, out, _ = cli(capsys, "--version")
    assert code == 0 and out.startswith("ippbench ")
    code, out, _ = cli(capsys, "planners")
    assert code == 0
    assert "greedy" in out and "coverage" in out
    # columns stay aligned past a long name (rl_ours_residual): every row's id, and its
    # source, start where the header's do
    lines = out.splitlines()
    header = lines[0]
    rows = [line for line in lines[1:] if "entry point" in line]
    assert any(len(line.split()[0]) > 12 for line in rows)
    for line in rows:
        name, pid = line.split()[:2]
        assert line.index(pid, len(name)) == header.index(" id ") + 1, line
        assert line.index("entry point") == header.index("source"), line


def test_broken_plugin_does_not_break_other_planners(capsys, tmp_path, monkeypatch):
    from ippbench.registry import PlannerEntry, registry

    registry.names()  # load the entry points first
    monkeypatch.setitem(registry._entries, "broken_plugin",
                        PlannerEntry("broken_plugin", "no_such_module.sub:Planner", "test"))
    run_ok(capsys, tmp_path / "ok", "n_missions=1", "planner=greedy")
    code, _out, err = cli(capsys, "run", f"results_dir={tmp_path / 'bad'}", *SMALL,
                          "n_missions=1", "planner=broken_plugin")
    assert_user_error(code, err, "cannot be loaded")
    assert "cannot be loaded" in err and "no_such_module" in err
