"""One error path: every user mistake is one ``ippbench: error: …`` line and exit status 2
(Ctrl-C: one line and 130), with no traceback, and is found before the run directory is
touched."""

from __future__ import annotations

import errno
import pathlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ippbench.config import MissionConfig
from ippbench.errors import IppbenchError
from ippbench.missions import builders

from cli_helpers import SMALL, assert_user_error, cli, run_dirs

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]



def nothing_written(results: Path) -> bool:
    return not results.exists() or not any(results.rglob("*"))


@pytest.mark.parametrize(("overrides", "pattern"), [
    (["n_missions=abc"], "Value 'abc' of type 'str' could not be converted to Integer"),
    (["mision.budget_s=3"], "unknown config key 'mision.budget_s'"),
    (["planner.params.per_costx=1"], "Did you mean 'per_cost'?"),
    (["n_missions==3"], "Error parsing override 'n_missions==3'"),
    (["+foo=1"], "unknown config key 'foo' (added with +?)"),
    (["+mission.sensor.nois_std=1"], "Did you mean 'noise_std'?"),
    (["--bogus"], "unrecognized arguments: --bogus"),
    (["-m", "--cfg", "job"], "only one of --run, --multirun, --cfg"),
    (["planner=choice(greedy,nope)"], "requires --multirun"),
    (["mission=discrete", "mission.n_classes=0"], "mission.n_classes must be an integer >= 2"),
    (["mission.grid_size=1000"], "mission.grid_size=1000 with mission.map='kf' needs about"),
    (["mission.budget_s=1e9"], "mission.budget_s=1e+09 allows up to 433,012,701 steps"),
    (["mission.sensor.kind=cam"], "Invalid value 'cam', expected one of [point, camera]"),
    (["formulation.normalise=H0"], "Invalid value 'H0', expected one of [step, prior]"),
    (["mission.map=kalman"], "Invalid value 'kalman', expected one of [kf, gp, categorical]"),
], ids=["type", "key-typo", "param-typo", "parse", "plus-key", "plus-nested", "flag",
        "two-modes", "sweep-without-m", "n_classes", "grid_size", "budget", "enum-sensor",
        "enum-normalise", "enum-map"])
def test_mistakes_are_one_line_exit_2(capsys, tmp_path, overrides, pattern):
    results = tmp_path / "results"
    code, _, err = cli(capsys, "run", f"results_dir={results}", *SMALL, "n_missions=1",
                       *overrides)
    assert_user_error(code, err, pattern)
    assert nothing_written(results)


@pytest.mark.parametrize(("overrides", "pattern"), [
    (["mission.name=../../../x"], "mission.name='../../../x' is not a safe name"),
    (["mission.name=a/b"], "mission.name='a/b' is not a safe name"),
    (["protocol.name=.."], "protocol.name='..' is not a safe name"),
    (["mission=discrete", "mission.n_classes=100000"],
     "mission.n_classes=100000 is more than the 1000 classes"),
    (["mission.sensor.spacing_m=1e-9"],
     "mission.sensor.spacing_m=1e-09 allows up to 1.5e+11 captures per mission (150 m flown"),
    (["mission.map=gp", "mission.sensor.spacing_m=1e-9"], "captures per mission"),
    (["mission.prior_mean=nan"], "mission.prior_mean must be a number in [0, 1]"),
    (["mission.prior_mean=5"], "mission.prior_mean must be a number in [0, 1]"),
    (["mission.move_radius_steps=1000"],
     "mission.move_radius_steps=1000 exceeds the lattice: 5 waypoints per side allow moves "
     "of at most 4 steps"),
    (["planner=mcts", "planner.params.depth=1000000"],
     "planner.params.depth must be an integer in 1..1000, got 1000000"),
    (["mission.side_m=1e308"], "makes a lattice of 2.5e+307 waypoints per side"),
    (["mission.budget_s=1e308", "mission.v_max=1e-300"],
     "use mission.budget_s <= 4e+304"),
    (["mission.terrain.source=raster", "mission.terrain.path={tmp}/complex.npy",
      "mission.name=cplx"], "holds complex numbers (dtype complex128)"),
], ids=["name-dotdot", "name-slash", "protocol-dotdot", "n_classes-huge", "spacing-tiny",
        "spacing-tiny-gp", "prior-nan", "prior-out-of-range", "move-radius", "mcts-depth",
        "side-overflow", "budget-overflow", "complex-raster"])
def test_unbounded_inputs_are_refused_before_anything_is_written(capsys, tmp_path, overrides,
                                                                 pattern):
    """Each value would have crashed after the run directory existed, hung, written outside
    the results folder or been silently truncated. Numbers of the messages, by hand, for the
    SMALL mission (20 m side, 4 m lattice, 30 s, 5 m/s): the longest flight is 5 · 30 =
    150 m, so 1e-9 m spacing allows 150 / 1e-9 = 1.5e11 captures; the lattice has
    floor(20 / 4) = 5 waypoints per side, so a move spans at most 4 steps; 1e308 m / 4 m =
    2.5e307 waypoints per side; at v_max = 1e-300 m/s the 4 m move takes 4e300 s, and
    10,000 steps of it 4e304 s."""
    np.save(tmp_path / "complex.npy", np.ones((8, 8)) * (1 + 2j))
    results = tmp_path / "results"
    overrides = [o.format(tmp=tmp_path) for o in overrides]
    code, _, err = cli(capsys, "run", f"results_dir={results}", *SMALL, "n_missions=1",
                       *overrides)
    assert_user_error(code, err, pattern)
    assert nothing_written(results)
    assert not (tmp_path.parents[1] / "x-static").exists()  # ../../../x from results/..


def test_key_typo_suggests_the_key(capsys, tmp_path):
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path}", "mision.budget_s=3")
    assert_user_error(code, err, "Did you mean 'mission'?")
    assert "+mision" not in err  # Hydra's "append with +" would add the typo to the config


def test_memory_estimate_names_a_grid_that_fits(monkeypatch):
    """A kf map of G×G cells holds ~4 dense (G²)² float64 matrices: G = 100 needs
    4·8·10⁸ B ≈ 3.0 GiB, G = 56 needs 4·8·56⁴ B ≈ 0.29 GiB; with 1 GiB available the
    largest grid the 10 %-steps search offers is below 76 (4·8·76⁴ B ≈ 0.99 GiB)."""
    monkeypatch.setattr(builders, "available_memory_bytes", lambda: 2**30)
    assert builders.memory_estimate_bytes(MissionConfig(grid_size=100), 40) == 32 * 10**8
    with pytest.raises(IppbenchError, match=r"needs about 3\.0 GiB .* use mission.grid_size"
                                            r" <= (\d+)") as exc:
        builders.check_mission_size(MissionConfig(grid_size=100))
    g = int(str(exc.value).rsplit("<= ", 1)[1])
    assert builders.memory_estimate_bytes(MissionConfig(grid_size=g), 40) <= 2**30
    builders.check_mission_size(MissionConfig(grid_size=g))
    builders.check_mission_size(MissionConfig())  # the default mission fits


def test_step_bound(monkeypatch):
    """Default mission: the shortest move (5 m at 5 m/s, 3 m/s²) flies 2·√(5/3) ≈ 2.58 s, so
    100 s allow 38 steps; the bound is MAX_STEPS."""
    steps, t_min = builders.max_steps(MissionConfig())
    assert t_min == pytest.approx(2 * (5 / 3) ** 0.5) and steps == 38
    builders.check_mission_size(MissionConfig(budget_s=builders.MAX_STEPS * t_min * 0.999))
    with pytest.raises(IppbenchError, match="more than the 10,000 a mission may take"):
        builders.check_mission_size(MissionConfig(budget_s=builders.MAX_STEPS * t_min * 1.01))


def test_run_dir_under_a_file(capsys, tmp_path):
    f = tmp_path / "a_file"
    f.write_text("")
    for run_dir in (f, f / "run"):
        code, _, err = cli(capsys, "run", f"hydra.run.dir={run_dir}",
                           f"results_dir={tmp_path}", *SMALL, "n_missions=1")
        assert_user_error(code, err, "a file is in the way")
        assert str(run_dir) in err


def test_read_only_results_directory(capsys, tmp_path, monkeypatch):
    """As Hydra creates the run directory (simulated: the tests may run as root, for whom
    permissions do not apply)."""
    results = tmp_path / "ro"
    real = pathlib.Path.mkdir

    def mkdir(self, *args, **kwargs):
        if str(self).startswith(str(results)):
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "mkdir", mkdir)
    code, _, err = cli(capsys, "run", f"results_dir={results}", *SMALL, "n_missions=1")
    assert_user_error(code, err, "Permission denied")
    assert "cannot write" in err


def test_ctrl_c_is_one_line_and_resumes(capsys, tmp_path, monkeypatch):
    import ippbench.runner

    real = ippbench.runner.run_episode
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(ippbench.runner, "run_episode", interrupted)
    try:
        code, _, err = cli(capsys, "run", f"results_dir={tmp_path}", *SMALL, "n_missions=3")
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C escaped the CLI as a KeyboardInterrupt")
    assert code == 130
    assert err.strip().splitlines() == ["ippbench: interrupted; re-run to resume"]
    monkeypatch.undo()
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path}", *SMALL, "n_missions=3")
    assert code == 0, err
    assert "1 missions done, 2 to run" in err
    (d,) = run_dirs(tmp_path)
    assert list(pd.read_parquet(d / "episodes.parquet")["mission_index"]) == [0, 1, 2]


def test_rejected_checkpoint_leaves_no_run_directory(capsys, tmp_path):
    """The checkpoint is loaded and checked while the run is validated, before the store."""
    pytest.importorskip("torch")
    from ippbench.planners.rl import shipped_checkpoint

    results = tmp_path / "results"
    code, _, err = cli(capsys, "run", f"results_dir={results}", *SMALL, "n_missions=1",
                       "planner=rl_base_c", "formulation=prev",
                       f"planner.params.checkpoint={shipped_checkpoint('rl_base_d')}")
    assert_user_error(code, err, "trained for planner 'rl_base_d', not 'rl_base_c'")
    assert nothing_written(results)


def test_resume_without_a_record_is_one_line(capsys, tmp_path):
    """A resume.zip (here a truncated one) in a folder without the training's record of
    its settings: nothing to check a resume against (a damaged resume.zip beside its
    record: tests/test_rl.py)."""
    pytest.importorskip("sb3_contrib")
    out = tmp_path / "train"
    out.mkdir()
    (out / "resume.zip").write_bytes(b"PK\x03\x04 truncated")
    code, _, err = cli(capsys, "train", "planner=rl_base_c", f"out_dir={out}", "resume=true",
                       "n_envs=1", "n_steps=16", "batch_size=16", "total_timesteps=32",
                       "progress=false")
    assert_user_error(code, err, "cannot resume the training in")
    assert "records its settings" in err


def test_tables_usage_error_is_one_line(capsys):
    code, _, err = cli(capsys, "tables")
    assert_user_error(code, err, "the following arguments are required: paths")


def test_unreadable_results_file(capsys, tmp_path):
    bad = tmp_path / "run" / "episodes.parquet"
    bad.parent.mkdir()
    bad.write_bytes(b"not parquet")
    code, _, err = cli(capsys, "summarize", str(tmp_path))
    assert_user_error(code, err, "cannot read")


def test_hydra_sweep_syntax_passes_the_precheck(capsys, tmp_path):
    code, _, err = cli(capsys, "run", "-m", f"results_dir={tmp_path}", *SMALL,
                       "n_missions=1", "planner=choice(greedy,coverage)")
    assert code == 0, err
    assert [d.parent.name for d in run_dirs(tmp_path)] == ["coverage-ours", "greedy-ours"]


def test_a_closed_stdout_ends_quietly():
    """`ippbench planners | head`: when the reader has gone, the command stops without an
    error line or traceback, with the status of a writer stopped by SIGPIPE (141)."""
    import os
    import subprocess
    import sys

    r, w = os.pipe()
    os.close(r)  # every write to w now fails with EPIPE
    try:
        res = subprocess.run([sys.executable, "-m", "ippbench.cli", "planners"], stdout=w,
                             stderr=subprocess.PIPE, text=True, timeout=120, check=False)
    finally:
        os.close(w)
    assert res.returncode == 141, res.stderr
    assert res.stderr == ""


def test_memory_refusal_names_the_settings_that_scale(monkeypatch):
    """With 1 GiB available a 128² kf map (4·8·128⁴ B = 8 GiB) is refused; the exact gp map
    on an FFT terrain holds N×(n + N) floats for N ≈ 5 m/s · 100 s / 1.25 m + 38 = 438
    measurements (4·8·438·16 822 B ≈ 0.22 GiB), so the message names it, and it fits."""
    from dataclasses import replace

    from ippbench.config import TerrainConfig

    monkeypatch.setattr(builders, "available_memory_bytes", lambda: 2**30)
    with pytest.raises(IppbenchError, match=r"mission\.map=gp mission\.terrain\.generator="
                                            r"spectral would fit.*grid_size <= \d+$"):
        builders.check_mission_size(MissionConfig(grid_size=128))
    alt = replace(MissionConfig(grid_size=128), map="gp",
                  terrain=TerrainConfig(generator="spectral"))
    assert builders.memory_estimate_bytes(alt, 38) == 4 * 8 * 438 * (128**2 + 438)
    builders.check_mission_size(alt)
    # a grid so large that even the linear settings do not fit gets no such hint
    with pytest.raises(IppbenchError) as exc:
        builders.check_mission_size(MissionConfig(grid_size=1000))
    assert "would fit" not in str(exc.value)
