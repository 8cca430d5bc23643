"""Figures (ippbench.figures) and replays (ippbench.replay) on tiny real runs: every file is
a non-trivial PNG and PDF, a known mission's path is drawn where it flew (in the figure's
artists and in the PNG's pixels), curves and forest rows carry numbers worked out from the
result tables by hand, and bad input is one clear error."""

from __future__ import annotations

import contextlib
import io
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from ippbench.errors import IppbenchError
from ippbench.figures.curves import cell_curves, mission_curves, plot_unc_curves
from ippbench.figures.forest import forest_rows, plot_forest
from ippbench.figures.output import DPI, save_figure
from ippbench.figures.panel import PATH_COLOUR, START_COLOUR, plot_mission_panel
from ippbench.replay import replay_mission

from cli_helpers import SMALL, assert_user_error, cli

pytestmark = pytest.mark.unit

#: The SMALL mission's lattice: side 20 m, spacing 4 m -> 5 points per axis, centred, so the
#: first lies at (20 − 4·4) / 2 = 2 m: point (row, col) is at x = 2 + 4·col, y = 2 + 4·row.
ORIGIN_M, SPACING_M = 2.0, 4.0


def _main(*args: str) -> str:
    """``ippbench ARGS`` in-process, outside any test's capsys: stdout; a failure raises."""
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra

    from ippbench.cli import main

    repo = ConfigStore.instance().repo
    before = set(repo)
    out = io.StringIO()
    try:
        with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(out):
            mp.setattr(sys, "argv", ["ippbench"])
            GlobalHydra.instance().clear()
            main(list(args))
    finally:
        GlobalHydra.instance().clear()
        for key in set(repo) - before - {"hydra"}:  # as conftest's _no_leaked_config_groups
            del repo[key]
    return out.getvalue()


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """Greedy and coverage on 2 small continuous missions, greedy on 2 discrete ones."""
    root = tmp_path_factory.mktemp("figures") / "results"
    for extra in (["planner=greedy"], ["planner=coverage"],
                  ["planner=greedy", "mission=discrete"]):
        _main("run", f"results_dir={root}", "n_missions=2", *SMALL, *extra)
    return root


def run_dir(results: Path, cell: str, variant: str) -> Path:
    (found,) = (results / cell / variant).iterdir()
    return found


@pytest.fixture(scope="module")
def plotted(results) -> tuple[Path, list[Path]]:
    out = results.parent / "figures"
    printed = _main("plot", str(results / "continuous-static"), "--out", str(out),
                    "--mission-index", "1")
    return out, [Path(line) for line in printed.split()]


# --- files --------------------------------------------------------------------------------
def test_plot_writes_every_figure_as_png_and_pdf(plotted):
    out, files = plotted
    stems = sorted({f.stem for f in files})
    assert stems == ["forest_ii",
                     "panel_continuous-static_coverage-ours_seed0_m1",
                     "panel_continuous-static_greedy-ours_seed0_m1",
                     "unc_curves_continuous_static"]
    assert sorted(files) == sorted(out / f"{s}.{x}" for s in stems for x in ("png", "pdf"))
    for f in files:
        data = f.read_bytes()
        if f.suffix == ".png":
            assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 20_000, f
            with Image.open(f) as im:
                assert im.width >= 600 and im.height >= 250, (f, im.size)
                # not a blank canvas: anti-aliased text and lines (and maps) make hundreds
                # of colours, and more than 1 % of the pixels are not white
                rgb = np.asarray(im.convert("RGB")).astype(np.int64)
                packed = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
                assert len(np.unique(packed)) > 100, f
                assert (rgb < 250).any(axis=-1).mean() > 0.01, f
        else:
            assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF"), f
            assert len(data) > 10_000, f


def test_the_same_results_give_the_same_pdf(results, tmp_path):
    # no creation date or other state of the process in the file: a figure is reproducible
    steps = pd.read_parquet(run_dir(results, "continuous-static", "greedy-ours")
                            / "steps.parquet").assign(budget_s=30.0)
    first, second = (save_figure(plot_unc_curves(cell_curves(steps), "t"), tmp_path / d,
                                 "c")[1] for d in ("a", "b"))
    assert first.read_bytes() == second.read_bytes()


# --- the panel: the path is drawn where the mission flew -------------------------------------
def _recorded_path(run: Path, index: int) -> np.ndarray:
    st = pd.read_parquet(run / "steps.parquet")
    st = st[st["mission_index"] == index].sort_values("step")
    rows, cols = st["row"].to_numpy(), st["col"].to_numpy()
    return np.stack([ORIGIN_M + SPACING_M * cols, ORIGIN_M + SPACING_M * rows], axis=1)


def _artist(fig, gid: str):
    (found,) = [a for a in fig.findobj() if a.get_gid() == gid]
    return found


def _rgb(colour: str) -> np.ndarray:
    return np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])


@pytest.mark.parametrize("cell,variant", [("continuous-static", "greedy-ours"),
                                          ("discrete-static", "greedy-ours")])
def test_panel_draws_the_path_where_it_flew(results, cell, variant):
    run = run_dir(results, cell, variant)
    expected = _recorded_path(run, 1)
    assert len(expected) > 3  # a path worth checking
    fig = plot_mission_panel(replay_mission(run, 1), "test")
    path = _artist(fig, "path")
    np.testing.assert_allclose(np.column_stack(path.get_data()), expected)
    np.testing.assert_allclose(np.column_stack(_artist(fig, "path_line").get_data()), expected)
    np.testing.assert_allclose(np.column_stack(_artist(fig, "start").get_data()),
                               expected[:1])
    # the measurement points lie on the flown segments, the last of each at its waypoint
    meas = np.column_stack(_artist(fig, "measurements").get_data())
    seg_a, seg_b = expected[:-1], expected[1:]
    t = np.clip(np.einsum("smk,sk->sm", meas[None] - seg_a[:, None], seg_b - seg_a)
                / np.einsum("sk,sk->s", seg_b - seg_a, seg_b - seg_a)[:, None], 0, 1)
    dist = np.linalg.norm(meas[None] - (seg_a[:, None] + t[..., None] *
                                        (seg_b - seg_a)[:, None]), axis=-1).min(axis=0)
    assert dist.max() < 1e-9

    # the PNG's pixels: path colour at every waypoint, not at lattice points far from the path
    png = io.BytesIO()  # as save_figure renders its PNG (the PDF is not needed here)
    fig.savefig(png, format="png", dpi=DPI)
    with Image.open(png) as im:
        pixels = np.asarray(im.convert("RGB")).astype(int)
    assert pixels.shape[:2] == (round(fig.get_figheight() * DPI),
                                round(fig.get_figwidth() * DPI))
    ax = path.axes

    def colour_at(xy: np.ndarray) -> np.ndarray:
        px, py = ax.transData.transform(xy)
        return pixels[round(float(pixels.shape[0] - py)), round(float(px))]

    allowed = [_rgb(PATH_COLOUR), _rgb(START_COLOUR)]
    for k, xy in enumerate(expected):
        c = colour_at(xy)
        assert min(np.abs(c - a).max() for a in allowed) < 40, (k, xy, c)
    grid = np.array([(ORIGIN_M + SPACING_M * j, ORIGIN_M + SPACING_M * i)
                     for i in range(5) for j in range(5)])
    def to_path(xy: np.ndarray) -> float:  # distance to the flown polyline
        u = np.clip(np.einsum("sk,sk->s", xy - seg_a, seg_b - seg_a)
                    / np.einsum("sk,sk->s", seg_b - seg_a, seg_b - seg_a), 0, 1)
        return float(np.linalg.norm(xy - (seg_a + u[:, None] * (seg_b - seg_a)), axis=1).min())

    far = [xy for xy in grid if np.linalg.norm(meas - xy, axis=1).min() > SPACING_M / 2
           and to_path(xy) > SPACING_M / 2]
    assert far  # a path of a few moves leaves lattice points unvisited
    for xy in far:
        assert np.abs(colour_at(xy) - _rgb(PATH_COLOUR)).max() > 80, xy


def test_replay_reproduces_the_recorded_unc(results):
    run = run_dir(results, "continuous-static", "greedy-ours")
    ep = pd.read_parquet(run / "episodes.parquet").set_index("mission_index")
    for i in (0, 1):
        assert replay_mission(run, i).unc == pytest.approx(ep.loc[i, "unc"], abs=1e-9)


def _tampered(results: Path, tmp_path: Path, change) -> Path:
    src = run_dir(results, "continuous-static", "greedy-ours")
    dst = tmp_path / "run"
    shutil.copytree(src, dst)
    st = pd.read_parquet(dst / "steps.parquet")
    change(st)
    st.to_parquet(dst / "steps.parquet", index=False)
    return dst


def test_replay_refuses_a_path_that_departs_from_the_record(results, tmp_path):
    def move_step_2(st):
        sel = (st["mission_index"] == 1) & (st["step"] == 2)
        st.loc[sel, "row"] = (st.loc[sel, "row"] + 1) % 5

    run = _tampered(results, tmp_path, move_step_2)
    with pytest.raises(IppbenchError, match=r"replaying mission 1 of .*: step 2 flies to "
                                            r"\(\d+, \d+\), the record says"):
        replay_mission(run, 1)
    replay_mission(run, 0)  # the other mission is untouched


def test_replay_refuses_a_map_that_departs_from_the_record(results, tmp_path):
    def bump_unc(st):
        st.loc[st["mission_index"] == 0, "unc"] += 0.01

    run = _tampered(results, tmp_path, bump_unc)
    with pytest.raises(IppbenchError, match=r"replayed map ends at Unc\. .*the record at"):
        replay_mission(run, 0)


def test_replay_refuses_an_unfinished_mission(results):
    run = run_dir(results, "continuous-static", "greedy-ours")
    with pytest.raises(IppbenchError, match=r"no finished mission with index 5 \(finished: "
                                            r"0\.\.1\)"):
        replay_mission(run, 5)


# --- curves and forest: numbers from the tables ---------------------------------------------
def test_mission_curve_is_interpolated_and_held_by_hand():
    # steps at 0, 10, 20 s with Unc. 1, 0.5, 0.4; on 0, 5, 10, 25, 30 s: 1, 0.75 (halfway),
    # 0.5, then held at 0.4 after the last step
    steps = pd.DataFrame({"seed": 0, "mission_index": 0, "step": [2, 0, 1],
                          "budget_used_s": [20.0, 0.0, 10.0], "unc": [0.4, 1.0, 0.5]})
    curves, seeds = mission_curves(steps, np.array([0.0, 5, 10, 25, 30]))
    np.testing.assert_allclose(curves[:, 0], [1.0, 0.75, 0.5, 0.4, 0.4])
    assert seeds.tolist() == [0]
    # a mission without a defined Unc. (empty ROI) is left out
    empty = steps.assign(mission_index=1, unc=np.nan)
    curves, _ = mission_curves(pd.concat([steps, empty]), np.array([0.0, 10]))
    assert curves.shape == (2, 1)


def test_curve_lines_are_the_mean_over_missions(results):
    # the line's value at the budget is the mean of the missions' last recorded Unc.
    st = pd.concat(pd.read_parquet(p) for p in results.glob("continuous-static/*/*/"
                                                            "steps.parquet"))
    ep = pd.concat(pd.read_parquet(p) for p in results.glob("continuous-static/*/*/"
                                                            "episodes.parquet"))
    steps = st.merge(ep[["label", "mission_index", "budget_s"]], on=["label", "mission_index"])
    curves = cell_curves(steps)
    assert [c.label for c in curves] == ["greedy", "coverage"]  # the paper's order
    fig = plot_unc_curves(curves, "t")
    for c in curves:
        final = ep.loc[ep["label"] == c.label, "unc"].mean()  # Unc. after the last step
        line = _artist(fig, f"{c.label}/ours")
        assert line.get_ydata()[-1] == pytest.approx(final)
        assert line.get_ydata()[0] == pytest.approx(1.0)  # the prior, normalised
        assert np.all(c.lo <= c.mean + 1e-12) and np.all(c.mean <= c.hi + 1e-12)


def test_forest_rows_are_the_paired_differences(results):
    from ippbench.results import load_episodes

    ep = pd.concat(pd.read_parquet(p) for p in results.glob("continuous-static/*/*/"
                                                            "episodes.parquet"))
    g = ep[ep["label"] == "greedy"].set_index("mission_index")["ii"]
    c = ep[ep["label"] == "coverage"].set_index("mission_index")["ii"]
    rows = forest_rows(load_episodes([results]))
    assert [r["name"] for r in rows] == [
        "Greedy (unified) − Coverage (unified) · continuous/static"]
    (row,) = rows
    assert row["n"] == 2
    assert row["mean"] == pytest.approx(100 * (g - c).mean())
    assert row["p_better"] == pytest.approx(((g > c) + 0.5 * (g == c)).mean())
    assert row["lo"] <= row["mean"] <= row["hi"]
    fig = plot_forest(rows)
    left, right = fig.axes[:2]
    marker = left.containers[0].lines[0]  # the errorbar's point
    assert marker.get_gid() == "difference"
    assert marker.get_xdata()[0] == pytest.approx(row["mean"])
    assert right.containers[0].lines[0].get_xdata()[0] == pytest.approx(row["p_better"])


# --- user errors ---------------------------------------------------------------------------
@pytest.mark.usefixtures("isolate_cli")
@pytest.mark.parametrize("args,pattern", [
    (["MISSING"], "MISSING' does not exist"),
    (["EMPTY"], "no episodes.parquet under"),
    (["RESULTS", "--mission-index", "-1"], "--mission-index must be an integer >= 0, got '-1'"),
    (["RESULTS", "--mission-index", "one"], "--mission-index must be an integer >= 0, got "
                                            "'one'"),
    (["RESULTS", "--mission-index", "7"], "--mission-index 7: no run under"),
    (["RESULTS", "--out", "A_FILE"], "is a file, not a folder"),
    ([], "plot: the following arguments are required: paths"),
])
def test_plot_mistakes_are_one_line(capsys, results, tmp_path, args, pattern):
    (tmp_path / "EMPTY").mkdir()
    (tmp_path / "A_FILE").write_text("keep me")
    subst = {"MISSING": str(tmp_path / "MISSING"), "EMPTY": str(tmp_path / "EMPTY"),
             "RESULTS": str(results), "A_FILE": str(tmp_path / "A_FILE")}
    out = tmp_path / "out"
    args = [subst.get(a, a) for a in args]
    code, stdout, err = cli(capsys, "plot", *args,
                            *([] if "--out" in args or not args else ["--out", str(out)]))
    assert_user_error(code, err, pattern)
    assert stdout == "" and not out.exists()  # nothing written
    assert (tmp_path / "A_FILE").read_text() == "keep me"


@pytest.mark.usefixtures("isolate_cli")
def test_plot_refuses_a_run_whose_replay_departs(capsys, results, tmp_path):
    def move(st):
        st.loc[(st["mission_index"] == 0) & (st["step"] == 1), "col"] += 1

    run = _tampered(results, tmp_path, move)
    code, out, err = cli(capsys, "plot", str(run), "--out", str(tmp_path / "out"))
    assert_user_error(code, err, "step 1 flies to")
    assert out == "" and not (tmp_path / "out").exists()  # refused before any figure


def test_file_names_and_display_names_of_user_labels():
    from ippbench.figures.output import display_name, file_stem

    # labels and mission names are user input: only [A-Za-z0-9._+-] reach a file name
    assert file_stem("panel", "my mission/2", "greedy raw-ours", "seed0") == \
        "panel_my-mission-2_greedy-raw-ours_seed0"
    assert file_stem("../..", "") == "..-.._x"  # never a path, never empty
    assert display_name("rl_ours", "rl_ours", "ours") == "RL-Ours (unified)"
    assert display_name("greedy-raw", "greedy") == "greedy-raw"  # a variant keeps its label
