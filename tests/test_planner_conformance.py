"""Every built-in planner passes the inherited conformance suite."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pytest

from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig
from ippbench.episode import run_episode
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.planners.coverage import footprint_lane_steps, path_cost
from ippbench.registry import registry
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


# --- coverage specifics -----------------------------------------------------------------------
def _mission(feature: str, budget_s: float = 100.0):
    """The benchmark's own geometry: 50 m terrain, 5 m lattice (10×10), 10 m camera at 60°."""
    sensor = SensorConfig(kind="camera", spacing_m=5.0, altitude_m=10.0, fov_deg=60.0) \
        if feature == "discrete" else SensorConfig(kind="point", spacing_m=1.5)
    cfg = MissionConfig(name=feature, feature=feature, side_m=50.0, grid_size=16,
                        lattice_spacing_m=5.0, budget_s=budget_s,
                        map="categorical" if feature == "discrete" else "kf", sensor=sensor)
    return build_mission(cfg, ProtocolConfig(), 0, 0)


def _lanes(waypoints: list[tuple[int, int]]) -> list[int]:
    """The lane coordinate of each lane (waypoints come in pairs: both ends of a lane)."""
    (r0, c0), (r1, c1) = waypoints[0], waypoints[1]
    axis = 0 if r0 == r1 else 1
    assert (c0 != c1) if axis == 0 else (r0 != r1)
    return [wp[axis] for wp in waypoints[::2]]


@pytest.mark.parametrize(("feature", "steps"), [
    # camera: footprint 2·10·tan 30° = 11.55 m; floor(11.55 / 5) = 2 lattice steps (10 m
    # lanes leave no gap between adjacent footprints; 15 m would)
    ("discrete", 2),
])
def test_coverage_lane_spacing_from_the_sensor_footprint(feature, steps):
    mission = _mission(feature)
    spec = mission.spec
    if feature == "discrete":
        assert mission.sensor.footprint_side_m == pytest.approx(20 * np.tan(np.pi / 6))
    assert footprint_lane_steps(spec) == steps
    planner = registry.make("coverage")
    planner.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    lanes = _lanes(planner.waypoints)
    assert len(lanes) == (spec.lattice.n - 1) // steps + 1
    assert set(np.abs(np.diff(lanes))) == {steps}
    # an explicit spacing overrides the footprint
    planner = registry.make("coverage", lane_spacing_steps=3)
    planner.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    assert set(np.abs(np.diff(_lanes(planner.waypoints)))) == {3}


@pytest.mark.parametrize(("feature", "budget_s"), [("discrete", 150.0), ("continuous", 60.0)])
def test_coverage_flies_until_no_action_fits(feature, budget_s):
    mission = _mission(feature, budget_s=budget_s)
    spec = mission.spec
    planner = registry.make("coverage")
    res = run_episode(mission, planner, make_formulation("ours", spec), 1, 2)
    used = res.summary["budget_used_s"]
    assert used <= spec.budget_s + 1e-9
    # no action fits any more, so less than the most expensive action's cost is left
    assert used >= spec.budget_s - spec.action_costs_s.max()
    assert mission.done
    if feature == "discrete":
        # the 10 m-lane pattern ends before 150 s: the planner restarts it, not stops
        assert planner.pattern_cost_s < used


def test_coverage_fit_budget_takes_the_densest_fitting_pattern():
    spec = _mission("discrete", budget_s=100.0).spec
    planner = registry.make("coverage", fit_budget=True)
    planner.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    s = int(np.abs(np.diff(_lanes(planner.waypoints)))[0])
    assert planner.pattern_cost_s <= spec.budget_s
    # the next denser pattern (in its cheapest orientation) would not fit
    assert s > 1
    denser = registry.make("coverage", lane_spacing_steps=s - 1)
    denser.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    assert denser.pattern_cost_s > spec.budget_s
    assert denser.pattern_cost_s == pytest.approx(path_cost(spec, spec.start, denser.waypoints))


def test_coverage_fit_budget_with_explicit_spacing_is_refused():
    with pytest.raises(IppbenchError, match="fit_budget"):
        registry.make("coverage", fit_budget=True, lane_spacing_steps=2)
    registry.make("coverage", fit_budget=True)  # alone, both are fine
    registry.make("coverage", lane_spacing_steps=2)
