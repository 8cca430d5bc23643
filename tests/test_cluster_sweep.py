"""Sweeps on Hydra's submitit launcher: a ``submitit_local`` multirun runs its jobs in other
processes, their records travel through the results directory and the jobs' own configs,
and its results equal a plain run's (issue #15 item 5); the joblib launcher uses every core
(issue #12 item 6)."""

from __future__ import annotations

import json
import os

import joblib
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser

from ippbench import sweep
from ippbench.commands import register_configs
from ippbench.errors import IppbenchError
from ippbench.resources import conf_dir

from cli_helpers import SMALL, assert_user_error, cli, run_dirs

pytestmark = [pytest.mark.usefixtures("isolate_cli")]

WALL_CLOCK = ["replan_time_median_s", "replan_time_mean_s"]
#: The fastest planner (no look-ahead) on a small mission: two jobs of one mission each.
JOB = [*SMALL, "n_missions=1", "planner=coverage"]


def test_submitit_local_sweep_lands_and_equals_plain_runs(capsys, tmp_path, monkeypatch):
    # Nothing in this process's environment names the records folder, and submitit's job
    # processes inherit only that environment: the jobs can find it only through their
    # configs (hydra.job.env_set), as on a cluster node.
    monkeypatch.delenv(sweep.RECORDS_ENV, raising=False)
    cluster, plain = tmp_path / "cluster", tmp_path / "plain"
    code, _, err = cli(capsys, "run", "-m", "hydra/launcher=submitit_local",
                       f"results_dir={cluster}", *JOB, "seed=0,1")
    assert code == 0, err
    assert "sweep: 2 jobs: 2 finished; record: " in err
    for seed in (0, 1):
        code, _, err = cli(capsys, "run", f"results_dir={plain}", *JOB, f"seed={seed}")
        assert code == 0, err

    # the same run directories (named by config hash) with the same results
    names = [d.relative_to(cluster) for d in run_dirs(cluster)]
    assert names == [d.relative_to(plain) for d in run_dirs(plain)] and len(names) == 2
    for name in names:
        ran, ref = (pd.read_parquet(root / name / "episodes.parquet") for root in
                    (cluster, plain))
        assert len(ran) == 1
        pd.testing.assert_frame_equal(ran.drop(columns=WALL_CLOCK), ref.drop(columns=WALL_CLOCK))

    # every job wrote its record from its own process, and the records folder is gone
    (record,) = (cluster / "sweeps").glob("*.json")
    jobs = json.loads(record.read_text())["jobs"]
    assert [(j["status"], j["overrides"]) for j in jobs] == [("finished", "seed=0"),
                                                            ("finished", "seed=1")]
    assert sorted(j["run_dir"] for j in jobs) == sorted(str(cluster / n) for n in names)
    assert [p.name for p in (cluster / "sweeps").iterdir()] == [record.name]
    # a job's provenance names the overrides that reproduce it, not the worker's argv
    prov = json.loads((cluster / names[1] / "provenance.json").read_text())
    assert prov["invocations"][0]["argv"][-1] == "seed=1"
    assert f"results_dir={cluster}" in prov["invocations"][0]["argv"]


def test_records_folder_lies_on_the_results_dir_and_its_path_travels_in_the_config(tmp_path):
    results = tmp_path / "shared results"  # a space and a quote must survive the override
    with sweep.records({"invalid": {}}, results / "it's") as folder:
        assert folder.parent == (results / "it's" / "sweeps").resolve()
        assert json.loads((folder / "meta.json").read_text()) == {"invalid": {}}
        override = OverridesParser.create().parse_override(sweep.records_override(folder))
        assert override.key_or_group == f"hydra.job.env_set.{sweep.RECORDS_ENV}"
        assert override.value() == str(folder)
    assert not folder.exists()


def test_records_folder_that_cannot_be_created_is_one_error(capsys, tmp_path):
    (tmp_path / "file").write_text("")
    code, _, err = cli(capsys, "run", "-m", f"results_dir={tmp_path / 'file' / 'res'}",
                       *JOB, "seed=0,1")
    assert_user_error(code, err, "cannot create the sweep's records folder in")
    assert "Not a directory" in err


def test_a_job_the_launcher_lost_is_listed_as_not_run_with_the_launchers_error(
        capsys, tmp_path, monkeypatch):
    from submitit.core.utils import UncompletedJobError

    lost = UncompletedJobError("Job 17 (task: 0) with path ... has not produced any output "
                               "(state: TIMEOUT)")
    assert sweep.is_launcher_failure(lost)
    assert not sweep.is_launcher_failure(IppbenchError("x"))
    meta = {"invalid": {}, "varying": ["seed"], "names": ["seed=0", "seed=1"]}
    with sweep.records(meta, tmp_path) as folder:
        monkeypatch.setenv(sweep.RECORDS_ENV, str(folder))  # as Hydra does for job 0
        sweep.record(0, ["seed=0"], "finished", tmp_path / "run0")
        with pytest.raises(IppbenchError, match="1 of 2 sweep jobs did not finish"):
            sweep.finish(folder, 2, tmp_path, f"UncompletedJobError: {lost}")
    err = capsys.readouterr().err
    assert "sweep: 2 jobs: 1 finished, 1 not run; record: " in err
    assert "  job 1 not run (seed=1): no record: the launcher reported " \
           "UncompletedJobError: Job 17" in err
    (record,) = (tmp_path / "sweeps").glob("*.json")
    assert [j["status"] for j in json.loads(record.read_text())["jobs"]] == ["finished",
                                                                             "not run"]


def test_joblib_launcher_runs_one_job_per_core_by_default():
    """ippbench leaves the joblib launcher at the plugin's n_jobs=-1: one job per core."""
    register_configs()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["hydra/launcher=joblib"], return_hydra_config=True)
    n_jobs = cfg.hydra.launcher.n_jobs
    assert n_jobs == -1
    assert joblib.effective_n_jobs(n_jobs) == joblib.cpu_count() == len(os.sched_getaffinity(0))
