"""The conformance checks (ippbench/conformance.py, and the pytest suite ippbench/testing.py
that calls them) really fail broken planners, and the registry is strict.

Each broken planner breaks exactly one rule; the matching check must raise, and a correct
control planner must pass the same checks, so a failure is due to the planted bug.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass

import numpy as np
import pytest

from ippbench.conformance import ConformanceError, check_planner
from ippbench.errors import IppbenchError
from ippbench.planner import Planner
from ippbench.registry import PlannerRegistry, registry
from ippbench.sensors import Measurement
from ippbench.testing import PlannerConformance

pytestmark = pytest.mark.unit


class _FirstValid(Planner):
    """Correct control: the first valid action."""

    name = "_test_first_valid"

    def plan(self, ctx):
        return int(np.flatnonzero(ctx.valid_mask)[0])


class _InvalidAction(Planner):
    name = "_test_broken_invalid_action"

    def plan(self, ctx):
        invalid = np.flatnonzero(~ctx.valid_mask)
        return int(invalid[0]) if len(invalid) else len(ctx.valid_mask)


class _GlobalRng(Planner):
    name = "_test_broken_global_rng"

    def plan(self, ctx):
        valid = np.flatnonzero(ctx.valid_mask)
        return int(valid[int(np.random.rand() * len(valid))])  # noqa: NPY002 - the bug


class _MutatesBelief(Planner):
    name = "_test_broken_mutates_belief"

    def plan(self, ctx):
        a = int(np.flatnonzero(ctx.valid_mask)[0])
        sites = ctx.sites(a)
        values = np.zeros(len(sites), dtype=np.int64 if ctx.spec.feature == "discrete"
                          else float)
        ctx.belief.update(Measurement(sites, values))  # the bug: planners must only simulate
        return a


class _Nondeterministic(Planner):
    """Hidden process-global state: the n-th mission this class plans differs from the first,
    whatever the seed (as a clock or ``id(object())`` would, but without flakiness)."""

    name = "_test_broken_nondeterministic"
    _missions = itertools.count()

    def reset(self, spec, formulation, rng):
        super().reset(spec, formulation, rng)
        self._offset = next(type(self)._missions)

    def plan(self, ctx):
        valid = np.flatnonzero(ctx.valid_mask)
        return int(valid[(self._offset + ctx.step) % len(valid)])


class _Unpicklable(_FirstValid):
    name = "_test_broken_unpicklable"

    def __init__(self, **params):
        super().__init__(**params)
        self.callback = lambda x: x  # lambdas do not pickle


class _ClaimsContinuousOnly(_FirstValid):
    """Declares continuous-only support but its reset never checks (skips super().reset)."""

    name = "_test_broken_no_refusal"
    feature_types = frozenset({"continuous"})

    def reset(self, spec, formulation, rng):
        self.spec, self.formulation, self.rng = spec, formulation, rng


class _ParamsDoNotRoundTrip(_FirstValid):
    name = "_test_broken_params"

    @dataclass
    class Params:
        depth: int = 2

    def get_params(self):
        return {"depth": self.params.depth + 1}


BROKEN = (_FirstValid, _InvalidAction, _GlobalRng, _MutatesBelief, _Nondeterministic,
          _Unpicklable, _ClaimsContinuousOnly, _ParamsDoNotRoundTrip)
for _cls in BROKEN:
    if _cls.name not in registry.names():  # the module may be imported twice
        registry.register(_cls.name, _cls, source="tests/test_conformance_catches_bugs.py")


def suite(planner_name: str) -> PlannerConformance:
    cls = type(f"Conformance_{planner_name}", (PlannerConformance,),
               {"planner_name": planner_name})
    return cls()


CONTROL = suite(_FirstValid.name)


def test_control_planner_passes_all_checks():
    CONTROL.test_valid_actions_and_budget("ours")
    CONTROL.test_valid_actions_and_budget("prev")
    CONTROL.test_same_seed_same_trajectory()
    CONTROL.test_global_rng_untouched()
    CONTROL.test_plan_does_not_mutate_belief()
    CONTROL.test_params_round_trip()
    CONTROL.test_picklable()


def test_catches_invalid_actions():
    with pytest.raises(AssertionError, match="invalid action"):
        suite(_InvalidAction.name).test_valid_actions_and_budget("ours")


def test_catches_global_rng():
    s = suite(_GlobalRng.name)
    s.test_valid_actions_and_budget("ours")  # otherwise a legal planner
    with pytest.raises(AssertionError):
        s.test_global_rng_untouched()


def test_catches_belief_mutation():
    s = suite(_MutatesBelief.name)
    s.test_global_rng_untouched()
    with pytest.raises(AssertionError, match="mutated"):
        s.test_plan_does_not_mutate_belief()


def test_catches_nondeterminism():
    s = suite(_Nondeterministic.name)
    s.test_valid_actions_and_budget("ours")
    with pytest.raises(AssertionError):
        s.test_same_seed_same_trajectory()


def test_catches_unpicklable():
    with pytest.raises(AssertionError, match="a fresh planner does not pickle"):
        suite(_Unpicklable.name).test_picklable()


def test_catches_missing_refusal():
    # the class-level check refuses, but reset() does not
    with pytest.raises(AssertionError, match=r"reset\(\) accepted a discrete mission"):
        suite(_ClaimsContinuousOnly.name).test_refuses_unsupported_missions()


def test_catches_params_round_trip():
    with pytest.raises(AssertionError, match="does not round-trip"):
        suite(_ParamsDoNotRoundTrip.name).test_params_round_trip()


# --- check_planner: the same checks without pytest, all failures in one error -----------------
def test_check_planner_passes_a_correct_planner_and_names_what_ran():
    ran = check_planner(_FirstValid)
    assert ran == ["valid_actions_and_budget[ours]", "valid_actions_and_budget[prev]",
                   "same_seed_same_trajectory", "global_rng_untouched",
                   "plan_does_not_mutate_belief", "params_round_trip", "picklable",
                   "refuses_unsupported_missions"]


class _TwoBugs(_ParamsDoNotRoundTrip):
    """Its parameters do not round-trip and it does not pickle: two rules broken."""

    name = "_test_broken_two_bugs"

    def __init__(self, **params):
        super().__init__(**params)
        self.callback = lambda x: x


def test_check_planner_lists_every_failure_in_one_error():
    with pytest.raises(ConformanceError) as info:
        check_planner(_TwoBugs)
    failed = [check for check, _ in info.value.failures]
    assert failed == ["params_round_trip", "picklable"]
    first, *rest = str(info.value).splitlines()
    assert first.startswith("planner '_test_broken_two_bugs' (")
    assert first.endswith("_TwoBugs) failed 2 of 8 conformance checks:")
    assert rest[0].startswith("  - params_round_trip: get_params() does not round-trip")
    assert rest[1].startswith("  - picklable: a fresh planner does not pickle")
    assert isinstance(info.value, IppbenchError)


def test_check_planner_reports_a_crash_as_a_failure_and_refuses_non_planners():
    class Crashes(_FirstValid):
        name = "_test_crashes"

        def plan(self, ctx):
            raise ZeroDivisionError("boom")

    with pytest.raises(ConformanceError, match="raised ZeroDivisionError: boom"):
        check_planner(Crashes)
    with pytest.raises(ConformanceError, match=r"not a subclass of ippbench\.planner\.Planner"):
        check_planner(dict)
    with pytest.raises(ConformanceError, match=re.escape(
            "cannot be built with {'depth': 3}: planner '_test_first_valid' has no parameter "
            "'depth'")):
        check_planner(_FirstValid, {"depth": 3})


# --- registry ---------------------------------------------------------------------------------
def test_duplicate_registration_raises():
    reg = PlannerRegistry(group=None)
    reg.register("alpha", _FirstValid)
    with pytest.raises(IppbenchError, match="'alpha' is registered twice"):
        reg.register("alpha", "somewhere:Else")
    with pytest.raises(IppbenchError, match="registered twice"):
        registry.register("greedy", _FirstValid)


def test_unknown_name_lists_known_and_suggests():
    reg = PlannerRegistry(group=None)
    for n in ("greedy", "coverage", "mcts"):
        reg.register(n, f"ippbench.planners.{n}:X")
    with pytest.raises(IppbenchError, match=r"known: coverage, greedy, mcts\. Did you mean "
                                            r"'greedy'\?"):
        reg.get("gredy")
    with pytest.raises(IppbenchError, match=r"unknown planner 'zzz'; known: coverage"):
        reg.get("zzz")
    with pytest.raises(IppbenchError, match="Did you mean 'coverage'"):
        registry.make("coverag")


def test_registry_checks_declared_name_and_targets():
    reg = PlannerRegistry(group=None)
    reg.register("other_name", _FirstValid)
    with pytest.raises(IppbenchError, match="declares name='_test_first_valid'"):
        reg.get("other_name")
    reg.register("missing", "no_such_module_xyz:Planner")
    with pytest.raises(IppbenchError, match="cannot be loaded"):
        reg.get("missing")


def test_unknown_parameter_suggests():
    with pytest.raises(IppbenchError, match=r"no parameter 'per_cots'.*Did you mean 'per_cost'"):
        registry.make("greedy", per_cots=True)


def test_registry_reports_every_entry_point_conflict_and_never_answers_partially(monkeypatch):
    # two distributions both claim "dup", a third claims "greedy" twice: one error naming
    # both conflicts, on every call (a partial list after the first error would hide them)
    from types import SimpleNamespace

    import ippbench.registry as reg_mod

    def ep(name, value, dist):
        return SimpleNamespace(name=name, value=value, dist=SimpleNamespace(name=dist))

    eps = [ep("dup", "a:A", "pkg-a"), ep("ok", "c:C", "pkg-c"), ep("dup", "b:B", "pkg-b"),
           ep("greedy", "d:D", "pkg-d"), ep("greedy", "e:E", "pkg-e")]
    monkeypatch.setattr(reg_mod, "entry_points", lambda group: eps)
    reg = PlannerRegistry(group="test.group")
    for _ in range(2):
        with pytest.raises(IppbenchError) as err:
            reg.names()
        msg = str(err.value)
        assert "'dup': a:A (entry point of pkg-a) and b:B (entry point of pkg-b)" in msg
        assert "'greedy': d:D (entry point of pkg-d) and e:E (entry point of pkg-e)" in msg
