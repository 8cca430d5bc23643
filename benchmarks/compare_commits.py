"""Median ``plan()`` time of the search planners at two or more commits, side by side.

Each commit is a Python interpreter with that commit installed (a clone and its own venv).
For every planner setting and feature the commits run the same missions (root seed 0,
formulation ``prev`` unless ``--formulation ours``, one BLAS thread) in alternating rounds,
so machine load drifts over all of them alike; the table gives each commit's median over
the rounds, its ratio to the first commit, and whether every commit flew the same actions
(a speed change must not change results). A 1024² Cholesky timed before and after gives
the yardstick for Cholesky units.

Usage::

    python benchmarks/compare_commits.py --missions 2 --rounds 2 \\
        old=/path/to/clone-old/.venv/bin/python new=.venv/bin/python

The worker imports ``build_mission`` from ``ippbench.missions.builders``, or from the
top-level ``missions`` package of commits before it moved under ``ippbench``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from yardstick import cholesky_s_in_worker

#: (planner, params) rows of the table: the defaults, MCTS at 25 simulations (its cost that
#: does not grow with the search) and the reference MCTS settings.
SETTINGS = [("cmaes", {}), ("mcts", {}), ("mcts", {"n_simulations": 25}), ("greedy", {}),
            ("mcts", {"depth": 5, "gamma": 0.95, "epsilon_rollout": 0.5, "objective": "rate",
                      "backup": "mean"})]  # the last: conf/planner/mcts_reference.yaml

WORKER = '''
import json, sys, time
import numpy as np
from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig
from ippbench.formulations import make_formulation
try:
    from ippbench.missions.builders import build_mission
except ImportError:  # commits before the missions package moved under ippbench
    from missions.builders import build_mission
from ippbench.registry import registry
try:
    from ippbench.threads import one_blas_thread
except ImportError:  # older commits: the worker's environment pins BLAS to one thread
    from contextlib import nullcontext as one_blas_thread

name, feature, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
params, formulation = json.loads(sys.argv[4]), sys.argv[5]
cfg = MissionConfig(grid_size=32) if feature == "continuous" else MissionConfig(
    name="discrete", feature="discrete", map="categorical", grid_size=32,
    sensor=SensorConfig(kind="camera"))
acts, times = [], []
with one_blas_thread():
    for i in range(n):
        m = build_mission(cfg, ProtocolConfig(), 0, i)
        ctx = m.reset(seed=i)
        p = registry.make(name, **params)
        p.reset(m.spec, make_formulation(formulation, m.spec), np.random.default_rng(i))
        while not m.done:
            t0 = time.perf_counter()
            a = p.plan(ctx)
            times.append(time.perf_counter() - t0)
            acts.append(int(a))
            m.step(a)
            ctx = m.context()
print(json.dumps({"times": times, "acts": acts}))
'''


#: The workers' environment: one BLAS / OpenMP thread, for commits without
#: ``ippbench.threads`` as for those with it.
ONE_THREAD_ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                  "MKL_NUM_THREADS": "1"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("commits", nargs="+", help="LABEL=PYTHON: an interpreter per commit")
    ap.add_argument("--missions", type=int, default=2, help="missions per feature")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds")
    ap.add_argument("--planners", default=",".join(dict.fromkeys(n for n, _ in SETTINGS)),
                    help="comma list of the planners to measure (default: all)")
    ap.add_argument("--formulation", default="prev", choices=("prev", "ours"),
                    help="the planners' formulation (default: prev)")
    ap.add_argument("--features", default="continuous,discrete",
                    help="comma list of the mission features to run (default: both)")
    ap.add_argument("--defaults-only", action="store_true",
                    help="only the planners' default settings (skip the other rows)")
    args = ap.parse_args()
    features = args.features.split(",")
    if not features or set(features) - {"continuous", "discrete"}:
        ap.error(f"--features: {args.features!r}; choose from continuous, discrete")
    wanted = args.planners.split(",")
    unknown = sorted(set(wanted) - {n for n, _ in SETTINGS})
    if unknown:
        ap.error(f"--planners: unknown {', '.join(unknown)}; choose from "
                 f"{', '.join(dict.fromkeys(n for n, _ in SETTINGS))}")
    commits = [c.split("=", 1) for c in args.commits]
    chol = [cholesky_ms()]
    with tempfile.TemporaryDirectory() as tmp:  # run outside any checkout (no shadowing)
        worker = Path(tmp) / "worker.py"
        worker.write_text(WORKER)
        print("| planner | feature | " + " | ".join(label for label, _ in commits)
              + " | same actions |")
        print("|---|---|" + "---|" * len(commits) + "---|")
        for name, params in (s for s in SETTINGS if s[0] in wanted
                             and not (args.defaults_only and s[1])):
            for feature in features:
                med = {label: [] for label, _ in commits}
                acts = {}
                for _ in range(args.rounds):
                    for label, python in commits:
                        out = subprocess.run([python, str(worker), name, feature,
                                              str(args.missions), json.dumps(params),
                                              args.formulation],
                                             capture_output=True, text=True, check=True,
                                             cwd=tmp, env=ONE_THREAD_ENV)
                        d = json.loads(out.stdout)
                        med[label].append(float(np.median(d["times"])) * 1e3)
                        acts[label] = d["acts"]
                base = float(np.median(med[commits[0][0]]))
                cells = []
                for label, _ in commits:
                    m = float(np.median(med[label]))
                    cells.append(f"{m:.1f} ms" + ("" if label == commits[0][0]
                                                  else f" ({base / m:.2f}x)"))
                same = len({tuple(a) for a in acts.values()}) == 1
                setting = name + (f" {params}" if params else "")
                print(f"| {setting} | {feature} | " + " | ".join(cells)
                      + f" | {'yes' if same else 'NO'} |")
                sys.stdout.flush()
    chol.append(cholesky_ms())
    print(f"\nYardstick: a 1024² Cholesky (one BLAS thread) took {chol[0]:.0f} ms before and "
          f"{chol[1]:.0f} ms after; divide the times by their mean for Cholesky units.")


def cholesky_ms(repeats: int = 5) -> float:
    """Median milliseconds of the yardstick (``yardstick.py``: a 1024² lower Cholesky) on one
    BLAS thread, in a worker like the timed ones."""
    return 1e3 * cholesky_s_in_worker(sys.executable, ONE_THREAD_ENV, repeats)


if __name__ == "__main__":
    main()
