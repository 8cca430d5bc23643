"""MCTS ``plan`` and its batched one-step rewards, pinned by hand on tiny missions.

What a user relies on from ``MCTSPlanner.plan``: the only valid move is returned without a
search (and without a draw from the planner's stream); otherwise the move with the best
root value, each root child's value under ``integral`` being its step value plus the
terminal ``ρ b² / (2 b₀)`` with ``ρ`` from the configured ``opportunity``; children tied at
the top go to greedy's tie-break (most uncertainty removed per second). And from
``_one_step_rewards``: each valid move's reward, recomputed with ``simulate`` and
``reward``, at every pose and carry (its memo of site batches never mixes two of them).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_science_pins import _look, _tiny_mission_with_history

from ippbench.planners.mcts import Node
from ippbench.registry import registry


@pytest.fixture(scope="module")
def instance():
    """A 10×10 continuous mission with 8 moves (4 straight of 4 m, 4 diagonals) and a point
    sensor of 2 m spacing, after a little history (test_science_pins' integral instance)."""
    return _tiny_mission_with_history(move_radius_steps=1.5, index=18)


def _only(ctx, actions):
    """``ctx`` with only ``actions`` valid."""
    mask = np.zeros_like(ctx.valid_mask)
    mask[list(actions)] = True
    assert ctx.valid_mask[mask].all()
    return dataclasses.replace(ctx, valid_mask=mask)


def _planner(ctx, formulation, seed: int = 0, **params):
    mcts = registry.make("mcts", **params)
    mcts.reset(ctx.spec, formulation, np.random.default_rng(seed))
    return mcts


def _recording_roots(mcts):
    """Patch ``mcts._simulate`` to record the root every simulation starts from."""
    roots, simulate = [], mcts._simulate

    def spy(ctx, root):
        roots.append(root)
        simulate(ctx, root)

    mcts._simulate = spy
    return roots


# --- one valid move, two valid moves -------------------------------------------------------
def test_one_valid_move_is_returned_without_a_search(instance):
    ctx, formulation = instance
    for a in np.flatnonzero(ctx.valid_mask)[[0, -1]]:
        mcts = _planner(ctx, formulation, n_simulations=20)
        roots = _recording_roots(mcts)
        before = mcts.rng.bit_generator.state
        assert mcts.plan(_only(ctx, [a])) == a
        assert roots == [] and mcts.rng.bit_generator.state == before  # no search, no draw


def test_two_valid_moves_are_searched_and_the_better_one_chosen(instance):
    """Depth 1, ``rate``, max backup: each root child's value is its reward rate ``r / c``
    (``_look`` by hand); of two valid moves the better is the higher index, so a planner that
    returned the first valid move without searching would be wrong. The search draws from
    the planner's own stream, never numpy's global one."""
    ctx, formulation = instance
    b0 = ctx.budget_left_s
    look = _look(ctx, formulation, ctx.belief, np.asarray(ctx.position), ctx.carry_m, b0, b0)
    pair = next((a, b) for a in sorted(look) for b in sorted(look)
                if a < b and look[b][2] > 1.05 * look[a][2])
    mcts = _planner(ctx, formulation, depth=1, n_simulations=6, pw_k=100.0, objective="rate",
                    backup="max")
    roots = _recording_roots(mcts)
    # numpy's legacy global state is what a user's own np.random calls draw from
    before, glob = mcts.rng.bit_generator.state, np.random.get_state()  # noqa: NPY002
    assert mcts.plan(_only(ctx, pair)) == pair[1]
    assert mcts.rng.bit_generator.state != before  # the expansions drew from it
    after = np.random.get_state()  # noqa: NPY002
    assert after[0] == glob[0] and np.array_equal(after[1], glob[1]) and after[2:] == glob[2:]
    root = roots[0]
    assert len(roots) == 6 and all(r is root for r in roots) and root.n == 6
    assert sorted(root.children) == list(pair)
    for a in pair:
        assert root.children[a].best == pytest.approx(look[a][2], rel=1e-9)


# --- the integral objective's terminal value: ρ from the configured opportunity ----------
@pytest.mark.parametrize("opportunity, rho_factor", [(0.0, 0.0), (3.0, 3.0), (None, 0.5)])
def test_root_values_under_integral_carry_the_opportunity(instance, opportunity, rho_factor):
    """Depth 1, ``integral``: every root child is at the horizon, so its value is
    ``r (b₀ − c/2) / b₀ + ρ (b₀ − c)² / (2 b₀)`` with ``ρ = opportunity × max(r / c)``
    over the root's moves (``None``: the continuous default 0.5), and the chosen move is
    the best of those values."""
    ctx, formulation = instance
    spec, b0 = ctx.spec, ctx.budget_left_s
    look = _look(ctx, formulation, ctx.belief, np.asarray(ctx.position), ctx.carry_m, b0, b0)
    rho = rho_factor * max(max(x[2] for x in look.values()), 0.0)
    want = {}
    for a, (_, value, _) in look.items():
        left = b0 - spec.action_costs_s[a]
        assert spec.valid_mask(spec.destination(ctx.position, a), left).any()
        want[a] = value + rho * left ** 2 / (2 * b0)
    mcts = _planner(ctx, formulation, depth=1, n_simulations=2 * len(look), pw_k=100.0,
                    objective="integral", opportunity=opportunity, backup="max")
    roots = _recording_roots(mcts)
    chosen = mcts.plan(ctx)
    root = roots[0]
    assert root.n == 2 * len(look) and sorted(root.children) == sorted(look)
    for a, kid in root.children.items():
        assert kid.best == pytest.approx(want[a], rel=1e-9), a
    assert chosen == max(want, key=want.get)


def test_the_opportunity_changes_the_choice(instance):
    """The instance separates: the terminal value favours the short moves, so the choice
    with ``opportunity = 3`` differs from the myopic one (``opportunity = 0``)."""
    ctx, formulation = instance
    picks = {o: _planner(ctx, formulation, depth=1, n_simulations=16, pw_k=100.0,
                         objective="integral", opportunity=o, backup="max").plan(ctx)
             for o in (0.0, 3.0)}
    assert picks[0.0] != picks[3.0], picks


# --- ties at the root go to greedy's tie-break ------------------------------------------
class _NoSignal:
    """A formulation that rewards nothing (every reward 0), with the wrapped one's
    uncertainty measure (what the tie-break reads)."""

    def __init__(self, inner):
        self._inner = inner

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def reward(self, before, after):
        return 0.0 * self._inner.reward(before, after)

    def rewards(self, before, afters):
        return 0.0 * np.asarray(self._inner.rewards(before, afters), float)

    def pair_rewards(self, before, after):
        return 0.0 * np.asarray(self._inner.pair_rewards(before, after), float)


def _gain_per_second(ctx, formulation, a) -> float:
    """Uncertainty one move removes from the whole (observable) map, per second."""
    measure, _ = formulation.reward_terms(ctx.belief)
    after = ctx.belief.simulate(ctx.sites(a))
    gain = ctx.belief.uncertainty(measure) - after.uncertainty(measure)
    observable = getattr(ctx.spec, "observable", None)
    if observable is not None:
        gain = gain * observable
    return float(gain.sum()) / float(ctx.spec.action_costs_s[a])


@pytest.mark.parametrize("objective", ["integral", "rate"])
def test_tied_root_children_go_to_the_most_uncertainty_removed(instance, objective):
    """No signal: every root child's value is 0 with equal visits, so ``plan`` picks the
    move that removes the most uncertainty per second, by hand; with two valid moves and
    with all of them."""
    ctx, inner = instance
    formulation = _NoSignal(inner)
    valid = np.flatnonzero(ctx.valid_mask)
    gains = {int(a): _gain_per_second(ctx, inner, a) for a in valid}
    best = max(gains, key=gains.get)
    assert best != valid[0] and gains[best] > 1.01 * sorted(gains.values())[-2]
    low = next(a for a in valid if a < best and gains[a] < gains[best] / 1.01)
    for moves in ([low, best], valid):
        mcts = _planner(ctx, formulation, depth=2, n_simulations=2 * len(moves), pw_k=100.0,
                        objective=objective, backup="max")
        roots = _recording_roots(mcts)
        assert mcts.plan(_only(ctx, moves)) == best, moves
        kids = roots[0].children.values()
        assert len(kids) == len(moves) and {k.best for k in kids} == {0.0}
        assert {k.n for k in kids} == {2}


# --- _one_step_rewards: every pose and carry its own -----------------------------------------
def test_one_step_rewards_at_each_pose_and_carry_by_hand(instance):
    """Poses sharing a row or a column and carries 0, 0.3 and 1.7 m (a sample every 2 m:
    different sample points along each move) at one planner, in turn: each call returns
    every valid move's ``reward(belief, belief.simulate(sites))`` from that pose and carry,
    the repeated first call too (read from the memo)."""
    ctx, formulation = instance
    mcts = _planner(ctx, formulation)
    calls = [((1, 2), 0.0), ((2, 2), 0.0), ((2, 1), 0.0), ((2, 2), 0.3), ((2, 2), 1.7),
             ((1, 2), 0.0)]  # the 3×3 interior of the 5×5 lattice: all 8 moves valid
    seen = []
    for pos, carry in calls:
        pos = np.array(pos)
        node = Node(ctx.belief, pos, 100.0, mcts._valid(pos, 100.0), carry_m=carry)
        assert len(node.valid) == 8  # one valid set: only pose and carry tell the calls apart
        want = [formulation.reward(ctx.belief, ctx.belief.simulate(ctx.sites(a, pos, carry)))
                for a in node.valid]
        got = mcts._one_step_rewards(ctx, node)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-15)
        seen.append(tuple(np.round(want, 12)))
    assert len(set(seen)) == 5  # the five distinct poses and carries differ


def test_depth_two_builds_its_childrens_batches_together(instance, monkeypatch):
    """At depth 2 the root's children are one move above the horizon; ``plan`` builds all
    their one-step batches in one ``one_step_batches`` call, keyed as ``_child`` would look
    them up, so the search builds none one child at a time; and its choice is the one the
    same search makes when it builds each batch on demand."""
    import ippbench.planners.mcts as mcts_module

    ctx, formulation = instance
    one_by_one = []
    build = mcts_module.one_step_batch

    def counting(*args, **kwargs):
        one_by_one.append(args[2])
        return build(*args, **kwargs)

    monkeypatch.setattr(mcts_module, "one_step_batch", counting)
    mcts = _planner(ctx, formulation, seed=4)
    chosen = mcts.plan(ctx)
    assert one_by_one == []
    assert len(mcts._batches) == len(np.flatnonzero(ctx.valid_mask))

    on_demand = _planner(ctx, formulation, seed=4)
    monkeypatch.setattr(on_demand, "_prefetch_one_step", lambda ctx, node: None)
    assert on_demand.plan(ctx) == chosen
    assert len(one_by_one) == len(mcts._batches)
