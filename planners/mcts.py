"""Finite-horizon rollout Monte-Carlo tree search (UCT with progressive widening).

Every replanning step builds a fresh tree over action sequences from the current pose:

* **Nodes** are identified by their path (the action sequence from the root; children are
  keyed by action index), never by hashing arrays. A node holds the belief look-ahead view
  after its path, its lattice pose and its remaining budget.
* **Selection**: UCT on min–max normalised node values,
  ``Q̃ + c·sqrt(ln N_parent / N_child)``, with ``Q̃ = (Q − min Q)/(max Q − min Q)`` over the
  node's children.
* **Progressive widening**: a node with ``N`` visits may have ``ceil(k·N^α)`` children (at
  most its valid actions). A new child is the untried action with the best one-step
  reward rate with probability ``1 − ε_expand``, otherwise a random untried one.
* **Rollout** from a new child to the horizon ``depth``: ε-greedy (best one-step reward
  rate with probability ``1 − ε_rollout``, else a random valid action), respecting the
  simulated remaining budget.
* **Objective** (:mod:`ippbench.planners.objectives`): the formulation's (``ours`` or ``prev``)
  step rewards, simulated with the belief look-ahead, turned into values either per second
  of flight (``rate``, the reference planners') or as information held to the end of the
  mission plus the value of the budget left at the horizon (``integral``, the II's own
  accounting); returns are discounted by ``γ`` in rollouts and in the tree backup.
* **Backup** (``backup``): a node's value is the mean return of the simulations through it
  (``mean``, classic UCT) or the best return found through it (``max``). The look-ahead is
  deterministic (continuous: the variance update does not depend on the measured values;
  discrete: expected observations), so every simulated return is the exact value of a path
  that can be flown, and the best one found is the right statistic; ``mean`` averages in
  the poor siblings that exploration visits.
* **Discrete maps**: observations are taken in *expectation*: a look-ahead view counts how
  often each cell has been observed along the path and reports the exact expected
  uncertainty after those observations, while ``p_I`` stays the current belief's (its
  expectation).
* **Decision**: the root child with the highest value (ties: more visits), as the
  reference; children still tied go to greedy's tie-break
  (:func:`~ippbench.planner.break_ties`: most uncertainty removed from the whole map, then
  the lowest action index), so a formulation that gives no signal explores.

**Defaults, and why they differ from the reference** (``planner=mcts_reference``:
``depth=5 gamma=0.95 epsilon_rollout=0.5 objective=rate backup=mean``). With 100
simulations at depth 5 each root action gets about 8 simulations spread over a 12⁴-leaf
subtree, so its value is dominated by the random tail; a depth-2 tree with 100 simulations
nearly enumerates the 144 two-move paths, and with a deterministic look-ahead the best
return through a node (``backup="max"``) is the value of a path that can be flown.
Ranking paths by reward per second (``rate``) ignores *when* information arrives, which
the II scores, so the default objective is ``integral`` with ``γ = 1`` (the integral already
weighs later information less). The measured difference between the two is in
``docs/calibration_report.md`` (``benchmarks/calibration.py``).

**Discrete missions: little for look-ahead to find.** The occupancy map's cells are
independent, so before a cell is observed its ``p_I`` is the prior and a look-ahead over the
belief has no spatial structure to plan towards (``benchmarks/headroom_oracle.py`` measures
how much an oracle reward that knows the true ROI would let the search gain).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ippbench.errors import IppbenchError, check_integer, check_positive, check_range
from ippbench.mission import PlanningContext
from ippbench.planner import Planner, break_ties, one_step_batch, one_step_batches, tied_best
from ippbench.planners.objectives import (
    check_objective,
    opportunity_rate,
    resolve_opportunity,
    step_values,
    terminal_value,
)
from ippbench.sensors import PathSites

#: ``ln N`` by visit count ``N``, for :func:`uct_choice` (a search asks for the same few
#: hundred counts over and over).
_LOGS: dict[int, float] = {}


def uct_choice(q: list[float], n: list[int], parent_n: int, c: float) -> int:
    """Index of the child UCT selects: the first maximum of ``Q̃ + c·sqrt(ln N_parent / N)``.

    Args:
        q: The children's values ``Q``, one per child (at least one).
        n: Their visit counts ``N`` (every child has been visited once when it is created).
        parent_n: The parent's visits ``N_parent`` (``ln`` of at least 1).
        c: Exploration constant, applied to the min–max normalised ``Q̃`` (all zero when the
            children's values are equal).

    Plain Python over the handful of children: numpy's per-call overhead on arrays of about
    ten values cost more than the arithmetic (the same IEEE operations in the same order).
    """
    lo, hi = min(q), max(q)
    span = hi - lo
    log_n = _LOGS.get(parent_n)
    if log_n is None:  # numpy's log (not math.log, which may differ in the last bit)
        log_n = _LOGS[parent_n] = float(np.log(max(parent_n, 1)))
    best, best_u = 0, -math.inf
    for i, (qi, ni) in enumerate(zip(q, n, strict=True)):
        u = ((qi - lo) / span if span > 0 else 0.0) + c * math.sqrt(log_n / max(ni, 1e-9))
        if u > best_u:
            best, best_u = i, u
    return best


@dataclass(eq=False)
class Node:
    """A tree node: the state reached by one action path from the root."""

    view: object
    position: np.ndarray
    budget_left_s: float
    valid: np.ndarray  # valid action indices here (none listed at the horizon: unused)
    n: int = 0
    w: float = 0.0
    best: float = -math.inf  # highest return of any simulation through this node
    children: dict[int, Node] = field(default_factory=dict)
    reward: float = 0.0  # reward of the edge into this node
    depth: int = 0  # tree depth (root 0); a node at the horizon needs no view
    # action -> (view, objective value, reward rate), computed once per node
    scores: dict[int, tuple[object, float, float]] | None = None
    carry_m: float = 0.0  # metres flown since the sensor's last capture (ctx.carry_after)

    @property
    def q(self) -> float:
        return self.w / self.n if self.n else 0.0

    def value(self, backup: str) -> float:
        """Mean return (``backup="mean"``) or best return found (``"max"``)."""
        return self.best if backup == "max" and self.n else self.q


#: The moves listed at a node at the horizon (never read; see MCTSPlanner._child).
_NO_MOVES = np.zeros(0, np.int64)
_NO_MOVES.flags.writeable = False


def _batch_key(position, carry_m: float, valid: np.ndarray) -> tuple:
    """Key of a one-step batch in ``MCTSPlanner._batches``: the lattice point, the carry
    (rounded as the sensor rounds it) and the valid moves."""
    return int(position[0]), int(position[1]), round(carry_m, 9), valid.tobytes()


#: The deepest search horizon accepted: far beyond any mission's steps (a default mission
#: takes at most 38), where a rollout ends at the budget anyway.
MAX_DEPTH = 1000


class MCTSPlanner(Planner):
    """Rollout MCTS over the action set (see the module docstring)."""

    name = "mcts"
    version = 2  # v2: objectives, max backup, new defaults (v1 = the reference settings)
    stochastic = True

    @dataclass
    class Params:
        """MCTS hyperparameters (the module docstring says why they are not the reference's
        100 simulations, depth 5, c = 2, γ = 0.95)."""

        n_simulations: int = 100  # simulations per replanning step
        depth: int = 2  # horizon in actions
        c: float = 2.0  # UCT exploration constant (on normalised Q)
        gamma: float = 1.0  # discount
        pw_k: float = 4.0  # progressive widening: children <= ceil(k N^alpha)
        pw_alpha: float = 0.75
        epsilon_expand: float = 0.2  # random (not best one-step) expansion probability
        epsilon_rollout: float = 1.0  # random (not best one-step) rollout-action probability
        # integral: information held to the end of the mission (the II's own accounting);
        # rate: reward per second of flight (the reference's)
        objective: str = "integral"
        opportunity: float | None = None  # integral: information rate of the time left after
        # the horizon, x the root's best one-step reward rate; None: per feature type
        # (ippbench.planners.objectives.DEFAULT_OPPORTUNITY: continuous 0.5, discrete 1.0)
        # max: best return found through the node (the look-ahead is deterministic, so it is
        # the value of a flyable path); mean: classic UCT (the reference's)
        backup: str = "max"

    def validate_params(self) -> None:
        p = self.params
        check_integer("planner.params.n_simulations", p.n_simulations, 1)
        check_integer("planner.params.depth", p.depth, 1, MAX_DEPTH)
        check_positive("planner.params.c", p.c, allow_zero=True)
        check_range("planner.params.gamma", p.gamma, 0.0, 1.0)
        check_positive("planner.params.pw_k", p.pw_k)
        check_range("planner.params.pw_alpha", p.pw_alpha, 0.0, 1.0)
        check_range("planner.params.epsilon_expand", p.epsilon_expand, 0.0, 1.0)
        check_range("planner.params.epsilon_rollout", p.epsilon_rollout, 0.0, 1.0)
        if p.backup not in ("mean", "max"):
            raise IppbenchError(f"planner.params.backup must be 'mean' or 'max', got {p.backup!r}")
        check_objective(p.objective, p.opportunity)

    # --- tree mechanics --------------------------------------------------------------------
    def reset(self, spec, formulation, rng: np.random.Generator) -> None:
        super().reset(spec, formulation, rng)
        # per-mission tables of what depends on the lattice point alone (the lattice and
        # the sensor are fixed for a mission): which moves stay on the lattice, and the
        # batched sites of the one-step look-ahead
        self._on_lattice: dict[tuple[int, int], np.ndarray] = {}
        self._batches: dict[tuple[int, int, float, bytes], PathSites] = {}
        self._terminals: dict[float, float] = {}  # _terminal's memo, cleared by plan()

    def _valid(self, position: np.ndarray, budget: float) -> np.ndarray:
        """``flatnonzero(spec.valid_mask(position, budget))``, its lattice half memoised."""
        key = (int(position[0]), int(position[1]))
        inside = self._on_lattice.get(key)
        if inside is None:
            inside = self.spec.lattice.contains(np.asarray(position) + self.spec.actions.moves)
            self._on_lattice[key] = inside
        return np.flatnonzero(inside & self.spec.fits_budget(self.spec.action_costs_s, budget))

    def _node(self, view, position: np.ndarray, budget: float, carry_m: float) -> Node:
        return Node(view, position, budget, self._valid(position, budget), carry_m=carry_m)

    def _one_step_rewards(self, ctx: PlanningContext, node: Node) -> np.ndarray:
        """``one_step_rewards`` of the node's valid actions; the batch of their sites is
        built once per (lattice point, sensor carry, valid set) and mission, so the
        look-ahead also reuses its layout of that batch (``simulate_paths``)."""
        key = _batch_key(node.position, node.carry_m, node.valid)
        batch = self._batches.get(key)
        if batch is None:
            batch = one_step_batch(ctx, node.valid, node.position, node.carry_m)
            self._batches[key] = batch
        return self.formulation.pair_rewards(node.view, node.view.simulate_paths(batch).step(1))

    def _prefetch_one_step(self, ctx: PlanningContext, node: Node) -> None:
        """Build the one-step batches of all of ``node``'s children in one call
        (``one_step_batches``), for a node two moves above the horizon: each child it
        creates is scored with ``_one_step_rewards``, and at the default depth 2 (the root)
        nearly every child is created (100 simulations over about 12 moves), so building
        the batches together costs less than building them one child at a time. The
        children's points, budgets and carries are computed as ``_child`` computes them
        (the same IEEE operations, elementwise), so the batches are the ones it would
        look up.
        """
        acts = node.valid
        positions = np.asarray(node.position) + self.spec.actions.moves[acts]
        budgets = node.budget_left_s - self.spec.action_costs_s[acts]
        carries = ctx.carry_after(acts, node.carry_m)
        todo: dict[tuple, tuple[np.ndarray, np.ndarray, float]] = {}
        for position, budget, carry in zip(positions, budgets, carries, strict=True):
            valid = self._valid(position, float(budget))
            key = _batch_key(position, float(carry), valid)
            if len(valid) and key not in self._batches:
                todo[key] = (valid, position, float(carry))
        if todo:
            sets, points, carry_m = zip(*todo.values(), strict=True)
            self._batches.update(zip(todo, one_step_batches(ctx, list(sets), np.array(points),
                                                            list(carry_m)), strict=True))

    def _value(self, reward, actions, budget_before):
        """Objective value of the formulation ``reward`` of ``actions`` taken with
        ``budget_before`` seconds left (scalars or arrays)."""
        return step_values(self.params.objective, reward, self.spec.action_costs_s[actions],
                           budget_before, self._b0)

    def _edge(self, ctx: PlanningContext, node: Node, a: int) -> tuple[object, float]:
        view = node.view.simulate(ctx.sites(a, node.position, node.carry_m))
        r = self.formulation.reward(node.view, view)
        return view, float(self._value(r, a, node.budget_left_s))

    def _terminal(self, budget_left_s: float) -> float:
        """Value of the budget left at the horizon: zero for objective ``rate`` and when no
        move fits any more (the mission would end there, as on a path that runs out early;
        the budget alone decides that, ``MissionSpec.any_move_fits``).

        Memoised per budget for one ``plan()`` (``ρ`` and ``b₀`` are fixed there): the
        paths of a tree end on few distinct budgets (sums of a few move costs).
        """
        value = self._terminals.get(budget_left_s)
        if value is None:
            if self.params.objective == "rate" or not self.spec.any_move_fits(budget_left_s):
                value = 0.0
            else:
                value = float(terminal_value(self.params.objective, self._rho, budget_left_s,
                                             self._b0))
            self._terminals[budget_left_s] = value
        return value

    def _greedy_key(self, scores: dict[int, tuple[object, float, float]]):
        """Ranking of moves for expansion and greedy rollout steps: the reward rate under
        ``integral`` (its step values favour long moves), the step value itself (the same
        rate) under ``rate``."""
        i = 1 if self.params.objective == "rate" else 2
        return lambda a: scores[a][i]

    def _scores(self, ctx: PlanningContext, node: Node) -> dict[int, tuple[object, float, float]]:
        """Look-ahead view, objective value and reward rate of every valid action at
        ``node`` (computed once, batched).

        The views come from one ``simulate_many`` call, because most scored nodes go on to
        create several children from them; scoring with ``simulate_paths`` and simulating
        each created child again was measured slower (100 simulations: about one
        ``simulate`` per created child on top of the scoring). Children at the horizon are
        never expanded or rolled out from, so a node one step above it is scored without
        views (``one_step_rewards``) and its children hold ``view=None``.
        """
        if node.scores is None:
            if node.depth == int(self.params.depth) - 1:
                r = self._one_step_rewards(ctx, node)
                views = [None] * len(node.valid)
            else:
                sites = ctx.sites_of(node.valid, node.position, node.carry_m)
                views = node.view.simulate_many(sites)
                r = self.formulation.rewards(node.view, views)
            value = self._value(r, node.valid, node.budget_left_s)
            rate = r / self.spec.action_costs_s[node.valid]
            node.scores = {int(a): (v, float(x), float(y))
                           for a, v, x, y in zip(node.valid, views, value, rate, strict=True)}
        return node.scores

    def _child(self, node: Node, a: int, view, reward: float) -> Node:
        position = self.spec.destination(node.position, a)
        budget = node.budget_left_s - float(self.spec.action_costs_s[a])
        depth = node.depth + 1
        if depth >= int(self.params.depth):
            # a node at the horizon is never expanded or rolled out from, so its moves and
            # carry are never read: skipping them saves most child creations at depth 2
            child = Node(view, position, budget, _NO_MOVES, carry_m=math.nan)
        else:
            child = self._node(view, position, budget,
                               float(self._ctx.carry_after(a, node.carry_m)))
        child.reward, child.depth = reward, depth
        node.children[a] = child
        return child

    def _expand(self, ctx: PlanningContext, node: Node) -> Node:
        scores = self._scores(ctx, node)
        untried = [a for a in scores if a not in node.children]
        if self.rng.random() < self.params.epsilon_expand:
            a = untried[int(self.rng.integers(len(untried)))]
        else:
            a = max(untried, key=self._greedy_key(scores))
        view, r, _ = scores[a]
        return self._child(node, a, view, r)

    def _select(self, node: Node) -> Node:
        kids = list(node.children.values())
        b = self.params.backup
        i = uct_choice([k.value(b) for k in kids], [k.n for k in kids], node.n,
                       float(self.params.c))
        return kids[i]

    def _rollout(self, ctx: PlanningContext, node: Node, steps: int) -> float:
        """Discounted return of an ε-greedy rollout of ``steps`` actions from ``node``
        (greedy steps take the best one-step reward rate), plus the terminal value if the
        rollout reaches the horizon.

        With the reference depth 5, ``epsilon_rollout = 1`` (uniformly random rollouts) scored
        the same II as the reference's 0.5 on 6 paired continuous missions at 2.4x less
        replanning time, because a greedy rollout step costs a look-ahead of every valid
        action. At the default depth 2 a rollout is at most one move.
        """
        view, pos, budget, carry = node.view, node.position, node.budget_left_s, node.carry_m
        total, disc = 0.0, 1.0
        for k in range(steps):
            # the first step leaves from the tree node itself, so scores computed for it
            # here serve its expansions later
            probe = node if k == 0 else Node(view, pos, budget, self._valid(pos, budget),
                                             depth=node.depth + k, carry_m=carry)
            valid = probe.valid
            if len(valid) == 0:
                break
            if self.rng.random() < self.params.epsilon_rollout:
                a = int(valid[int(self.rng.integers(len(valid)))])
                if probe.depth == int(self.params.depth) - 1:
                    # one move above the horizon: the node's batched one-step scores (no
                    # views), which its expansion reuses, cost less than one view here
                    # plus the batch there
                    view, r, _ = self._scores(ctx, probe)[a]
                else:
                    view, r = self._edge(ctx, probe, a)
            else:
                scores = self._scores(ctx, probe)
                a = max(scores, key=self._greedy_key(scores))
                view, r, _ = scores[a]
            total += disc * r
            disc *= self.params.gamma
            budget -= float(self.spec.action_costs_s[a])
            if k + 1 < steps:  # the point and carry reached are read by the next step only
                pos = self.spec.destination(pos, a)
                carry = float(ctx.carry_after(a, carry))
        else:
            total += disc * self._terminal(budget)
        return total

    def _simulate(self, ctx: PlanningContext, root: Node) -> None:
        p = self.params
        path, node, tail = [root], root, 0.0
        for depth in range(p.depth):
            if len(node.valid) == 0:
                break
            allowed = min(len(node.valid), math.ceil(p.pw_k * max(node.n, 1) ** p.pw_alpha))
            if len(node.children) < allowed:
                node = self._expand(ctx, node)
                path.append(node)
                tail = self._rollout(ctx, node, p.depth - depth - 1)
                break
            node = self._select(node)
            path.append(node)
        else:  # the tree path itself reached the horizon
            tail = self._terminal(node.budget_left_s)
        ret = tail
        for nd in reversed(path):  # a node's value includes the reward of the edge into it
            ret = nd.reward + p.gamma * ret
            nd.n += 1
            nd.w += ret
            nd.best = max(nd.best, ret)

    def plan(self, ctx: PlanningContext) -> int:
        self._ctx = ctx
        root = self._node(ctx.belief, np.asarray(ctx.position), ctx.budget_left_s, ctx.carry_m)
        root.valid = np.flatnonzero(ctx.valid_mask)
        if len(root.valid) == 1:
            return int(root.valid[0])
        self._b0, self._rho = float(ctx.budget_left_s), 0.0
        if int(self.params.depth) == 2:
            self._prefetch_one_step(ctx, root)
        if self.params.objective == "integral":
            rates = [x[2] for x in self._scores(ctx, root).values()]
            opportunity = resolve_opportunity(self.params.opportunity, self.spec.feature)
            self._rho = opportunity_rate(opportunity, rates)
        self._terminals.clear()  # they depend on ρ and b₀, fixed from here on
        for _ in range(int(self.params.n_simulations)):
            self._simulate(ctx, root)
        kids = sorted(root.children.items())
        b = self.params.backup
        # best value, then most visits; children still tied (e.g. every return 0: the
        # formulation gave no signal) go to greedy's principled tie-break (break_ties)
        values = np.array([kid.value(b) for _, kid in kids])
        tied = tied_best(values)
        visits = np.array([kids[i][1].n for i in tied])
        tied = tied[visits == visits.max()]
        if len(tied) > 1:
            actions = np.array([kids[i][0] for i in tied])
            return int(actions[break_ties(ctx, self.formulation, actions,
                                          np.zeros(len(actions)))])
        return int(kids[int(tied[0])][0])
