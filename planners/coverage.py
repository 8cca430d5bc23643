"""Coverage (lawnmower / boustrophedon) planner, as flown in survey deployments; ignores
the belief.

At reset the planner lays out boustrophedon lanes over the waypoint lattice: lanes ``s``
lattice steps apart, centred in the terrain, along rows or columns, in the orientation and
direction whose whole flight (approach from the start included) is cheapest. The lane
spacing comes from the sensor, as a survey pilot would set it: the widest lattice multiple
that leaves no gap between adjacent lanes' footprints, ``s = max(1, floor(w / spacing))``
with ``w = 2 h tan(FoV/2)`` the camera footprint side (an 11.5 m footprint on a 5 m
lattice gives 10 m lanes). A point sensor has no footprint width to set ``s`` by, so its
lanes are the densest whose whole flight fits the budget: a survey pilot with a point
sensor plans the pattern that covers the whole terrain once in the flight time available,
as densely as that time allows (the finest lattice lanes would spend the budget on a strip
of the terrain and leave the rest unseen). The pattern is flown
until the budget is spent (restarted if it ends early), so a lawnmower that cannot cover
the terrain in time covers what it can; lanes are flown in full-length moves
(:func:`lane_waypoints`). ``lane_spacing_steps`` sets ``s`` explicitly;
``fit_budget=true`` instead takes the densest pattern whose whole flight fits the budget
(the "budget-fitted" baseline; if none fits, the sparsest). Between waypoints the planner
moves with the action that gets closest to the next waypoint (ties: the cheaper move), so
every move is a legal action.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippbench.errors import IppbenchError
from ippbench.mission import MissionSpec, PlanningContext
from ippbench.planner import Planner


def step_towards(spec: MissionSpec, ij: np.ndarray, target: np.ndarray,
                 mask: np.ndarray | None = None) -> int:
    """The action (among ``mask``) that brings ``ij`` closest to ``target``."""
    dest = ij[None, :] + spec.actions.moves
    ok = spec.lattice.contains(dest) if mask is None else mask
    dist = np.hypot(*(dest - target[None, :]).T)
    key = np.where(ok, dist * 1e3 + spec.action_costs_s, np.inf)
    return int(np.argmin(key))


def lane_waypoints(n: int, spacing: int, transpose: bool, flip_rows: bool,
                   flip_cols: bool, leg_steps: int = 1) -> list[tuple[int, int]]:
    """Lattice waypoints of a boustrophedon with lanes ``spacing`` apart on an ``n×n`` lattice.

    Each lane spans the largest multiple of ``leg_steps`` lattice steps that fits (from the
    first column), so a lane is flown in full-length moves only: a stop-and-go UAV pays an
    acceleration overhead per move, and a short remainder move would buy fewer images per
    second than the planners it is compared with (on the default 10-point lattice with
    two-step moves the lanes span 40 of the 45 m; the camera footprint still reaches all
    but the last 1.7 m).
    """
    n_lanes = (n - 1) // spacing + 1
    first = ((n - 1) - (n_lanes - 1) * spacing) // 2
    span = max(1, (n - 1) - (n - 1) % max(1, leg_steps))
    pts: list[tuple[int, int]] = []
    for k in range(n_lanes):
        r = first + k * spacing
        ends = [0, span] if k % 2 == 0 else [span, 0]
        for c in ends:
            rr = n - 1 - r if flip_rows else r
            cc = n - 1 - c if flip_cols else c
            pts.append((cc, rr) if transpose else (rr, cc))
    return pts


def path_cost(spec: MissionSpec, start: tuple[int, int],
              waypoints: list[tuple[int, int]]) -> float:
    """Flight time in seconds of following ``waypoints`` from ``start`` with step_towards."""
    ij, total = np.array(start), 0.0
    for wp in waypoints:
        target = np.array(wp)
        while not np.array_equal(ij, target):
            a = step_towards(spec, ij, target)
            total += float(spec.action_costs_s[a])
            ij = spec.destination(ij, a)
    return total


def footprint_lane_steps(spec: MissionSpec) -> int:
    """Lane spacing in lattice steps from the sensor footprint (see the module docstring)."""
    s = spec.sensor
    width = 2.0 * s.altitude_m * np.tan(np.deg2rad(s.fov_deg) / 2.0) if s.kind == "camera" \
        else 0.0
    return max(1, int(np.floor(width / spec.lattice.spacing_m + 1e-9)))


class CoveragePlanner(Planner):
    """Lawnmower coverage with lanes from the sensor footprint, flown until the budget ends."""

    name = "coverage"
    version = 3

    @dataclass
    class Params:
        """Coverage hyperparameters."""

        # None: from the sensor (camera: its footprint; point: the densest pattern whose
        # whole flight fits the budget)
        lane_spacing_steps: int | None = None
        fit_budget: bool = False  # densest pattern whose whole flight fits the budget

    def validate_params(self) -> None:
        s = self.params.lane_spacing_steps
        if s is not None and (int(s) != s or s < 1):
            raise IppbenchError(f"planner.params.lane_spacing_steps must be an integer >= 1 or "
                                f"null, got {s!r}")
        if s is not None and self.params.fit_budget:
            raise IppbenchError("planner.params.fit_budget=true chooses the lane spacing "
                                f"itself; leave lane_spacing_steps null (got {s!r})")

    def reset(self, spec: MissionSpec, formulation, rng: np.random.Generator) -> None:
        super().reset(spec, formulation, rng)
        n = spec.lattice.n
        fit = self.params.fit_budget or (self.params.lane_spacing_steps is None
                                         and spec.sensor.kind == "point")
        if fit:
            spacings = list(range(1, max(n, 2)))
        else:
            spacings = [self.params.lane_spacing_steps or footprint_lane_steps(spec)]
        best = None
        for s in spacings:
            leg = int(np.floor(spec.actions.radius_steps + 1e-9))
            variants = [lane_waypoints(n, min(s, max(n - 1, 1)), t, fr, fc, leg)
                        for t in (False, True) for fr in (False, True) for fc in (False, True)]
            costs = [path_cost(spec, spec.start, v) for v in variants]
            i = int(np.argmin(costs))
            best = (variants[i], costs[i])
            if costs[i] <= spec.budget_s:
                break
        self.waypoints = best[0]
        self.pattern_cost_s = best[1]
        self._next = 0

    def plan(self, ctx: PlanningContext) -> int:
        ij = np.array(ctx.position)
        while self._next < len(self.waypoints) and \
                np.array_equal(ij, np.array(self.waypoints[self._next])):
            self._next += 1
        if self._next >= len(self.waypoints):  # pattern finished with budget left: restart it
            self._next = 0
            if np.array_equal(ij, np.array(self.waypoints[0])):
                self._next = 1 % len(self.waypoints)
        return step_towards(self.spec, ij, np.array(self.waypoints[self._next]), ctx.valid_mask)
