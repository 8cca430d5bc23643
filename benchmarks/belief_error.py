"""How far the scalable ``gp`` map is from the exact grid Kalman filter on the same data.

For each grid size and mission (the default continuous mission, root seed 0), greedy flies
the ``kf`` map, and every measurement it takes is replayed, in flight order, into a ``gp``
map of the same mission (the same terrain, sensor and prior). At the end of the mission the
two posteriors are compared cell by cell: ``max |Δμ|`` and ``max |Δσ²|`` over the grid.
The two maps are different exact models (``kf`` snaps every site to its cell centre, ``gp``
keeps the raw position), so the gap is a model difference that should shrink with the cell
size, not round-off.

Printed: one row per grid size, the median and maximum over missions of both gaps, and the
mean ``kf`` posterior variance at the end for scale (the prior variance is ``σ_f²``).

Usage: python benchmarks/belief_error.py [--grid-sizes 32 64] [--missions 10]

The paired II / RMSE of greedy on the two maps come from ``ippbench run`` (docs/scaling.md).
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
from bench_replanning import mission_config

from ippbench.config import ProtocolConfig
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.registry import registry
from ippbench.threads import one_blas_thread


def replay_gap(grid_size: int, index: int) -> tuple[float, float, float]:
    """``(max |Δμ|, max |Δσ²|, mean kf σ²)`` at the end of mission ``index``."""
    base = mission_config("continuous", grid_size)
    kf = build_mission(dataclasses.replace(base, map="kf"), ProtocolConfig(), 0, index)
    gp = build_mission(dataclasses.replace(base, map="gp"), ProtocolConfig(), 0, index)
    ctx = kf.reset(seed=index)
    gp.reset(seed=index)
    if not np.array_equal(kf.truth, gp.truth):
        raise RuntimeError("the two maps' missions must share one terrain")
    planner = registry.make("greedy")
    planner.reset(kf.spec, make_formulation("ours", kf.spec), np.random.default_rng(index))
    while not kf.done:
        outcome = kf.step(planner.plan(ctx))
        gp.belief.update(outcome.measurement)
        ctx = kf.context()
    a, b = kf.belief, gp.belief
    return (float(np.max(np.abs(a.mean - b.mean))),
            float(np.max(np.abs(a.variance - b.variance))), float(np.mean(a.variance)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid-sizes", type=int, nargs="+", default=[32, 64])
    ap.add_argument("--missions", type=int, default=10)
    args = ap.parse_args()
    print("| G | missions | max abs Δμ: median (max) | max abs Δσ²: median (max) | mean kf σ² |")
    print("|---|---|---|---|---|")
    with one_blas_thread():
        for g in args.grid_sizes:
            gaps = np.array([replay_gap(g, i) for i in range(args.missions)])
            print(f"| {g} | {args.missions} | {np.median(gaps[:, 0]):.4f} "
                  f"({gaps[:, 0].max():.4f}) | {np.median(gaps[:, 1]):.5f} "
                  f"({gaps[:, 1].max():.5f}) | {gaps[:, 2].mean():.4f} |")


if __name__ == "__main__":
    main()
