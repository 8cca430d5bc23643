"""One mission like the paper's Fig. 3, from a replay of its recorded flight.

Four maps of the terrain, each ``side_m × side_m`` metres with ``x`` to the right and ``y``
up (the map grid's cell ``(row, col)`` at ``x = col``, ``y = row``, as
:attr:`ippbench.geometry.Grid.centres_m` and :meth:`ippbench.geometry.Lattice.position_m`
lay them out):

1. the ground truth (continuous: the field with its area of interest ``f ≥ f_th``
   outlined; discrete: the classes, the interesting ones named);
2. the final map: its mean (continuous) or its most probable class (discrete);
3. the unified belief ``p_I`` of the final map (eq. 5 / eq. 4);
4. the flown path (lattice waypoints joined in flight order, the start marked) with every
   measurement point, over the final map's uncertainty (variance or entropy).
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure

from ippbench.figures.output import new_figure
from ippbench.replay import Replay

#: Colours of the path panel: waypoints and their lines, measurement points, the start.
PATH_COLOUR = "#ff00ff"
MEASUREMENT_COLOUR = "#ffa500"
START_COLOUR = "#00c000"


def _grid(values: np.ndarray, size: int) -> np.ndarray:
    """A flat ``(G*G,)`` map as the ``(G, G)`` image of rows ``y``, columns ``x``."""
    return np.asarray(values, float).reshape(size, size)


def plot_mission_panel(replay: Replay, title: str) -> Figure:
    """The four-map figure of one replayed mission.

    The path panel's artists carry ``gid``\\ s, so a caller can read back what was drawn:
    ``"path"`` (the waypoints, ``(x, y)`` metres in flight order, as markers),
    ``"path_line"`` (the same points joined), ``"measurements"``, ``"start"``.

    Args:
        replay: A flown mission (:func:`ippbench.replay.replay_mission`).
        title: The figure's title.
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
        fig.colorbar(im, ax=axes[0], shrink=0.8)
        truth = np.ma.masked_array(_grid(mission.truth, g), _grid(invalid, g) > 0)
        axes[0].contour(truth, levels=[spec.f_th], colors="white", linewidths=1.0,
                        origin="lower", extent=extent)
        im = show(axes[1], belief.mean, "map mean", cmap="viridis", vmin=0.0, vmax=1.0)
        fig.colorbar(im, ax=axes[1], shrink=0.8)
        uncertainty, unc_name = np.asarray(belief.variance), "map variance"
    else:
        k = int(spec.n_classes)
        cmap = ListedColormap([f"C{i % 10}" for i in range(k)])
        norm = BoundaryNorm(np.arange(k + 1) - 0.5, k)
        interesting = ", ".join(map(str, spec.interesting_classes))
        im = show(axes[0], mission.truth, f"ground truth (F_I = {{{interesting}}})",
                  cmap=cmap, norm=norm)
        fig.colorbar(im, ax=axes[0], shrink=0.8, ticks=range(k))
        im = show(axes[1], np.argmax(belief.probs, axis=1), "class map (most probable)",
                  cmap=cmap, norm=norm)
        fig.colorbar(im, ax=axes[1], shrink=0.8, ticks=range(k))
        uncertainty, unc_name = np.asarray(belief.uncertainty("entropy")), "map entropy"
    im = show(axes[2], belief.interest_probability(), "unified belief p_I", cmap="magma",
              vmin=0.0, vmax=1.0)
    fig.colorbar(im, ax=axes[2], shrink=0.8)
    im = show(axes[3], uncertainty, f"flown path over the {unc_name}", cmap="Greys",
              vmin=0.0)
    fig.colorbar(im, ax=axes[3], shrink=0.8)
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
    ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3,
              frameon=False)
    axes[0].set_ylabel("y [m]")
    fig.suptitle(title)
    return fig
