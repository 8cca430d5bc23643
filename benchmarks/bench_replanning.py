"""Replanning time: median ``plan()`` wall-clock time per planner, and how it scales.

Three tables, all measured in this one process with BLAS pinned to one thread (as the
runner does), with a 1024² Cholesky timed before and after them as the yardstick (times
divided by it are comparable across machines: "Cholesky units"):

1. every planner at its default settings on the default continuous and discrete missions
   (full missions, every step's ``plan()`` timed), with the paper's reported times beside
   them for orientation (Table I; they were measured on other hardware);
2. greedy and MCTS against map grid size G (same 50 m terrain), up to G = 64;
3. MCTS against its simulation count.

Usage: python benchmarks/bench_replanning.py [--quick] [--missions N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from yardstick import cholesky_s

from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.registry import registry
from ippbench.threads import one_blas_thread

#: Per-step replanning times reported in the paper's Table I (continuous / discrete), s.
PAPER_S = {"greedy": (0.05, 0.03), "mcts": (2.86, 1.95), "cmaes": (6.05, 3.75)}


def mission_config(feature: str, grid_size: int = 32) -> MissionConfig:
    if feature == "continuous":
        return MissionConfig(grid_size=grid_size)
    return MissionConfig(name="discrete", feature="discrete", map="categorical",
                         grid_size=grid_size, sensor=SensorConfig(kind="camera"))


def plan_times(planner_name: str, cfg: MissionConfig, n_missions: int,
               max_steps: int | None = None, formulation: str = "ours",
               **params) -> np.ndarray:
    """Wall-clock seconds of every ``plan()`` call over ``n_missions`` missions."""
    times = []
    for i in range(n_missions):
        mission = build_mission(cfg, ProtocolConfig(), 0, i)
        ctx = mission.reset(seed=i)
        planner = registry.make(planner_name, **params)
        planner.reset(mission.spec, make_formulation(formulation, mission.spec),
                      np.random.default_rng(i))
        steps = 0
        while not mission.done and (max_steps is None or steps < max_steps):
            t0 = time.perf_counter()
            a = planner.plan(ctx)
            times.append(time.perf_counter() - t0)
            mission.step(a)
            ctx = mission.context()
            steps += 1
    return np.asarray(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one mission, few steps (smoke run)")
    ap.add_argument("--missions", type=int, default=3, help="missions per planner and feature")
    args = ap.parse_args()
    n = 1 if args.quick else args.missions
    steps = 3 if args.quick else None
    chol0 = cholesky_s()
    with one_blas_thread():
        print("Default settings, median (p90) plan() time in ms over all steps of "
              f"{n} mission(s) per feature")
        print("| planner | continuous | discrete | paper (cont. / disc.) |")
        print("|---|---|---|---|")
        for name in ("coverage", "greedy", "mcts", "cmaes"):
            cells = []
            for feature in ("continuous", "discrete"):
                t = plan_times(name, mission_config(feature), n, steps) * 1e3
                cells.append(f"{np.median(t):.1f} ({np.quantile(t, 0.9):.1f})")
            paper = PAPER_S.get(name)
            ref = f"{paper[0] * 1e3:.0f} / {paper[1] * 1e3:.0f}" if paper else "-"
            print(f"| {name} | {cells[0]} | {cells[1]} | {ref} |")

        print("\nScaling with grid size G (continuous, KF map), median ms per plan()")
        print("| G | cells | greedy | mcts |")
        print("|---|---|---|---|")
        for g in (16, 32, 48, 64):
            cfg = mission_config("continuous", g)
            row = [np.median(plan_times(p, cfg, 1, 3 if args.quick else 8)) * 1e3
                   for p in ("greedy", "mcts")]
            print(f"| {g} | {g * g} | {row[0]:.1f} | {row[1]:.1f} |")

        print("\nMCTS scaling with simulations (continuous, G = 32), median ms per plan()")
        print("| n_simulations | continuous | discrete |")
        print("|---|---|---|")
        for sims in (25, 50, 100, 200):
            row = [np.median(plan_times("mcts", mission_config(f), 1, 3 if args.quick else 8,
                                        n_simulations=sims)) * 1e3
                   for f in ("continuous", "discrete")]
            print(f"| {sims} | {row[0]:.1f} | {row[1]:.1f} |")
    chol1 = cholesky_s()
    print(f"\nYardstick: a 1024² Cholesky took {chol0 * 1e3:.0f} ms before and "
          f"{chol1 * 1e3:.0f} ms after (one BLAS thread); Cholesky units = ms / "
          f"{(chol0 + chol1) / 2 * 1e3:.0f}.")


if __name__ == "__main__":
    main()
