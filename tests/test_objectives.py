"""Planning objectives (planners/objectives.py) and their use by MCTS."""

from __future__ import annotations

import numpy as np
import pytest

from ippbench.config import ProtocolConfig
from ippbench.conformance import small_mission_config
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.planners.objectives import opportunity_rate, step_values, terminal_value
from ippbench.registry import registry

pytestmark = pytest.mark.unit


def test_step_values_by_hand():
    r, c = np.array([2.0, 3.0]), np.array([4.0, 5.0])
    np.testing.assert_allclose(step_values("rate", r, c, 50.0, 50.0), [0.5, 0.6])
    # held from the middle of the move (b - c/2 = 48 and 47.5 s) over b0 = 50 s
    np.testing.assert_allclose(step_values("integral", r, c, 50.0, 50.0), [1.92, 2.85])


def test_terminal_and_opportunity_by_hand():
    np.testing.assert_allclose(terminal_value("integral", 0.1, np.array([10.0, 20.0]), 50.0),
                               [0.1, 0.4])  # 0.1 * b^2 / 100
    np.testing.assert_allclose(terminal_value("rate", 0.1, np.array([10.0, 20.0]), 50.0), 0.0)
    assert opportunity_rate(0.5, [2.0 / 4.0, 3.0 / 5.0]) == pytest.approx(0.3)  # 0.5 * 0.6
    assert opportunity_rate(0.5, [-1.0 / 4.0]) == 0.0  # never a negative rate


def contexts(feature: str, n: int = 3):
    """A few mid-mission planning contexts of small missions."""
    for index in range(n):
        mission = build_mission(small_mission_config(feature), ProtocolConfig(), 0, index)
        ctx = mission.reset(seed=index)
        for _ in range(2):
            mission.step(int(np.flatnonzero(ctx.valid_mask)[-1]))
            ctx = mission.context()
        yield mission, ctx


@pytest.mark.parametrize(("feature", "opportunity", "expected"),
                         [("continuous", 0.25, 0.25), ("discrete", 0.25, 0.25),
                          ("continuous", None, 0.5), ("discrete", None, 1.0)])
def test_depth_one_mcts_integral_ranks_by_hand_formula(feature, opportunity, expected):
    """At depth 1 every valid move becomes a root child (progressive widening allows
    ceil(4 N^0.75) >= 12 of them within 100 simulations) whose value is exact, so MCTS takes
    the best move of the hand-written one-step integral objective. ``opportunity=None`` is
    the per-feature default: 0.5 continuous, 1.0 discrete."""
    for mission, ctx in contexts(feature):
        form = make_formulation("ours", mission.spec)
        valid = np.flatnonzero(ctx.valid_mask)
        b, c = ctx.budget_left_s, mission.spec.action_costs_s[valid]
        r = np.array([form.reward(ctx.belief, ctx.belief.simulate(ctx.sites(int(a))))
                      for a in valid])
        rho = expected * max((r / c).max(), 0.0)
        by_hand = r * (b - c / 2) / b + rho * (b - c) ** 2 / (2 * b)
        mcts = registry.make("mcts", objective="integral", opportunity=opportunity, depth=1)
        mcts.reset(mission.spec, form, np.random.default_rng(0))
        assert mcts.plan(ctx) == valid[int(np.argmax(by_hand))]


def test_mcts_depth_one_is_greedy_under_the_rate_objective():
    """At depth 1 (exact continuous look-ahead, highest-value decision) MCTS's rate
    objective is exactly greedy's reward per second: same action."""
    for mission, ctx in contexts("continuous", n=4):
        form = make_formulation("ours", mission.spec)
        greedy = registry.make("greedy")
        mcts = registry.make("mcts", objective="rate", depth=1, gamma=1.0)
        for p in (greedy, mcts):
            p.reset(mission.spec, form, np.random.default_rng(0))
        assert mcts.plan(ctx) == greedy.plan(ctx)


def test_bad_objective_is_a_clear_error():
    with pytest.raises(IppbenchError, match="objective must be one of rate, integral"):
        registry.make("mcts", objective="ii")
    with pytest.raises(IppbenchError, match="opportunity"):
        registry.make("mcts", opportunity=-1.0)


def test_opportunity_defaults_per_feature():
    from ippbench.planners.objectives import resolve_opportunity

    assert resolve_opportunity(None, "continuous") == 0.5
    assert resolve_opportunity(None, "discrete") == 1.0
    assert resolve_opportunity(0.3, "discrete") == 0.3
