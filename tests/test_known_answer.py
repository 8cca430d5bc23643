"""Known-answer missions: tiny missions whose optimum brute force can find.

The objective is one MCTS maximises: ``rate``, ``Σ_t r_t / cost_t`` over ``depth`` actions
(γ = 1), or ``integral``, written out in :func:`brute_force`, with ``r_t`` the formulation
reward of the look-ahead step. Brute force enumerates every action sequence; greedy under the
same objective maximises only the first move's term. On a mission where the best first
action needs look-ahead (greedy's choice is not the optimum's first action), MCTS with a
generous simulation budget must find the optimum's first action.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ippbench.config import ProtocolConfig
from ippbench.conformance import small_mission_config
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.registry import registry

pytestmark = pytest.mark.unit

DEPTH = 3


def tiny_mission(feature: str, index: int):
    cfg = small_mission_config(feature, grid_size=10, budget_s=60.0)
    cfg.move_radius_steps = 1.0  # 4 actions: 4^3 = 64 sequences
    return build_mission(cfg, ProtocolConfig(), 0, index)


def brute_force(ctx, formulation, depth: int, objective: str = "rate",
                opportunity: float = 0.25) -> dict[int, float]:
    """Best objective value per first action, over all valid sequences of ``depth``.

    ``rate``: sum of reward per second. ``integral`` (written out here, independently of
    ``ippbench.planners.objectives``): each reward times the budget left at the middle of its move
    over the root budget, plus ``ρ·b_end²/(2·b_root)`` with ``ρ = opportunity ×`` the best
    one-step reward rate at the root.
    """
    spec = ctx.spec
    b0 = ctx.budget_left_s
    root_rates = [formulation.reward(ctx.belief, ctx.belief.simulate(ctx.sites(a)))
                  / spec.action_costs_s[a] for a in np.flatnonzero(ctx.valid_mask)]
    rho = opportunity * max(max(root_rates), 0.0)
    best: dict[int, float] = {}
    for seq in itertools.product(range(spec.n_actions), repeat=depth):
        view, pos, budget, total = ctx.belief, np.asarray(ctx.position), b0, 0.0
        ok = True
        for a in seq:
            if not spec.valid_mask(pos, budget)[a]:
                ok = False
                break
            nxt = view.simulate(ctx.sites(a, pos))
            r, c = formulation.reward(view, nxt), spec.action_costs_s[a]
            total += r / c if objective == "rate" else r * (budget - c / 2) / b0
            view, budget = nxt, budget - c
            pos = spec.destination(pos, a)
        if ok:
            if objective == "integral" and spec.valid_mask(pos, budget).any():
                total += rho * budget ** 2 / (2 * b0)  # budget left that can still be flown
            best[seq[0]] = max(best.get(seq[0], -np.inf), total)
    return best


def trap_instances(feature: str, n_wanted: int = 2, max_tries: int = 40,
                   require_trap: bool = True, objective: str = "rate"):
    """(ctx, formulation, optimum, greedy action) with a clear optimum first action under
    ``objective``; with ``require_trap`` only instances where the same objective's one-step
    (greedy) choice is suboptimal."""
    found = []
    for index in range(max_tries):
        mission = tiny_mission(feature, index)
        ctx = mission.reset(seed=index)
        formulation = make_formulation("ours", mission.spec)
        for a in (0, 1):  # a little history so the belief is not uniform
            if ctx.valid_mask[a]:
                mission.step(a)
                ctx = mission.context()
        best = brute_force(ctx, formulation, DEPTH, objective)
        one_step = brute_force(ctx, formulation, 1, objective)  # greedy under objective
        g = max(one_step, key=one_step.get)
        opt = max(best, key=best.get)
        runner_up = max((v for a, v in best.items() if a != opt), default=-np.inf)
        clear = best[opt] > 1.02 * runner_up  # the optimum beats every other first action
        if clear and (g != opt or not require_trap):
            found.append((ctx, formulation, opt, g))
            if len(found) == n_wanted:
                break
    return found


def check_mcts_finds(instances, objective: str = "rate", backup: str = "max") -> None:
    for ctx, formulation, opt, g in instances:
        mcts = registry.make("mcts", n_simulations=3000, depth=DEPTH, gamma=1.0, c=0.3,
                             pw_k=100.0, epsilon_expand=0.0, epsilon_rollout=0.0,
                             objective=objective,
                             opportunity=0.25, backup=backup)
        mcts.reset(ctx.spec, formulation, np.random.default_rng(0))
        assert mcts.plan(ctx) == opt, f"MCTS missed the optimum {opt} (greedy took {g})"


@pytest.mark.parametrize("backup", ["max", "mean"])
def test_mcts_finds_lookahead_optimum_where_greedy_fails(backup):
    """Continuous KF missions: greedy's myopic choice is a trap, MCTS escapes it (with
    either backup, given a generous simulation budget)."""
    instances = trap_instances("continuous")
    assert instances, "no trap instance among the tiny continuous missions"
    check_mcts_finds(instances, backup=backup)


def test_mcts_integral_objective_finds_its_lookahead_optimum():
    """The same under the information-integral objective (hand-written in brute_force)."""
    instances = trap_instances("continuous", objective="integral")
    assert instances, "no integral-objective trap instance among the tiny continuous missions"
    check_mcts_finds(instances, objective="integral")


def test_mcts_finds_brute_force_optimum_discrete():
    """Discrete maps reward only footprint cells, so traps are rare on tiny missions; MCTS
    (expected observations, as brute force) must still find the depth-3 optimum."""
    instances = trap_instances("discrete", n_wanted=3, require_trap=False)
    assert len(instances) == 3
    check_mcts_finds(instances)


def test_brute_force_depth_one_is_greedy():
    """Sanity check of the oracle: at depth 1 the brute-force optimum is greedy's choice."""
    mission = tiny_mission("continuous", 3)
    ctx = mission.reset(seed=0)
    mission.step(int(np.flatnonzero(ctx.valid_mask)[0]))
    ctx = mission.context()
    formulation = make_formulation("ours", mission.spec)
    best = brute_force(ctx, formulation, 1)
    greedy = registry.make("greedy")
    greedy.reset(mission.spec, formulation, np.random.default_rng(0))
    assert greedy.plan(ctx) == max(best, key=best.get)


def test_cmaes_never_worse_than_its_greedy_initialisation():
    """CMA-ES keeps the greedy path unless it finds a better one (its own objective)."""
    mission = tiny_mission("continuous", 5)
    ctx = mission.reset(seed=5)
    formulation = make_formulation("ours", mission.spec)
    planner = registry.make("cmaes", horizon=3, popsize=6, max_iter=6)
    planner.reset(mission.spec, formulation, np.random.default_rng(1))
    init = planner.greedy_path(ctx)
    a = planner.plan(ctx)
    assert ctx.valid_mask[a]
    assert planner.last_value >= planner.path_value(ctx, init) - 1e-12
