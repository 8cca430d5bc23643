"""A mission: the environment a planner acts in.

:class:`MissionSpec` is everything a planner may know about a mission (geometry, budget,
sensor, map hyperparameters, start); the ground truth stays inside :class:`Mission`. The
mission looks like a Gymnasium env: ``reset(seed=…)`` then ``step(action)``. The mission,
never the planner, charges flight time against the budget; it ends when no action fits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields, make_dataclass, replace

import numpy as np

from ippbench.config import SensorConfig
from ippbench.errors import IppbenchError, check_integer, check_positive, check_range
from ippbench.geometry import ActionSet, Grid, Kinematics, Lattice, move_costs
from ippbench.maps import CategoricalBelief, GPBelief, KalmanBelief
from ippbench.sensors import CameraSensor, Measurement, PointSensor, Sensor, Sites

FEATURES = ("continuous", "discrete")
MAP_KINDS = {"continuous": ("kf", "gp"), "discrete": ("categorical",)}
SENSOR_KINDS = {"continuous": ("point", "camera"), "discrete": ("camera",)}
#: Slack of every budget test (s): a move whose flight time equals the budget left up to
#: round-off still fits.
BUDGET_TOLERANCE_S = 1e-9


#: The mission's sensor parameters: the fields and defaults of the config schema
#: :class:`~ippbench.config.SensorConfig`, frozen (the mission builder resolves ``spacing_m``).
#: A frozen copy, not the schema itself, because a :class:`MissionSpec` is an immutable,
#: hashable value handed to every planner, while the schema cannot be frozen: OmegaConf makes
#: a frozen dataclass read-only, and no YAML file or override could then set a field.
SensorSpec = make_dataclass("SensorSpec", [(f.name, f.type, field(default=f.default))
                                           for f in fields(SensorConfig)], frozen=True,
                            namespace={"__module__": __name__,  # pickled by reference
                                       "__doc__": "Sensor parameters (ippbench.sensors)."})


@dataclass(frozen=True)
class MissionSpec:
    """Everything a planner may know about one mission.

    Attributes:
        feature: ``"continuous"`` or ``"discrete"``.
        grid, lattice, actions, kinematics: Geometry (see :mod:`ippbench.geometry`).
        budget_s: Flight-time budget ``B`` in seconds.
        map_kind: ``kf`` or ``gp`` (continuous), ``categorical`` (discrete).
        sensor: Sensor parameters (:data:`SensorSpec`, ``spacing_m`` set).
        f_th: Interest threshold in ``[0, 1]`` (continuous); the source of every belief's
            threshold (:meth:`make_belief`).
        l_gp: Matérn-3/2 lengthscale of the map prior in normalised units (continuous).
        interesting_classes: ``F_I`` (discrete), sorted class ids.
        n_classes: ``K`` (discrete).
        signal_var, prior_mean: GP prior ``σ_f²`` and mean.
        start: Start lattice index ``(row, col)``.
        protocol, mission_index, root_seed, terrain: Provenance of this mission.
        observable: Cells with data, flat bool ``(G*G,)`` (read-only), or ``None``: every
            cell. No-data cells of a raster are out of the mission: the sensor measures
            nothing there and no formulation rewards them (known before flight, as a survey
            area's outline is), besides never being scored.
        action_costs_s, move_lengths_m: Every action's flight time (s) and segment length
            (m), shape ``(A,)``, read-only; ``cheapest_move_s`` their smallest cost. Derived.
    """

    feature: str
    grid: Grid
    lattice: Lattice
    actions: ActionSet
    kinematics: Kinematics
    budget_s: float
    map_kind: str
    sensor: SensorSpec
    start: tuple[int, int]
    f_th: float = 0.4
    l_gp: float = 0.35
    interesting_classes: tuple[int, ...] = ()
    n_classes: int = 3
    signal_var: float = 1.0 / 12.0
    prior_mean: float = 0.5
    protocol: str = "static"
    mission_index: int = 0
    root_seed: int = 0
    terrain: str = ""
    observable: np.ndarray | None = field(default=None, repr=False, compare=False)
    action_costs_s: np.ndarray = field(init=False, repr=False, compare=False)
    move_lengths_m: np.ndarray = field(init=False, repr=False, compare=False)
    cheapest_move_s: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.feature not in FEATURES:
            raise IppbenchError(f"mission.feature must be one of {FEATURES}, got {self.feature!r}")
        if self.map_kind not in MAP_KINDS[self.feature]:
            raise IppbenchError(f"mission.map must be one of {MAP_KINDS[self.feature]} for "
                                f"{self.feature} missions, got {self.map_kind!r}")
        if self.sensor.kind not in SENSOR_KINDS[self.feature]:
            raise IppbenchError(f"sensor.kind must be one of {SENSOR_KINDS[self.feature]} for "
                                f"{self.feature} missions, got {self.sensor.kind!r}")
        check_positive("mission.budget_s", self.budget_s)
        check_range("f_th", self.f_th, 0.0, 1.0)
        check_positive("mission.signal_var", self.signal_var)
        if self.feature == "continuous":
            check_positive("l_gp", self.l_gp)
        else:
            check_integer("mission.n_classes", self.n_classes, 2)
            cls = self.interesting_classes
            if not cls or any(c < 0 or c >= self.n_classes for c in cls):
                raise IppbenchError(f"interesting classes must be a non-empty subset of "
                                    f"0..{self.n_classes - 1}, got {cls!r}")
        if not bool(self.lattice.contains(np.array(self.start))):
            raise IppbenchError(f"start {self.start} lies outside the {self.lattice.n}x"
                                f"{self.lattice.n} waypoint lattice")
        if self.observable is not None:
            obs = np.array(self.observable, bool).ravel()
            if obs.shape != (self.grid.n_cells,):
                raise IppbenchError(f"observable cells must have shape ({self.grid.n_cells},), "
                                    f"got {obs.shape}")
            obs.flags.writeable = False
            object.__setattr__(self, "observable", obs)
        # per-action tables, fixed for the mission (look-aheads read them per simulated move)
        costs = move_costs(self.lattice, self.actions, self.kinematics)
        lengths = np.hypot(*self.actions.moves.T) * self.lattice.spacing_m
        for name, table in (("action_costs_s", costs), ("move_lengths_m", lengths)):
            table.flags.writeable = False
            object.__setattr__(self, name, table)
        object.__setattr__(self, "cheapest_move_s", float(costs.min()))

    @property
    def n_actions(self) -> int:
        return self.actions.n_actions

    @property
    def f_th_encoded(self) -> float:
        """``f_th`` as the unified state encodes it: ``1 − |F_I|/K`` for discrete missions."""
        if self.feature == "continuous":
            return float(self.f_th)
        return 1.0 - len(self.interesting_classes) / self.n_classes

    @property
    def l_gp_encoded(self) -> float:
        """``l_GP`` as the unified state encodes it: 0 for occupancy maps."""
        return float(self.l_gp) if self.feature == "continuous" else 0.0

    def destination(self, ij: tuple[int, int] | np.ndarray, action: int) -> np.ndarray:
        """Lattice index reached by ``action`` from ``ij``, shape ``(2,)`` (may be outside)."""
        return np.asarray(ij) + self.actions.moves[action]

    def fits_budget(self, cost_s, budget_left_s) -> np.ndarray | bool:
        """Whether flight time ``cost_s`` fits ``budget_left_s`` (arrays broadcast), up to
        :data:`BUDGET_TOLERANCE_S`, the test :meth:`valid_mask` applies to every action
        (written out there, where one point is a hot path); planners use it for paths."""
        return np.asarray(cost_s) <= np.asarray(budget_left_s) + BUDGET_TOLERANCE_S

    def valid_mask(self, ij: tuple[int, int] | np.ndarray, budget_left_s) -> np.ndarray:
        """Actions that stay on the lattice and fit the remaining budget.

        Args:
            ij: A lattice point ``(row, col)``, shape ``(2,)``, or ``B`` of them, ``(B, 2)``.
            budget_left_s: Seconds left: a number, or an array of shape ``(B,)`` with ``B``
                points.

        Returns:
            Shape ``(A,)``, or ``(B, A)`` for ``B`` points.
        """
        dest = np.asarray(ij)[..., None, :] + self.actions.moves
        if isinstance(budget_left_s, np.ndarray):  # one budget per point; the scalar case
            budget_left_s = budget_left_s[..., None]  # is a hot path and skips this
        return self.lattice.contains(dest) & (self.action_costs_s
                                              <= budget_left_s + BUDGET_TOLERANCE_S)

    def any_move_fits(self, budget_left_s: float) -> bool:
        """``valid_mask(ij, budget_left_s).any()`` for every ``ij``: a one-step move, the
        cheapest there is, stays on a lattice of two or more points a side from anywhere on
        it, so only the budget decides, not the position."""
        return self.lattice.n >= 2 and bool(self.fits_budget(self.cheapest_move_s,
                                                             budget_left_s))

    def make_sensor(self) -> Sensor:
        s = self.sensor
        if s.kind == "point":
            return PointSensor(self.grid, self.feature, spacing_m=s.spacing_m,
                               noise_std=s.noise_std, observable=self.observable)
        return CameraSensor(self.grid, self.feature, spacing_m=s.spacing_m,
                            altitude_m=s.altitude_m, fov_deg=s.fov_deg, noise_std=s.noise_std,
                            flip_prob=s.flip_prob, n_classes=self.n_classes,
                            observable=self.observable)

    def make_belief(self, sensor: Sensor):
        """A fresh prior belief of this mission's map kind.

        The one place a mission's threshold :attr:`f_th` enters a map: a Gaussian belief
        keeps it to compute ``p_I`` (eq. 5), and its views and snapshots take the belief's
        (see :mod:`ippbench.formulations`).
        """
        if self.map_kind == "kf":
            return KalmanBelief(self.grid.centres, self.l_gp, self.signal_var, self.prior_mean,
                                self.f_th)
        if self.map_kind == "gp":
            return GPBelief(self.grid.centres, self.l_gp, self.signal_var, self.prior_mean,
                            self.f_th)
        return CategoricalBelief(self.grid.n_cells, self.n_classes,
                                 np.array(self.interesting_classes), sensor.confusion)


@dataclass(frozen=True)
class PlanningContext:
    """What a planner sees when asked for the next action (all read-only).

    Attributes:
        spec: The mission spec.
        belief: The live belief; use ``belief.simulate(...)`` for look-ahead, never update.
        position: Current lattice index ``(row, col)``.
        budget_left_s: Remaining flight-time budget in seconds.
        valid_mask: Valid actions now, shape ``(A,)``, bool.
        step: Number of actions executed so far.
        sensor: The mission's sensor, for :meth:`sites` of hypothetical moves.
        carry_m: Metres flown since the sensor's last capture (it captures every
            ``spacing_m`` of path, the spacing carried across moves: :mod:`ippbench.sensors`).
    """

    spec: MissionSpec
    belief: object
    position: tuple[int, int]
    budget_left_s: float
    valid_mask: np.ndarray
    step: int
    sensor: Sensor
    carry_m: float = 0.0

    @property
    def action_costs_s(self) -> np.ndarray:
        """Flight time of every action in seconds, shape ``(A,)``."""
        return self.spec.action_costs_s

    @property
    def position_m(self) -> np.ndarray:
        return self.spec.lattice.position_m(self.position)

    def sites(self, action: int, origin: tuple[int, int] | np.ndarray | None = None,
              carry_m: float | None = None) -> Sites:
        """Measurement sites of ``action`` taken from ``origin`` (default: current pose) with
        ``carry_m`` metres flown since the last capture (default: :attr:`carry_m`, the
        current pose's; a look-ahead passes the carry it reached, :meth:`carry_after`)."""
        i, j = self.position if origin is None else origin
        carry = self.carry_m if carry_m is None else carry_m
        return self.sensor.lattice_sites(self.spec.lattice, self.spec.actions, (int(i), int(j)),
                                         int(action), carry)

    def sites_of(self, actions, origin: tuple[int, int] | np.ndarray | None = None,
                 carry_m: float | None = None) -> list[Sites]:
        """:meth:`sites` of every action in ``actions`` (indices), in order, from one origin
        at one carry, computed together (``Sensor.lattice_moves_sites``)."""
        i, j = self.position if origin is None else origin
        carry = self.carry_m if carry_m is None else carry_m
        return self.sensor.lattice_moves_sites(self.spec.lattice, self.spec.actions,
                                               (int(i), int(j)), actions, carry)

    def carry_after(self, action, carry_m: float | None = None):
        """The carry after flying ``action`` (an index, or an array of them) with
        ``carry_m`` (default: :attr:`carry_m`)."""
        carry = self.carry_m if carry_m is None else carry_m
        return self.sensor.carry_after(self.spec.move_lengths_m[action], carry)


@dataclass(frozen=True)
class StepOutcome:
    """Result of :meth:`Mission.step`.

    Attributes:
        measurement: Everything measured during the move.
        cost_s: Flight time of the move in seconds.
        done: Whether no action fits the remaining budget any more.
        capture_times_s: Budget used (seconds since mission start) at each camera image,
            in flight order, shape ``(c,)``; empty for point sensors, whose samples the
            metrics interpolate between steps.
    """

    measurement: Measurement
    cost_s: float
    done: bool
    capture_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))


class Mission:
    """One mission: ground truth, live belief, pose and budget.

    Args:
        spec: The mission spec.
        truth: Ground-truth field on the map grid, flat shape ``(G*G,)``: values in
            ``[0, 1]`` (continuous) or class ids ``0..K-1`` (discrete). Values of invalid
            cells are arbitrary (never read by the metrics).
        valid: Cells whose ground truth is known, flat bool ``(G*G,)``; ``None`` means all.
            No-data cells of a raster are invalid: never scored, never in the true ROI,
            never in an Unc. trace, never measured and never rewarded (the spec's
            :attr:`MissionSpec.observable`, set from ``valid`` when the spec has none).
    """

    def __init__(self, spec: MissionSpec, truth: np.ndarray,
                 valid: np.ndarray | None = None) -> None:
        truth = np.asarray(truth)
        if truth.shape != (spec.grid.n_cells,):
            raise IppbenchError(f"ground truth must have shape ({spec.grid.n_cells},), "
                                f"got {truth.shape}")
        valid = np.ones(truth.shape, bool) if valid is None else np.asarray(valid, bool).ravel()
        if valid.shape != truth.shape:
            raise IppbenchError(f"validity mask must have shape {truth.shape}, got {valid.shape}")
        valid.flags.writeable = False
        if spec.observable is None and not valid.all():
            spec = replace(spec, observable=valid)
        self.spec = spec
        self.truth = truth
        self.valid = valid
        self.sensor = spec.make_sensor()
        self._rng: np.random.Generator | None = None

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> PlanningContext:
        """Start the mission at ``spec.start`` with a prior belief.

        Args:
            seed: Seed of the sensor-noise stream.
        """
        self._rng = np.random.default_rng(seed)
        self.belief = self.spec.make_belief(self.sensor)
        self.position = tuple(int(v) for v in self.spec.start)
        self.budget_left_s = float(self.spec.budget_s)
        self.steps = 0
        self.carry_m = 0.0
        return self.context()

    @property
    def budget_used_s(self) -> float:
        return self.spec.budget_s - self.budget_left_s

    def valid_mask(self) -> np.ndarray:
        return self.spec.valid_mask(self.position, self.budget_left_s)

    @property
    def done(self) -> bool:
        return not self.valid_mask().any()

    def context(self) -> PlanningContext:
        mask = self.valid_mask()
        mask.flags.writeable = False
        return PlanningContext(self.spec, self.belief, self.position, self.budget_left_s, mask,
                               self.steps, self.sensor, self.carry_m)

    def step(self, action: int, on_capture: Callable[[float], None] | None = None
             ) -> StepOutcome:
        """Fly ``action``, measure along the way, update the belief, charge the budget.

        Camera images update the belief one at a time, in flight order; after each,
        ``on_capture(budget_used_s)`` is called with the budget used at that image's capture
        (so a recorder can count an image from its capture, not from the arrival). Point
        samples update the belief in one batch.
        """
        if self._rng is None:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        if not (0 <= a < self.spec.n_actions) or not self.valid_mask()[a]:
            raise ValueError(f"invalid action {action!r} at {self.position} with "
                             f"{self.budget_left_s:.2f} s left")
        lat = self.spec.lattice
        dest = self.spec.destination(self.position, a)
        sites = self.sensor.sites(lat.position_m(self.position), lat.position_m(dest),
                                  self.carry_m)
        meas = self.sensor.read(sites, self.truth, self._rng)
        cost = float(self.spec.action_costs_s[a])
        t0 = self.budget_used_s
        capture_times = np.zeros(0)
        if self.sensor.kind == "camera":
            fracs = np.unique(sites.frac)
            dist = float(np.hypot(*self.spec.actions.moves[a])) * lat.spacing_m
            capture_times = t0 + np.asarray(self.spec.kinematics.time_at(fracs * dist, dist))
            for frac, t in zip(fracs, capture_times, strict=True):
                keep = sites.frac == frac
                self.belief.update(Measurement(sites.select(keep), meas.values[keep]))
                if on_capture is not None:
                    on_capture(float(t))
        else:
            self.belief.update(meas)
        self.budget_left_s -= cost
        self.carry_m = float(self.sensor.carry_after(self.spec.move_lengths_m[a], self.carry_m))
        self.position = (int(dest[0]), int(dest[1]))
        self.steps += 1
        return StepOutcome(meas, cost, self.done, capture_times)
