"""Head-room of look-ahead: greedy vs MCTS when the planners are told the true ROI.

A search planner can only beat greedy where its reward has structure a multi-step plan can
exploit. This diagnostic runs greedy and MCTS twice on the same missions (common random
numbers): once with the ``ours`` formulation reward, and once with an *oracle* reward that
knows the ground-truth area of interest and pays exactly the reduction of the Unc.
numerator the II integrates (continuous: ``log(1 + tr Σ[ξ_I])``; discrete: the sum of the
Shannon entropies over ``ξ_I``). The oracle is not a planner anyone can deploy; the gap
``mcts − greedy`` under it bounds what look-ahead could add with a better belief of where the
ROI is, and the same gap under ``ours`` is what it adds with the belief we have.

Usage: python benchmarks/headroom_oracle.py [--feature discrete] [--missions 20] [--seed 6]
"""

from __future__ import annotations

import argparse

import numpy as np

from ippbench.aggregate import bootstrap_mean_ci
from ippbench.episode import run_episode
from ippbench.formulations import Formulation, make_formulation
from ippbench.metrics import roi_continuous, roi_discrete
from ippbench.missions.builders import build_mission
from ippbench.missions.sampler import load_mission_config, load_protocol_config
from ippbench.registry import registry
from ippbench.seeding import mission_seed
from ippbench.threads import one_blas_thread

#: (label, planner, params) compared under both rewards.
PLANNERS = (("greedy", "greedy", {}),
            ("mcts (defaults: depth 2, 100 sim.)", "mcts", {}),
            ("mcts depth 3, 300 sim.", "mcts", {"depth": 3, "n_simulations": 300}))


class OracleFormulation(Formulation):
    """Reward = reduction of the Unc. numerator over the TRUE ROI (a diagnostic only)."""

    name = "oracle"

    def __init__(self, spec, roi: np.ndarray, base: Formulation) -> None:
        super().__init__(spec)
        self.roi, self.base = roi, base

    def _numerator(self, belief) -> float:
        if self.spec.feature == "continuous":
            return float(np.log1p(belief.uncertainty("variance")[self.roi].sum()))
        return float(belief.uncertainty("entropy")[self.roi].sum())

    def rewards(self, before, afters: list) -> np.ndarray:
        b = self._numerator(before)
        return np.array([b - self._numerator(a) for a in afters])

    def state(self, belief, position_m, budget_left_s):
        return self.base.state(belief, position_m, budget_left_s)


def run(feature: str, protocol: str, n_missions: int, root_seed: int
        ) -> dict[tuple[str, str], np.ndarray]:
    """II per mission for every (planner label, reward) pair, shape ``(n_missions,)``."""
    mission_cfg, protocol_cfg = load_mission_config(feature), load_protocol_config(protocol)
    out: dict[tuple[str, str], list[float]] = {}
    for i in range(n_missions):
        mission = build_mission(mission_cfg, protocol_cfg, root_seed, i)
        spec = mission.spec
        roi = roi_continuous(mission.truth, spec.f_th) if feature == "continuous" \
            else roi_discrete(mission.truth, spec.interesting_classes)
        key = (root_seed, spec.protocol, spec.feature, i)
        for reward in ("ours", "oracle"):
            ours = make_formulation("ours", spec)
            form = ours if reward == "ours" else OracleFormulation(spec, roi, ours)
            for label, name, params in PLANNERS:
                res = run_episode(mission, registry.make(name, **params), form,
                                  mission_seed(*key, "sensor"), mission_seed(*key, "planner"))
                out.setdefault((label, reward), []).append(float(res.summary["ii"]))
    return {k: np.asarray(v) for k, v in out.items()}


def paired(a: np.ndarray, b: np.ndarray) -> str:
    d = 100 * (a - b)
    lo, hi = bootstrap_mean_ci(d, n_boot=4000)
    return f"{d.mean():+.2f} [{lo:+.2f}, {hi:+.2f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--feature", default="discrete", choices=["continuous", "discrete"])
    ap.add_argument("--protocol", default="static", choices=["static", "varying"])
    ap.add_argument("--missions", type=int, default=20)
    ap.add_argument("--seed", type=int, default=6, help="root seed (not the reference 3-5)")
    args = ap.parse_args()
    with one_blas_thread():
        ii = run(args.feature, args.protocol, args.missions, args.seed)
    print(f"{args.feature} {args.protocol}, root seed {args.seed}, {args.missions} paired "
          f"missions; II x100, paired differences vs greedy with 95 % bootstrap CI")
    print("| planner | reward | II | - greedy (same reward) |")
    print("|---|---|---|---|")
    for reward in ("ours", "oracle"):
        base = ii[("greedy", reward)]
        for label, _, _ in PLANNERS:
            x = ii[(label, reward)]
            diff = "" if label == "greedy" else paired(x, base)
            print(f"| {label} | {reward} | {100 * x.mean():.2f} | {diff} |")


if __name__ == "__main__":
    main()
