"""One convention for every subcommand: ``-h/--help`` prints its own usage, ``-v``/``-q`` set
the logging level, messages (Hydra's launcher lines included) go to stderr and results to
stdout, a sweep ends with one combined table; a missing optional dependency is one line
naming the extra; sweep records of a killed sweep are cleaned; results honour the umask."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ippbench import atomic, sweep
from ippbench.cli import COMMANDS

from cli_helpers import SMALL, assert_user_error, cli, run_dirs

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]

@pytest.mark.parametrize("name", list(COMMANDS))
@pytest.mark.parametrize("flag", ["-h", "--help"])
def test_every_command_answers_help_with_its_own_usage(capsys, name, flag):
    code, out, err = cli(capsys, name, flag)
    assert code == 0, err
    assert out.startswith(f"usage: ippbench {name} "), out[:200]
    assert "powered by Hydra" not in out


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_commands_help_documents_the_verbosity_flags(capsys, name):
    _, out, _ = cli(capsys, name, "--help")
    assert "-v, --verbose" in out and "-q, --quiet" in out, out


def test_hydra_apps_list_only_their_own_groups(capsys):
    _, out, _ = cli(capsys, "run", "--help")
    groups = out.split("config groups (GROUP=OPTION):")[1].split("\n\n")[0]
    assert [line.split(":")[0].strip() for line in groups.strip().splitlines()] == \
        ["planner", "formulation", "mission", "protocol"]
    assert "greedy_raw" in groups and "mcts_reference" in groups  # variant configs too
    assert "recipe" not in out and "experiment:" not in out
    assert "n_missions: 100" in out  # the composed config
    _, out, _ = cli(capsys, "train", "--help")
    groups = out.split("config groups (GROUP=OPTION):")[1].split("\n\n")[0]
    assert groups.strip() == "recipe: rl_base_c, rl_base_d, rl_ours, rl_ours_residual"
    assert "total_timesteps:" in out


def test_shell_completion_is_refused_in_one_line(capsys):
    for app in ("run", "train"):
        code, out, err = cli(capsys, app, "--shell-completion", "install=bash")
        assert_user_error(code, err, f"shell completion is not offered for ippbench {app}")
        assert out == ""


def test_quiet_and_verbose_set_the_level_of_stderr_messages(capsys, tmp_path):
    args = ["run", f"results_dir={tmp_path}", *SMALL, "n_missions=1"]
    code, _, err = cli(capsys, *args)
    assert code == 0, err
    code, out, err = cli(capsys, *args)  # resumes: an INFO message
    assert code == 0 and "resuming" in err and "resuming" not in out
    for quiet in (["-q"], ["--quiet"]):
        code, out, err = cli(capsys, *args[:1], *quiet, *args[1:])
        assert code == 0, err
        assert "resuming" not in err and "results:" in out
    code, _, err = cli(capsys, *args, "-v")  # a flag anywhere, not taken as an override
    assert code == 0 and "resuming" in err


def test_a_sweep_prints_hydra_on_stderr_and_one_combined_table(capsys, tmp_path):
    code, out, err = cli(capsys, "run", "-m", f"results_dir={tmp_path}", *SMALL,
                         "n_missions=1", "seed=0,1", "planner=greedy,coverage")
    assert code == 0, err
    assert "Launching 4 jobs locally" in err and "Launching" not in out
    assert out.count("sweep summary:") == 1 and out.count("results:") == 1, out
    rows = [line.split() for line in out.splitlines() if line.startswith("continuous")]
    # one row per label (seeds pooled: 2 seeds of 1 mission each)
    assert sorted(r[2] for r in rows) == ["coverage", "greedy"]
    assert all(r[-2:] == ["2", "1"] for r in rows), rows
    assert len(run_dirs(tmp_path)) == 4


def test_stale_sweep_records_are_removed_on_the_next_start(tmp_path):
    """A sweep killed with SIGKILL leaves its records folder; the next sweep removes it, but
    never the folder of a sweep still running (whose owner lock is held)."""

    parent = tmp_path / "sweeps"
    stale, live = parent / ".20260101T000000Z-1-a.records", parent / ".x-2-b.records"
    for d in (stale, live):
        d.mkdir(parents=True)
        (d / "job0.json").write_text("{}")
    # a lock held by another process, as a running sweep holds it
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from filelock import FileLock
        lock = FileLock({str(live / sweep.OWNER_LOCK)!r}); lock.acquire()
        print("held", flush=True); time.sleep(60)""")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with sweep.records({"invalid": {}, "varying": [], "names": []}, tmp_path) as folder:
            assert not stale.exists() and live.is_dir() and folder.is_dir()
    finally:
        holder.kill()
        holder.wait()
    assert not folder.exists()
    assert sweep.remove_stale_records(parent) == [live]  # its owner died: now stale


def test_a_killed_sweep_leaves_no_records_behind_the_next(tmp_path):
    """The same through the command line: SIGKILL a sweep while its job runs, then sweep
    again."""
    script = textwrap.dedent(f"""
        import os, signal
        import ippbench.runner as r
        def killed(*a, **k):
            os.kill(os.getpid(), signal.SIGKILL)
        r.execute_run = killed
        from ippbench.cli import main
        main(["run", "-m", "results_dir={tmp_path}", *{SMALL!r}, "n_missions=1", "seed=0"])
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=300, check=False)
    assert res.returncode == -9, res.stderr
    assert len(list((tmp_path / "sweeps").glob(".*.records"))) == 1
    res = subprocess.run([sys.executable, "-m", "ippbench.cli", "run", "-m",
                          f"results_dir={tmp_path}", *SMALL, "n_missions=1", "seed=0"],
                         capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    assert list((tmp_path / "sweeps").glob(".*.records")) == []


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_result_files_have_the_mode_of_a_plain_write(tmp_path, umask):
    old = os.umask(umask)
    try:
        (tmp_path / "plain").write_bytes(b"x")
        atomic.atomic_write_bytes(tmp_path / "atomic", b"x")
    finally:
        os.umask(old)
    modes = [stat.S_IMODE((tmp_path / n).stat().st_mode) for n in ("plain", "atomic")]
    assert modes == [0o666 & ~umask] * 2


#: Run ``ippbench`` with torch, Stable-Baselines3 and sb3-contrib unimportable, as on a
#: machine where the ``rl`` extra is not installed.
_WITHOUT_RL = textwrap.dedent("""
    import sys
    class Absent:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("torch", "stable_baselines3", "sb3_contrib"):
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    sys.meta_path.insert(0, Absent())
    from ippbench.cli import main
    main(sys.argv[1:])
""")


def _without_rl(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _WITHOUT_RL, *args], capture_output=True,
                          text=True, timeout=300, check=False, cwd=cwd)


@pytest.mark.parametrize("args", [
    ["run", "planner=rl_ours", "n_missions=1"],
    ["run", "-m", "planner=rl_base_c", "formulation=prev", "seed=0,1", "n_missions=1"],
    ["train", "planner=rl_base_c", "total_timesteps=32"],
], ids=["run", "sweep", "train"])
def test_a_missing_extra_is_one_line_naming_it(tmp_path, args):
    res = _without_rl(*args, f"{'out_dir' if args[0] == 'train' else 'results_dir'}=out",
                      cwd=tmp_path)
    assert_user_error(res.returncode, res.stderr, "needs torch, which is not installed; "
                                                  "pip install 'ippbench[rl]'")
    assert list(tmp_path.iterdir()) == []  # no results, no train folder


def test_planners_lists_the_extras_and_what_is_missing(tmp_path, capsys):
    code, out, _ = cli(capsys, "planners")
    assert code == 0
    rows = {line.split()[0]: line for line in out.splitlines()[1:]}
    assert "[rl]" in rows["rl_ours"] and "[rl]" not in rows["greedy"]
    assert "missing" not in out  # the test environment has the rl extra
    res = _without_rl("planners", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    rows = {line.split()[0]: line for line in res.stdout.splitlines()[1:]}
    assert all("[rl] missing" in rows[n] for n in ("rl_ours", "rl_base_c", "rl_base_d"))
    assert "missing" not in rows["greedy"]
    assert "pip install 'ippbench[rl]'" in res.stdout


def test_a_slurm_sweep_without_srun_is_one_line(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no srun here
    code, _, err = cli(capsys, "run", "-m", "hydra/launcher=submitit_slurm",
                       f"results_dir={tmp_path / 'r'}", "seed=0,1")
    assert_user_error(code, err, "hydra/launcher=submitit_slurm needs SLURM's srun")
    assert not (tmp_path / "r").exists()
