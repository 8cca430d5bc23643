"""Sensor models: where a measurement is taken (sites) and what it reads (values).

A sensor first turns a move into measurement *sites* (:class:`Sites`), which depend only on
geometry, so planners can simulate them without knowing the terrain. The mission then
reads the sites against the ground truth with the sensor stream's noise.

* ``point``: noisy point samples ``z = F(x) + ε``, ``ε ~ N(0, σ_n²)``, taken along the
  flown segment every ``spacing_m`` metres (the last one at the arrival waypoint). ``F(x)``
  is the ground-truth value of the map cell containing ``x``.
* ``camera``: a square downward footprint of side ``2 h tan(FoV/2)`` centred below the
  arrival waypoint, covering every map cell whose centre lies inside it. Continuous
  features read cell values plus Gaussian noise; discrete features read each cell's label
  drawn from the confusion-matrix row of its true class (:func:`confusion_matrix`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippbench.errors import IppbenchError, check_positive, check_range
from ippbench.geometry import Grid

#: Reference flip probabilities of a semantic camera against altitude (m), as used by the
#: group's multi-UAV work; intermediate altitudes are linearly interpolated.
FLIP_PROB_TABLE = ((5.0, 0.01), (10.0, 0.27), (15.0, 0.38))


@dataclass(frozen=True)
class Sites:
    """Where one measurement batch is taken.

    Attributes:
        cells: Flat map-cell index of every site, shape ``(m,)``, int.
        xy: Site coordinates normalised to ``[0, 1]²``, shape ``(m, 2)``.
        noise_var: Measurement noise variance of every site (continuous), shape ``(m,)``;
            zeros for discrete sensors.
    """

    cells: np.ndarray
    xy: np.ndarray
    noise_var: np.ndarray

    def __post_init__(self) -> None:
        for name in ("cells", "xy", "noise_var"):  # shared through caches: keep immutable
            a = np.asarray(getattr(self, name))
            if a.flags.writeable:
                a = a.copy()
                a.flags.writeable = False
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return len(self.cells)

    @staticmethod
    def concat(batches: list[Sites]) -> Sites:
        return Sites(np.concatenate([b.cells for b in batches]),
                     np.concatenate([b.xy for b in batches]),
                     np.concatenate([b.noise_var for b in batches]))


@dataclass(frozen=True)
class Measurement:
    """Sites plus what was read there: float values (continuous) or int labels (discrete)."""

    sites: Sites
    values: np.ndarray


def flip_probability(altitude_m: float) -> float:
    """Label flip probability of the semantic camera at ``altitude_m`` (interpolated)."""
    alts, probs = zip(*FLIP_PROB_TABLE, strict=True)
    return float(np.interp(altitude_m, alts, probs))


def confusion_matrix(n_classes: int, flip_prob: float) -> np.ndarray:
    """Symmetric confusion matrix ``C = (1-p) I + p/(K-1) (1 - I)``.

    Row = true class, column = observed class; rows sum to one. Shape ``(K, K)``.
    """
    k = int(n_classes)
    eye = np.eye(k)
    return (1.0 - flip_prob) * eye + flip_prob / (k - 1) * (1.0 - eye)


class Sensor:
    """Base class: maps a move to :class:`Sites` and reads sites against ground truth."""

    kind: str = ""

    def __init__(self, grid: Grid, feature: str) -> None:
        self.grid = grid
        self.feature = feature

    def sites(self, from_m: np.ndarray, to_m: np.ndarray) -> Sites:
        """Sites of the measurement taken while flying ``from_m -> to_m`` (metres)."""
        raise NotImplementedError

    def read(self, sites: Sites, truth: np.ndarray, rng: np.random.Generator) -> Measurement:
        """Read ``sites`` against the flat ground truth ``truth`` (shape ``(G*G,)``)."""
        if self.feature == "continuous":
            noise = rng.standard_normal(len(sites)) * np.sqrt(sites.noise_var)
            return Measurement(sites, truth[sites.cells] + noise)
        conf = self.confusion
        true = truth[sites.cells].astype(np.int64)
        # inverse-CDF sampling of one observed label per cell from row C[true]
        cdf = np.cumsum(conf[true], axis=1)
        u = rng.random(len(sites))[:, None]
        labels = np.minimum((u > cdf).sum(axis=1), conf.shape[0] - 1)
        return Measurement(sites, labels.astype(np.int64))

    @property
    def confusion(self) -> np.ndarray:
        raise IppbenchError(f"the {self.kind!r} sensor has no confusion matrix")


class PointSensor(Sensor):
    """Point samples along the flown segment (continuous features only)."""

    kind = "point"

    def __init__(self, grid: Grid, feature: str, *, spacing_m: float, noise_std: float) -> None:
        super().__init__(grid, feature)
        if feature != "continuous":
            raise IppbenchError(
                "sensor.kind='point' measures continuous features only; use sensor.kind="
                f"'camera' for mission.feature={feature!r}"
            )
        self.spacing_m = check_positive("sensor.spacing_m", spacing_m)
        self.noise_std = check_positive("sensor.noise_std", noise_std)
        self._cache: dict[tuple[float, ...], Sites] = {}

    def sites(self, from_m: np.ndarray, to_m: np.ndarray) -> Sites:
        key = (*np.round(from_m, 6).tolist(), *np.round(to_m, 6).tolist())
        hit = self._cache.get(key)
        if hit is None:
            hit = self._segment_sites(np.asarray(from_m, float), np.asarray(to_m, float))
            if len(self._cache) < 65536:  # lattice moves repeat; arbitrary waypoints do not
                self._cache[key] = hit
        return hit

    def _segment_sites(self, from_m: np.ndarray, to_m: np.ndarray) -> Sites:
        dist = float(np.hypot(*(to_m - from_m)))
        n = max(1, int(np.ceil(dist / self.spacing_m - 1e-9)))
        frac = np.arange(1, n + 1) / n
        pts = from_m + frac[:, None] * (to_m - from_m)
        return Sites(self.grid.cell_of(pts), pts / self.grid.side_m,
                     np.full(n, self.noise_std**2))


class CameraSensor(Sensor):
    """Square downward footprint below the arrival waypoint."""

    kind = "camera"

    def __init__(self, grid: Grid, feature: str, *, altitude_m: float, fov_deg: float,
                 noise_std: float, flip_prob: float | None, n_classes: int) -> None:
        super().__init__(grid, feature)
        self.altitude_m = check_positive("sensor.altitude_m", altitude_m)
        self.fov_deg = check_range("sensor.fov_deg", fov_deg, 1.0, 170.0)
        self.noise_std = check_positive("sensor.noise_std", noise_std)
        p = flip_probability(altitude_m) if flip_prob is None else flip_prob
        self.flip_prob = check_range("sensor.flip_prob", p, 0.0, 1.0 - 1.0 / n_classes)
        self.n_classes = n_classes
        self.half_side_m = altitude_m * np.tan(np.deg2rad(fov_deg) / 2.0)
        self._cache: dict[tuple[float, float], Sites] = {}

    @property
    def confusion(self) -> np.ndarray:
        return confusion_matrix(self.n_classes, self.flip_prob)

    def sites(self, from_m: np.ndarray, to_m: np.ndarray) -> Sites:
        key = (round(float(to_m[0]), 6), round(float(to_m[1]), 6))
        hit = self._cache.get(key)
        if hit is None:
            c = self.grid.centres_m
            inside = np.all(np.abs(c - np.asarray(to_m, float)) <= self.half_side_m + 1e-9, axis=1)
            cells = np.flatnonzero(inside)
            if len(cells) == 0:  # footprint smaller than a cell: the cell below the UAV
                cells = self.grid.cell_of(np.asarray(to_m, float)[None])
            var = self.noise_std**2 if self.feature == "continuous" else 0.0
            hit = Sites(cells, self.grid.centres[cells], np.full(len(cells), var))
            if len(self._cache) < 4096:  # off-lattice waypoints (CMA-ES) are not worth keeping
                self._cache[key] = hit
        return hit
