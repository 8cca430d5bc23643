"""Science worked out from first principles: the behaviours small realistic bugs changed
without failing a test (the II of a point-sensor episode, UCT selection, MCTS's discount,
prev-C's defaults and approximate ROI, the categorical Bayes update with an asymmetric
confusion matrix, coverage lanes of a point sensor).

Every expected number is computed here by hand-written code or written out in a comment,
never taken from the function under test.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import itertools
import math
from dataclasses import fields

import numpy as np
import pytest
import yaml

from ippbench.config import FormulationConfig, ProtocolConfig
from ippbench.conformance import small_mission, small_mission_config
from ippbench.episode import run_episode
from ippbench.formulations import PrevFormulation, make_formulation
from ippbench.maps.categorical import CategoricalBelief
from ippbench.missions.builders import build_mission
from ippbench.planners.coverage import CoveragePlanner, footprint_lane_steps, lane_waypoints
from ippbench.planners.mcts import Node, uct_choice
from ippbench.registry import registry
from ippbench.sensors import Measurement, Sites

pytestmark = pytest.mark.unit


# --- the II of a point-sensor (continuous) episode --------------------------------------------
def _ii_linear_by_hand(t: list[float], u: list[float], budget_s: float) -> float:
    """``1 − (1/B) ∫_0^B Unc`` of the curve through ``(t_i, u_i)``, linear between records
    and held at the last one, sampled every second to ``B`` and summed by the trapezoid rule
    (the grid :func:`ippbench.metrics.information_integral` documents), written with loops."""
    def at(b: float) -> float:
        if b >= t[-1]:
            return u[-1]
        for i in range(len(t) - 1):
            if t[i] <= b <= t[i + 1]:
                if t[i + 1] == t[i]:
                    return u[i + 1]
                return u[i] + (u[i + 1] - u[i]) * (b - t[i]) / (t[i + 1] - t[i])
        raise AssertionError(b)

    grid = [min(float(k), budget_s) for k in range(math.ceil(budget_s) + 1)]
    area = sum(0.5 * (at(a) + at(b)) * (b - a) for a, b in itertools.pairwise(grid))
    return 1.0 - area / budget_s


@pytest.fixture(scope="module")
def point_episode():
    mission = small_mission("continuous", index=1, seed=3, budget_s=30.0)
    assert mission.spec.sensor.kind == "point"
    res = run_episode(mission, registry.make("greedy"), make_formulation("ours", mission.spec),
                      sensor_seed=5, planner_seed=6)
    return mission, res


def test_point_sensor_ii_is_the_integral_over_budget_used(point_episode):
    """The continuous II integrates Unc. over the budget used (interpolated between step
    rows), not over the step index."""
    mission, res = point_episode
    b = mission.spec.budget_s
    t = [r["budget_used_s"] for r in res.steps]
    u = [r["unc"] for r in res.steps]
    assert t[0] == 0.0 and u[0] == 1.0 and len(t) >= 5
    # the steps are not one second each: budget used and step index are different axes
    assert all(abs(ti - i) > 0.5 for i, ti in enumerate(t) if i > 0)
    ii = res.summary["ii"]
    assert ii == pytest.approx(_ii_linear_by_hand(t, u, b), abs=1e-12)
    # the same curve against the step index (1 s per step) scores a clearly different II
    by_index = _ii_linear_by_hand([float(r["step"]) for r in res.steps], u, b)
    assert abs(by_index - ii) > 0.05
    # and holding each step's Unc. (the camera rule) is another number again
    held = 1.0 - sum(u[i] * ((t[i + 1] if i + 1 < len(t) else b) - t[i])
                     for i in range(len(t))) / b
    assert abs(held - ii) > 1e-3


# --- MCTS: the UCT selection rule -------------------------------------------------------------
def test_uct_choice_by_hand_pins():
    # Q = (0, 5, 10) normalises to Q̃ = (0, 0.5, 1); visits (1, 4, 10), parent 15, c = 1:
    # ln 15 = 2.70805; bonuses sqrt(2.70805 / n) = 1.64562, 0.82281, 0.52039;
    # scores 1.64562, 1.32281, 1.52039: the rarely visited child wins.
    q, n = np.array([0.0, 5.0, 10.0]), np.array([1.0, 4.0, 10.0])
    assert uct_choice(q, n, 15, 1.0) == 0
    # c = 0.5: bonuses 0.82281, 0.41141, 0.26020; scores 0.82281, 0.91141, 1.26020
    assert uct_choice(q, n, 15, 0.5) == 2
    # c = 0.9: scores 1.48106, 1.24053, 1.46835: child 0, barely
    assert uct_choice(q, n, 15, 0.9) == 0
    # c = 0.3 with (1, 1, 10) visits: 0.49369, 0.99369, 1.15612
    assert uct_choice(q, np.array([1.0, 1.0, 10.0]), 15, 0.3) == 2
    # c = 0: pure exploitation; an unvisited child (N = 0) gets an unbounded bonus when c > 0
    assert uct_choice(q, n, 15, 0.0) == 2
    assert uct_choice(q, np.array([3.0, 0.0, 10.0]), 13, 0.1) == 1
    # equal values: Q̃ = 0 everywhere and the bonus alone decides; ties go to the first
    assert uct_choice(np.array([2.0, 2.0]), np.array([5.0, 2.0]), 7, 1.0) == 1
    assert uct_choice(np.array([2.0, 2.0]), np.array([3.0, 3.0]), 6, 1.0) == 0
    # the scale of Q does not matter (min–max normalised), only its order
    assert uct_choice(1e-6 * q, n, 15, 0.5) == uct_choice(1e6 * q, n, 15, 0.5) == 2
    # a parent with 1 visit: ln 1 = 0, no bonus, best value
    assert uct_choice(q, n, 1, 5.0) == 2


def test_mcts_select_on_a_hand_made_node():
    """MCTSPlanner._select reads each child's value under the configured backup."""
    spec = small_mission("continuous").spec

    def child(n: int, w: float, best: float) -> Node:
        return Node(None, np.zeros(2), 0.0, np.array([], int), n=n, w=w, best=best)

    # mean values (w / n): 1.0, 2.0, 0.5; best returns: 4.0, 2.5, 1.0
    root = Node(None, np.zeros(2), 0.0, np.array([0, 1, 2]), n=12)
    root.children = {0: child(2, 2.0, 4.0), 1: child(8, 16.0, 2.5), 2: child(2, 1.0, 1.0)}
    for backup, c, want in [
        # mean: Q̃ = (1/3, 1, 0); ln 12 = 2.48491; bonuses sqrt(2.48491/n) = 1.11466,
        # 0.55733, 1.11466; c = 0.1: 0.44480, 1.05573, 0.11147 -> child 1
        ("mean", 0.1, 1),
        # c = 1: 1.44799, 1.55733, 1.11466 -> child 1
        ("mean", 1.0, 1),
        # c = 2: 2.56265, 2.11466, 2.22932 -> child 0
        ("mean", 2.0, 0),
        # max: Q̃ = (1, 0.5, 0); c = 0.1: 1.11147, 0.55573, 0.11147 -> child 0
        ("max", 0.1, 0),
        # c = 2: 3.22932, 1.61466, 2.22932 -> child 0
        ("max", 2.0, 0),
    ]:
        mcts = registry.make("mcts", backup=backup, c=c)
        mcts.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
        assert mcts._select(root) is root.children[want], (backup, c)


# --- MCTS: a discounted known-answer mission --------------------------------------------------
DEPTH = 2
GAMMA = 0.75


def _step_rates(ctx, formulation) -> list[tuple[int, list[float]]]:
    """Brute force: ``(first action, [r_t / cost_t for t < DEPTH])`` of every valid action
    sequence of ``DEPTH`` moves (``r_t`` the formulation reward of the look-ahead step)."""
    spec = ctx.spec
    out = []
    for seq in itertools.product(range(spec.n_actions), repeat=DEPTH):
        view, pos, budget, terms = ctx.belief, np.asarray(ctx.position), ctx.budget_left_s, []
        for a in seq:
            if not spec.valid_mask(pos, budget)[a]:
                break
            nxt = view.simulate(ctx.sites(a, pos))
            cost = spec.action_costs_s[a]
            terms.append(formulation.reward(view, nxt) / cost)
            view, budget, pos = nxt, budget - cost, spec.destination(pos, a)
        else:
            out.append((seq[0], terms))
    return out


def _discounted_optimum(rates, gamma: float) -> tuple[int, float]:
    """First action of the best ``Σ_t γ^t r_t / cost_t`` and its margin over the runner-up."""
    best: dict[int, float] = {}
    for a, terms in rates:
        best[a] = max(best.get(a, -np.inf), sum(gamma ** t * x for t, x in enumerate(terms)))
    opt = max(best, key=best.get)
    return opt, best[opt] / max(v for a, v in best.items() if a != opt)


def _tiny_mission_with_history(move_radius_steps: float, index: int):
    """A 10×10 continuous mission (budget 60 s) of root seed 0, after moves 0 and 1 where
    they fit (a little history, so the belief is not uniform): its context and ``ours``."""
    cfg = small_mission_config("continuous", grid_size=10, budget_s=60.0)
    cfg.move_radius_steps = move_radius_steps
    mission = build_mission(cfg, ProtocolConfig(), 0, index)
    ctx = mission.reset(seed=index)
    for a in (0, 1):
        if ctx.valid_mask[a]:
            mission.step(a)
            ctx = mission.context()
    return ctx, make_formulation("ours", mission.spec)


@pytest.fixture(scope="module")
def discounted_instance():
    """A tiny mission (4 one-step moves: 16 two-move sequences; found by searching the first
    40) whose optimum first action under γ = 0.75 is another than under γ² = 0.5625, the
    same objective with the discount applied twice (the optimum changes at γ ≈ 0.62)."""
    ctx, formulation = _tiny_mission_with_history(move_radius_steps=1.0, index=17)
    return ctx, formulation, _step_rates(ctx, formulation)


def test_mcts_discounted_known_answer(discounted_instance):
    """γ = 0.75 under the ``rate`` objective: MCTS with 40 simulations (the depth-2 tree has
    20 nodes; the other known-answer tests use 3000) finds the brute-force discounted
    optimum."""
    ctx, formulation, rates = discounted_instance
    opt, margin = _discounted_optimum(rates, GAMMA)
    twice, margin_twice = _discounted_optimum(rates, GAMMA ** 2)
    assert opt != twice and margin > 1.02 and margin_twice > 1.02  # the instance separates
    # the max backup: each first action's value is its best simulated path's return
    mcts = registry.make("mcts", n_simulations=40, depth=DEPTH, gamma=GAMMA, c=2.0,
                         pw_k=100.0, epsilon_expand=0.0, epsilon_rollout=0.0,
                         objective="rate", backup="max")
    mcts.reset(ctx.spec, formulation, np.random.default_rng(0))
    assert mcts.plan(ctx) == opt


# --- MCTS under the integral objective: greedy expansion, look-ahead, terminal value -------
OPPORTUNITY = 0.25


@pytest.fixture(scope="module")
def integral_instance():
    """A tiny continuous mission with 8 moves (4 of 4 m, 4 diagonals of 5.66 m, so the
    moves' costs differ and a point sensor of 2 m spacing leaves a carry after a diagonal),
    found by searching the first 20: one greedy rollout per root move scores a different best
    first move when rollouts rank moves by reward rate (the rule) than by step value."""
    return _tiny_mission_with_history(move_radius_steps=1.5, index=18)


def _look(ctx, formulation, view, pos, carry, budget, b0):
    """Every valid move from ``pos``: its view, integral step value ``r (b − c/2) / b₀``
    and reward rate ``r / c``, from sites computed in metres (``Sensor.sites``)."""
    spec, lat = ctx.spec, ctx.spec.lattice
    out = {}
    for a in np.flatnonzero(spec.valid_mask(pos, budget)):
        sites = ctx.sensor.sites(lat.position_m(pos),
                                 lat.position_m(np.asarray(pos) + spec.actions.moves[a]), carry)
        nxt = view.simulate(sites)
        r, c = formulation.reward(view, nxt), spec.action_costs_s[a]
        out[int(a)] = (nxt, r * (budget - c / 2) / b0, r / c)
    return out


def _greedy_rollout_returns(ctx, formulation, depth: int, key: int) -> dict[int, float]:
    """Brute force: per root move, its value plus ``depth − 1`` greedy moves (ranked by
    ``_look``'s entry ``key``: 2 the reward rate, 1 the step value), plus the terminal
    ``ρ b² / (2 b₀)`` (ρ = OPPORTUNITY × the best root rate) when a move still fits."""
    spec, b0 = ctx.spec, ctx.budget_left_s
    root = _look(ctx, formulation, ctx.belief, np.asarray(ctx.position), ctx.carry_m, b0, b0)
    rho = OPPORTUNITY * max(max(x[2] for x in root.values()), 0.0)
    out = {}
    for a, (view, total, _) in root.items():
        pos = spec.destination(ctx.position, a)
        budget = b0 - spec.action_costs_s[a]
        carry = float(ctx.carry_after(a, ctx.carry_m))
        for _ in range(depth - 1):
            s = _look(ctx, formulation, view, pos, carry, budget, b0)
            best = max(s, key=lambda m: s[m][key])  # the first best, as max() over a dict
            view, v, _ = s[best]
            total += v
            carry = float(ctx.carry_after(best, carry))
            budget -= spec.action_costs_s[best]
            pos = spec.destination(pos, best)
        if spec.valid_mask(pos, budget).any():
            total += rho * budget ** 2 / (2 * b0)
        out[a] = total
    return out


def test_mcts_integral_greedy_expansion_known_answer(integral_instance):
    """Depth 3, ``integral``, greedy expansion and rollouts, one simulation per root move
    (each root child is expanded once, best reward rate first, and rolled out greedily two
    moves): the chosen move is the best of the brute-forced greedy rollout returns."""
    ctx, formulation = integral_instance
    by_rate = _greedy_rollout_returns(ctx, formulation, 3, key=2)
    by_value = _greedy_rollout_returns(ctx, formulation, 3, key=1)
    opt = max(by_rate, key=by_rate.get)
    assert opt != max(by_value, key=by_value.get)  # the instance separates the two rankings
    assert by_rate[opt] > 1.02 * max(v for a, v in by_rate.items() if a != opt)
    mcts = registry.make("mcts", n_simulations=int(ctx.valid_mask.sum()), depth=3, gamma=1.0,
                         pw_k=100.0, epsilon_expand=0.0, epsilon_rollout=0.0,
                         objective="integral", opportunity=OPPORTUNITY, backup="max")
    mcts.reset(ctx.spec, formulation, np.random.default_rng(0))
    assert mcts.plan(ctx) == opt
    # one simulation: the only root child is the greedy expansion's, the best reward rate
    # (on a 12-move mission where that is move 3 of valid moves up to 11)
    mission = small_mission("continuous", index=1)
    start = mission.reset(seed=1)
    f = make_formulation("ours", mission.spec)
    root = _look(start, f, start.belief, np.asarray(start.position), 0.0, start.budget_left_s,
                 start.budget_left_s)
    first = max(root, key=lambda a: root[a][2])
    assert (first, max(root)) == (3, 11)
    one = registry.make("mcts", n_simulations=1, depth=3, epsilon_expand=0.0,
                        objective="integral", opportunity=OPPORTUNITY)
    one.reset(mission.spec, f, np.random.default_rng(0))
    assert one.plan(start) == first


def _planner_at_root(ctx, formulation, objective: str, depth: int = 3):
    mcts = registry.make("mcts", depth=depth, objective=objective, opportunity=OPPORTUNITY)
    mcts.reset(ctx.spec, formulation, np.random.default_rng(0))
    mcts._ctx, mcts._b0, mcts._rho = ctx, float(ctx.budget_left_s), 0.0
    return mcts


def test_mcts_look_ahead_from_a_deeper_node(integral_instance):
    """``_edge`` and ``_scores`` of a node one diagonal away from the root (another pose,
    a carry of 5.657 − 4 = 1.657 m, less budget) look ahead from that node, with its carry
    and its budget: the same numbers as ``_look`` from the node by hand."""
    ctx, formulation = integral_instance
    spec = ctx.spec
    diag = next(a for a in np.flatnonzero(ctx.valid_mask)
                if abs(spec.actions.moves[a]).sum() == 2)
    pos = spec.destination(ctx.position, diag)
    carry = float(ctx.carry_after(diag, ctx.carry_m))
    assert carry == pytest.approx(4 * math.sqrt(2) - 4)  # two samples at 2 and 4 m
    budget = ctx.budget_left_s - spec.action_costs_s[diag]
    b0 = ctx.budget_left_s
    want = _look(ctx, formulation, ctx.belief, pos, carry, budget, b0)
    wrong = _look(ctx, formulation, ctx.belief, np.asarray(ctx.position), carry, budget, b0)
    assert all(abs(want[a][2] - wrong[a][2]) > 1e-6 for a in want if a in wrong)
    for depth in (3, 2):  # a node above the horizon's parent, and its parent (no views)
        mcts = _planner_at_root(ctx, formulation, "integral", depth)
        node = mcts._node(ctx.belief, pos, budget, carry)
        node.depth = 1
        np.testing.assert_array_equal(node.valid, sorted(want))
        scores = mcts._scores(ctx, node)
        assert sorted(scores) == sorted(want)
        for a, (_, value, rate) in scores.items():
            assert value == pytest.approx(want[a][1], rel=1e-9), (depth, a)
            assert rate == pytest.approx(want[a][2], rel=1e-9), (depth, a)
        if depth == 3:
            for a in want:
                view, value = mcts._edge(ctx, node, a)
                assert value == pytest.approx(want[a][1], rel=1e-9), a
                assert formulation.reward(ctx.belief, view) == pytest.approx(
                    formulation.reward(ctx.belief, want[a][0]), rel=1e-9)


def test_mcts_child_and_greedy_rollout_by_hand(integral_instance):
    """A child one diagonal away from a node 1 m after a sample: its pose, budget, carry
    (1 + 5.657 − 3·2 m) and depth; greedy rollouts (ε_rollout = 0) from a node return the
    moves' integral values plus the terminal ``ρ b² / (2 b₀)``, worked with ``_look`` from
    each move's own pose and carry."""
    ctx, formulation = integral_instance
    spec, b0 = ctx.spec, ctx.budget_left_s
    diag = next(a for a in np.flatnonzero(ctx.valid_mask)
                if abs(spec.actions.moves[a]).sum() == 2)

    def planner(depth: int, gamma: float = 1.0):
        mcts = registry.make("mcts", depth=depth, epsilon_rollout=0.0, objective="integral",
                             gamma=gamma)
        mcts.reset(spec, formulation, np.random.default_rng(0))
        mcts._ctx, mcts._b0, mcts._rho = ctx, b0, 0.01
        return mcts

    def greedy(pos, carry, budget, steps: int, gamma: float = 1.0) -> float:
        """Σ_t γ^t v_t + γ^steps ρ b² / (2 b₀) of ``steps`` greedy moves."""
        view, total = ctx.belief, 0.0
        for t in range(steps):
            s = _look(ctx, formulation, view, pos, carry, budget, b0)
            best = max(s, key=lambda m: s[m][2])
            view, v, _ = s[best]
            total += gamma ** t * v
            carry = float(ctx.carry_after(best, carry))
            budget -= spec.action_costs_s[best]
            pos = spec.destination(pos, best)
        return total + gamma ** steps * 0.01 * budget ** 2 / (2 * b0)

    mcts = planner(3)
    root = mcts._node(ctx.belief, np.asarray(ctx.position), b0, 1.0)
    root.depth = 1
    child = mcts._child(root, diag, ctx.belief, 0.5)
    np.testing.assert_array_equal(child.position,
                                  np.asarray(ctx.position) + spec.actions.moves[diag])
    assert child.budget_left_s == pytest.approx(b0 - spec.action_costs_s[diag], abs=1e-12)
    assert child.carry_m == pytest.approx(1 + 4 * math.sqrt(2) - 6) and ctx.carry_m == 0.0
    assert (child.depth, child.reward, root.children[diag]) == (2, 0.5, child)
    # from the child (depth 2 of 3): one greedy move to the horizon
    assert mcts._rollout(ctx, child, 1) == pytest.approx(
        greedy(child.position, child.carry_m, child.budget_left_s, 1), rel=1e-9)
    # two moves from a node 1 m after a sample (ctx's carry is 0): a diagonal first leaves
    # 0.657 m for the second greedy move, which changes its value against 0 or 1.657 m
    pos, budget = spec.destination(ctx.position, 1), b0 - spec.action_costs_s[1]
    start = planner(4)._node(ctx.belief, pos, budget, 1.0)
    start.depth = 1
    deep = planner(4)
    assert deep._rollout(ctx, start, 2) == pytest.approx(greedy(pos, start.carry_m, budget, 2),
                                                         rel=1e-9)
    # discounted (γ = 0.5): v₀ + 0.5 v₁ + 0.25 × terminal
    halved = planner(4, gamma=0.5)
    assert halved._rollout(ctx, start, 2) == pytest.approx(
        greedy(pos, start.carry_m, budget, 2, gamma=0.5), rel=1e-9)


def _root(mcts, ctx):
    """The root ``plan`` builds (``objective="rate"``: no ρ to set)."""
    mcts._ctx, mcts._b0, mcts._rho = ctx, float(ctx.budget_left_s), 0.0
    root = mcts._node(ctx.belief, np.asarray(ctx.position), ctx.budget_left_s, ctx.carry_m)
    root.valid = np.flatnonzero(ctx.valid_mask)
    return root


def test_mcts_progressive_widening_by_hand(integral_instance):
    """k = 1, α = 0.5: a root with N visits may have ceil(√N) children, so simulation i
    (N = i − 1 before it) expands the root at i = 1, 3, 6 and 11 (N = 0, 2, 5, 10)."""
    ctx, formulation = integral_instance
    mcts = registry.make("mcts", depth=2, pw_k=1.0, pw_alpha=0.5, objective="rate")
    mcts.reset(ctx.spec, formulation, np.random.default_rng(0))
    root = _root(mcts, ctx)
    assert len(root.valid) >= 4
    counts = []
    for _ in range(11):
        mcts._simulate(ctx, root)
        counts.append(len(root.children))
    assert counts == [1, 1, 2, 2, 2, 3, 3, 3, 3, 3, 4]
    assert root.n == 11 and sum(k.n for k in root.children.values()) == 11


def test_mcts_backup_where_no_move_fits_after_the_first():
    """Budget for one move only: every child has no valid move, so a simulation through it
    ends there with nothing more (tail 0) and is still counted: each child's best return is
    its own edge reward, and the root has one visit per simulation."""
    mission = small_mission("continuous", index=1)
    ctx = mission.reset(seed=1)
    costs = ctx.spec.action_costs_s
    budget = 1.5 * costs.min()  # the cheapest moves fit once, never twice
    ctx = dataclasses.replace(ctx, budget_left_s=budget,
                              valid_mask=ctx.valid_mask & (costs <= budget))
    mcts = registry.make("mcts", n_simulations=30, depth=2, pw_k=100.0, objective="rate",
                         backup="max")
    mcts.reset(ctx.spec, make_formulation("ours", mission.spec), np.random.default_rng(0))
    root = _root(mcts, ctx)
    assert len(root.valid) >= 2
    for _ in range(30):
        mcts._simulate(ctx, root)
    assert root.n == 30 and sum(k.n for k in root.children.values()) == 30
    for child in root.children.values():
        assert len(child.valid) == 0
        assert child.best == child.reward and child.q == pytest.approx(child.reward)


def test_mcts_terminal_value_by_hand(integral_instance):
    """The value of the budget left at the horizon: ``ρ b² / (2 b₀)`` under ``integral``
    while a move fits, zero when none fits (the mission would end there), zero always under
    ``rate``."""
    ctx, formulation = integral_instance
    cheapest = float(ctx.spec.action_costs_s.min())
    mcts = _planner_at_root(ctx, formulation, "integral")
    mcts._b0, mcts._rho = 50.0, 0.3
    assert mcts._terminal(20.0) == pytest.approx(0.3 * 400.0 / 100.0)  # 1.2
    assert mcts._terminal(cheapest) == pytest.approx(0.3 * cheapest ** 2 / 100.0)
    assert mcts._terminal(0.999 * cheapest) == 0.0
    assert mcts._terminal(0.0) == 0.0
    rate = _planner_at_root(ctx, formulation, "rate")
    rate._b0, rate._rho = 50.0, 0.3
    for budget in (20.0, cheapest, 0.999 * cheapest, 0.0):
        assert rate._terminal(budget) == 0.0


# --- prev: defaults and prev-C's approximate ROI ----------------------------------------------
def test_prev_defaults_equal_the_config_schema_and_yaml():
    spec = small_mission("continuous").spec
    f = make_formulation("prev", spec)
    schema = {x.name: x.default for x in fields(FormulationConfig)}
    text = importlib.resources.files("ippbench.conf").joinpath("formulation/prev.yaml")
    yaml_cfg = yaml.safe_load(text.read_text())
    assert (f.beta, f.undecided_margin) == (schema["beta"], schema["undecided_margin"])
    assert (f.beta, f.undecided_margin) == (yaml_cfg["beta"], yaml_cfg["undecided_margin"])
    assert f.beta == 1.0 and f.undecided_margin == 0.05  # the paper's prev-C / prev-D


class _Gaussian:
    """A continuous belief written out by hand (mean, variance, threshold)."""

    feature = "continuous"

    def __init__(self, mean, var, f_th):
        self.mean, self.variance, self.f_th = np.asarray(mean), np.asarray(var), f_th

    def uncertainty(self, measure):
        assert measure == "variance"
        return self.variance


def test_prev_c_approximate_roi_by_hand():
    spec = small_mission("continuous").spec
    before = _Gaussian([0.20, 0.42, 0.45, 0.60, 0.10], [0.01, 0.01, 1e-4, 0.04, 0.25], 0.5)
    after = _Gaussian(before.mean, [0.005, 0.002, 5e-5, 0.01, 0.05], 0.5)
    # μ + 1·σ = 0.30, 0.52, 0.46, 0.80, 0.60 >= 0.5 -> Î = cells 1, 3, 4
    f = make_formulation("prev", spec)
    np.testing.assert_array_equal(f.interest_weights(before), [0, 1, 0, 1, 1])
    # reward: variance reduction over Î = 0.008 + 0.03 + 0.2
    assert f.reward(before, after) == pytest.approx(0.238, abs=1e-12)
    # β = 0: Î = {μ >= 0.5} = cell 3 alone; β = 3: 0.50, 0.72, 0.48, 1.20, 1.60 -> 0, 1, 3, 4
    np.testing.assert_array_equal(
        PrevFormulation(spec, beta=0.0).interest_weights(before), [0, 0, 0, 1, 0])
    np.testing.assert_array_equal(
        PrevFormulation(spec, beta=3.0).interest_weights(before), [1, 1, 0, 1, 1])
    assert PrevFormulation(spec, beta=0.0).reward(before, after) == pytest.approx(0.03)


class _Categorical:
    feature = "discrete"

    def __init__(self, p_interest):
        self.p = np.asarray(p_interest)

    def interest_probability(self):
        return self.p


def test_prev_d_weights_by_hand():
    spec = small_mission("discrete").spec
    prior = len(spec.interesting_classes) / spec.n_classes
    # default δ = 0.05: above prior + δ -> 1, below prior − δ -> 0, in between 0.5
    p = prior + np.array([0.2, 0.051, 0.049, 0.0, -0.049, -0.051, -0.2])
    w = make_formulation("prev", spec).interest_weights(_Categorical(p))
    np.testing.assert_array_equal(w, [1, 1, 0.5, 0.5, 0.5, 0, 0])
    # the band is closed: |p_I − prior| <= δ is undecided (conf/formulation/prev.yaml)
    edges = np.array([prior + 0.05, prior - 0.05])
    f = make_formulation("prev", spec)
    np.testing.assert_array_equal(f.interest_weights(_Categorical(edges)), [0.5, 0.5])
    assert f.interest_weights(_Categorical(edges)).dtype == np.float64


# --- the categorical Bayes update with an asymmetric confusion matrix -------------------------
#: rows: true class, columns: observed label; rows sum to 1; C ≠ Cᵀ
CONFUSION = np.array([[0.7, 0.2, 0.1],
                      [0.1, 0.8, 0.1],
                      [0.3, 0.3, 0.4]])


def _sites(cells):
    cells = np.asarray(cells)
    return Sites(cells, np.zeros((len(cells), 2)), np.zeros(len(cells)))


def test_categorical_update_asymmetric_confusion_by_hand():
    belief = CategoricalBelief(3, 3, np.array([2]), CONFUSION)
    # cell 0 sees label 0: p ∝ C[:, 0] = (0.7, 0.1, 0.3) / 1.1
    # cell 1 sees labels 0 and 2: p ∝ C[:, 0]·C[:, 2] = (0.07, 0.01, 0.12) / 0.2
    belief.update(Measurement(_sites([0, 1, 1]), np.array([0, 0, 2])))
    np.testing.assert_allclose(belief.probs[0], [0.7 / 1.1, 0.1 / 1.1, 0.3 / 1.1], atol=1e-12)
    np.testing.assert_allclose(belief.probs[1], [0.35, 0.05, 0.6], atol=1e-12)
    np.testing.assert_allclose(belief.probs[2], [1 / 3] * 3, atol=1e-12)
    # p_I = p(class 2): 0.3/1.1, 0.6, 1/3
    np.testing.assert_allclose(belief.interest_probability(), [0.3 / 1.1, 0.6, 1 / 3])
    # a second batch on the non-uniform prior of cell 0: label 1 -> ∝ (0.7·0.2, 0.1·0.8,
    # 0.3·0.3) = (0.14, 0.08, 0.09) / 0.31
    belief.update(Measurement(_sites([0]), np.array([1])))
    np.testing.assert_allclose(belief.probs[0], [0.14 / 0.31, 0.08 / 0.31, 0.09 / 0.31],
                               atol=1e-12)


def _entropy(p):
    p = np.asarray(p, float)
    return float(-(p[p > 0] * np.log(p[p > 0])).sum())


def test_categorical_expected_lookahead_asymmetric_confusion_by_hand():
    """E[H] after one or two looks at a cell: Σ over labels o of q(o)·H(posterior), with the
    predictive q(o) = Σ_k p(k)·C[k, o] (rows of C are true classes)."""
    belief = CategoricalBelief(2, 3, np.array([2]), CONFUSION)
    belief.update(Measurement(_sites([0]), np.array([2])))  # cell 0: ∝ (0.1, 0.1, 0.4)
    p = np.array([0.1, 0.1, 0.4]) / 0.6
    np.testing.assert_allclose(belief.probs[0], p, atol=1e-12)
    one = 0.0
    for o in range(3):
        joint = [p[k] * CONFUSION[k, o] for k in range(3)]
        q = sum(joint)
        one += q * _entropy([j / q for j in joint])
    two = 0.0
    for o1, o2 in itertools.product(range(3), repeat=2):
        joint = [p[k] * CONFUSION[k, o1] * CONFUSION[k, o2] for k in range(3)]
        q = sum(joint)
        two += q * _entropy([j / q for j in joint])
    v1 = belief.simulate(_sites([0]))
    assert v1.uncertainty("entropy")[0] == pytest.approx(one, abs=1e-12)
    assert v1.uncertainty("entropy")[1] == pytest.approx(math.log(3), abs=1e-12)
    v2 = belief.simulate(_sites([0, 0]))
    assert v2.uncertainty("entropy")[0] == pytest.approx(two, abs=1e-12)
    assert v2.uncertainty("exp_entropy")[1] == pytest.approx(3.0, abs=1e-12)


def test_categorical_sampled_lookahead_draws_from_the_predictive():
    """A sampled look-ahead draws each label from q(o) = Σ_k p(k) C[k, o] and applies
    Bayes' rule: over many cells the label frequencies match q (uniform prior:
    q = column sums / 3 = (1.1, 1.3, 0.6) / 3), and each posterior is ∝ C[:, o]."""
    n = 30000
    belief = CategoricalBelief(n, 3, np.array([2]), CONFUSION)
    view = belief.simulate(_sites(np.arange(n)), rng=np.random.default_rng(0))
    post = {o: CONFUSION[:, o] / CONFUSION[:, o].sum() for o in range(3)}
    labels = np.full(n, -1)
    for o, p in post.items():
        labels[np.all(np.isclose(view.probs, p, atol=1e-12), axis=1)] = o
    assert (labels >= 0).all()
    freq = np.bincount(labels, minlength=3) / n
    # binomial standard error sqrt(q(1−q)/n) <= 0.003; 5 of them
    np.testing.assert_allclose(freq, np.array([1.1, 1.3, 0.6]) / 3, atol=0.015)


# --- coverage lanes of a point sensor ---------------------------------------------------------
def test_lane_waypoints_by_hand():
    # 5×5 lattice, lanes 2 apart: rows 0, 2, 4, alternating direction, spanning 4 steps
    assert lane_waypoints(5, 2, False, False, False) == [
        (0, 0), (0, 4), (2, 4), (2, 0), (4, 0), (4, 4)]
    # 6×6, spacing 2: 3 lanes over 5 steps leave 1 spare, centred: rows 0, 2, 4 (first = 0)
    # with two-step moves a lane spans 4 of the 5 steps
    assert lane_waypoints(6, 2, False, False, False, leg_steps=2) == [
        (0, 0), (0, 4), (2, 4), (2, 0), (4, 0), (4, 4)]
    # 7×7, spacing 4: 2 lanes, 6 − 4 = 2 spare -> first lane at row 1; transposed, flipped
    assert lane_waypoints(7, 4, True, True, False) == [(0, 5), (6, 5), (6, 1), (0, 1)]
    # 6×6 with one-step moves (the default): a lane spans all 5 steps; 2 lanes 3 apart
    # leave 2 spare -> rows 1 and 4; columns flipped
    assert lane_waypoints(6, 3, False, False, True) == [(1, 5), (1, 0), (4, 0), (4, 5)]
    # 10×10, three-step moves: 9 steps hold three, span 9; with two-step moves, span 8
    assert lane_waypoints(10, 9, False, False, False, leg_steps=3) == [
        (0, 0), (0, 9), (9, 9), (9, 0)]
    assert lane_waypoints(10, 9, False, False, False, leg_steps=2)[1] == (0, 8)
    # 2×2 with two-step moves: no whole move fits, a lane still spans the one step
    assert lane_waypoints(2, 1, False, False, False, leg_steps=2) == [
        (0, 0), (0, 1), (1, 1), (1, 0)]


def test_point_sensor_lanes_are_one_lattice_step_apart():
    mission = small_mission("continuous", budget_s=200.0)
    spec = mission.spec
    assert spec.sensor.kind == "point" and footprint_lane_steps(spec) == 1
    planner = CoveragePlanner()
    planner.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    n = spec.lattice.n
    wp = np.array(planner.waypoints)
    assert len(wp) == 2 * n  # one lane per lattice line, two waypoints each
    lane_axis = 0 if len(set(wp[:, 0])) == n else 1
    assert sorted(set(wp[:, lane_axis])) == list(range(n))
    # consecutive lanes are neighbours: the pattern steps one lattice line at a time
    np.testing.assert_array_equal(np.abs(np.diff(wp[::2, lane_axis])), np.ones(n - 1))
    # flown with budget to spare, the episode reaches every waypoint of the pattern
    res = run_episode(mission, planner, make_formulation("ours", spec), 1, 2)
    visited = {(r["row"], r["col"]) for r in res.steps}
    assert {tuple(int(x) for x in p) for p in wp} <= visited


# --- gaps found by mutation testing (benchmarks/mutation.py) ----------------------------------
def test_belief_snapshot_is_a_frozen_copy():
    """BeliefArrays.of: the arrays a reward needs, copied and read-only, for both maps."""
    from ippbench.maps.arrays import BeliefArrays

    for feature in ("continuous", "discrete"):
        mission = small_mission(feature)
        ctx = mission.reset(seed=0)
        mission.step(int(np.flatnonzero(ctx.valid_mask)[0]))
        live = mission.belief
        snap = BeliefArrays.of(live)
        assert snap.feature == feature
        np.testing.assert_array_equal(snap.interest_probability(), live.interest_probability())
        if feature == "continuous":
            assert snap.f_th == live.f_th == mission.spec.f_th
            np.testing.assert_array_equal(snap.mean, live.mean)
            np.testing.assert_array_equal(snap.uncertainty("variance"), live.variance)
            frozen = (snap.mean, snap.variance, snap.interest_probability())
        else:
            np.testing.assert_array_equal(snap.probs, live.probs)
            np.testing.assert_array_equal(snap.interesting, mission.spec.interesting_classes)
            np.testing.assert_array_equal(snap.uncertainty("entropy"),
                                          live.uncertainty("entropy"))
            frozen = (snap.probs, snap.interest_probability())
        for a in frozen:
            assert not a.flags.writeable
            assert not np.shares_memory(a, np.asarray(live.interest_probability()))
        before = [np.array(a, copy=True) for a in frozen]
        ctx = mission.context()
        mission.step(int(np.flatnonzero(ctx.valid_mask)[-1]))  # the live belief moves on
        for a, b in zip(frozen, before, strict=True):
            np.testing.assert_array_equal(a, b)


def test_footprint_lane_spacing_at_an_exact_multiple():
    """A footprint exactly two lattice steps wide gives two-step lanes, although
    ``2 h tan(45°)`` is a hair under ``2 h`` in floating point."""
    import dataclasses

    spec = small_mission("discrete").spec
    assert spec.lattice.spacing_m == 4.0
    cam = dataclasses.replace(spec.sensor, kind="camera", altitude_m=4.0, fov_deg=90.0)
    assert 2 * 4.0 * np.tan(np.deg2rad(45.0)) < 8.0  # 7.999999999999999
    assert footprint_lane_steps(dataclasses.replace(spec, sensor=cam)) == 2
    # 11.5 m over 4 m: floor(2.87) = 2; 3.9 m: below one step, still 1
    for fov, h, want in [(60.0, 9.96, 2), (60.0, 3.38, 1)]:
        cam = dataclasses.replace(spec.sensor, kind="camera", altitude_m=h, fov_deg=fov)
        assert footprint_lane_steps(dataclasses.replace(spec, sensor=cam)) == want


def test_coverage_restarts_its_pattern_when_it_ends_with_budget_left():
    import dataclasses

    mission = small_mission("continuous", budget_s=400.0)
    spec = mission.spec
    planner = CoveragePlanner()
    planner.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    wp = [np.array(p) for p in planner.waypoints]
    ctx = mission.reset(seed=0)

    def at(ij):
        return dataclasses.replace(ctx, position=tuple(int(x) for x in ij),
                                   valid_mask=spec.valid_mask(np.asarray(ij), 400.0))

    def towards(ij, target):  # the move that gets closest to target (hand-written)
        dest = np.asarray(ij)[None, :] + spec.actions.moves
        ok = spec.valid_mask(np.asarray(ij), 400.0)
        d = np.where(ok, np.hypot(*(dest - target).T) * 1e3 + spec.action_costs_s, np.inf)
        return int(np.argmin(d))

    # at the last waypoint with the pattern done: head back to the first
    planner._next = len(wp) - 1
    assert planner.plan(at(wp[-1])) == towards(wp[-1], wp[0])
    assert planner._next == 0
    # done while standing on the first waypoint: head for the second
    planner._next = len(wp)
    assert planner.plan(at(wp[0])) == towards(wp[0], wp[1])
    assert planner._next == 1


def test_gp_belief_defaults_equal_the_grid_filters():
    """``gp`` and ``kf`` built with their defaults are the same model (σ_f² = 1, prior mean
    0.5, f_th = 0.5): the same posterior after the same batch."""
    from ippbench.maps.gaussian import GPBelief, KalmanBelief

    centres = np.stack(np.meshgrid((np.arange(4) + 0.5) / 4, (np.arange(4) + 0.5) / 4),
                       -1).reshape(-1, 2)
    gp, kf = GPBelief(centres, 0.3), KalmanBelief(centres, 0.3)
    assert (gp.signal_var, gp.prior_mean, gp.f_th) == (1.0, 0.5, 0.5)
    np.testing.assert_allclose(gp.variance, 1.0)
    np.testing.assert_allclose(gp.mean, 0.5)
    cells = np.array([0, 5, 10])
    m = Measurement(Sites(cells, centres[cells], np.full(3, 0.01)), np.array([0.9, 0.2, 0.6]))
    gp.update(m)
    kf.update(m)
    np.testing.assert_allclose(gp.mean, kf.mean, atol=1e-8)
    np.testing.assert_allclose(gp.variance, kf.variance, atol=1e-8)
    np.testing.assert_allclose(gp.interest_probability(), kf.interest_probability(), atol=1e-8)


def test_formulation_refuses_a_belief_of_another_threshold_with_the_fix():
    from ippbench.errors import IppbenchError

    spec = small_mission("continuous").spec
    wrong = _Gaussian(np.zeros(3), np.ones(3), spec.f_th + 0.1)
    for name in ("ours", "prev"):
        with pytest.raises(IppbenchError) as err:
            make_formulation(name, spec).state(wrong, np.zeros(2), 10.0)
        assert str(err.value).endswith("build the belief with MissionSpec.make_belief")
        assert f"f_th={spec.f_th!r}" in str(err.value)


def _move(spec, dr: int, dc: int) -> int:
    """The action index of the lattice move ``(dr, dc)``."""
    (i,) = np.flatnonzero((spec.actions.moves == (dr, dc)).all(axis=1))
    return int(i)


def test_step_towards_by_hand():
    from ippbench.planners.coverage import step_towards

    spec = small_mission("continuous").spec  # moves of radius 2: 1, diagonal and 2 steps
    one, two = _move(spec, 0, 1), _move(spec, 0, 2)
    assert spec.action_costs_s[one] < spec.action_costs_s[two]
    # (2, 0) -> (2, 4): the two-step move ends 2 away, the one-step move 3
    assert step_towards(spec, np.array([2, 0]), np.array([2, 4])) == two
    # (2, 0) -> (2, 1.5): (2, 1) and (2, 2) are both 0.5 away: the cheaper move wins
    assert step_towards(spec, np.array([2, 0]), np.array([2.0, 1.5])) == one
    # only the moves of a mask count
    mask = np.zeros(spec.n_actions, bool)
    mask[one] = True
    assert step_towards(spec, np.array([2, 0]), np.array([2, 4]), mask) == one


def test_path_cost_by_hand():
    from ippbench.planners.coverage import path_cost

    spec = small_mission("continuous").spec
    c = spec.action_costs_s
    assert path_cost(spec, (2, 0), []) == 0.0
    assert path_cost(spec, (2, 0), [(2, 0)]) == 0.0
    # (2, 0) -> (2, 4): two two-step moves; then back to (2, 3): one one-step move
    assert path_cost(spec, (2, 0), [(2, 4), (2, 3)]) == pytest.approx(
        2 * c[_move(spec, 0, 2)] + c[_move(spec, 0, -1)])


def test_point_sensor_lanes_on_a_fine_lattice():
    """A point sensor has no footprint width: one-step lanes even when a lattice step is
    shorter than a metre."""
    import dataclasses

    spec = small_mission("continuous").spec
    fine = dataclasses.replace(spec, lattice=dataclasses.replace(spec.lattice, spacing_m=0.5))
    assert footprint_lane_steps(fine) == 1


def test_fit_budget_takes_the_densest_pattern_that_fits():
    spec = small_mission("continuous", budget_s=400.0).spec
    n = spec.lattice.n

    def fitted(budget_s):
        import dataclasses

        p = CoveragePlanner(fit_budget=True)
        s = dataclasses.replace(spec, budget_s=budget_s)
        p.reset(s, make_formulation("ours", s), np.random.default_rng(0))
        lanes = sorted({w[0] for w in p.waypoints} if p.waypoints[0][0] == p.waypoints[1][0]
                       else {w[1] for w in p.waypoints})
        return lanes, p.pattern_cost_s

    lanes, cost = fitted(400.0)  # everything fits: lanes one step apart
    assert lanes == list(range(n)) and cost <= 400.0
    assert fitted(cost) == (lanes, cost)  # a flight of exactly the budget fits
    sparse, sparse_cost = fitted(cost - 1e-6)  # the densest no longer fits: sparser lanes
    assert len(sparse) < n and sparse_cost <= cost - 1e-6


def test_information_integral_grid_and_first_record_by_hand():
    from ippbench import metrics

    # linear: records (0, 1), (6, 0.4), B = 10, grid step 4 -> b = 0, 4, 8, 10 with
    # Unc. 1, 0.6, 0.4, 0.4; trapezoids 3.2 + 2.0 + 0.8 = 6.0 -> II = 1 − 6/10 = 0.4
    # (the exact area under the polyline, 5.8, would give 0.42)
    ii = metrics.information_integral(np.array([0.0, 6.0]), np.array([1.0, 0.4]), 10.0,
                                      step_s=4.0)
    assert ii == pytest.approx(0.4, abs=1e-12)
    # step 1 on the same curve: the grid hits the kink at 6, so the polyline's 0.42
    assert metrics.information_integral(np.array([0.0, 6.0]), np.array([1.0, 0.4]),
                                        10.0) == pytest.approx(0.42, abs=1e-12)
    # held, first image at 10 s: Unc. 1 until then, 0.5 on [10, 30), 0.2 to B = 100:
    # area 10 + 10 + 14 = 34 -> 0.66
    ii = metrics.information_integral(np.array([10.0, 30.0]), np.array([0.5, 0.2]), 100.0,
                                      hold=True)
    assert ii == pytest.approx(0.66, abs=1e-12)
    # a record past B counts up to B only: (0, 1), (8, 0.5), (12, 0.1) held, B = 10 -> 8 + 1
    ii = metrics.information_integral(np.array([0.0, 8.0, 12.0]), np.array([1.0, 0.5, 0.1]),
                                      10.0, hold=True)
    assert ii == pytest.approx(0.1, abs=1e-12)


def _coverage(spec, **params) -> CoveragePlanner:
    p = CoveragePlanner(**params)
    p.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    return p


def test_coverage_flies_the_cheapest_of_the_eight_orientations():
    """The pattern is the cheapest of the 8 lane layouts (rows or columns, either direction
    each way, the approach from the start included). On a 9×9 lattice with lanes 3 apart
    each start below has its only cheapest layouts transposed or flipped."""
    import dataclasses

    from ippbench.planners.coverage import path_cost

    cfg = small_mission_config("continuous", budget_s=400.0)
    cfg.side_m, cfg.lattice_spacing_m, cfg.grid_size = 45.0, 5.0, 16
    spec = build_mission(cfg, ProtocolConfig(), 0, 0).spec
    n = spec.lattice.n
    assert n == 9 and spec.actions.radius_steps == 2.0
    layouts = {(t, fr, fc): lane_waypoints(n, 3, t, fr, fc, leg_steps=2)
               for t in (False, True) for fr in (False, True) for fc in (False, True)}
    chosen = set()
    for start in ((0, 5), (5, 4), (5, 6), (8, 5)):
        s = dataclasses.replace(spec, start=start)
        p = _coverage(s, lane_spacing_steps=3)
        costs = {k: path_cost(s, start, v) for k, v in layouts.items()}
        assert p.pattern_cost_s == pytest.approx(min(costs.values()))
        (k,) = [k for k, v in layouts.items() if v == p.waypoints]
        assert costs[k] == min(costs.values())
        chosen.add(k)
    # each of transposing, flipping rows and flipping columns was needed somewhere, and so
    # was leaving each out
    assert all(any(k[i] for k in chosen) and any(not k[i] for k in chosen)
               for i in range(3)), chosen


def test_coverage_lanes_span_whole_moves():
    """9 lattice steps hold four two-step moves: a lane spans 8 steps, not 9."""
    cfg = small_mission_config("continuous", budget_s=400.0)
    cfg.side_m, cfg.lattice_spacing_m, cfg.grid_size = 50.0, 5.0, 16
    spec = build_mission(cfg, ProtocolConfig(), 0, 0).spec
    assert spec.lattice.n == 10 and spec.actions.radius_steps == 2.0
    wp = np.array(_coverage(spec).waypoints)
    spans = np.abs(wp[0::2] - wp[1::2]).max(axis=1)
    np.testing.assert_array_equal(spans, 8)


def test_coverage_lane_spacing_wider_than_the_lattice():
    """A spacing of n − 1 steps or more leaves the two edge lanes (the sparsest pattern)."""
    spec = small_mission("continuous").spec
    n = spec.lattice.n
    for s in (n - 1, n, 3 * n):
        wp = _coverage(spec, lane_spacing_steps=s).waypoints
        lanes = {w[0] for w in wp} if wp[0][0] == wp[1][0] else {w[1] for w in wp}
        assert sorted(lanes) == [0, n - 1], s
    # a two-point lattice: two lanes, one step apart
    cfg = small_mission_config("continuous")
    cfg.lattice_spacing_m = 10.0
    spec = build_mission(cfg, ProtocolConfig(), 0, 0).spec
    assert spec.lattice.n == 2
    wp = _coverage(spec, lane_spacing_steps=5).waypoints
    assert len(wp) == 4 and {w[0] for w in wp} == {w[1] for w in wp} == {0, 1}


def test_greedy_ranks_by_reward_per_second_or_raw_reward():
    """``per_cost=True`` takes the best reward per second of flight, ``False`` the best raw
    reward (both recomputed here from the look-ahead), and they differ on this mission."""
    mission = small_mission("continuous", index=1, seed=0)
    ctx = mission.reset(seed=0)
    spec = mission.spec
    f = make_formulation("ours", spec)
    valid = np.flatnonzero(ctx.valid_mask)
    raw = {int(a): f.reward(ctx.belief, ctx.belief.simulate(ctx.sites(int(a)))) for a in valid}
    rate = {a: r / spec.action_costs_s[a] for a, r in raw.items()}
    assert max(raw, key=raw.get) != max(rate, key=rate.get)
    for per_cost, want in ((True, rate), (False, raw)):
        g = registry.make("greedy", per_cost=per_cost)
        g.reset(spec, f, np.random.default_rng(0))
        assert g.plan(ctx) == max(want, key=want.get)


def test_coverage_heads_for_the_first_waypoint_first():
    from ippbench.planners.coverage import step_towards

    for index in range(3):
        mission = small_mission("continuous", index=index, budget_s=100.0)
        ctx = mission.reset(seed=0)
        p = _coverage(mission.spec)
        wp = [np.array(w) for w in p.waypoints]
        ij = np.array(ctx.position)
        target = wp[1] if np.array_equal(ij, wp[0]) else wp[0]
        assert p.plan(ctx) == step_towards(mission.spec, ij, target, ctx.valid_mask)


@pytest.mark.parametrize(("params", "message"), [
    ({"lane_spacing_steps": 1.5}, "lane_spacing_steps must be an integer >= 1 or null, got 1.5"),
    ({"lane_spacing_steps": 0}, "lane_spacing_steps must be an integer >= 1 or null, got 0"),
    ({"lane_spacing_steps": 2, "fit_budget": True},
     "planner.params.fit_budget=true chooses the lane spacing itself; leave "
     "lane_spacing_steps null (got 2)"),
])
def test_coverage_refuses_bad_lane_settings(params, message):
    from ippbench.errors import IppbenchError

    with pytest.raises(IppbenchError) as err:
        registry.make("coverage", **params)
    assert message in str(err.value)


def test_metric_recorder_scores_only_valid_cells():
    """Cells outside the raster's valid mask leave the ROI; no mask means every cell."""
    from ippbench.episode import MetricRecorder

    for feature in ("continuous", "discrete"):
        mission = small_mission(feature)
        mission.reset(seed=0)
        spec, truth = mission.spec, np.asarray(mission.truth)
        roi = truth >= spec.f_th if feature == "continuous" \
            else np.isin(truth, spec.interesting_classes)
        assert roi.sum() >= 4
        valid = np.zeros(truth.shape, bool)
        valid[: truth.size // 2] = True
        assert (roi & ~valid).any() and (roi & valid).any()
        rec = MetricRecorder(spec, truth, mission.belief, valid)
        np.testing.assert_array_equal(rec.roi, roi & valid)
        np.testing.assert_array_equal(MetricRecorder(spec, truth, mission.belief).roi, roi)
        row = rec.record(mission.belief)
        assert row["unc"] == pytest.approx(1.0)
        # the metrics of the other feature type are float NaN (a row of floats)
        for k in (("miou", "f1") if feature == "continuous" else ("rmse", "mll")):
            assert isinstance(row[k], float) and math.isnan(row[k])


def test_episode_scores_only_the_valid_cells_of_its_mission():
    from ippbench.mission import Mission

    base = small_mission("continuous", budget_s=12.0)
    valid = np.zeros(base.truth.shape, bool)
    valid[: base.truth.size // 2] = True
    mission = Mission(base.spec, base.truth, valid)
    roi = np.asarray(base.truth) >= base.spec.f_th
    assert (roi & ~valid).any()
    res = run_episode(mission, registry.make("greedy"),
                      make_formulation("ours", mission.spec), 1, 2)
    assert res.summary["roi_cells"] == int((roi & valid).sum())


def test_belief_arrays_interest_probability_of_a_batch():
    """p_I of a (B, n, K) batch of categorical states: the interesting classes' sum per cell
    (eq. 4), shape (B, n)."""
    from ippbench.maps.arrays import BeliefArrays

    probs = np.array([[[0.5, 0.3, 0.2], [0.1, 0.1, 0.8]],
                      [[0.2, 0.2, 0.6], [0.7, 0.2, 0.1]]])  # B = 2, n = 2, K = 3
    arrays = BeliefArrays("discrete", probs=probs, interesting=np.array([1, 2]))
    np.testing.assert_allclose(arrays.interest_probability(), [[0.5, 0.9], [0.8, 0.3]])


class _Scripted:
    """A planner that returns the given actions in turn (then the first valid one)."""

    id = "scripted-v1"

    def __init__(self, actions):
        self.actions = list(actions)

    def reset(self, spec, formulation, rng):
        pass

    def plan(self, ctx):
        return self.actions.pop(0) if self.actions else int(np.flatnonzero(ctx.valid_mask)[0])


def test_episode_rows_and_summary_bookkeeping(point_episode):
    mission, res = point_episode
    rows, s = res.steps, res.summary
    first = rows[0]
    assert (first["step"], first["budget_used_s"], first["action"]) == (0, 0.0, -1)
    assert (first["row"], first["col"]) == tuple(mission.spec.start)
    assert math.isnan(first["replan_time_s"])
    times = [r["replan_time_s"] for r in rows[1:]]
    assert all(0.0 < t < 60.0 for t in times)
    assert s["n_steps"] == len(rows) - 1 == rows[-1]["step"]
    assert s["replan_time_median_s"] == pytest.approx(float(np.median(times)))
    assert s["replan_time_mean_s"] == pytest.approx(float(np.mean(times)))
    assert s["budget_used_s"] == rows[-1]["budget_used_s"]
    for k in ("unc", "rmse", "mll"):
        assert s[k] == rows[-1][k]
        assert s.get(f"prior_{k}", first[k]) == first[k]
    # a point sensor: one measurement per sample site along every flown segment
    mission.reset(seed=5)
    n = sum(len(mission.step(r["action"]).measurement.sites) for r in rows[1:])
    assert s["n_measurements"] == n


@pytest.mark.parametrize("bad", [True, 1.0, -1, 12, "first-invalid"])
def test_episode_refuses_an_invalid_action(bad):
    from ippbench.episode import PlannerError

    mission = small_mission("continuous")
    ctx = mission.reset(seed=0)
    if bad == "first-invalid":
        bad = int(np.flatnonzero(~ctx.valid_mask)[0])
    with pytest.raises(PlannerError) as err:
        run_episode(mission, _Scripted([bad]), make_formulation("ours", mission.spec), 0, 0)
    valid = np.flatnonzero(ctx.valid_mask)
    assert str(err.value) == (f"planner scripted-v1 returned invalid action {bad!r} at step 0 "
                              f"(valid: {valid})")


def test_episode_with_no_move_that_fits():
    """A budget below the cheapest move: no step, the prior's Unc. held to B (II = 0) and
    no replanning time to report."""
    mission = small_mission("continuous", budget_s=1.0)
    res = run_episode(mission, registry.make("greedy"), make_formulation("ours", mission.spec),
                      0, 0)
    s = res.summary
    assert s["n_steps"] == 0 and len(res.steps) == 1 and s["ii"] == 0.0
    assert math.isnan(s["replan_time_median_s"]) and math.isnan(s["replan_time_mean_s"])
