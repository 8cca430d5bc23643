"""Greedy one-step look-ahead planner.

For every valid action, simulate the measurement it would take with the belief's
look-ahead (expected observations for discrete maps), score it with the formulation's
reward, divide by the action's flight time (``per_cost``; moves differ in cost), and take
the best (the reference greedy). Deterministic: ties (scores within a relative 1e-9) go to
the move that removes the most uncertainty from the whole map, then to the lowest action
index (:func:`~ippbench.planner.break_ties`), so a formulation that gives no signal
explores instead of repeating action 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippbench.mission import PlanningContext
from ippbench.planner import Planner, break_ties, one_step_scores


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
        return int(valid[break_ties(ctx, self.formulation, valid, scores)])
