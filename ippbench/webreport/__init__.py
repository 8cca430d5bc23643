"""The results browser: ``ippbench report RESULTS_DIR [--out DIR] [--panels N] [--open]``.

A static site of one results folder (:mod:`ippbench.webreport.site`) that opens from
``file://`` with no server and no network: Overview, Compare, Curves, Missions and
Provenance pages, drawn with Plotly's bundle from the ``plotly`` wheel, the numbers
computed here by the project's own statistics (:mod:`ippbench.webreport.data`) and the
mission panels drawn for a chosen subset (:mod:`ippbench.webreport.panels`).
"""

from __future__ import annotations

import shlex
from pathlib import Path

from ippbench.shell import command_parser, non_negative_int
from ippbench.webreport.panels import DEFAULT_PANELS
from ippbench.webreport.site import build_report


def report(args: list[str]) -> None:
    """``ippbench report``: build the site and print where it is, its size and time."""
    ap = command_parser("report",
                        "an offline HTML report of a results folder (open <out>/index.html)")
    ap.add_argument("paths", nargs="+", type=Path, metavar="RESULTS_DIR",
                    help="results folders or episodes.parquet files")
    ap.add_argument("--out", type=Path, default=None,
                    help="the site's folder (default: <first RESULTS_DIR>/report); an "
                         "older report there is replaced whole")
    ap.add_argument("--panels", type=str, default=str(DEFAULT_PANELS), metavar="N",
                    help="draw the panels of missions 0..N-1 of every run of the lowest "
                         "root seed "
                         f"(default {DEFAULT_PANELS}; 0: none)")
    ap.add_argument("--open", action="store_true",
                    help="open the overview in the default web browser afterwards")
    ns = ap.parse_args(args)
    n_panels = non_negative_int("--panels", ns.panels)
    first = ns.paths[0]
    out = ns.out or (first if first.is_dir() else first.parent) / "report"
    done = build_report(ns.paths, out, n_panels,
                        command=shlex.join(["ippbench", "report", *args]))
    index = Path(done["out"]) / "index.html"
    print(f"{index} ({done['files']} files, {done['bytes'] / 1e6:.1f} MB, "
          f"{done['panels']} panels, {done['seconds']:.1f} s)")
    if ns.open:
        import webbrowser

        webbrowser.open(index.resolve().as_uri())


__all__ = ["build_report", "report"]
