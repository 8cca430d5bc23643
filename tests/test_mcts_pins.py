"""Pins of MCTS behaviour no other test held: every hyperparameter's check by its exact
message and its closed bounds, and a child created at the search horizon.

The horizon child is built on :mod:`test_science_pins`' tiny 8-move mission and compared
with the mission's own geometry (``MissionSpec.destination`` and the move's flight time).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_science_pins import _planner_at_root, integral_instance  # noqa: F401 (a fixture)

from ippbench.errors import IppbenchError
from ippbench.planners.mcts import MAX_DEPTH
from ippbench.registry import registry

pytestmark = pytest.mark.unit

ABOVE_ONE = math.nextafter(1.0, 2.0)  # the float just past a closed upper bound of 1
BELOW_ZERO = math.nextafter(0.0, -1.0)  # the float just past a closed lower bound of 0


# --- parameters: each refused by its exact message, each closed bound accepted ----------------
@pytest.mark.parametrize(("params", "message"), [
    ({"n_simulations": 0}, "planner.params.n_simulations must be an integer >= 1, got 0"),
    ({"n_simulations": 1.5}, "planner.params.n_simulations must be an integer >= 1, got 1.5"),
    ({"depth": 0}, f"planner.params.depth must be an integer in 1..{MAX_DEPTH}, got 0"),
    ({"depth": MAX_DEPTH + 1},
     f"planner.params.depth must be an integer in 1..{MAX_DEPTH}, got {MAX_DEPTH + 1}"),
    ({"depth": 2.5}, f"planner.params.depth must be an integer in 1..{MAX_DEPTH}, got 2.5"),
    ({"c": -0.1}, "planner.params.c must be a finite number >= 0, got -0.1"),
    ({"c": math.inf}, "planner.params.c must be a finite number >= 0, got inf"),
    ({"gamma": ABOVE_ONE}, f"planner.params.gamma must be in [0.0, 1.0], got {ABOVE_ONE!r}"),
    ({"gamma": BELOW_ZERO},
     f"planner.params.gamma must be in [0.0, 1.0], got {BELOW_ZERO!r}"),
    ({"pw_k": 0.0}, "planner.params.pw_k must be a finite number > 0, got 0.0"),
    ({"pw_k": -1.0}, "planner.params.pw_k must be a finite number > 0, got -1.0"),
    ({"pw_alpha": ABOVE_ONE},
     f"planner.params.pw_alpha must be in [0.0, 1.0], got {ABOVE_ONE!r}"),
    ({"pw_alpha": BELOW_ZERO},
     f"planner.params.pw_alpha must be in [0.0, 1.0], got {BELOW_ZERO!r}"),
    ({"epsilon_expand": ABOVE_ONE},
     f"planner.params.epsilon_expand must be in [0.0, 1.0], got {ABOVE_ONE!r}"),
    ({"epsilon_expand": BELOW_ZERO},
     f"planner.params.epsilon_expand must be in [0.0, 1.0], got {BELOW_ZERO!r}"),
    ({"epsilon_rollout": ABOVE_ONE},
     f"planner.params.epsilon_rollout must be in [0.0, 1.0], got {ABOVE_ONE!r}"),
    ({"epsilon_rollout": BELOW_ZERO},
     f"planner.params.epsilon_rollout must be in [0.0, 1.0], got {BELOW_ZERO!r}"),
    ({"backup": "median"}, "planner.params.backup must be 'mean' or 'max', got 'median'"),
    ({"objective": "reward"},
     "planner.params.objective must be one of rate, integral, got 'reward'"),
    ({"opportunity": -0.5}, "planner.params.opportunity must be a finite number >= 0, got -0.5"),
    # a bool is not a count (True == 1 in Python), nor is a numeric string
    ({"n_simulations": True}, "planner.params.n_simulations must be an integer >= 1, got True"),
    ({"depth": "2"}, "planner.params.depth must be an integer in 1..1000, got '2'"),
])
def test_parameter_errors_name_the_parameter_the_value_and_the_range(params, message):
    with pytest.raises(IppbenchError) as err:
        registry.make("mcts", **params)
    assert str(err.value) == message


@pytest.mark.parametrize("params", [
    # every lower bound at once (c, the discount, α and both ε may be exactly 0)
    {"n_simulations": 1, "depth": 1, "c": 0.0, "gamma": 0.0, "pw_k": 1e-9, "pw_alpha": 0.0,
     "epsilon_expand": 0.0, "epsilon_rollout": 0.0, "objective": "rate", "opportunity": 0.0,
     "backup": "mean"},
    # every upper bound at once (the deepest horizon, γ = α = ε = 1)
    {"depth": MAX_DEPTH, "gamma": 1.0, "pw_alpha": 1.0, "epsilon_expand": 1.0,
     "epsilon_rollout": 1.0, "objective": "integral", "backup": "max"},
])
def test_the_closed_bounds_are_accepted(params):
    planner = registry.make("mcts", **params)
    for name, value in params.items():
        assert getattr(planner.params, name) == value, name


# --- a child at the search horizon ---------------------------------------------------------------
@pytest.mark.parametrize("depth", [1, 2])
def test_a_child_at_the_horizon_holds_its_view_pose_budget_and_edge(integral_instance,  # noqa: F811
                                                                    depth):
    """A child one diagonal from a node one move above the horizon (``depth − 1``) is at the
    horizon: it holds the view it was given (the look-ahead after its path), the lattice
    pose the move reaches, the budget less the move's flight time, the edge's reward and
    its depth, and its parent lists it under the move."""
    ctx, formulation = integral_instance
    spec = ctx.spec
    diag = next(int(a) for a in np.flatnonzero(ctx.valid_mask)
                if abs(spec.actions.moves[a]).sum() == 2)
    mcts = _planner_at_root(ctx, formulation, "integral", depth)
    parent = mcts._node(ctx.belief, np.asarray(ctx.position), ctx.budget_left_s, 1.0)
    parent.depth = depth - 1
    view = ctx.belief.simulate(ctx.sites(diag, ctx.position, 1.0))
    child = mcts._child(parent, diag, view, 0.5)
    assert child.view is view
    np.testing.assert_array_equal(child.position,
                                  np.asarray(ctx.position) + spec.actions.moves[diag])
    # a diagonal of 4·√2 m on the 4 m lattice
    assert spec.lattice.spacing_m * math.sqrt(2) == pytest.approx(
        float(np.hypot(*(spec.lattice.position_m(child.position)
                         - spec.lattice.position_m(ctx.position)))), abs=1e-12)
    assert child.budget_left_s == pytest.approx(
        ctx.budget_left_s - spec.action_costs_s[diag], abs=1e-12)
    assert (child.depth, child.reward, child.n) == (depth, 0.5, 0)
    assert parent.children == {diag: child}
