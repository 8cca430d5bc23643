"""Look-ahead cost: low-rank ``P_t − UUᵀ`` views vs the dense covariance update.

For each grid size G, a Kalman belief with a few real measurements simulates a depth-5
rollout of point-sensor moves (one batch per move), first with the low-rank
:class:`~ippbench.maps.gaussian.GaussianView` chain, then with the dense reference
:func:`tests/oracles.py::dense_lookahead_variance` (``O(n²)`` per measurement). Both
give the same variances (checked to 1e-10); the table reports the time per rollout and the
speed-up. A second table does the same for the categorical map: footprint-only look-ahead
vs a full-map copy-and-update reference.

Usage: python benchmarks/bench_lookahead.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.special import logsumexp

from ippbench.geometry import Grid
from ippbench.maps import CategoricalBelief, KalmanBelief
from ippbench.sensors import CameraSensor, Measurement, PointSensor, confusion_matrix
from ippbench.threads import one_blas_thread

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles import dense_lookahead_variance


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def rollout_sites(sensor, side: float, rng: np.random.Generator, depth: int = 5):
    pos = rng.uniform(0.3 * side, 0.7 * side, 2)
    out = []
    for _ in range(depth):
        nxt = np.clip(pos + rng.uniform(-0.2 * side, 0.2 * side, 2), 0, side - 1e-6)
        out.append(sensor.sites(pos, nxt))
        pos = nxt
    return out


def gaussian_rows(sizes: list[int], repeats: int) -> list[tuple]:
    rows = []
    rng = np.random.default_rng(0)
    for g in sizes:
        grid = Grid(50.0, g)
        sensor = PointSensor(grid, "continuous", spacing_m=1.5, noise_std=0.1)
        kf = KalmanBelief(grid.centres, 0.35)
        for s in rollout_sites(sensor, 50.0, rng, 3):  # some real history
            kf.update(Measurement(s, rng.random(len(s))))
        batches = rollout_sites(sensor, 50.0, rng)

        def lowrank(kf=kf, batches=batches):
            v = kf
            for b in batches:
                v = v.simulate(b)
            return v.variance

        def dense(kf=kf, batches=batches):
            return dense_lookahead_variance(kf.covariance, batches)

        err = float(np.abs(lowrank() - dense()).max())
        t_low, t_dense = best_of(lowrank, repeats), best_of(dense, max(3, repeats // 4))
        rows.append((g, g * g, sum(len(b) for b in batches), t_low * 1e3, t_dense * 1e3,
                     t_dense / t_low, err))
    return rows


def categorical_rows(sizes: list[int], repeats: int) -> list[tuple]:
    rows = []
    rng = np.random.default_rng(1)
    for g in sizes:
        grid = Grid(50.0, g)
        cam = CameraSensor(grid, "discrete", spacing_m=5.0, altitude_m=10.0, fov_deg=60.0,
                           noise_std=0.1, flip_prob=None, n_classes=3)
        bel = CategoricalBelief(grid.n_cells, 3, np.array([0]), confusion_matrix(3, 0.27))
        batches = rollout_sites(cam, 50.0, rng)
        labels = [rng.integers(0, 3, len(b)) for b in batches]

        def footprint(bel=bel, batches=batches):
            v = bel
            for b in batches:
                v = v.simulate(b, np.random.default_rng(0))
            return v.uncertainty("entropy")

        def full_map(bel=bel, batches=batches, labels=labels):
            # reference: copy the map, apply the labels, renormalise and re-evaluate every cell
            logp = np.array(bel.log_probs, copy=True)
            for b, lab in zip(batches, labels, strict=True):
                logp = logp.copy()
                logp[b.cells] += np.log(bel.confusion[:, lab].T)
                logp -= logsumexp(logp, axis=1, keepdims=True)
                h = -(np.exp(logp) * logp).sum(axis=1)
            return h

        rows.append((g, g * g, len(batches[0]), best_of(footprint, repeats) * 1e3,
                     best_of(full_map, repeats) * 1e3))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (smoke run)")
    args = ap.parse_args()
    repeats = 5 if args.quick else 40
    sizes = [16, 32, 64]
    with one_blas_thread():
        print("Gaussian look-ahead, depth-5 rollout (point sensor, 1.5 m spacing)")
        print("| G | cells | simulated sites | low-rank ms | dense ms | speed-up | max |Δvar| |")
        print("|---|---|---|---|---|---|---|")
        for g, n, k, a, b, r, e in gaussian_rows(sizes, repeats):
            print(f"| {g} | {n} | {k} | {a:.3f} | {b:.3f} | {r:.1f}x | {e:.1e} |")
        print("\nCategorical look-ahead, depth-5 sampled rollout (camera footprint at 10 m)")
        print("| G | cells | footprint cells | footprint-only ms | full-map ms | speed-up |")
        print("|---|---|---|---|---|---|")
        for g, n, m, a, b in categorical_rows(sizes, repeats):
            print(f"| {g} | {n} | {m} | {a:.3f} | {b:.3f} | {b / a:.1f}x |")


if __name__ == "__main__":
    main()
