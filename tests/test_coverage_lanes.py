"""Coverage's lane rule for a point sensor: the densest lawnmower whose whole flight fits the
budget (a point sensor has no footprint to set lanes by)."""

from __future__ import annotations

import numpy as np
import pytest

from ippbench.conformance import small_mission
from ippbench.formulations import make_formulation
from ippbench.planners.coverage import lane_waypoints, path_cost
from ippbench.registry import registry


def _lanes(planner) -> int:
    """Lane spacing (lattice steps) of the planner's pattern: the gap between lane 1 and 2."""
    w = np.array(planner.waypoints)
    axis = 0 if w[0, 0] == w[1, 0] else 1  # lanes run along rows (constant row) or columns
    return int(abs(w[2, axis] - w[0, axis]))


@pytest.mark.parametrize("budget_s", [40.0, 80.0, 160.0])
def test_point_sensor_lanes_are_the_densest_pattern_that_fits_the_budget(budget_s):
    mission = small_mission("continuous", index=0, budget_s=budget_s)
    spec = mission.spec
    planner = registry.make("coverage")
    planner.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    s = _lanes(planner)
    assert planner.pattern_cost_s <= budget_s
    # every denser spacing's cheapest variant overruns the budget (worked out here by
    # enumerating the same patterns independently of the planner's search)
    n, leg = spec.lattice.n, int(spec.actions.radius_steps)
    for denser in range(1, s):
        costs = [path_cost(spec, spec.start, lane_waypoints(n, denser, t, fr, fc, leg))
                 for t in (False, True) for fr in (False, True) for fc in (False, True)]
        assert min(costs) > budget_s, (denser, min(costs))
    # and it equals the explicit fit_budget option
    explicit = registry.make("coverage", fit_budget=True)
    explicit.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    assert explicit.waypoints == planner.waypoints


def test_more_budget_gives_denser_point_sensor_lanes():
    spacings = []
    for budget_s in (40.0, 400.0):
        spec = small_mission("continuous", index=0, budget_s=budget_s).spec
        planner = registry.make("coverage")
        planner.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
        spacings.append(_lanes(planner))
    assert spacings[1] < spacings[0]


def test_camera_lanes_still_come_from_the_footprint():
    spec = small_mission("discrete", index=0).spec
    planner = registry.make("coverage")
    planner.reset(spec, make_formulation("ours", spec), np.random.default_rng(0))
    width = 2 * spec.sensor.altitude_m * np.tan(np.deg2rad(spec.sensor.fov_deg) / 2)
    assert _lanes(planner) == max(1, int(width // spec.lattice.spacing_m))
