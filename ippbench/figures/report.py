"""Every figure of the results under some paths: what ``ippbench plot`` runs."""

from __future__ import annotations

import logging
from pathlib import Path

import pandas as pd

from ippbench.aggregate import check_variants
from ippbench.comparisons import Comparison
from ippbench.errors import IppbenchError, check_integer, io_error
from ippbench.figures.curves import STEP_COLUMNS, cell_curves, plot_unc_curves
from ippbench.figures.forest import forest_rows, plot_forest
from ippbench.figures.output import file_stem, save_figure
from ippbench.figures.panel import class_names, panel_title, plot_mission_panel
from ippbench.replay import read_run_config, replay_mission
from ippbench.results import load_episodes
from ippbench.tables import missions_in

log = logging.getLogger(__name__)

#: The grouping whose variants must be distinct: one line of a curve figure per label and
#: formulation within a mission cell.
FIGURE_GROUP = ["mission", "protocol", "label", "formulation"]
#: The metric of the forest plot (the paper's headline metric).
FOREST_METRIC = "ii"


def episode_files(paths: list[Path]) -> list[Path]:
    """Every ``episodes.parquet`` under ``paths`` (folders searched recursively, files taken
    as they are), as :func:`ippbench.results.load_episodes` finds them.

    Raises:
        IppbenchError: A path that does not exist, or no file found.
    """
    for p in paths:
        if not Path(p).exists():
            raise IppbenchError(f"{str(p)!r} does not exist")
    files = sorted({f for p in paths for f in (Path(p).rglob("episodes.parquet")
                                               if Path(p).is_dir() else [Path(p)])})
    if not files:
        raise IppbenchError(f"no episodes.parquet under {', '.join(map(str, paths))}")
    return files


def load_runs(paths: list[Path]) -> tuple[pd.DataFrame, pd.DataFrame,
                                          dict[Path, pd.DataFrame]]:
    """The finished missions under ``paths``, their steps, and each run directory's
    missions.

    Returns:
        ``(episodes, steps, runs)``: ``steps`` holds :data:`STEP_COLUMNS` for the finished
        missions only (an interrupted mission's steps are left out); ``runs`` maps every
        run directory to its rows of ``episodes``.

    Raises:
        IppbenchError: Missing or unreadable files, no finished mission, or two variants
            under one label (:func:`ippbench.aggregate.check_variants`).
    """
    episodes, steps, runs = [], [], {}
    for f in episode_files(paths):
        ep = load_episodes([f])
        if not len(ep):
            continue
        steps_path = f.parent / "steps.parquet"
        try:
            st = pd.read_parquet(steps_path, columns=["mission_index", "step",
                                                      "budget_used_s", "unc"])
        except FileNotFoundError:
            raise IppbenchError(f"{str(f)!r} has no steps.parquet beside it, which the Unc. "
                                "curves need") from None
        except Exception as exc:  # pyarrow raises several types for a damaged file
            raise IppbenchError(f"cannot read {str(steps_path)!r}: {exc}") from None
        keys = ["mission_index", *(c for c in STEP_COLUMNS if c in ep and c not in st)]
        steps.append(st.merge(ep[keys], on="mission_index", how="inner"))
        episodes.append(ep)
        runs[f.parent] = ep
    if not episodes:
        raise IppbenchError(f"no finished mission under {', '.join(map(str, paths))}")
    episodes_df = pd.concat(episodes, ignore_index=True)
    check_variants(episodes_df, FIGURE_GROUP)
    return episodes_df, pd.concat(steps, ignore_index=True)[list(STEP_COLUMNS)], runs


def make_figures(paths: list[Path], out_dir: Path, mission_index: int = 0,
                 panel_seed: int | None = None, comparisons: list[Comparison] | None = None,
                 metric: str = FOREST_METRIC) -> list[Path]:
    """Write every figure of the results under ``paths`` into ``out_dir``.

    * ``unc_curves_<mission>_<protocol>``: Unc. over budget per variant, per mission cell;
    * ``forest_<metric>``: the paired ``comparisons`` of ``metric`` (default: those behind
      the paper's claims, of II) where any ran;
    * ``panel_<mission>-<protocol>_<label>-<formulation>_seed<s>_m<N>``: mission
      ``mission_index`` of every run directory that finished it (with ``panel_seed``: of
      that root seed only), replayed.

    Each as PNG and PDF, written atomically (an existing figure is replaced whole).

    Returns:
        The files written.

    Raises:
        IppbenchError: Bad paths, no finished mission, a negative ``mission_index`` or one
            no run finished, an output path that is not a folder, a replay that departs from
            its record.
    """
    check_integer("--mission-index", mission_index, 0)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise IppbenchError(f"--out {str(out_dir)!r} is a file, not a folder")
    episodes, steps, runs = load_runs(list(paths))
    has_mission = [d for d, ep in runs.items() if (ep["mission_index"] == mission_index).any()
                   and (panel_seed is None or (ep["seed"] == panel_seed).all())]
    if not has_mission:
        finished = sorted(set(int(i) for i in episodes["mission_index"]))
        raise IppbenchError(f"--mission-index {mission_index}: no run under "
                            f"{', '.join(map(str, paths))} finished that mission (finished "
                            f"indices: {finished[0]}..{finished[-1]})")
    # replay first: a run whose replay departs from its record is refused before any
    # figure is written
    for run_dir, ep in runs.items():
        if not (ep["mission_index"] == mission_index).any():
            log.info("%s did not finish mission %d: no panel", run_dir, mission_index)
    replays = {d: replay_mission(d, mission_index) for d in has_mission}
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise io_error("cannot create the output folder", out_dir, exc) from None
    written: list[Path] = []
    for mission, _feature in missions_in(episodes):
        for protocol in sorted(set(episodes.loc[episodes["mission"] == mission,
                                                "protocol"])):
            cell = steps[(steps["mission"] == mission) & (steps["protocol"] == protocol)]
            fig = plot_unc_curves(cell_curves(cell), f"{mission} / {protocol}")
            written += save_figure(fig, out_dir, file_stem("unc_curves", mission, protocol))
    rows = forest_rows(episodes, metric, comparisons)
    if rows:
        written += save_figure(plot_forest(rows, metric), out_dir,
                               file_stem("forest", metric))
    else:
        log.info("no paired comparison ran on the same missions: no forest plot")
    for run_dir, replay in replays.items():
        ep = runs[run_dir].iloc[0]
        names = class_names(read_run_config(run_dir), replay.mission.spec.n_classes)
        fig = plot_mission_panel(replay, panel_title(ep, mission_index, replay.unc), names)
        written += save_figure(fig, out_dir, panel_stem(ep, mission_index))
    return written


def panel_stem(episode, mission_index: int) -> str:
    """The file stem of one mission's panel:
    ``panel_<mission>-<protocol>_<label>-<formulation>_seed<s>_m<N>``.

    Args:
        episode: A row of the run's episodes (``mission``, ``protocol``, ``label``,
            ``formulation``, ``seed``).
        mission_index: The mission drawn.
    """
    return file_stem("panel", f"{episode['mission']}-{episode['protocol']}",
                     f"{episode['label']}-{episode['formulation']}",
                     f"seed{int(episode['seed'])}", f"m{int(mission_index)}")
