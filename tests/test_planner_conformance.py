"""Every built-in planner passes the inherited conformance suite."""

from __future__ import annotations

import pytest

from ippbench.testing import PlannerConformance

pytestmark = pytest.mark.unit


class TestCoverage(PlannerConformance):
    planner_name = "coverage"


class TestGreedy(PlannerConformance):
    planner_name = "greedy"
