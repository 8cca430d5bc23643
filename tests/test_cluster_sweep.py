"""Sweeps on Hydra's submitit launcher: a ``submitit_local`` multirun runs its jobs in other
processes, their records travel through the results directory and the jobs' own configs,
and its results equal a plain run's; the joblib launcher uses every core."""

from __future__ import annotations

import json
import os
from pathlib import Path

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


@pytest.fixture
def jobs_import_tests(monkeypatch):
    """Let job processes import the test modules: the launcher ships Hydra's config store to
    them, which holds the schema of every registered planner, the planners that test modules
    register included (as a user's own planner modules must be importable on the nodes)."""
    path = [str(Path(__file__).parent), *filter(None, [os.environ.get("PYTHONPATH")])]
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(path))


def test_submitit_local_sweep_lands_and_equals_plain_runs(capsys, tmp_path, monkeypatch,
                                                          jobs_import_tests):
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


# --- SLURM, with stand-ins for its commands ----------------------------------------------------
FAKE_SBATCH = r"""#!/bin/bash
# sbatch: runs every array task of the script here, at once, in an environment of PATH and
# PYTHONPATH only (as a cluster that exports nothing to its nodes but the setup it is
# given), and keeps each task's state for sacct;
# the task numbered $FAKE_SLURM_KILL is "killed at its time limit" before it starts
state=$FAKE_SLURM_STATE; script=$(mktemp); cp "${@: -1}" "$script"; jid=4242
range=$(grep -oP '^#SBATCH --array=\K[0-9]+-[0-9]+' "$script")
for i in $(seq ${range%-*} ${range#*-}); do
  if [ "$i" = "${FAKE_SLURM_KILL:-}" ]; then echo TIMEOUT > $state/${jid}_$i; continue; fi
  echo RUNNING > $state/${jid}_$i
  ( env -i PATH="$PATH" PYTHONPATH="${PYTHONPATH:-}" SLURM_JOB_ID=$((jid + i + 1)) \
      SLURM_ARRAY_JOB_ID=$jid \
      SLURM_ARRAY_TASK_ID=$i SLURM_NTASKS=1 SLURM_JOB_NUM_NODES=1 SLURM_NODEID=0 \
      SLURM_PROCID=0 SLURM_LOCALID=0 SLURM_JOB_NODELIST=node$i bash "$script" \
      && echo COMPLETED > $state/${jid}_$i || echo FAILED > $state/${jid}_$i
  ) </dev/null >/dev/null 2>&1 &
done
echo "Submitted batch job $jid"
"""
FAKE_SRUN = r"""#!{python}
# srun: the command, its output in the --output/--error files (%A %a %t substituted)
import os, subprocess, sys
args, files = sys.argv[1:], {{}}
while args[0].startswith("-"):
    flag = args.pop(0)
    if flag in ("--output", "--error"):
        path = args.pop(0)
        for k, v in (("%A", "SLURM_ARRAY_JOB_ID"), ("%a", "SLURM_ARRAY_TASK_ID")):
            path = path.replace(k, os.environ[v])
        files[flag] = path.replace("%t", "0")
os.makedirs(os.path.dirname(files["--output"]), exist_ok=True)
with open(files["--output"], "w") as out, open(files["--error"], "w") as err:
    sys.exit(subprocess.call(args, stdout=out, stderr=err))
"""
FAKE_SACCT = r"""#!/bin/bash
echo "JobID|State|NodeList"
for f in $FAKE_SLURM_STATE/*; do echo "$(basename $f)|$(cat $f)|node"; done
"""


@pytest.fixture
def fake_slurm(tmp_path, monkeypatch, jobs_import_tests):
    """``sbatch``, ``srun``, ``sacct`` and ``scancel`` stand-ins on the PATH."""
    import sys

    bin_dir, state = tmp_path / "slurm-bin", tmp_path / "slurm-state"
    bin_dir.mkdir()
    state.mkdir()
    for name, text in (("sbatch", FAKE_SBATCH), ("srun", FAKE_SRUN.format(python=sys.executable)),
                       ("sacct", FAKE_SACCT), ("scancel", "#!/bin/bash\n")):
        (bin_dir / name).write_text(text)
        (bin_dir / name).chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("FAKE_SLURM_STATE", str(state))
    monkeypatch.delenv(sweep.RECORDS_ENV, raising=False)
    return monkeypatch


#: The settings of docs/cluster.md.
SLURM = ["hydra/launcher=submitit_slurm", "hydra.launcher.partition=cpu",
         "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=2",
         "hydra.launcher.timeout_min=120", "hydra.launcher.array_parallelism=2"]


@pytest.mark.slow
def test_submitit_slurm_sweep_records_every_job_from_nodes_that_share_only_the_results_dir(
        capsys, tmp_path, fake_slurm):
    code, _, err = cli(capsys, "run", "-m", *SLURM, f"results_dir={tmp_path / 'res'}", *JOB,
                       "seed=0,1")
    assert code == 0, err
    assert "sweep: 2 jobs: 2 finished; record: " in err
    assert len(run_dirs(tmp_path / "res")) == 2
    (script,) = (tmp_path / "res" / ".submitit").glob("*/*_submission.sh")
    assert {"#SBATCH --cpus-per-task=1", "#SBATCH --partition=cpu", "#SBATCH --mem=2GB",
            "#SBATCH --time=120", "#SBATCH --array=0-1%2"} <= set(script.read_text().splitlines())


@pytest.mark.slow
def test_a_job_slurm_killed_is_listed_as_not_run_and_the_sweep_exits_2(
        capsys, tmp_path, fake_slurm):
    fake_slurm.setenv("FAKE_SLURM_KILL", "1")
    code, _, err = cli(capsys, "run", "-m", *SLURM, f"results_dir={tmp_path / 'res'}", *JOB,
                       "seed=0,1")
    assert_user_error(code, err, "1 of 2 sweep jobs did not finish")
    assert "sweep: 2 jobs: 1 finished, 1 not run; record: " in err
    assert "  job 1 not run (seed=1): no record: the launcher reported UncompletedJobError: " \
           "Job 4242_1" in err and "(state: TIMEOUT)" in err
    assert [d.name.split("-")[0] for d in run_dirs(tmp_path / "res")] == ["seed0"]
