"""Resume, checked on row contents: a run interrupted part-way and resumed holds exactly
the rows of a run that was never interrupted (each mission once, the same numbers)."""

from __future__ import annotations

import pandas as pd
import pytest

import ippbench.runner

from cli_helpers import SMALL, cli, run_rows

pytestmark = pytest.mark.usefixtures("isolate_cli")

#: Sensor noise is seeded per mission, so a resumed mission that drew another seed (or
#: another mission's) would show in its rows.
RUN = [*SMALL, "n_missions=3"]


def test_interrupted_then_resumed_run_equals_a_clean_run(capsys, tmp_path, monkeypatch):
    interrupt_at = 1  # Ctrl-C while the middle mission is flown
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path / 'clean'}", *RUN)
    assert code == 0, err
    clean_ep, clean_st = run_rows(tmp_path / "clean")
    assert list(clean_ep["mission_index"]) == [0, 1, 2]

    real, calls = ippbench.runner.run_episode, []

    def killed(*args, **kwargs):
        calls.append(1)
        if len(calls) == interrupt_at + 1:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(ippbench.runner, "run_episode", killed)
    resumed = tmp_path / "resumed"
    code, _, err = cli(capsys, "run", f"results_dir={resumed}", *RUN)
    assert code == 130, err
    part_ep, _ = run_rows(resumed)
    assert list(part_ep["mission_index"]) == list(range(interrupt_at))
    monkeypatch.undo()
    code, _, err = cli(capsys, "run", f"results_dir={resumed}", *RUN)
    assert code == 0, err

    ep, st = run_rows(resumed)
    assert not ep.duplicated(["mission_index"]).any()
    assert not st.duplicated(["mission_index", "step"]).any()
    pd.testing.assert_frame_equal(ep.reset_index(drop=True), clean_ep.reset_index(drop=True))
    pd.testing.assert_frame_equal(st.reset_index(drop=True), clean_st.reset_index(drop=True))
    assert f"{interrupt_at} missions done, {3 - interrupt_at} to run" in err
