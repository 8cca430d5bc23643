"""Figure creation and saving, shared by every figure of :mod:`ippbench.figures`."""

from __future__ import annotations

import io
import re
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ippbench.atomic import atomic_write_bytes
from ippbench.comparisons import formulation_name, is_reference
from ippbench.tables import PLANNER_TEX

#: Formats every figure is written in.
FORMATS = ("png", "pdf")
#: Resolution of the PNGs (dots per inch); the figure's own, so that a pixel of the PNG is
#: a pixel of the canvas the figure was laid out on (tests read positions back from it).
DPI = 100


def new_figure(width_in: float, height_in: float) -> Figure:
    """An empty figure of ``width_in × height_in`` inches on an Agg canvas, with
    constrained layout."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, out_dir: Path, stem: str) -> list[Path]:
    """Write ``fig`` as ``<out_dir>/<stem>.png`` and ``.pdf``, each atomically (a file is
    either the old one or the complete new one). The PDF carries no creation date, so the
    same results give the same bytes. The layout of the first rendering is kept for the
    others (``fig``'s layout engine is set to ``"none"`` afterwards).

    Returns:
        The paths written, PNG first.
    """
    paths = []
    for i, fmt in enumerate(FORMATS):
        if i == 1:
            # the first rendering laid the figure out; keep that layout rather than solve
            # it again (the costliest part of a rendering), so every format shows the same
            fig.set_layout_engine("none")
        buf = io.BytesIO()
        metadata = {"CreationDate": None} if fmt == "pdf" else {"Software": None}
        fig.savefig(buf, format=fmt, dpi=DPI, metadata=metadata)
        path = Path(out_dir) / f"{stem}.{fmt}"
        atomic_write_bytes(path, buf.getvalue())
        paths.append(path)
    return paths


def display_name(label: str, planner: str, formulation: str | None = None) -> str:
    """A variant's name in a figure: the paper's name for a built-in planner under its
    default label (``RL-Ours``), else the label, with the formulation's displayed name in
    brackets (``ours`` as ``unified``: ``RL-Ours (unified)``)."""
    name = PLANNER_TEX[label] if is_reference(label, planner) else str(label)
    return name if formulation is None else f"{name} ({formulation_name(formulation)})"


def file_stem(*parts: object) -> str:
    """A file name from ``parts``: joined by ``_``, anything but letters, digits, ``_``, ``.``,
    ``-`` and ``+`` replaced by ``-`` (labels and mission names are user input)."""
    return "_".join(re.sub(r"[^A-Za-z0-9._+-]+", "-", str(p)).strip("-") or "x" for p in parts)
