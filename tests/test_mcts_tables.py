"""MCTS's memoised pieces against what they replace, and its UCT choice worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ippbench.conformance import small_mission
from ippbench.formulations import make_formulation
from ippbench.planner import one_step_rewards
from ippbench.planners.mcts import Node, uct_choice
from ippbench.registry import registry

pytestmark = pytest.mark.unit


def test_uct_choice_by_hand():
    # Q = (1, 3, 2), N = (1, 4, 2), parent 7 visits, c = 0.5: Q̃ = (0, 1, 0.5) and
    # ln 7 = 1.9459, so U = (0 + 0.5·1.3950, 1 + 0.5·0.6975, 0.5 + 0.5·0.9864)
    # = (0.6975, 1.3487, 0.9932): the second child
    assert uct_choice([1.0, 3.0, 2.0], [1, 4, 2], 7, 0.5) == 1
    # c = 2 favours the once-visited child: (2.790, 2.395, 2.473)
    assert uct_choice([1.0, 3.0, 2.0], [1, 4, 2], 7, 2.0) == 0
    # equal values: Q̃ is all zero, the least visited wins; a full tie goes to the first
    assert uct_choice([5.0, 5.0], [3, 2], 5, 1.0) == 1
    assert uct_choice([5.0, 5.0], [2, 2], 5, 1.0) == 0
    # a parent with no visits yet: ln max(N, 1) = 0 leaves Q̃ alone
    assert uct_choice([0.0, 1.0], [1, 1], 0, 3.0) == 1


def test_uct_choice_matches_the_formula_on_random_children():
    rng = np.random.default_rng(0)
    for _ in range(200):
        k = int(rng.integers(2, 9))
        q, n = rng.normal(size=k), rng.integers(1, 20, size=k)
        parent, c = int(n.sum()), float(rng.uniform(0, 3))
        span = q.max() - q.min()
        u = [(qi - q.min()) / span + c * math.sqrt(math.log(parent) / ni)
             for qi, ni in zip(q, n, strict=True)]
        assert uct_choice(q.tolist(), n.tolist(), parent, c) == int(np.argmax(u))


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_memoised_valid_moves_and_one_step_rewards_equal_the_mission_s(feature):
    mission = small_mission(feature, budget_s=60.0)
    ctx = mission.reset(seed=0)
    planner = registry.make("mcts")
    planner.reset(mission.spec, make_formulation("ours", mission.spec), np.random.default_rng(0))
    spec = mission.spec
    costs = sorted(set(spec.action_costs_s.tolist()))
    budgets = [0.0, costs[0] - 1e-6, costs[0], costs[0] + 1e-12, costs[-1], 100.0]
    for i in range(spec.lattice.n):
        for j in range(spec.lattice.n):
            pos = np.array([i, j])
            for b in budgets:
                np.testing.assert_array_equal(planner._valid(pos, b),
                                              np.flatnonzero(spec.valid_mask(pos, b)))
            valid = planner._valid(pos, 100.0)
            node = Node(ctx.belief, pos, 100.0, valid)
            for _ in range(2):  # the second call reads the memoised batch
                np.testing.assert_array_equal(planner._one_step_rewards(ctx, node),
                                              one_step_rewards(ctx, planner.formulation, valid,
                                                               ctx.belief, pos))
