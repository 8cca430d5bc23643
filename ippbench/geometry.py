"""Terrain geometry, the waypoint lattice, the action set and flight-time costs.

Units: metres for positions and distances, seconds for times. Inside the maps, cell
coordinates are normalised to ``[0, 1]²`` (divided by the terrain side ``L``) so that GP
lengthscales and thresholds mean the same thing at every grid size.

Conventions:
    * The map grid is ``G×G`` cells of side ``L/G``; cell ``(row, col)`` has flat index
      ``row * G + col`` (C order) and its centre at ``((col + 0.5) L/G, (row + 0.5) L/G)``
      as ``(x, y)``.
    * The waypoint lattice has ``n×n`` points spaced ``s`` metres apart, centred in the
      terrain: point ``(i, j)`` (row, column) lies at ``x = x0 + j s``, ``y = x0 + i s`` with
      ``x0 = (L - (n - 1) s) / 2``.
    * An action is a relative lattice move ``(di, dj)``; the action set is a fixed, ordered
      list so that learned policies have a fixed output layer.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ippbench.errors import IppbenchError, check_integer, check_positive


@dataclass(frozen=True)
class Grid:
    """The square terrain of side ``side_m`` discretised into ``size×size`` map cells."""

    side_m: float
    size: int

    def __post_init__(self) -> None:
        check_positive("mission.side_m", self.side_m)
        check_integer("mission.grid_size", self.size, 2)

    @property
    def n_cells(self) -> int:
        return self.size * self.size

    @property
    def cell_m(self) -> float:
        """Side of one cell in metres."""
        return self.side_m / self.size

    @cached_property
    def centres_m(self) -> np.ndarray:
        """Cell centres as ``(x, y)`` in metres, shape ``(G*G, 2)``, C order."""
        c = (np.arange(self.size) + 0.5) * self.cell_m
        xx, yy = np.meshgrid(c, c)  # xx varies along columns, yy along rows
        return np.stack([xx.ravel(), yy.ravel()], axis=1)

    @cached_property
    def centres(self) -> np.ndarray:
        """Cell centres normalised to ``[0, 1]²``, shape ``(G*G, 2)``."""
        return self.centres_m / self.side_m

    def cell_of(self, xy_m: np.ndarray) -> np.ndarray:
        """Flat index of the cell containing each point.

        Args:
            xy_m: Points in metres, shape ``(m, 2)`` as ``(x, y)``.

        Returns:
            Flat cell indices, shape ``(m,)``; points on the far border map to the last cell.
        """
        xy_m = np.asarray(xy_m, dtype=float).reshape(-1, 2)
        ij = np.floor(xy_m / self.cell_m).astype(np.int64)
        ij = np.clip(ij, 0, self.size - 1)
        return ij[:, 1] * self.size + ij[:, 0]


@dataclass(frozen=True)
class Kinematics:
    """Trapezoidal velocity profile of the UAV."""

    v_max: float = 5.0  # m/s
    a_max: float = 3.0  # m/s²

    def __post_init__(self) -> None:
        check_positive("mission.v_max", self.v_max)
        check_positive("mission.a_max", self.a_max)

    def flight_time(self, distance_m: np.ndarray | float) -> np.ndarray | float:
        """Flight time in seconds for a rest-to-rest move of ``distance_m`` metres.

        Accelerate at ``a_max`` to at most ``v_max``, cruise, decelerate:
        ``d_acc = min(d/2, v²/(2a))`` and ``t = (d - 2 d_acc)/v + 2 sqrt(2 d_acc / a)``.
        With ``v = a = 2`` this is ``d/2 + 1`` for ``d >= 2``.
        """
        d = np.asarray(distance_m, dtype=float)
        d_acc = np.minimum(d / 2.0, self.v_max**2 / (2.0 * self.a_max))
        t = (d - 2.0 * d_acc) / self.v_max + 2.0 * np.sqrt(2.0 * d_acc / self.a_max)
        return t if t.ndim else float(t)

    def time_at(self, along_m: np.ndarray | float, distance_m: float) -> np.ndarray | float:
        """Seconds after departure at which a rest-to-rest move of ``distance_m`` metres has
        covered ``along_m`` metres (``0 <= along_m <= distance_m``).

        Same trapezoid as :meth:`flight_time`: accelerate over ``d_acc``, cruise at the peak
        speed ``v_p = sqrt(2 a d_acc)``, decelerate over the last ``d_acc``. ``time_at(d, d)``
        equals ``flight_time(d)``.
        """
        d = float(distance_m)
        x = np.clip(np.asarray(along_m, dtype=float), 0.0, d)
        a = self.a_max
        d_acc = min(d / 2.0, self.v_max**2 / (2.0 * a))
        v_p = np.sqrt(2.0 * a * d_acc)
        t_acc = v_p / a
        t_total = float(self.flight_time(d))
        accel = np.sqrt(2.0 * np.maximum(x, 0.0) / a)
        cruise = t_acc + (x - d_acc) / max(v_p, 1e-12)
        decel = t_total - np.sqrt(2.0 * np.maximum(d - x, 0.0) / a)
        t = np.where(x <= d_acc, accel, np.where(x <= d - d_acc, cruise, decel))
        return t if t.ndim else float(t)


@dataclass(frozen=True)
class Lattice:
    """The equidistant waypoint lattice the UAV flies between."""

    side_m: float
    spacing_m: float

    def __post_init__(self) -> None:
        check_positive("mission.lattice_spacing_m", self.spacing_m)
        if self.spacing_m > self.side_m:
            raise IppbenchError(
                f"mission.lattice_spacing_m must be <= mission.side_m ({self.side_m}), "
                f"got {self.spacing_m!r}"
            )

    @property
    def n(self) -> int:
        """Lattice points per axis."""
        return int(np.floor(self.side_m / self.spacing_m + 1e-9))

    @property
    def origin_m(self) -> float:
        return (self.side_m - (self.n - 1) * self.spacing_m) / 2.0

    def position_m(self, ij: tuple[int, int] | np.ndarray) -> np.ndarray:
        """``(x, y)`` in metres of lattice point(s) ``(row, col)``; shape ``(..., 2)``."""
        ij = np.asarray(ij, dtype=float)
        return self.origin_m + self.spacing_m * ij[..., ::-1]

    def contains(self, ij: np.ndarray) -> np.ndarray:
        """Whether lattice index/indices ``(row, col)`` lie inside the lattice."""
        ij = np.asarray(ij)
        return np.all((ij >= 0) & (ij < self.n), axis=-1)


@dataclass(frozen=True)
class ActionSet:
    """The fixed, ordered set of relative lattice moves.

    Every lattice displacement ``(di, dj) != (0, 0)`` with Euclidean length ``<= radius``
    lattice steps, ordered by length and then by angle, so the order is stable and
    documented (index 0 is the shortest move pointing along +x).
    """

    radius_steps: float = 2.0

    def __post_init__(self) -> None:
        check_positive("mission.move_radius_steps", self.radius_steps)
        if self.radius_steps < 1:
            raise IppbenchError(
                f"mission.move_radius_steps must be >= 1 (at least the 4-neighbourhood), "
                f"got {self.radius_steps!r}"
            )

    @cached_property
    def moves(self) -> np.ndarray:
        """Relative moves ``(di, dj)`` in lattice steps, shape ``(n_actions, 2)``, int."""
        r = int(np.floor(self.radius_steps))
        cand = [(di, dj) for di in range(-r, r + 1) for dj in range(-r, r + 1)
                if (di, dj) != (0, 0) and np.hypot(di, dj) <= self.radius_steps + 1e-9]
        # angle of the move in the (x, y) plane: x ~ dj, y ~ di
        cand.sort(key=lambda m: (round(float(np.hypot(*m)), 9),
                                 float(np.arctan2(m[0], m[1]) % (2 * np.pi))))
        return np.array(cand, dtype=np.int64)

    @property
    def n_actions(self) -> int:
        return len(self.moves)


def move_costs(lattice: Lattice, actions: ActionSet, kin: Kinematics) -> np.ndarray:
    """Flight time of every action in seconds, shape ``(n_actions,)`` (pose-independent)."""
    return np.asarray(kin.flight_time(np.hypot(*actions.moves.T) * lattice.spacing_m))


def episode_step_bound(budget_s: float, action_costs_s: np.ndarray) -> int:
    """``ceil(budget_s / min(action_costs_s))``: no episode of a mission takes more steps,
    since every step costs at least the cheapest move's flight time (100 s over
    2·√(5/3) ≈ 2.58 s: 38.7, so 39 for the default mission). Gymnasium's
    ``max_episode_steps`` of the env (:mod:`ippbench.gym_env`)."""
    return int(np.ceil(float(budget_s) / float(np.min(action_costs_s)) - 1e-9))
