"""Planner conformance suite for pytest, inherited by every planner's tests (like
scikit-learn's estimator checks and Hydra's launcher tests).

Use it from a pytest module::

    from ippbench.testing import PlannerConformance

    class TestMyPlanner(PlannerConformance):
        planner_name = "my_planner"      # registered name
        planner_params = {"depth": 2}    # optional hyperparameters for fast tests

Each test calls one check of :mod:`ippbench.conformance`, where the rules are stated; that
module needs no pytest (:func:`ippbench.conformance.check_planner` runs them all at once).
"""

from __future__ import annotations

from typing import Any, ClassVar

import pytest

from ippbench import conformance
from ippbench.conformance import FORMULATIONS
from ippbench.registry import registry


class PlannerConformance:
    """Inherit and set :attr:`planner_name` (and :attr:`planner_params`)."""

    planner_name: ClassVar[str] = ""
    planner_params: ClassVar[dict[str, Any]] = {}
    #: Formulations the planner serves; the single-formulation checks use the first one.
    formulations: ClassVar[tuple[str, ...]] = FORMULATIONS

    def _check(self, check, formulation: str | None = None) -> None:
        check(registry.get(self.planner_name), self.planner_params,
              formulation or self.formulations[0])

    @pytest.mark.parametrize("formulation", FORMULATIONS)
    def test_valid_actions_and_budget(self, formulation):
        if formulation not in self.formulations:
            pytest.skip(f"{self.planner_name} does not use formulation {formulation}")
        self._check(conformance.check_valid_actions_and_budget, formulation)

    def test_same_seed_same_trajectory(self):
        self._check(conformance.check_same_seed_same_trajectory)

    def test_global_rng_untouched(self):
        self._check(conformance.check_global_rng_untouched)

    def test_plan_does_not_mutate_belief(self):
        self._check(conformance.check_plan_does_not_mutate_belief)

    def test_params_round_trip(self):
        self._check(conformance.check_params_round_trip)

    def test_picklable(self):
        self._check(conformance.check_picklable)

    def test_refuses_unsupported_missions(self):
        if set(conformance.supported_features(registry.get(self.planner_name))) \
                >= {"continuous", "discrete"}:
            pytest.skip(f"{self.planner_name} supports every feature type")
        self._check(conformance.check_refuses_unsupported_missions)
