"""Planner conformance suite, inherited by every planner's tests (like scikit-learn's
estimator checks and Hydra's launcher tests).

Use it from a pytest module::

    from ippbench.testing import PlannerConformance

    class TestMyPlanner(PlannerConformance):
        planner_name = "my_planner"      # registered name
        planner_params = {"depth": 2}    # optional hyperparameters for fast tests

Checks: only valid actions, the budget is never exceeded, the same seed gives the same
trajectory, global RNG state (``random``, ``np.random``) is untouched, the live belief is
never mutated by ``plan``, parameters round-trip, the planner pickles before and after a
mission (the joblib launcher needs it), and missions of unsupported feature types are
refused with :class:`~ippbench.errors.IppbenchError`.
"""

from __future__ import annotations

import copy
import pickle
import random
from typing import Any, ClassVar

import numpy as np
import pytest

from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig
from ippbench.episode import run_episode
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.mission import Mission
from ippbench.registry import registry
from ippbench.seeding import mission_seed


def small_mission_config(feature: str, grid_size: int = 12, budget_s: float = 40.0
                         ) -> MissionConfig:
    """A small, fast mission of either feature type for tests (20 m terrain, 4 m lattice)."""
    if feature == "continuous":
        return MissionConfig(name="continuous", feature=feature, side_m=20.0,
                             grid_size=grid_size, lattice_spacing_m=4.0, budget_s=budget_s,
                             map="kf", sensor=SensorConfig(kind="point", spacing_m=2.0))
    return MissionConfig(name="discrete", feature=feature, side_m=20.0, grid_size=grid_size,
                         lattice_spacing_m=4.0, budget_s=budget_s, map="categorical",
                         sensor=SensorConfig(kind="camera", altitude_m=4.0))


def small_mission(feature: str, index: int = 0, seed: int = 0, **kw) -> Mission:
    from ippbench.missions.builders import build_mission

    return build_mission(small_mission_config(feature, **kw), ProtocolConfig(), seed, index)


def belief_fingerprint(belief) -> tuple:
    """Arrays that define a belief's state, copied (for "not mutated" checks)."""
    if belief.feature == "continuous":
        return (np.array(belief.mean, copy=True), np.array(belief.variance, copy=True),
                getattr(belief, "version", None))
    return (np.array(belief.probs, copy=True), getattr(belief, "version", None))


class PlannerConformance:
    """Inherit and set :attr:`planner_name` (and :attr:`planner_params`)."""

    planner_name: ClassVar[str] = ""
    planner_params: ClassVar[dict[str, Any]] = {}
    #: Formulations the planner serves; the single-formulation checks use the first one.
    formulations: ClassVar[tuple[str, ...]] = ("ours", "prev")

    # --- helpers -------------------------------------------------------------------------
    def make(self):
        return registry.make(self.planner_name, **self.planner_params)

    @property
    def supported(self) -> list[str]:
        return sorted(registry.get(self.planner_name).feature_types)

    def episode(self, feature: str, formulation: str | None = None, index: int = 0,
                planner=None, planner_seed: int = 7):
        formulation = formulation or self.formulations[0]
        mission = small_mission(feature, index)
        planner = self.make() if planner is None else planner
        return run_episode(mission, planner, make_formulation(formulation, mission.spec),
                           mission_seed(0, "static", feature, index, "sensor"),
                           planner_seed), mission

    # --- checks --------------------------------------------------------------------------
    @pytest.mark.parametrize("formulation", ["ours", "prev"])
    def test_valid_actions_and_budget(self, formulation):
        if formulation not in self.formulations:
            pytest.skip(f"{self.planner_name} does not use formulation {formulation}")
        for feature in self.supported:
            mission = small_mission(feature, 1)
            planner = self.make()
            ctx = mission.reset(seed=1)
            planner.reset(mission.spec, make_formulation(formulation, mission.spec),
                          np.random.default_rng(3))
            n = 0
            while not mission.done:
                a = planner.plan(ctx)
                assert isinstance(a, int | np.integer), f"plan() returned {type(a)}"
                assert ctx.valid_mask[a], f"invalid action {a} at step {n}"
                mission.step(a)
                ctx = mission.context()
                n += 1
                assert mission.budget_left_s >= -1e-9, "budget exceeded"
            assert n >= 1
            assert mission.budget_used_s <= mission.spec.budget_s + 1e-9

    def test_same_seed_same_trajectory(self):
        for feature in self.supported:
            a, _ = self.episode(feature, planner_seed=11)
            b, _ = self.episode(feature, planner_seed=11)
            assert [r["action"] for r in a.steps] == [r["action"] for r in b.steps]
            for k in ("ii", "unc", "n_steps", "budget_used_s"):
                assert a.summary[k] == b.summary[k] or (np.isnan(a.summary[k])
                                                        and np.isnan(b.summary[k]))

    def test_global_rng_untouched(self):
        random.seed(123)
        np.random.seed(123)  # noqa: NPY002 - checking that the legacy global state is unused
        py_state, np_state = random.getstate(), np.random.get_state()  # noqa: NPY002
        for feature in self.supported:
            self.episode(feature)
        assert random.getstate() == py_state
        after = np.random.get_state()  # noqa: NPY002
        assert all(np.array_equal(x, y) for x, y in zip(np_state, after, strict=True))

    def test_plan_does_not_mutate_belief(self):
        for feature in self.supported:
            mission = small_mission(feature, 2)
            planner = self.make()
            ctx = mission.reset(seed=2)
            planner.reset(mission.spec, make_formulation(self.formulations[0], mission.spec),
                          np.random.default_rng(0))
            for _ in range(3):
                if mission.done:
                    break
                before = belief_fingerprint(mission.belief)
                a = planner.plan(ctx)
                after = belief_fingerprint(mission.belief)
                for x, y in zip(before, after, strict=True):
                    assert np.array_equal(x, y), "plan() mutated the live belief"
                mission.step(a)
                ctx = mission.context()

    def test_params_round_trip(self):
        planner = self.make()
        params = planner.get_params()
        clone = registry.make(self.planner_name, **params)
        assert clone.get_params() == params
        with pytest.raises(IppbenchError, match="no parameter"):
            registry.make(self.planner_name, not_a_parameter=1)

    def test_picklable(self):
        planner = self.make()
        clone = pickle.loads(pickle.dumps(planner))
        assert clone.get_params() == planner.get_params()
        feature = self.supported[0]
        res, _ = self.episode(feature, planner=planner)
        used = pickle.loads(pickle.dumps(planner))
        res2, _ = self.episode(feature, planner=copy.deepcopy(used))
        assert [r["action"] for r in res.steps] == [r["action"] for r in res2.steps]

    def test_refuses_unsupported_missions(self):
        cls = registry.get(self.planner_name)
        unsupported = [f for f in ("continuous", "discrete") if f not in cls.feature_types]
        if not unsupported:
            pytest.skip(f"{self.planner_name} supports every feature type")
        for feature in unsupported:
            mission = small_mission(feature)
            with pytest.raises(IppbenchError, match=self.planner_name):
                cls.check_supports(mission.spec)
            with pytest.raises(IppbenchError):
                self.make().reset(mission.spec,
                                  make_formulation(self.formulations[0], mission.spec),
                                  np.random.default_rng(0))
