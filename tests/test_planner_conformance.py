"""Every built-in planner passes the inherited conformance suite."""

from __future__ import annotations

from typing import Any, ClassVar

import pytest

from ippbench.testing import PlannerConformance

pytestmark = pytest.mark.unit


class TestCoverage(PlannerConformance):
    planner_name = "coverage"


class TestGreedy(PlannerConformance):
    planner_name = "greedy"


class TestMCTS(PlannerConformance):
    planner_name = "mcts"
    planner_params: ClassVar[dict[str, Any]] = {"n_simulations": 20, "depth": 3}


class TestCMAES(PlannerConformance):
    planner_name = "cmaes"
    planner_params: ClassVar[dict[str, Any]] = {"horizon": 3, "popsize": 6, "max_iter": 4}
