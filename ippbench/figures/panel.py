"""One mission like the paper's Fig. 3, from a replay of its recorded flight.

Four maps of the terrain, each ``side_m × side_m`` metres with ``x`` to the right and ``y``
up (the map grid's cell ``(row, col)`` at ``x = col``, ``y = row``, as
:attr:`ippbench.geometry.Grid.centres_m` and :meth:`ippbench.geometry.Lattice.position_m`
lay them out):

1. the ground truth (continuous: the field with its area of interest ``f ≥ f_th``
   outlined; discrete: the classes by name, the interesting ones marked ``*``);
2. the final map: its mean (continuous) or its most probable class (discrete);
3. the unified belief ``p_I`` of the final map (eq. 5 / eq. 4);
4. the flown path (lattice waypoints joined in flight order, the start marked) with every
   measurement point, over the final map's uncertainty (variance or entropy).

Every colorbar says what it measures. A class is named as its mission names it: a
catalogued raster's ``class_names`` (:mod:`ippbench.datasets`), else ``class k``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure

from ippbench import datasets
from ippbench.datasets import DATA_SCHEME
from ippbench.figures.output import display_name, new_figure
from ippbench.replay import Replay

#: Colours of the path panel: waypoints and their lines, measurement points, the start.
PATH_COLOUR = "#ff00ff"
MEASUREMENT_COLOUR = "#ffa500"
START_COLOUR = "#00c000"


def class_names(config: dict, n_classes: int) -> list[str]:
    """The name of every class ``0..n_classes-1`` of a run's missions.

    Args:
        config: The run config (``config.yaml`` as a dict, :func:`ippbench.replay.read_run_config`).
        n_classes: ``K``.

    Returns:
        The catalogue's ``class_names`` when the mission's terrain is a catalogued raster
        (``mission.terrain.path: data:NAME``) that names ``K`` classes, else ``class k``.
    """
    path = str(((config.get("mission") or {}).get("terrain") or {}).get("path") or "")
    if path.startswith(DATA_SCHEME):
        entry = datasets.catalogue().get(path[len(DATA_SCHEME):])
        if entry is not None and entry.class_names and len(entry.class_names) == n_classes:
            return list(entry.class_names)
    return [f"class {k}" for k in range(n_classes)]


def panel_title(episode, mission_index: int, unc: float) -> str:
    """The title of one mission's panel: variant, cell, seed, mission and its final Unc.
    ×100 (the tables' unit).

    Args:
        episode: A row of the run's episodes (``label``, ``planner``, ``formulation``,
            ``mission``, ``protocol``, ``seed``).
        mission_index: The mission drawn.
        unc: Its final Unc. in ``[0, 1]``.
    """
    name = display_name(episode["label"], episode["planner"], episode["formulation"])
    return (f"{name} · {episode['mission']} / {episode['protocol']} · seed "
            f"{episode['seed']} · mission {mission_index} · final Unc. ×100 = "
            f"{100.0 * unc:.2f}")


def _grid(values: np.ndarray, size: int) -> np.ndarray:
    """A flat ``(G*G,)`` map as the ``(G, G)`` image of rows ``y``, columns ``x``."""
    return np.asarray(values, float).reshape(size, size)


def plot_mission_panel(replay: Replay, title: str,
                       names: list[str] | None = None) -> Figure:
    """The four-map figure of one replayed mission.

    The path panel's artists carry ``gid``\\ s, so a caller can read back what was drawn:
    ``"path"`` (the waypoints, ``(x, y)`` metres in flight order, as markers),
    ``"path_line"`` (the same points joined), ``"measurements"``, ``"start"``.

    Args:
        replay: A flown mission (:func:`ippbench.replay.replay_mission`).
        title: The figure's title (:func:`panel_title`).
        names: Discrete: the name of each class (:func:`class_names`; ``None``:
            ``class k``).
    """
    mission = replay.mission
    spec, belief = mission.spec, mission.belief
    g, side = spec.grid.size, spec.grid.side_m
    extent = (0.0, side, 0.0, side)
    invalid = ~np.asarray(mission.valid, bool)
    fig = new_figure(15.0, 4.0)
    axes = fig.subplots(1, 4)

    def show(ax, values, name, **kw):
        img = np.ma.masked_array(_grid(values, g), _grid(invalid, g) > 0)  # no-data: blank
        im = ax.imshow(img, origin="lower", extent=extent, interpolation="nearest", **kw)
        ax.set_title(name)
        ax.set_xlabel("x [m]")
        ax.set_aspect("equal")
        return im

    if spec.feature == "continuous":
        im = show(axes[0], mission.truth, "ground truth (— f ≥ f_th)", cmap="viridis",
                  vmin=0.0, vmax=1.0)
        fig.colorbar(im, ax=axes[0], shrink=0.8, label="field value f")
        truth = np.ma.masked_array(_grid(mission.truth, g), _grid(invalid, g) > 0)
        axes[0].contour(truth, levels=[spec.f_th], colors="white", linewidths=1.0,
                        origin="lower", extent=extent)
        im = show(axes[1], belief.mean, "map mean", cmap="viridis", vmin=0.0, vmax=1.0)
        fig.colorbar(im, ax=axes[1], shrink=0.8, label="mean of f")
        uncertainty, unc_name = np.asarray(belief.variance), "map variance"
    else:
        k = int(spec.n_classes)
        cmap = ListedColormap([f"C{i % 10}" for i in range(k)])
        norm = BoundaryNorm(np.arange(k + 1) - 0.5, k)
        names = list(names) if names is not None else [f"class {i}" for i in range(k)]
        if len(names) != k:
            raise ValueError(f"{len(names)} class names for {k} classes")
        wanted = set(int(c) for c in spec.interesting_classes)
        ticks = [f"{n} *" if i in wanted else n for i, n in enumerate(names)]
        im = show(axes[0], mission.truth, "ground truth (* interesting)", cmap=cmap,
                  norm=norm)
        for i, ax in enumerate(axes[:2]):
            if i == 1:
                im = show(ax, np.argmax(belief.probs, axis=1), "class map (most probable)",
                          cmap=cmap, norm=norm)
            bar = fig.colorbar(im, ax=ax, shrink=0.8, ticks=range(k))
            bar.ax.set_yticklabels(ticks, fontsize="small")  # the names label the bar
        uncertainty, unc_name = np.asarray(belief.uncertainty("entropy")), "map entropy"
    im = show(axes[2], belief.interest_probability(), "unified belief p_I", cmap="magma",
              vmin=0.0, vmax=1.0)
    fig.colorbar(im, ax=axes[2], shrink=0.8, label="P(cell interesting)")
    im = show(axes[3], uncertainty, f"flown path over the {unc_name}", cmap="Greys",
              vmin=0.0)
    fig.colorbar(im, ax=axes[3], shrink=0.8,
                 label="variance of f" if spec.feature == "continuous" else "entropy [nats]")
    ax = axes[3]
    # the measurements lie on the flown segments: drawn over the line, under the waypoints
    ax.plot(*replay.path_m.T, "-", color=PATH_COLOUR, lw=1.5, gid="path_line", zorder=3)
    ax.plot(*replay.measurements_m.T, ".", color=MEASUREMENT_COLOUR, ms=3,
            gid="measurements", label=f"measurements ({len(replay.measurements_m)})",
            zorder=4)
    ax.plot(*replay.path_m.T, "o", color=PATH_COLOUR, ms=6, gid="path",
            label=f"waypoints ({len(replay.path_m) - 1} moves)", zorder=5)
    ax.plot(*replay.path_m[0], "s", color=START_COLOUR, ms=8, gid="start", label="start",
            zorder=6)
    ax.set_xlim(0, side)
    ax.set_ylim(0, side)
    # below the map, where it hides no waypoint
    ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3,
              frameon=False)
    axes[0].set_ylabel("y [m]")
    fig.suptitle(title)
    return fig
