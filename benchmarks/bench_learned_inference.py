"""Inference cost of the learned planners beside the search planners they stand in for.

The paper sells its learned policy as search quality at inference cost: one network forward
pass per step instead of a look-ahead search. This measures, in one process and on the same
missions (the default continuous and discrete missions, every step of each), the median
``plan()`` time of the pure ``rl_ours``, the residual variant ``rl_ours_residual`` (one
belief look-ahead per valid move), the baselines, greedy and MCTS, and the ratio
MCTS / rl_ours measured side by side. BLAS and torch run on one thread, as in a run; a
1024² Cholesky before and after is the machine yardstick (``bench_replanning.py``).

The pure policy's time is split into its two parts: the state encoding
(:func:`ippbench.observations.build_observation`) and the network's forward pass.

Usage: python benchmarks/bench_learned_inference.py [--missions N] [--quick]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_replanning import mission_config, plan_times
from yardstick import cholesky_s

from ippbench.config import ProtocolConfig
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.registry import registry
from ippbench.threads import one_blas_thread

#: planner -> (formulation, feature types it serves)
PLANNERS = {"rl_ours": ("ours", ("continuous", "discrete")),
            "rl_ours_residual": ("ours", ("continuous", "discrete")),
            "rl_base_c": ("prev", ("continuous",)), "rl_base_d": ("prev", ("discrete",)),
            "greedy": ("prev", ("continuous", "discrete")),
            "mcts": ("prev", ("continuous", "discrete"))}


def split_pure_policy(feature: str, n_missions: int, max_steps: int | None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Seconds of rl_ours's state encoding and of its forward pass, at every step."""
    import torch

    from ippbench.observations import build_observation

    enc, fwd = [], []
    for i in range(n_missions):
        mission = build_mission(mission_config(feature), ProtocolConfig(), 0, i)
        ctx = mission.reset(seed=i)
        planner = registry.make("rl_ours")
        form = make_formulation("ours", mission.spec)
        planner.reset(mission.spec, form, np.random.default_rng(i))
        sig = planner._meta["observation_signature"]
        steps = 0
        while not mission.done and (max_steps is None or steps < max_steps):
            t0 = time.perf_counter()
            obs = build_observation(form, ctx.belief, ctx.position, ctx.budget_left_s,
                                    sig["obs_size"], sig["pose_channel"])
            t1 = time.perf_counter()
            with torch.inference_mode():
                planner._policy(torch.from_numpy(obs["grid"][None]),
                                torch.from_numpy(obs["vector"][None]))
            t2 = time.perf_counter()
            enc.append(t1 - t0)
            fwd.append(t2 - t1)
            mission.step(planner.plan(ctx))
            ctx = mission.context()
            steps += 1
    return np.asarray(enc), np.asarray(fwd)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=3, help="missions per planner and feature")
    ap.add_argument("--quick", action="store_true", help="one mission, 3 steps (smoke run)")
    args = ap.parse_args()
    n, steps = (1, 3) if args.quick else (args.missions, None)
    chol0 = cholesky_s()
    medians: dict[tuple[str, str], float] = {}
    with one_blas_thread():
        for name, (form, features) in PLANNERS.items():
            for feature in features:
                medians[name, feature] = float(np.median(
                    plan_times(name, mission_config(feature), n, steps, formulation=form)))
        split = {f: split_pure_policy(f, n, steps) for f in ("continuous", "discrete")}
    chol1 = cholesky_s()
    unit = (chol0 + chol1) / 2

    print(f"Median plan() time, ms, over every step of {n} default mission(s) per feature "
          "(one BLAS / torch thread)")
    print("| planner | formulation | continuous | discrete |")
    print("|---|---|---|---|")
    for name, (form, _) in PLANNERS.items():
        cells = [f"{medians[name, f] * 1e3:.2f}" if (name, f) in medians else "–"
                 for f in ("continuous", "discrete")]
        print(f"| {name} | {form} | {cells[0]} | {cells[1]} |")
    print("\n| ratio, measured side by side | continuous | discrete |")
    print("|---|---|---|")
    for other in ("mcts", "greedy", "rl_ours_residual"):
        cells = [f"{medians[other, f] / medians['rl_ours', f]:.1f}×"
                 for f in ("continuous", "discrete")]
        print(f"| {other} / rl_ours | {cells[0]} | {cells[1]} |")
    print("\nrl_ours per step, median ms: state encoding + forward pass")
    for f, (enc, fwd) in split.items():
        print(f"- {f}: {np.median(enc) * 1e3:.2f} + {np.median(fwd) * 1e3:.2f}")
    print(f"\nYardstick: a 1024² Cholesky took {chol0 * 1e3:.0f} ms before and "
          f"{chol1 * 1e3:.0f} ms after; rl_ours's median plan() is "
          + ", ".join(f"{medians['rl_ours', f] / unit:.3f} ({f})"
                      for f in ("continuous", "discrete")) + " Cholesky units.")


if __name__ == "__main__":
    main()
