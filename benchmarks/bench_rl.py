"""Learned-planner throughput: env steps/s (single and vectorised) and plan() latency.

Tables:

1. ``IPPEnv`` steps/s per training distribution (masked random actions, resets included).
   The filter's side-by-side against the dense textbook update is in
   ``benchmarks/bench_protocol.py``.
2. SB3 ``DummyVecEnv`` steps/s for ``n_envs`` in {1, 4, 8} (plus the ``action_masks`` call
   MaskablePPO makes every step).
3. Median / p90 wall time of ``plan()`` per RL planner over 200 calls on 32×32 missions
   (the shipped checkpoint, or an untrained stand-in of the same architecture if none),
   including building the observation; torch pinned to one thread.
4. With ``--train``: end-to-end MaskablePPO steps/s of a short run with the default
   network (no evaluation).

Usage: python benchmarks/bench_rl.py [--quick] [--train]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from ippbench.formulations import make_formulation
from ippbench.planners.ppo.train import (
    TRAINING_DISTRIBUTIONS,
    TrainConfig,
    make_env,
    make_vec_env,
    training_sampler,
)
from ippbench.threads import one_blas_thread


def env_rate(env, n: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for _ in range(n):
        a = int(rng.choice(np.flatnonzero(env.action_masks())))
        _, _, term, _, _ = env.step(a)
        if term:
            env.reset()
    return n / (time.perf_counter() - t0)


def vec_rate(vec, n: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    vec.seed(seed)
    vec.reset()
    steps = 0
    t0 = time.perf_counter()
    while steps < n:
        masks = np.stack(vec.env_method("action_masks"))
        acts = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        vec.step(acts)
        steps += vec.num_envs
    return steps / (time.perf_counter() - t0)


def plan_times(name: str, n_calls: int, tmp: Path) -> tuple[float, float, str]:
    from ippbench.planners.rl import shipped_checkpoint
    from ippbench.registry import registry

    path, source = shipped_checkpoint(name), "shipped"
    if not path.is_file():
        path, source = stand_in_checkpoint(name, tmp), "untrained stand-in"
    form = TRAINING_DISTRIBUTIONS[name][0]
    sampler = training_sampler(name, 123)
    planner = registry.make(name, checkpoint=str(path))
    times: list[float] = []
    i = 0
    while len(times) < n_calls:
        mission = sampler(i)
        i += 1
        ctx = mission.reset(seed=i)
        planner.reset(mission.spec, make_formulation(form, mission.spec),
                      np.random.default_rng(i))
        while not mission.done and len(times) < n_calls:
            t0 = time.perf_counter()
            a = planner.plan(ctx)
            times.append(time.perf_counter() - t0)
            mission.step(a)
            ctx = mission.context()
    t = np.array(times) * 1e3
    return float(np.median(t)), float(np.percentile(t, 90)), source


def stand_in_checkpoint(name: str, tmp: Path) -> Path:
    import torch

    from ippbench.observations import observation_signature
    from ippbench.planners.ppo.checkpoint import save_checkpoint
    from ippbench.planners.ppo.network import PolicyNet, network_config

    cfg = TrainConfig(planner=name)
    form, _, features = TRAINING_DISTRIBUTIONS[name]
    spec = training_sampler(name, 0)(0).spec
    sig = observation_signature(spec, form, cfg.obs_size, cfg.pose_channel)
    net = network_config(len(sig["channels"]), cfg.obs_size, sig["vector_dim"],
                         sig["n_actions"], cfg.cnn_channels, cfg.cnn_features,
                         cfg.vector_features, cfg.head_units, cfg.activation)
    torch.manual_seed(0)
    return save_checkpoint(tmp / f"{name}.pt", planner=name, feature_types=features,
                           observation_signature=sig, network=net,
                           state_dict=PolicyNet(net).state_dict())


def train_rate(name: str, steps: int, tmp: Path) -> float:
    from ippbench.planners.ppo.train import train

    cfg = TrainConfig(planner=name, total_timesteps=steps, eval_every_steps=10 * steps,
                      n_eval_missions=0, progress=False, out_dir=str(tmp / f"train-{name}"))
    t0 = time.perf_counter()
    train(cfg)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run with few steps")
    ap.add_argument("--train", action="store_true", help="also time end-to-end PPO")
    args = ap.parse_args()
    n_env = 200 if args.quick else 2000
    n_calls = 50 if args.quick else 200

    with one_blas_thread(), tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        print("1. IPPEnv steps/s (masked random actions, resets included)")
        print(f"{'planner':<10} {'missions':<44} {'steps/s':>9}")
        for name, (form, pairs, _) in TRAINING_DISTRIBUTIONS.items():
            rate = env_rate(make_env(TrainConfig(planner=name)), n_env)
            label = "+".join(f"{m}/{p}" for m, p in pairs) + f" ({form})"
            print(f"{name:<10} {label:<44} {rate:9.0f}")

        print("\n2. DummyVecEnv steps/s (with action_masks every step)")
        print(f"{'planner':<10} " + " ".join(f"{f'n_envs={n}':>10}" for n in (1, 4, 8)))
        for name in TRAINING_DISTRIBUTIONS:
            cfg = TrainConfig(planner=name)
            rates = [vec_rate(make_vec_env(cfg, n), n_env) for n in (1, 4, 8)]
            print(f"{name:<10} " + " ".join(f"{r:10.0f}" for r in rates))

        print(f"\n3. plan() wall time over {n_calls} calls (32x32 missions, 1 torch thread)")
        print(f"{'planner':<10} {'median ms':>10} {'p90 ms':>8}  checkpoint")
        for name in TRAINING_DISTRIBUTIONS:
            med, p90, source = plan_times(name, n_calls, tmp)
            print(f"{name:<10} {med:10.2f} {p90:8.2f}  {source}")

        if args.train:
            steps = 2048 if args.quick else 8192
            print(f"\n4. MaskablePPO end to end, {steps} steps, default network, no eval")
            for name in TRAINING_DISTRIBUTIONS:
                print(f"{name:<10} {train_rate(name, steps, tmp):8.0f} steps/s")


if __name__ == "__main__":
    main()
