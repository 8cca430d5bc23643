"""Build the results browser: a static site of one results folder.

Layout of the site (every page works from ``file://``: scripts only, no request for a
local file, nothing from the network)::

    <out>/
        index.html        Overview: every variant's mean (std over seeds) per mission cell
        compare.html      two variants, a metric: paired differences, scatter, distributions
        curves.html       Unc. over budget with bootstrap bands, variants toggled
        missions.html     one row per mission; a mission's panels side by side
        provenance.html   commands, code and library versions, config hashes, SHA-256s
        assets/plotly.min.js   Plotly's bundle, from the ``plotly`` wheel (written once)
        assets/data.js         the numbers (:mod:`ippbench.webreport.data`) as one script
        assets/report.js, assets/report.css
        panels/*.png      the panels drawn (:mod:`ippbench.webreport.panels`)
        .ippbench-report  marks the folder as a report (only such a folder is replaced)

The site is built in a temporary folder beside ``out`` and renamed into place, so a reader
sees the old report or the new one, never a mix, and a failed build leaves the old one.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path

import pandas as pd

from ippbench.aggregate import MISSION_IDENTITY, check_variants
from ippbench.atomic import fsync_dir
from ippbench.digest import sha256_file
from ippbench.errors import IppbenchError, check_integer, io_error
from ippbench.figures.report import load_runs
from ippbench.provenance import code_version
from ippbench.results import load_episodes
from ippbench.tables import TABLE_GROUP
from ippbench.webreport.data import build_data, default_workers, to_js, variant_key
from ippbench.webreport.panels import DEFAULT_PANELS, render_panels

#: The pages, in the order of the navigation bar: file name and title.
PAGES = {"index.html": "Overview", "compare.html": "Compare", "curves.html": "Curves",
         "missions.html": "Missions", "provenance.html": "Provenance"}
#: The files copied verbatim from the package into ``assets/``.
ASSETS = ("report.js", "report.css")
#: The file that marks a folder as a report this module wrote.
MARKER = ".ippbench-report"


def static_text(name: str) -> str:
    """A file of ``ippbench/webreport/static/``."""
    return resources.files("ippbench.webreport").joinpath("static", name).read_text("utf-8")


def plotly_js() -> tuple[str, str]:
    """Plotly's minified bundle as shipped inside the ``plotly`` wheel, and its version."""
    import plotly
    from plotly.offline import get_plotlyjs

    return get_plotlyjs(), plotly.__version__


def run_provenance(runs: dict[Path, pd.DataFrame], root: Path) -> list[dict]:
    """One entry per run directory: where it lies (relative to ``root`` when inside it),
    its variant and cell, config hash, planner and formulation ids and parameters, its
    ``provenance.json`` (code version, libraries, the commands that ran it) and the
    SHA-256 of its files."""
    out = []
    for run_dir, ep in sorted(runs.items(), key=lambda kv: str(kv[0])):
        first = ep.iloc[0]
        try:
            where = str(Path(run_dir).resolve().relative_to(root.resolve()))
        except ValueError:
            where = str(run_dir)
        try:
            prov = json.loads((Path(run_dir) / "provenance.json").read_text())
        except (OSError, ValueError):
            prov = {}
        files = {name: sha256_file(Path(run_dir) / name)
                 for name in ("config.yaml", "episodes.parquet", "steps.parquet")
                 if (Path(run_dir) / name).is_file()}
        out.append({"dir": where, "key": variant_key(first["label"], first["formulation"]),
                    "mission": first["mission"], "protocol": first["protocol"],
                    "seed": int(first["seed"]), "n_missions": len(ep),
                    "config_hash": first["config_hash"], "planner_id": first["planner_id"],
                    "planner_params": first["planner_params"],
                    "formulation_id": first["formulation_id"],
                    "formulation_params": first["formulation_params"],
                    "checkpoint_sha256": first["checkpoint_sha256"],
                    "ippbench": prov.get("ippbench"), "git": prov.get("git"),
                    "python": prov.get("python"), "libraries": prov.get("libraries", {}),
                    "commands": [" ".join(["ippbench run", *inv.get("argv", [])])
                                 for inv in prov.get("invocations", [])],
                    "sha256": files})
    return out


def page_html(name: str, title: str, results_name: str) -> str:
    """One page: the navigation, an empty ``<main>`` the page's script fills, the scripts."""
    nav = "".join(f'<a href="{f}"{" class=current" if f == name else ""}>{t}</a>'
                  for f, t in PAGES.items())
    page = name.removesuffix(".html")
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>{title} · ippbench report · {_escape(results_name)}</title>
<link rel="stylesheet" href="assets/report.css">
<script src="assets/plotly.min.js"></script>
<script src="assets/data.js"></script>
<script src="assets/report.js"></script>
</head><body data-page="{page}">
<header><span class="brand">ippbench report</span><nav>{nav}</nav>
<span class="source">{_escape(results_name)}</span></header>
<main id="main"><noscript>This report needs JavaScript (no network access).</noscript></main>
</body></html>
"""


def _escape(text: str) -> str:
    return (str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;"))


def check_out(out: Path) -> None:
    """Refuse an ``--out`` that is a file, or a non-empty folder that is not a report.

    Raises:
        IppbenchError: Naming ``out`` and what it is.
    """
    if out.exists() and not out.is_dir():
        raise IppbenchError(f"--out {str(out)!r} is a file, not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise IppbenchError(f"--out {str(out)!r} is a folder that holds something other than "
                            f"an ippbench report (no {MARKER} in it); choose an empty or new "
                            "folder, so nothing of yours is replaced")


def build_report(paths: list[Path], out: Path, n_panels: int = DEFAULT_PANELS,
                 command: str = "", workers: int | None = None,
                 only: pd.DataFrame | None = None,
                 drawn: Callable[[], Iterable[Path]] | None = None) -> dict:
    """Write the report of the results under ``paths`` into ``out`` (replacing an older
    report there).

    Args:
        paths: Results folders or ``episodes.parquet`` files.
        out: The site's folder.
        n_panels: Mission indices ``0..n_panels-1`` of every run of the lowest root seed
            drawn as panels (0: none).
        command: The command line shown on the Provenance page.
        workers: Processes for the comparisons and panels (default: every usable core).
        only: Episode rows to report (e.g. the ones a paper table selected): the missions
            under ``paths`` not among them, by run config hash and mission index, are left
            out of every page. ``None``: all.
        drawn: The figures' files, called when the panels are due; a panel among them is
            copied, not drawn again (:func:`ippbench.webreport.panels.render_panels`).

    Returns:
        ``{"out", "seconds", "bytes", "files", "panels"}`` of the site written.

    Raises:
        IppbenchError: Bad paths, no finished mission, two variants under one label
            (as ``ippbench tables``), a bad ``out``, a replay that departs from its record.
    """
    t0 = time.perf_counter()
    out = Path(out)
    check_integer("--panels", n_panels, 0)
    check_out(out)
    # the missions pooled by identity, refused as `ippbench tables` refuses them (its group,
    # its message); then each run's steps and rows for the curves and panels
    episodes = load_episodes(list(paths))
    check_variants(episodes, TABLE_GROUP)
    _, steps, runs = load_runs(list(paths))
    if only is not None:
        episodes, steps, runs = restrict(episodes, steps, runs, only)
    workers = default_workers() if workers is None else max(1, int(workers))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    except OSError as exc:
        raise io_error("cannot create the report folder", out, exc) from None
    try:
        data = build_data(episodes, steps, workers)
        data["panels"] = render_panels(runs, int(n_panels), tmp, workers, drawn)
        data["n_panels"] = int(n_panels)
        data["panel_seed"] = int(episodes["seed"].min())
        js, plotly_version = plotly_js()
        dirs = [Path(p) if Path(p).is_dir() else Path(p).parent for p in paths]
        root = Path(os.path.commonpath([d.resolve() for d in dirs]))
        data["source"] = [str(p) for p in paths]
        data["provenance"] = {
            "command": command, "generated_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "code": code_version(), "plotly": plotly_version,
            "runs": run_provenance(runs, root)}
        assets = tmp / "assets"
        assets.mkdir()
        (assets / "plotly.min.js").write_text(js, "utf-8")
        (assets / "data.js").write_bytes(to_js("IPPBENCH", data))
        for name in ASSETS:
            (assets / name).write_text(static_text(name), "utf-8")
        for name, title in PAGES.items():
            (tmp / name).write_text(page_html(name, title, str(paths[0])), "utf-8")
        (tmp / MARKER).write_text("written by ippbench report; replaced whole on rebuild\n")
        _swap_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    files = [p for p in out.rglob("*") if p.is_file()]
    return {"out": out, "seconds": time.perf_counter() - t0,
            "bytes": sum(p.stat().st_size for p in files), "files": len(files),
            "panels": sum(len(v) for v in data["panels"].values())}


def restrict(episodes: pd.DataFrame, steps: pd.DataFrame, runs: dict[Path, pd.DataFrame],
             only: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame,
                                          dict[Path, pd.DataFrame]]:
    """The episodes, steps and runs of the missions of ``only`` (matched by
    :data:`ippbench.aggregate.MISSION_IDENTITY`; steps, which do not carry the config hash,
    by variant, cell, seed and mission index)."""
    keep = only[MISSION_IDENTITY].drop_duplicates()
    episodes = episodes.merge(keep, on=MISSION_IDENTITY, how="inner")
    runs = {d: ep.merge(keep, on=MISSION_IDENTITY, how="inner") for d, ep in runs.items()}
    runs = {d: ep for d, ep in runs.items() if len(ep)}
    step_keys = ["mission", "protocol", "label", "formulation", "seed", "mission_index"]
    steps = steps.merge(episodes[step_keys].drop_duplicates(), on=step_keys, how="inner")
    if not len(episodes):
        raise IppbenchError("none of the selected missions is under the results paths")
    return episodes, steps, runs


def _swap_into_place(tmp: Path, out: Path) -> None:
    """Rename the finished ``tmp`` to ``out``; an old report there is moved aside first and
    removed after, so ``out`` is always a whole report (for the instant between the two
    renames, no folder)."""
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".old"))
        old.rmdir()
        out.rename(old)
    try:
        tmp.rename(out)
    except BaseException:
        if old is not None:
            old.rename(out)
        raise
    fsync_dir(out.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
