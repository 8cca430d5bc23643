"""Sweeps survive a bad job: every job is validated before any starts, a job that fails at
run time is recorded and the others run, and the sweep ends with a summary and a non-zero
status."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pytest

from ippbench.planner import Planner
from ippbench.registry import PlannerEntry, registry

from cli_helpers import SMALL, assert_user_error, cli, run_dirs

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]



class CrashingPlanner(Planner):
    """Passes validation, then fails in its first plan() (a bug at run time)."""

    name = "crashing"

    @dataclass
    class Params:
        """No hyperparameters."""

    def plan(self, ctx):
        raise RuntimeError("planner bug")


@pytest.fixture
def crashing(monkeypatch):
    registry.names()  # load the entry points first
    monkeypatch.setitem(registry._entries, "crashing",
                        PlannerEntry("crashing", CrashingPlanner, "test"))


def test_invalid_and_failing_jobs_do_not_stop_the_others(capsys, tmp_path, crashing):
    code, _, err = cli(capsys, "run", "-m", f"results_dir={tmp_path}", *SMALL, "n_missions=1",
                       "mission=discrete", "planner=greedy,crashing,rl_base_c,coverage")
    assert code == 2
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    # found before any job started: printed before the first job's output
    assert lines[0].startswith("ippbench: sweep job 2 (planner=rl_base_c) is invalid")
    assert "supports continuous missions only" in lines[0]
    assert "ippbench: error: sweep job 1 (planner=crashing) failed with RuntimeError: " \
           "planner bug" in err
    summary = lines[lines.index(next(x for x in lines if x.startswith("sweep: 4 jobs"))):]
    assert summary[0].startswith("sweep: 4 jobs: 2 finished, 1 invalid, 1 failed; record: ")
    assert summary[1].startswith("  job 1 failed (planner=crashing): RuntimeError")
    assert summary[2].startswith("  job 2 invalid (planner=rl_base_c): planner 'rl_base_c'")
    assert summary[-1].startswith("ippbench: error: 2 of 4 sweep jobs did not finish")
    # the jobs after the bad ones ran; the crashed one left a run without missions, the
    # invalid one nothing at all
    assert [d.parent.name for d in run_dirs(tmp_path)] == ["coverage-ours", "greedy-ours"]
    assert not list((tmp_path / "discrete-static").glob("rl_base_c-*"))
    (record,) = (tmp_path / "sweeps").glob("*.json")
    jobs = json.loads(record.read_text())["jobs"]
    assert [j["status"] for j in jobs] == ["finished", "failed", "invalid", "finished"]
    assert "planner bug" in jobs[1]["traceback"] and jobs[1]["overrides"] == "planner=crashing"
    assert jobs[0]["run_dir"].endswith(run_dirs(tmp_path)[1].name)


def test_a_job_that_cannot_be_composed_stops_the_sweep_before_it_starts(capsys, tmp_path):
    code, _, err = cli(capsys, "run", "-m", f"results_dir={tmp_path}", *SMALL,
                       "n_missions=1,abc")
    assert_user_error(code, err, "sweep job 1 (n_missions=abc) cannot be composed, so no "
                                 "job was started")
    assert "could not be converted to Integer" in err
    assert not any(tmp_path.rglob("*.parquet"))


def test_a_clean_sweep_exits_0_with_a_summary(capsys, tmp_path):
    code, _, err = cli(capsys, "run", "-m", f"results_dir={tmp_path}", *SMALL,
                       "n_missions=1", "seed=range(0,2)")
    assert code == 0, err
    assert "sweep: 2 jobs: 2 finished; record: " in err
    assert [d.name.split("-")[0] for d in run_dirs(tmp_path)] == ["seed0", "seed1"]


def test_hydra_composes_one_job_per_set_of_hydra_overrides_before_launching(monkeypatch):
    """prevalidate composed every job's own config, so Hydra's pre-launch check is left
    with the hydra.* overrides prevalidate cannot compose: one job per distinct set."""
    from hydra.plugins.sweeper import Sweeper

    from ippbench import sweep

    checked = []
    monkeypatch.setattr(Sweeper, "validate_batch_is_legal",
                        lambda self, batch: checked.append(batch))
    batch = [["seed=0", "hydra.job.chdir=false"], ["seed=1", "hydra.job.chdir=false"],
             ["seed=0", "hydra.job.chdir=true"], ["seed=1", "hydra.job.chdir=true"]]
    with sweep.hydra_checks_once():
        Sweeper.validate_batch_is_legal(None, batch)
    assert checked == [[batch[0], batch[2]]]
    Sweeper.validate_batch_is_legal(None, batch)  # the check is Hydra's again outside
    assert checked[-1] is batch


def test_a_bad_hydra_override_still_stops_the_sweep(capsys, tmp_path):
    code, _, err = cli(capsys, "run", "-m", f"results_dir={tmp_path}", *SMALL,
                       "n_missions=1", "seed=0,1", "hydra.job.no_such_key=1")
    assert code != 0 and "no_such_key" in err, err
    assert not any(tmp_path.rglob("*.parquet"))
