"""Greedy one-step look-ahead planner.

For every valid action, simulate the measurement it would take with the belief's
look-ahead (expected observations for discrete maps), score it with the formulation's
reward, divide by the action's flight time (``per_cost``; moves differ in cost), and take
the best (the reference greedy). Deterministic: ties (scores within a relative 1e-9,
:func:`~ippbench.planner.first_best`) go to the lowest action index.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippbench.mission import PlanningContext
from ippbench.planner import Planner, first_best
from ippbench.sensors import PathSites, Sites


def one_step_scores(ctx: PlanningContext, formulation, actions: np.ndarray,
                    per_cost: bool = True, view=None, origin=None) -> np.ndarray:
    """Formulation reward of each action in ``actions`` from ``view`` (default: the belief).

    Args:
        ctx: The planning context.
        formulation: The bound formulation.
        actions: Action indices, shape ``(m,)``.
        per_cost: Divide each reward by the action's flight time in seconds.
        view: Belief or look-ahead view to score from.
        origin: Lattice index the actions start from (default: the current pose).

    Returns:
        Scores, shape ``(m,)``.
    """
    view = ctx.belief if view is None else view
    scores = one_step_rewards(ctx, formulation, actions, view, origin)
    if per_cost:
        scores = scores / ctx.action_costs_s[actions]
    return scores


def one_step_rewards(ctx: PlanningContext, formulation, actions: np.ndarray, view,
                     origin=None) -> np.ndarray:
    """Formulation reward of each action in ``actions`` from ``view``, shape ``(m,)``.

    All actions are looked ahead in one batch (``simulate_paths`` with one segment per
    path); no view is built, so a planner that needs the view of one chosen action calls
    ``view.simulate`` for that one.
    """
    sites = [ctx.sites(int(a), origin) for a in actions]
    path = np.repeat(np.arange(len(sites)), [len(s) for s in sites])
    batch = PathSites(Sites.concat(sites), path, np.zeros(len(path), np.int64), len(sites), 1)
    return formulation.pair_rewards(view, view.simulate_paths(batch).step(1))


class GreedyPlanner(Planner):
    """One-step look-ahead on the formulation reward."""

    name = "greedy"
    version = 1

    @dataclass
    class Params:
        """Greedy hyperparameters."""

        # rank by reward per second of flight (moves differ in cost); false: by raw reward,
        # the ablation `planner=greedy_raw` (docs/calibration_report.md)
        per_cost: bool = True

    def plan(self, ctx: PlanningContext) -> int:
        valid = np.flatnonzero(ctx.valid_mask)
        scores = one_step_scores(ctx, self.formulation, valid, per_cost=self.params.per_cost)
        return int(valid[first_best(scores)])
