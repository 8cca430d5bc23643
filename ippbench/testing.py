"""Planner conformance suite for pytest, inherited by every planner's tests (like
scikit-learn's ``parametrize_with_checks`` and Hydra's launcher tests).

Use it from a pytest module::

    from ippbench.testing import PlannerConformance

    class TestMyPlanner(PlannerConformance):
        planner_name = "my_planner"      # registered name
        planner_params = {"depth": 2}    # optional hyperparameters for fast tests

The tests are generated from :data:`ippbench.conformance.CHECKS`, one ``test_<check>`` per
check (a check that runs per formulation is parametrised over
:data:`~ippbench.conformance.FORMULATIONS` and skipped for those the planner does not
serve), so a check added there is a test here. The rules are stated in
:mod:`ippbench.conformance`, which needs no pytest
(:func:`ippbench.conformance.check_planner` runs them all at once).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import pytest

from ippbench import conformance
from ippbench.conformance import CHECKS, FORMULATIONS, NOT_APPLICABLE
from ippbench.registry import registry


class PlannerConformance:
    """Inherit and set :attr:`planner_name` (and :attr:`planner_params`)."""

    planner_name: ClassVar[str] = ""
    planner_params: ClassVar[dict[str, Any]] = {}
    #: Formulations to check the planner under; ``None``: those it serves
    #: (:func:`ippbench.conformance.served_formulations`). The single-formulation checks
    #: use the first one.
    formulations: ClassVar[tuple[str, ...] | None] = None

    def _formulations(self) -> tuple[str, ...]:
        if self.formulations is not None:
            return tuple(self.formulations)
        return conformance.served_formulations(registry.get(self.planner_name))

    def _run(self, name: str, check: Callable[..., None], formulation: str | None) -> None:
        cls = registry.get(self.planner_name)
        served = self._formulations()
        if formulation is not None and formulation not in served:
            pytest.skip(f"{self.planner_name} does not use formulation {formulation}")
        reason = NOT_APPLICABLE[name](cls) if name in NOT_APPLICABLE else None
        if reason:
            pytest.skip(reason)
        check(cls, self.planner_params, formulation or served[0])


def _make_test(name: str, check: Callable[..., None], per_formulation: bool) -> Callable:
    """The test method ``test_<name>`` running ``check`` (per formulation, or once)."""
    if per_formulation:
        @pytest.mark.parametrize("formulation", FORMULATIONS)
        def test(self, formulation: str) -> None:
            self._run(name, check, formulation)
    else:
        def test(self) -> None:
            self._run(name, check, None)
    test.__name__ = test.__qualname__ = f"test_{name}"
    test.__doc__ = check.__doc__
    return test


for _name, _check, _per_formulation in CHECKS:
    setattr(PlannerConformance, f"test_{_name}", _make_test(_name, _check, _per_formulation))
