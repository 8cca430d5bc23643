"""The mission panels of the results browser: PNGs of replayed missions, for a chosen
subset.

A static site cannot replay a mission when a reader asks (there is no server), so the
panels are drawn when the site is built, for the missions ``0..n-1`` of every run directory
of the lowest root seed (``ippbench report --panels N``, default :data:`DEFAULT_PANELS`), as
``ippbench reproduce`` draws its panels: each such mission is drawn once per variant that
flew it (every variant flies the same missions of a seed), and the Missions page shows them
side by side. A panel costs a replay and a matplotlib rendering (about 1 s, 70 kB), so a
Table I folder (24 runs per seed) gets 24, not 72 or 7200. A mission outside the subset
lists the command that draws it. A panel the figures already drew
(:func:`ippbench.figures.make_figures`, the same function on the same replay, so the same
PNG bytes) is copied rather than replayed and drawn again: ``ippbench reproduce`` draws
each panel once.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterable
from pathlib import Path

import pandas as pd

from ippbench.figures.output import DPI, file_stem
from ippbench.figures.panel import class_names, panel_title, plot_mission_panel
from ippbench.figures.report import panel_stem
from ippbench.replay import read_run_config, replay_mission
from ippbench.threads import one_blas_thread
from ippbench.webreport.data import run_tasks, variant_key

#: Missions per run directory drawn by default (mission indices ``0..n-1``).
DEFAULT_PANELS = 1


def mission_id(row) -> str:
    """The key of one mission across variants: ``mission/protocol/seed/index``."""
    return f"{row['mission']}/{row['protocol']}/{int(row['seed'])}/{int(row['mission_index'])}"


def panel_tasks(runs: dict[Path, pd.DataFrame], n_panels: int) -> list[tuple]:
    """``(run_dir, mission_index, episode row)`` of every panel to draw: the finished
    missions with index ``< n_panels`` of every run directory of the lowest root seed."""
    tasks = []
    if not runs:
        return tasks
    seed = min(int(ep["seed"].min()) for ep in runs.values())
    for run_dir, ep in sorted(runs.items(), key=lambda kv: str(kv[0])):
        drawn = ep[(ep["mission_index"] < n_panels) & (ep["seed"] == seed)]
        for _, row in drawn.sort_values("mission_index").iterrows():
            tasks.append((run_dir, int(row["mission_index"]), row))
    return tasks


def render_panel(task: tuple) -> bytes:
    """The PNG bytes of one panel (:func:`ippbench.figures.panel.plot_mission_panel`).

    Raises:
        IppbenchError: A replay that departs from its record.
    """
    run_dir, index, row = task
    with one_blas_thread():
        replay = replay_mission(run_dir, index)
        names = class_names(read_run_config(run_dir), replay.mission.spec.n_classes)
        fig = plot_mission_panel(replay, panel_title(row, index, replay.unc), names)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def render_panels(runs: dict[Path, pd.DataFrame], n_panels: int, out_dir: Path,
                  workers: int = 1,
                  drawn: Callable[[], Iterable[Path]] | None = None) -> dict[str, list[dict]]:
    """Draw the panels of :func:`panel_tasks` into ``out_dir/panels/``.

    Args:
        runs: Each run directory's finished missions.
        n_panels: Mission indices ``0..n_panels-1`` of the lowest root seed are drawn.
        out_dir: The site's folder.
        workers: Processes for the replays and renderings.
        drawn: Called once, when the panels are due: the files the figures just wrote
            (:func:`ippbench.figures.make_figures`'s return value, which may still be
            drawn in another process until then). A panel's PNG among them, by its name
            (:func:`ippbench.figures.report.panel_stem`), is copied instead of replayed.

    Returns:
        ``{mission_id: [{"key": variant, "file": "panels/<name>.png"}, ...]}``, the
        variants in the order drawn.
    """
    tasks = panel_tasks(runs, n_panels)
    done = {p.name: p for p in drawn()} if drawn is not None else {}
    copied = [done.get(f"{panel_stem(row, index)}.png") for _, index, row in tasks]
    todo = [t for t, c in zip(tasks, copied, strict=True) if c is None]
    fresh = iter(run_tasks(render_panel, todo, workers))
    pngs = [c.read_bytes() if c is not None else next(fresh) for c in copied]
    (out_dir / "panels").mkdir(parents=True, exist_ok=True)
    index: dict[str, list[dict]] = {}
    for (_, mission_index, row), png in zip(tasks, pngs, strict=True):
        name = file_stem(row["mission"], row["protocol"], row["label"], row["formulation"],
                         f"seed{int(row['seed'])}", f"m{mission_index}") + ".png"
        (out_dir / "panels" / name).write_bytes(png)
        index.setdefault(mission_id(row), []).append(
            {"key": variant_key(row["label"], row["formulation"]), "file": f"panels/{name}"})
    return index
