"""What the CMA-ES engine alone costs of a CMA-ES ``plan()``: the floor under its target.

CMA-ES's ``plan()`` builds one strategy and runs ``ask`` / ``tell`` / ``stop`` once per
generation (``planners/cmaes.py``), whatever the look-ahead costs. This script measures, for
both engines (``vectorised``, the default, and ``pycma``, the ``cma`` package), in one
process with one BLAS thread and the 1024² Cholesky yardstick timed before and after:

1. **the engine's cost per generation**: ``ask`` + ``tell`` + ``stop`` of a strategy built
   exactly as the planner builds it (``planners/cmaes.py::new_search``; for cma: its
   options, no archive of sent samples, told with ``check_points=False``; ``2·horizon = 8``
   dimensions, population 12), on an objective that costs nothing (a sum of squares), over
   ``--runs`` searches of up to the planner's 32 generations; and the cost of building the
   strategy;
2. **generations per plan()** on the default missions (``bench_replanning.plan_times``, the
   default formulation of that script, ``ours``), counted by wrapping ``tell``, with the
   median ``plan()`` of the same missions;
3. **the floor**: building + generations × per-generation cost, in ms and in Cholesky units,
   beside issue 26's targets (2.2 / 0.9 units continuous / discrete).

The floor is what ``plan()`` would cost if decoding, the greedy start and the belief
look-ahead took no time at all. Where it is most of the target, no change to the planner's
own code can reach the target without changing the search (fewer generations or a smaller
population) or the engine: with ``cma`` it was 61 % of the discrete target, which is why the
vectorised engine exists.

Usage: python benchmarks/cma_floor.py [--missions N] [--runs N]
"""

from __future__ import annotations

import argparse
import time

import cma
import numpy as np
from bench_replanning import mission_config, plan_times
from yardstick import cholesky_s

from ippbench.planners.cma_engine import VectorisedCMAES
from ippbench.planners.cmaes import ENGINES, CMAESPlanner, new_search, tell
from ippbench.threads import one_blas_thread

#: Issue 26's targets for the median ``plan()``, in Cholesky units.
TARGET_UNITS = {"continuous": 2.2, "discrete": 0.9}
#: Each engine's class whose ``tell`` counts a generation.
STRATEGY_CLASS = {"vectorised": VectorisedCMAES, "pycma": cma.CMAEvolutionStrategy}


def engine_costs(engine: str, runs: int) -> tuple[float, float]:
    """Seconds to build a strategy and seconds per generation of ask + tell + stop."""
    rng, params = np.random.default_rng(0), CMAESPlanner.Params(engine=engine)
    x0 = np.linspace(0.0, 40.0, 2 * params.horizon)
    new_search(x0, params, rng)  # cma's first build evaluates its options
    build = per_gen = 0.0
    gens = 0
    for _ in range(runs):
        t0 = time.perf_counter()
        es = new_search(x0, params, rng)
        t1 = time.perf_counter()
        while not es.stop():
            xs = es.ask()  # the objective: one array operation, a few microseconds
            tell(es, xs, np.sum((np.asarray(xs) - 20.0) ** 2, axis=1))
            gens += 1
        build += t1 - t0
        per_gen += time.perf_counter() - t1
    return build / runs, per_gen / gens


def generations_per_plan(engine: str, feature: str, missions: int) -> tuple[float, float]:
    """Mean generations (``tell`` calls) per ``plan()`` and the median ``plan()`` seconds
    over ``missions`` default missions of ``feature``."""
    calls = [0]
    cls = STRATEGY_CLASS[engine]
    tell = cls.tell

    def counted(self, *args, **kwargs):
        calls[0] += 1
        return tell(self, *args, **kwargs)

    cls.tell = counted
    try:
        times = plan_times("cmaes", mission_config(feature), missions, engine=engine)
    finally:
        cls.tell = tell
    return calls[0] / len(times), float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=2, help="default missions per feature")
    ap.add_argument("--runs", type=int, default=40, help="searches timed for cma's costs")
    args = ap.parse_args()
    with one_blas_thread():
        chol0 = cholesky_s()
        costs = {e: engine_costs(e, args.runs) for e in ENGINES}
        rows = {(e, f): generations_per_plan(e, f, args.missions)
                for e in ENGINES for f in TARGET_UNITS}
        chol1 = cholesky_s()
    unit = (chol0 + chol1) / 2
    for engine, (build, per_gen) in costs.items():
        print(f"{engine}: per generation (ask + tell + stop) {per_gen * 1e3:.3f} ms "
              f"({per_gen / unit:.4f} units); building a strategy {build * 1e3:.2f} ms "
              f"({build / unit:.3f} units)")
    print(f"\nDefault missions ({args.missions} per feature), formulation ours:")
    print("| engine | feature | generations per plan() | engine floor | median plan() | "
          "target | floor / target |")
    print("|---|---|---|---|---|---|---|")
    for (engine, feature), (gens, median_s) in rows.items():
        build, per_gen = costs[engine]
        floor = build + gens * per_gen
        target = TARGET_UNITS[feature]
        print(f"| {engine} | {feature} | {gens:.1f} | {floor * 1e3:.1f} ms "
              f"({floor / unit:.2f} units) | {median_s * 1e3:.1f} ms "
              f"({median_s / unit:.2f} units) | {target} units | {floor / unit / target:.0%} |")
    print(f"\nYardstick: a 1024² Cholesky (one BLAS thread) took {chol0 * 1e3:.0f} ms before "
          f"and {chol1 * 1e3:.0f} ms after; units = ms / {unit * 1e3:.0f}.")


if __name__ == "__main__":
    main()
