"""The results store refuses what it cannot vouch for: damaged or inconsistent run
directories, a second writer, and it writes atomically (DESIGN.md §11)."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest
from hydra.core.global_hydra import GlobalHydra

from ippbench import atomic
from ippbench.atomic import atomic_write_bytes
from ippbench.cli import main
from ippbench.results import LOCK_NAME, RunStore

from cli_helpers import SMALL, assert_user_error, cli, files_of

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]



def run_in(capsys, run_dir: Path, *extra: str) -> tuple[int, str, str]:
    """``ippbench run`` into the explicit directory ``run_dir``."""
    return cli(capsys, "run", f"hydra.run.dir={run_dir}", f"results_dir={run_dir.parent}",
               *SMALL, *extra)


@pytest.fixture(scope="module")
def _finished_template(tmp_path_factory) -> Path:
    from hydra.core.config_store import ConfigStore

    d = tmp_path_factory.mktemp("template") / "run"
    argv, repo = sys.argv, ConfigStore.instance().repo
    before = set(repo)
    GlobalHydra.instance().clear()
    try:
        main(["run", f"hydra.run.dir={d}", f"results_dir={d.parent}", *SMALL, "n_missions=2"])
    finally:
        # what conftest's _no_leaked_config_groups does per test, for this module fixture
        sys.argv = argv
        GlobalHydra.instance().clear()
        for key in set(repo) - before - {"hydra"}:
            del repo[key]
    return d


@pytest.fixture
def finished(_finished_template, tmp_path) -> Path:
    """A run directory holding two finished greedy missions (a copy of one made per
    module: running them is the slow part)."""
    d = tmp_path / "run"
    shutil.copytree(_finished_template, d)
    return d


def refused(capsys, d: Path, pattern: str, *extra: str) -> None:
    """Running into ``d`` is refused with ``pattern``, and nothing in ``d`` changes."""
    before = files_of(d)
    code, _, err = run_in(capsys, d, "n_missions=3", *extra)
    assert_user_error(code, err, pattern)
    assert str(d) in err
    assert files_of(d) == before


# --- integrity: each damaged directory is one refusal naming the problem --------------------
def test_missing_config_with_results_is_refused(capsys, finished):
    """The issue's case: rm config.yaml, then another planner into the same directory was
    adopted; now neither the old nor a new config adopts it."""
    (finished / "config.yaml").unlink()
    refused(capsys, finished, "no config.yaml", "planner=coverage")
    refused(capsys, finished, "no config.yaml")


def test_missing_steps_is_refused(capsys, finished):
    (finished / "steps.parquet").unlink()
    refused(capsys, finished, "2 finished missions in episodes.parquet but no steps.parquet")


def test_missing_episodes_is_refused(capsys, finished):
    (finished / "episodes.parquet").unlink()
    refused(capsys, finished, "steps.parquet but no episodes.parquet")


def test_missing_steps_of_one_mission_is_refused(capsys, finished):
    st = pd.read_parquet(finished / "steps.parquet")
    st[st["mission_index"] != 1].to_parquet(finished / "steps.parquet", index=False)
    refused(capsys, finished, "no steps in steps.parquet for finished missions [1]")


def test_missing_or_extra_step_rows_are_refused(capsys, finished):
    st = pd.read_parquet(finished / "steps.parquet")
    last = st[st["mission_index"] == 0].index[-1]
    st.drop(index=last).to_parquet(finished / "steps.parquet", index=False)
    refused(capsys, finished, "step rows for mission 0")
    pd.concat([st, st.iloc[[0]]]).to_parquet(finished / "steps.parquet", index=False)
    refused(capsys, finished, "step rows for mission 0")


def test_steps_of_several_unfinished_missions_are_refused(capsys, finished):
    ep = pd.read_parquet(finished / "episodes.parquet")
    ep.iloc[:0].to_parquet(finished / "episodes.parquet", index=False)
    refused(capsys, finished, "steps for missions [0, 1] that are not in episodes.parquet")


def test_duplicate_episode_rows_are_refused(capsys, finished):
    ep = pd.read_parquet(finished / "episodes.parquet")
    pd.concat([ep, ep.iloc[[1]]]).to_parquet(finished / "episodes.parquet", index=False)
    refused(capsys, finished, "missions [1] twice")


def test_rows_of_another_run_are_refused(capsys, finished, tmp_path):
    """Tables copied in from another run (another planner) do not become this run's."""
    other = tmp_path / "other"
    code, _, err = run_in(capsys, other, "n_missions=2", "planner=coverage")
    assert code == 0, err
    for name in ("episodes.parquet", "steps.parquet"):
        (finished / name).write_bytes((other / name).read_bytes())
    refused(capsys, finished, "with planner='coverage' where this run has planner='greedy'")


def test_bad_yaml_config_is_refused(capsys, finished):
    (finished / "config.yaml").write_text("planner: {name: greedy\n  params: [\n")
    refused(capsys, finished, "config.yaml that is not valid YAML")
    (finished / "config.yaml").write_text("just a string\n")
    refused(capsys, finished, "does not hold a config mapping")


def test_invalid_provenance_is_refused(capsys, finished):
    (finished / "provenance.json").write_text('{"ippbench": "0.1.0", ')
    refused(capsys, finished, "provenance.json that is not valid JSON")
    (finished / "provenance.json").write_text('{"ippbench": "0.1.0"}')
    refused(capsys, finished, "without the list of 'invocations'")
    (finished / "provenance.json").unlink()
    refused(capsys, finished, "no provenance.json")


def test_unreadable_table_is_refused(capsys, finished):
    (finished / "episodes.parquet").write_bytes(b"PAR1 truncated")
    refused(capsys, finished, "unreadable episodes.parquet")


def test_table_of_another_schema_is_refused(capsys, finished):
    ep = pd.read_parquet(finished / "episodes.parquet")
    ep.drop(columns=["roi_cells"]).to_parquet(finished / "episodes.parquet", index=False)
    refused(capsys, finished, "missing: roi_cells")


def test_interrupted_write_is_resumed(capsys, finished):
    """Killed between the steps write and the episodes write: the mission whose episode row
    never landed is run again, and the tables equal a clean run's."""
    ep = pd.read_parquet(finished / "episodes.parquet")
    clean_steps = pd.read_parquet(finished / "steps.parquet")
    ep[ep["mission_index"] == 0].to_parquet(finished / "episodes.parquet", index=False)
    (finished / ".steps.parquet.x1y2.tmp").write_bytes(b"half a file")  # a killed write
    code, _, err = run_in(capsys, finished, "n_missions=2")
    assert code == 0, err
    assert "1 missions done, 1 to run" in err
    assert not list(finished.glob(".*.tmp"))
    again = pd.read_parquet(finished / "episodes.parquet")
    assert list(again["mission_index"]) == [0, 1]
    cols = [c for c in ep.columns if not c.startswith("replan_time")]
    pd.testing.assert_frame_equal(again[cols], ep[cols])
    st = pd.read_parquet(finished / "steps.parquet")
    cols = [c for c in st.columns if c != "replan_time_s"]
    pd.testing.assert_frame_equal(st[cols], clean_steps[cols])


# --- lock ------------------------------------------------------------------------------------
def test_second_writer_is_refused_at_once(capsys, finished):
    """A run holding the directory (here: a store opened by this process) makes a second
    writer refuse instead of interleaving; once it is released the second one resumes."""
    with RunStore(finished):
        refused(capsys, finished, "is in use by another ippbench process")
    code, _, err = run_in(capsys, finished, "n_missions=3")
    assert code == 0, err
    assert "2 missions done, 1 to run" in err


def test_lock_held_by_another_process(capsys, finished):
    """The lock is an OS lock between processes: a child holding it blocks this one; the
    kernel drops it when the child exits, so a killed run leaves no stale lock."""
    child = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys
            from filelock import FileLock
            lock = FileLock({str(finished / LOCK_NAME)!r})
            lock.acquire(timeout=0)
            print("locked", flush=True)
            sys.stdin.readline()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "locked"
        refused(capsys, finished, "is in use by another ippbench process")
    finally:
        child.kill()
        child.wait()
    code, _, err = run_in(capsys, finished, "n_missions=2")
    assert code == 0, err


def test_store_append_needs_open(tmp_path):
    with pytest.raises(RuntimeError, match="before open"):
        RunStore(tmp_path / "d").append({}, [])


# --- atomic, durable writes ------------------------------------------------------------------
def test_atomic_write_fsyncs_file_and_folder(tmp_path, monkeypatch):
    synced: list[str] = []
    real = os.fsync

    def fsync(fd):
        synced.append("dir" if os.path.isdir(f"/proc/self/fd/{fd}") else "file")
        real(fd)

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    atomic_write_bytes(tmp_path / "a.bin", b"data")
    assert (tmp_path / "a.bin").read_bytes() == b"data"
    assert synced == ["file", "dir"]


def test_failed_write_keeps_old_file_and_is_one_error(capsys, finished, monkeypatch):
    """Disk full while writing: the old tables stay as they were, no temporary file is left,
    the CLI prints one error line, and the mission finished before it stays in the journal,
    so the next run writes it into the tables instead of flying it again."""
    before = files_of(finished)
    real = os.replace

    def no_space(src, dst):
        if str(dst).endswith(".parquet"):
            raise OSError(errno.ENOSPC, "No space left on device")
        real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", no_space)
    code, _, err = run_in(capsys, finished, "n_missions=3")
    monkeypatch.undo()
    assert_user_error(code, err, "No space left on device")
    assert "cannot write" in err and "steps.parquet" in err
    after = files_of(finished)
    assert after.pop("provenance.json") != before.pop("provenance.json")  # invocation logged
    assert b'"mission_index":2' in after.pop("missions.journal")
    assert after == before
    assert not list(finished.glob(".*.tmp"))
    code, _, err = run_in(capsys, finished, "n_missions=3")
    assert code == 0, err
    assert "3 missions done, 0 to run" in err
    assert list(pd.read_parquet(finished / "episodes.parquet")["mission_index"]) == [0, 1, 2]
    assert not (finished / "missions.journal").exists()
