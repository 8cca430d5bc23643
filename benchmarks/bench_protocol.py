"""What the paper's full Table I protocol costs here: a fixed slice, measured and extrapolated.

The slice is ``--missions`` missions (root seed 0; timing only, the numbers feed nothing) of
every Table I row in every cell: coverage; greedy, MCTS and CMA-ES under ``ours`` and
``prev``; the learned policies (``rl_ours``, and ``rl_base_c`` / ``rl_base_d`` on their
feature type); continuous/discrete x static/varying. Each job runs as ``ippbench run`` runs
it (:func:`ippbench.runner.run_missions`, one BLAS thread, no results written).

Printed, per cell and row: wall seconds per mission and the median ``plan()`` time; then the
full protocol (3 seeds x 100 missions per cell and row) as CPU time and as wall time on
``--cores`` cores (jobs spread over cores; the longest job bounds it from below).

Side by side in the same run, on the same missions:

* **dense filter**: the continuous rows again with the textbook dense Kalman update
  (``tests/oracles.py::DenseKalmanBelief``, fresh ``n x n`` arrays per update) in place of the
  in-place one, the filter ``ippbench`` used before; the ratio is the filter's speed-up;
* **sequential CMA-ES**: CMA-ES with the one-path-at-a-time objective
  (``CMAESPlanner.path_value``, one look-ahead per waypoint) in place of the batched
  generation (``path_values``); the ratio is the batching's speed-up.

Each old variant runs right after its new row, so both see the same machine load.

Usage: python benchmarks/bench_protocol.py [--missions N] [--cores N] [--quick]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import ippbench.mission
from ippbench.commands import register_configs
from ippbench.planners.cmaes import CMAESPlanner
from ippbench.resources import conf_dir
from ippbench.runner import run_missions
from ippbench.sweep import compose_job

from oracles import DenseKalmanBelief

CELLS = [(m, p) for m in ("continuous", "discrete") for p in ("static", "varying")]
#: Table I's rows: (label, overrides); the RL baseline matching the feature is added per cell.
ROWS = [("coverage", ["planner=coverage"]),
        *[(f"{p}/{f}", [f"planner={p}", f"formulation={f}"])
          for p in ("greedy", "mcts", "cmaes") for f in ("ours", "prev")],
        ("rl_ours", ["planner=rl_ours"])]
#: The full protocol: root seeds x missions per seed.
FULL_MISSIONS = 3 * 100


def rows_of(feature: str) -> list[tuple[str, list[str]]]:
    base = "rl_base_c" if feature == "continuous" else "rl_base_d"
    return [*ROWS, (base, [f"planner={base}", "formulation=prev"])]


@contextlib.contextmanager
def dense_filter():
    """Missions built inside use the textbook dense Kalman filter."""
    saved = ippbench.mission.KalmanBelief
    ippbench.mission.KalmanBelief = DenseKalmanBelief
    try:
        yield
    finally:
        ippbench.mission.KalmanBelief = saved


def _sequential_values(self, ctx, paths_m):
    return np.array([self.path_value(ctx, p) for p in paths_m])


@contextlib.contextmanager
def sequential_cmaes():
    """CMA-ES scores its candidates one path and one waypoint at a time."""
    saved = CMAESPlanner.path_values
    CMAESPlanner.path_values = _sequential_values
    try:
        yield
    finally:
        CMAESPlanner.path_values = saved


def time_job(overrides: list[str], n: int) -> tuple[float, float]:
    """Wall seconds per mission and median ``plan()`` seconds of ``n`` missions."""
    cfg, _ = compose_job([*overrides, "seed=0", f"n_missions={n}", "progress=false"],
                         conf_dir())
    t0 = time.perf_counter()
    rows = run_missions(cfg, None, list(range(n)))
    wall = (time.perf_counter() - t0) / n
    return wall, float(np.median([r["replan_time_median_s"] for r in rows]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=2, help="missions per cell and row")
    ap.add_argument("--cores", type=int, default=os.cpu_count() or 1,
                    help="cores the full protocol is extrapolated to")
    ap.add_argument("--quick", action="store_true", help="one mission, no side-by-side rows")
    args = ap.parse_args()
    n = 1 if args.quick else args.missions
    register_configs()

    print(f"Slice: {n} mission(s) per cell and row, root seed 0, one core, BLAS 1 thread. "
          "Speed-ups: the same missions re-run at once with the dense filter / the "
          "sequential CMA-ES objective (old s / new s).\n")
    print("| cell | row | s / mission | median plan() ms | vs dense filter | "
          "vs sequential CMA-ES |")
    print("|---|---|---|---|---|---|")
    cost: dict[tuple[str, str], float] = {}
    for mission, protocol in CELLS:
        for label, ov in rows_of(mission):
            job = [f"mission={mission}", f"protocol={protocol}", *ov]
            wall, plan = time_job(job, n)
            cost[(f"{mission}/{protocol}", label)] = wall
            ratios = []
            for applies, variant in ((mission == "continuous" and label != "coverage",
                                      dense_filter),
                                     (label.startswith("cmaes"), sequential_cmaes)):
                if applies and not args.quick:
                    with variant():
                        old, _ = time_job(job, n)
                    ratios.append(f"{old / wall:.1f}x ({old:.2f} s)")
                else:
                    ratios.append("-")
            print(f"| {mission}/{protocol} | {label} | {wall:.2f} | {plan * 1e3:.1f} | "
                  f"{ratios[0]} | {ratios[1]} |", flush=True)

    jobs = {k: v * FULL_MISSIONS for k, v in cost.items()}  # 3 jobs (seeds) per cell-row
    cpu = sum(jobs.values())
    longest = max(jobs.values()) / 3
    wall = max(cpu / args.cores, longest)
    print(f"\nFull protocol ({FULL_MISSIONS} missions per cell and row, {len(cost)} "
          f"cell-rows): {cpu / 3600:.2f} CPU-hours; on {args.cores} cores about "
          f"{wall / 3600:.2f} h wall (longest single job {longest / 60:.0f} min)")
    by_planner: dict[str, float] = {}
    for (_, label), v in jobs.items():
        key = label.split("/")[0]
        by_planner[key] = by_planner.get(key, 0.0) + v
    print("share of CPU time: " + ", ".join(
        f"{k} {v / cpu:.0%}" for k, v in sorted(by_planner.items(), key=lambda kv: -kv[1])))

if __name__ == "__main__":
    main()
