"""The run directory's journal: finished missions survive any stop, the tables are rewritten
from it, and a resumed run holds exactly the rows of a run never stopped."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest

import ippbench.results
from ippbench import journal

from cli_helpers import SMALL, cli, run_rows

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]

RUN = [*SMALL, "n_missions=3"]


@pytest.fixture(scope="module")
def clean(tmp_path_factory) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The rows of a 3-mission run never stopped, its tables written after every mission."""
    out = tmp_path_factory.mktemp("clean")
    res = subprocess.run([sys.executable, "-c", textwrap.dedent(f"""
        import ippbench.results
        ippbench.results.TABLES_EVERY_S = 0.0
        from ippbench.cli import main
        main(["run", "results_dir={out}", *{RUN!r}])
    """)], capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    return run_rows(out)


def _run_dir(results):
    """The one run directory under ``results`` (found by its config: a killed run may
    have no tables yet)."""
    (config,) = results.rglob("config.yaml")
    return config.parent


def _killed_run(out, kill_at: int) -> subprocess.CompletedProcess:
    """``ippbench run`` into ``out``, SIGKILLed when mission ``kill_at`` starts; the tables
    are never rewritten before (``TABLES_EVERY_S`` infinite), so the journal alone holds the
    missions finished."""
    script = textwrap.dedent(f"""
        import os, signal
        import ippbench.results, ippbench.runner
        ippbench.results.TABLES_EVERY_S = float("inf")
        real, calls = ippbench.runner.run_episode, []
        def episode(*a, **k):
            calls.append(1)
            if len(calls) == {kill_at} + 1:
                os.kill(os.getpid(), signal.SIGKILL)
            return real(*a, **k)
        ippbench.runner.run_episode = episode
        from ippbench.cli import main
        main(["run", "results_dir={out}", *{RUN!r}])
    """)
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300, check=False)


def test_a_run_killed_with_sigkill_keeps_its_finished_missions(capsys, tmp_path, clean):
    res = _killed_run(tmp_path, kill_at=2)
    assert res.returncode == -9, res.stderr
    d = _run_dir(tmp_path)
    assert not (d / "episodes.parquet").exists()  # the tables were never written ...
    records, dropped = journal.read(d / journal.JOURNAL_NAME)
    assert [r[0]["mission_index"] for r in records] == [0, 1] and dropped == 0  # ... these were
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path}", *RUN)
    assert code == 0, err
    assert "2 missions done, 1 to run" in err
    assert not (d / journal.JOURNAL_NAME).exists()
    ep, st = run_rows(tmp_path)
    # the journal's rows are the rows themselves: equal, column types included
    pd.testing.assert_frame_equal(ep, clean[0])
    pd.testing.assert_frame_equal(st, clean[1])


def test_a_cut_off_last_line_is_dropped_and_its_mission_run_again(capsys, tmp_path, clean):
    res = _killed_run(tmp_path, kill_at=2)
    assert res.returncode == -9, res.stderr
    d = _run_dir(tmp_path)
    path = d / journal.JOURNAL_NAME
    lines = path.read_bytes().split(b"\n")
    path.write_bytes(lines[0] + b"\n" + lines[1][: len(lines[1]) // 2])  # killed mid-write
    assert journal.read(path)[1] == 1
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path}", *RUN)
    assert code == 0, err
    assert "1 missions done, 2 to run" in err
    assert "1 cut-off line(s)" in err
    ep, st = run_rows(tmp_path)
    pd.testing.assert_frame_equal(ep, clean[0])
    pd.testing.assert_frame_equal(st, clean[1])


@pytest.mark.parametrize("stopped", ["between the tables", "before the journal was deleted"])
def test_a_stop_while_the_tables_are_written_loses_and_repeats_nothing(capsys, tmp_path, clean,
                                                                      stopped):
    """The tables are written steps first, then episodes, then the journal is deleted; a
    stop after either write leaves rows of the journal's missions in the tables too."""
    res = _killed_run(tmp_path, kill_at=2)
    assert res.returncode == -9, res.stderr
    d = _run_dir(tmp_path)
    # what a stop would have left: the journal's missions' steps in steps.parquet (and,
    # after both writes, their episode rows in episodes.parquet), the journal still there
    records, _ = journal.read(d / journal.JOURNAL_NAME)
    frames = [ippbench.results._frames(ep, st) for ep, st in records]  # as the store writes
    ippbench.results.atomic_write_parquet(
        d / "steps.parquet", pd.concat([s for _, s in frames], ignore_index=True))
    if stopped == "before the journal was deleted":
        ippbench.results.atomic_write_parquet(
            d / "episodes.parquet", pd.concat([e for e, _ in frames], ignore_index=True))
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path}", *RUN)
    assert code == 0, err
    assert "2 missions done, 1 to run" in err
    ep, st = run_rows(tmp_path)
    assert not ep.duplicated(["mission_index"]).any()
    assert not st.duplicated(["mission_index", "step"]).any()
    pd.testing.assert_frame_equal(ep, clean[0])
    pd.testing.assert_frame_equal(st, clean[1])


@pytest.mark.parametrize("every_s", [0.0, float("inf")])
def test_the_tables_lag_the_journal_by_at_most_tables_every_s(capsys, tmp_path, monkeypatch,
                                                              every_s):
    """With ``TABLES_EVERY_S = 0`` the tables hold every mission as soon as it is appended;
    with an infinite one they are written only when the run ends, and then hold them all."""
    monkeypatch.setattr(ippbench.results, "TABLES_EVERY_S", every_s)
    seen: list[int] = []
    real = ippbench.results.RunStore.append

    def append(store, episode, steps):
        real(store, episode, steps)
        on_disk = pd.read_parquet(store.episodes_path) if store.episodes_path.exists() \
            else pd.DataFrame(columns=["mission_index"])
        seen.append(len(on_disk))
        assert len(store.episodes) == int(episode["mission_index"]) + 1  # in memory: all

    monkeypatch.setattr(ippbench.results.RunStore, "append", append)
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path}", *RUN)
    assert code == 0, err
    assert seen == ([1, 2, 3] if every_s == 0.0 else [0, 0, 0])
    ep, _ = run_rows(tmp_path)
    assert list(ep["mission_index"]) == [0, 1, 2]
    assert not (_run_dir(tmp_path) / journal.JOURNAL_NAME).exists()


def test_journal_lines_round_trip_numpy_scalars_exactly(tmp_path):
    path = tmp_path / journal.JOURNAL_NAME
    episode = {"mission_index": np.int64(4), "ii": np.float64(0.1) + 2e-17, "x": float("nan"),
               "ok": np.bool_(True), "name": "a b", "none": None}
    steps = [{"step": 0, "action": None}, {"step": np.int64(1), "action": np.int64(7)}]
    journal.append(path, journal.encode(episode, steps))
    journal.append(path, journal.encode({"mission_index": 5}, []))
    (got_ep, got_st), (second, _) = journal.read(path)[0]
    assert got_ep["ii"] == float(episode["ii"]) and np.isnan(got_ep["x"])
    assert got_ep["ok"] is True and got_ep["mission_index"] == 4 and got_ep["none"] is None
    assert got_st == [{"step": 0, "action": None}, {"step": 1, "action": 7}]
    assert second == {"mission_index": 5}
    # a damaged line (checksum mismatch) ends the journal: it and what follows are dropped
    data = path.read_bytes()
    path.write_bytes(data.replace(b'"name":"a b"', b'"name":"a c"'))
    assert journal.read(path) == ([], 2)


def test_an_unrecordable_value_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(TypeError, match="cannot record"):
        journal.encode({"mission_index": 0, "bad": object()}, [])
