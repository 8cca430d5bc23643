"""Sensor models: where a measurement is taken (sites) and what it reads (values).

A sensor first turns a move into measurement *sites* (:class:`Sites`), which depend only on
geometry, so planners can simulate them without knowing the terrain. The mission then
reads the sites against the ground truth with the sensor stream's noise.

**Captures along the flown path (both sensors).** The sensor captures every ``spacing_m``
metres of path flown, the spacing carried across segments: a segment of length ``d`` flown
``c`` metres after the last capture (the *carry*, ``0 <= c < spacing_m``) captures at
``spacing_m − c, 2·spacing_m − c, …`` metres along it, up to its end, and leaves the carry
``c + d − n·spacing_m`` (:func:`capture_distances`). Images and samples per metre are then
the same whatever the direction of the moves (a 7.07 m diagonal does not round to one image
and a 14.1 m one to three), and how many measurements a planner gets never depends on how it
chops its path into moves. A mission starts with carry 0, so a move of exactly one spacing
captures at its arrival. Planners' look-aheads call the same :meth:`Sensor.sites` with the
carry of the pose they look ahead from (:meth:`Sensor.carry_after`), so they simulate
exactly what the sensor will do.

* ``point``: noisy point samples ``z = F(x) + ε``, ``ε ~ N(0, σ_n²)``, one per capture.
  ``F(x)`` is the ground-truth value of the map cell containing ``x``.
* ``camera``: one image per capture, a square downward footprint of side
  ``2 h tan(FoV/2)`` centred below the capture position, covering every map cell whose
  centre lies inside it. Continuous features read cell values plus Gaussian noise;
  discrete features read each cell's label drawn from the confusion-matrix row of its true
  class (:func:`confusion_matrix`). A cell seen by two images of one segment is observed
  twice (independent draws).

**No-data cells** (:attr:`~ippbench.mission.MissionSpec.observable`) are measured nowhere:
a point sample above one, or the part of a footprint over them, yields no site.

Every site records the fraction of the segment flown when it was captured
(:attr:`Sites.frac`), so the metrics can count an image from its capture time.
"""

from __future__ import annotations

import hashlib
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
        frac: Fraction of the segment flown when each site was captured, in ``[0, 1]``,
            shape ``(m,)``; ``None`` means all at arrival (1).
    """

    cells: np.ndarray
    xy: np.ndarray
    noise_var: np.ndarray
    frac: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.frac is None:
            object.__setattr__(self, "frac", np.ones(len(np.asarray(self.cells))))
        for name in ("cells", "xy", "noise_var", "frac"):  # shared through caches: immutable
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
                     np.concatenate([b.noise_var for b in batches]),
                     np.concatenate([b.frac for b in batches]))

    def select(self, keep: np.ndarray) -> Sites:
        """The sites where boolean ``keep`` (shape ``(m,)``) is true."""
        return Sites(self.cells[keep], self.xy[keep], self.noise_var[keep], self.frac[keep])


@dataclass(frozen=True)
class PathSites:
    """The sites of ``n_paths`` alternative paths of up to ``n_steps`` segments each.

    Attributes:
        sites: All sites, path-major (a path's sites in flight order), shape ``(T,)``.
        path: Path index of every site, shape ``(T,)``, non-decreasing.
        step: Segment index of every site within its path, in ``[0, n_steps)``.
        n_paths: ``B``.
        n_steps: ``H``.
    """

    sites: Sites
    path: np.ndarray
    step: np.ndarray
    n_paths: int
    n_steps: int


@dataclass(frozen=True)
class Measurement:
    """Sites plus what was read there: float values (continuous) or int labels (discrete)."""

    sites: Sites
    values: np.ndarray


#: Slack of the capture rule (m): a capture due within this of a segment's end is taken
#: at the end, so lengths such as 10.000000001 do not depend on the last bit.
CAPTURE_TOLERANCE_M = 1e-9

#: Decimals of the carry that sites are computed and cached with: two carries that agree
#: to them are one carry (a cached value is then a function of its key alone).
CARRY_DECIMALS = 9


def rounded_carry(carry_m) -> float:
    """``carry_m`` (metres) to :data:`CARRY_DECIMALS` decimals, as every lattice-site
    function computes and caches with it."""
    return round(float(carry_m), CARRY_DECIMALS)


def capture_count(distance_m, spacing_m: float, carry_m=0.0):
    """Captures of a segment of ``distance_m`` flown ``carry_m`` after the last capture:
    ``floor((c + d) / spacing)`` (arrays broadcast)."""
    total = np.asarray(carry_m, float) + np.asarray(distance_m, float)
    return np.floor(total / float(spacing_m) + CAPTURE_TOLERANCE_M / float(spacing_m)
                    ).astype(np.int64)


def carry_after(distance_m, spacing_m: float, carry_m=0.0):
    """The carry (metres flown since the last capture) after a segment of ``distance_m``
    flown with ``carry_m``: ``c + d − n·spacing``, in ``[0, spacing)`` (arrays broadcast)."""
    n = capture_count(distance_m, spacing_m, carry_m)
    left = np.asarray(carry_m, float) + np.asarray(distance_m, float) - n * float(spacing_m)
    return np.where(left <= CAPTURE_TOLERANCE_M, 0.0, left)  # a capture at the end: 0


def capture_distances(distance_m: float, spacing_m: float, carry_m: float = 0.0
                      ) -> np.ndarray:
    """Where along a segment of ``distance_m`` metres the sensor captures, in metres from its
    start, when ``carry_m`` metres have been flown since the last capture: ``k·spacing − c``
    for ``k = 1..n`` (:func:`capture_count`), shape ``(n,)``; a capture due within
    :data:`CAPTURE_TOLERANCE_M` of the end is taken at the end."""
    n = int(capture_count(distance_m, spacing_m, carry_m))
    d = float(distance_m)
    at = np.arange(1, n + 1) * float(spacing_m) - float(carry_m)
    return np.where(d - at <= CAPTURE_TOLERANCE_M, d, at)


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

    def __init__(self, grid: Grid, feature: str, spacing_m: float,
                 observable: np.ndarray | None = None) -> None:
        self.grid = grid
        self.feature = feature
        self.spacing_m = check_positive("sensor.spacing_m", spacing_m)
        # no-data cells are measured nowhere: their sites are dropped from every capture
        self.observable = None if observable is None or np.all(observable) \
            else np.asarray(observable, bool).ravel()
        self._observable_key = None if self.observable is None \
            else hashlib.sha256(np.packbits(self.observable).tobytes()).hexdigest()
        self._cache: dict[tuple[float, ...], Sites] = {}
        self._moves: dict[tuple, Sites] = {}

    def sites(self, from_m: np.ndarray, to_m: np.ndarray, carry_m: float = 0.0) -> Sites:
        """Sites of the measurements taken while flying ``from_m -> to_m`` (metres),
        ``carry_m`` metres after the last capture, taken to 9 decimals (see the module
        docstring)."""
        # computed with the carry it is cached under (to 9 decimals, as lattice_sites does),
        # so a cached value never depends on which caller asked first: the sites of a flown
        # move once depended, in the last bits, on what a planner had looked up before
        carry = rounded_carry(carry_m)
        key = (*np.round(from_m, 6).tolist(), *np.round(to_m, 6).tolist(), carry)
        hit = self._cache.get(key)
        if hit is None:  # the scalar form of segments_sites (a tenth of its overhead)
            a, b = np.asarray(from_m, float), np.asarray(to_m, float)
            d = float(np.hypot(*(b - a)))
            frac = capture_distances(d, self.spacing_m, carry) / d if d > 0 else np.zeros(0)
            hit, _ = self._observed(*self._captures(a + frac[:, None] * (b - a), frac))
            if len(self._cache) < 65536:  # lattice moves repeat; arbitrary waypoints do not
                self._cache[key] = hit
        return hit

    def carry_after(self, distance_m, carry_m=0.0):
        """The carry after flying ``distance_m`` with ``carry_m`` (:func:`carry_after`)."""
        return carry_after(distance_m, self.spacing_m, carry_m)

    def lattice_sites(self, lattice, actions, ij: tuple[int, int], action: int,
                      carry_m: float = 0.0) -> Sites:
        """:meth:`sites` of lattice move ``action`` (of ``actions``) from point ``ij``.

        Search planners ask for hundreds of lattice moves per replanning step and every
        mission of a run flies the same lattice, so the sites of every (point, move) at
        carry 0 are computed once per sensor geometry in one :meth:`segments_sites` call and
        shared by all missions of the process (a lookup slices read-only arrays); other
        carries are computed on first use and kept per sensor.
        """
        carry = rounded_carry(carry_m)
        key = (ij[0], ij[1], action, carry)
        hit = self._moves.get(key)
        if hit is None:
            if carry == 0.0:
                table = _lattice_table(self, lattice, actions)
                hit = table.segment((ij[0] * lattice.n + ij[1]) * actions.n_actions + action)
            else:
                start = np.array(ij)
                hit = self.sites(lattice.position_m(start),
                                 lattice.position_m(start + actions.moves[action]), carry)
            if len(self._moves) < 262144:
                self._moves[key] = hit
        return hit

    def lattice_moves_sites(self, lattice, actions, ij: tuple[int, int], moves,
                            carry_m: float = 0.0) -> list[Sites]:
        """:meth:`lattice_sites` of several moves (action indices ``moves``) from one point
        ``ij`` at one carry, in order.

        A look-ahead scores every valid move from a point at the carry it reached there,
        which is rarely 0 and rarely seen before, so the moves not yet known are computed
        in one :meth:`segments_sites` call instead of one :meth:`sites` call each (the same
        values: both follow the capture rule term by term).
        """
        carry = rounded_carry(carry_m)
        out = [self._moves.get((ij[0], ij[1], int(a), carry)) for a in moves]
        missing = [k for k, hit in enumerate(out) if hit is None]
        if len(missing) > 1 and carry != 0.0:
            acts = np.asarray(moves, np.int64)[missing]
            [(sites, move)] = self.lattice_fans(lattice, actions, np.array([ij]), [acts],
                                                [carry])
            table = _SegmentTable(sites, move, len(acts))
            for s, (k, a) in enumerate(zip(missing, acts, strict=True)):
                out[k] = table.segment(s)
                if len(self._moves) < 262144:
                    self._moves[(ij[0], ij[1], int(a), carry)] = out[k]
        else:
            for k in missing:
                out[k] = self.lattice_sites(lattice, actions, ij, int(moves[k]), carry)
        return out

    def lattice_fans(self, lattice, actions, origins: np.ndarray, move_sets: list[np.ndarray],
                     carries_m: list[float]) -> list[tuple[Sites, np.ndarray]]:
        """The sites of several *fans* of lattice moves at once: fan ``i`` is every move of
        ``move_sets[i]`` (action indices) from point ``origins[i]`` at carry
        ``carries_m[i]``.

        A search planner scores every valid move from each child of a node; the children
        sit at different points with different carries, and one :meth:`segments_sites`
        call over all their moves replaces one :meth:`lattice_moves_sites` call (and a
        :class:`Sites` per move) each. The values are those of :meth:`lattice_moves_sites`
        bit for bit (it computes the moves not yet known there): the capture rule is
        elementwise, so a segment's sites do not depend on the batch it is computed in, and
        the carry is :func:`rounded_carry`'s, as there.

        Args:
            origins: Lattice indices ``(row, col)`` of the fans, shape ``(F, 2)``, int.
            move_sets: Each fan's action indices, in order.
            carries_m: Each fan's carry in metres.

        Returns:
            Per fan, its sites (every move's, in move order, each in flight order) and the
            position in ``move_sets[i]`` of the move each site belongs to, shape ``(m_i,)``.
        """
        sizes = np.array([len(m) for m in move_sets], np.int64)
        if sizes.sum() == 0:
            return [(Sites(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0)),
                     np.zeros(0, np.int64)) for _ in move_sets]
        start = np.repeat(np.asarray(origins, np.int64).reshape(-1, 2), sizes, axis=0)
        acts = np.concatenate([np.asarray(m, np.int64) for m in move_sets])
        carry = np.repeat([rounded_carry(c) for c in carries_m], sizes)
        sites, seg = self.segments_sites(lattice.position_m(start),
                                         lattice.position_m(start + actions.moves[acts]), carry)
        first_seg = np.cumsum(sizes) - sizes  # index of each fan's first segment
        bounds = np.searchsorted(seg, np.append(first_seg, len(acts)))  # seg is ascending
        return [(Sites(sites.cells[a:b], sites.xy[a:b], sites.noise_var[a:b], sites.frac[a:b]),
                 seg[a:b] - first)
                for first, a, b in zip(first_seg, bounds[:-1], bounds[1:], strict=True)]

    def geometry(self) -> tuple:
        """Everything :meth:`sites` depends on (the key of the shared lattice tables)."""
        g = self.grid
        return (type(self).__name__, g.size, g.side_m, self.feature, self.spacing_m,
                getattr(self, "noise_std", None), self._observable_key)

    def segments_sites(self, from_m: np.ndarray, to_m: np.ndarray,
                       carry_m: np.ndarray | None = None) -> tuple[Sites, np.ndarray]:
        """Sites of ``S`` segments at once, as :meth:`sites` would give each of them.

        Args:
            from_m: Segment starts in metres, shape ``(S, 2)``.
            to_m: Segment ends in metres, shape ``(S, 2)``.
            carry_m: Each segment's carry, shape ``(S,)``; ``None``: 0 for all.

        Returns:
            The sites of all segments concatenated in segment order (each segment's sites
            in :meth:`sites` order), and the segment index of every site, shape ``(T,)``.
        """
        a, b = np.asarray(from_m, float), np.asarray(to_m, float)
        d = np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])
        c = np.zeros(len(d)) if carry_m is None else np.asarray(carry_m, float)
        n = capture_count(d, self.spacing_m, c)  # capture_distances, for every segment
        seg = np.repeat(np.arange(len(n)), n)
        k = np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n) + 1
        at = k * self.spacing_m - c[seg]
        dist = np.where(d[seg] - at <= CAPTURE_TOLERANCE_M, d[seg], at)
        frac = dist / np.where(d[seg] > 0, d[seg], 1.0)
        sites, capture = self._observed(
            *self._captures(a[seg] + frac[:, None] * (b[seg] - a[seg]), frac))
        return sites, seg[capture]

    def _observed(self, sites: Sites, capture: np.ndarray) -> tuple[Sites, np.ndarray]:
        """``(sites, capture)`` without the sites on no-data cells."""
        if self.observable is None:
            return sites, capture
        keep = self.observable[sites.cells]
        return (sites, capture) if keep.all() else (sites.select(keep), capture[keep])

    def _captures(self, points_m: np.ndarray, frac: np.ndarray) -> tuple[Sites, np.ndarray]:
        """Sites of captures at ``points_m`` (shape ``(c, 2)``, metres) flown at ``frac``,
        and the capture index of every site, shape ``(m,)``."""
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

    def __init__(self, grid: Grid, feature: str, *, spacing_m: float, noise_std: float,
                 observable: np.ndarray | None = None) -> None:
        if feature != "continuous":
            raise IppbenchError(
                "sensor.kind='point' measures continuous features only; use sensor.kind="
                f"'camera' for mission.feature={feature!r}"
            )
        super().__init__(grid, feature, spacing_m, observable)
        self.noise_std = check_positive("sensor.noise_std", noise_std)

    def _captures(self, points_m: np.ndarray, frac: np.ndarray) -> tuple[Sites, np.ndarray]:
        return Sites(self.grid.cell_of(points_m), points_m / self.grid.side_m,
                     np.full(len(frac), self.noise_std**2), frac), np.arange(len(frac))


class CameraSensor(Sensor):
    """Square downward footprints, one image per capture along the flown segment."""

    kind = "camera"

    def __init__(self, grid: Grid, feature: str, *, spacing_m: float, altitude_m: float,
                 fov_deg: float, noise_std: float, flip_prob: float | None,
                 n_classes: int, observable: np.ndarray | None = None) -> None:
        super().__init__(grid, feature, spacing_m, observable)
        self.altitude_m = check_positive("sensor.altitude_m", altitude_m)
        self.fov_deg = check_range("sensor.fov_deg", fov_deg, 1.0, 170.0)
        self.noise_std = check_positive("sensor.noise_std", noise_std)
        p = flip_probability(altitude_m) if flip_prob is None else flip_prob
        self.flip_prob = check_range("sensor.flip_prob", p, 0.0, 1.0 - 1.0 / n_classes)
        self.n_classes = n_classes
        self.half_side_m = altitude_m * np.tan(np.deg2rad(fov_deg) / 2.0)

    def geometry(self) -> tuple:
        return (*super().geometry(), self.altitude_m, self.fov_deg)

    @property
    def footprint_side_m(self) -> float:
        """Side of the square ground footprint in metres, ``2 h tan(FoV/2)``."""
        return 2.0 * self.half_side_m

    @property
    def confusion(self) -> np.ndarray:
        return confusion_matrix(self.n_classes, self.flip_prob)

    def footprint(self, centre_m: np.ndarray) -> np.ndarray:
        """Flat indices of the cells one image centred at ``centre_m`` (metres) covers."""
        return self.footprints(np.asarray(centre_m, float)[None])[1]

    def footprints(self, centres_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cells of ``c`` images centred at ``centres_m`` (shape ``(c, 2)``, metres).

        A cell is covered when its centre lies inside the square footprint (a footprint
        smaller than a cell covers the cell below the UAV). Returns the image index and the
        flat cell index of every (image, cell) pair, image-major with cells ascending,
        shapes ``(m,)``.
        """
        p = np.asarray(centres_m, float).reshape(-1, 2)
        g = self.grid
        axis = (np.arange(g.size) + 0.5) * g.cell_m  # the coordinates of Grid.centres_m
        tol = self.half_side_m + 1e-9
        in_x = np.abs(axis[None, :] - p[:, :1]) <= tol  # (c, G) columns
        in_y = np.abs(axis[None, :] - p[:, 1:]) <= tol  # (c, G) rows
        # a square footprint covers a contiguous run of rows and of columns: build its
        # cells from (first, count) per axis, O(cells covered) rather than O(c G²)
        nx, ny = in_x.sum(axis=1), in_y.sum(axis=1)
        x0, y0 = in_x.argmax(axis=1), in_y.argmax(axis=1)
        empty = (nx == 0) | (ny == 0)
        if empty.any():
            y0[empty], x0[empty] = np.divmod(g.cell_of(p[empty]), g.size)
            nx[empty] = ny[empty] = 1
        per_image = nx * ny
        image = np.repeat(np.arange(len(p)), per_image)
        local = np.arange(len(image)) - np.repeat(np.cumsum(per_image) - per_image, per_image)
        row, col = np.divmod(local, nx[image])
        return image, (y0[image] + row) * g.size + x0[image] + col

    def _captures(self, points_m: np.ndarray, frac: np.ndarray) -> tuple[Sites, np.ndarray]:
        image, cells = self.footprints(points_m)
        var = self.noise_std**2 if self.feature == "continuous" else 0.0
        return Sites(cells, self.grid.centres[cells], np.full(len(cells), var),
                     frac[image]), image


class _SegmentTable:
    """The sites of many segments, flat, with per-segment offsets (read-only)."""

    def __init__(self, sites: Sites, seg: np.ndarray, n_segments: int) -> None:
        self.flat = sites  # its arrays are read-only, so slices of them are not copied
        self.offsets = np.concatenate([[0], np.cumsum(np.bincount(seg, minlength=n_segments))])

    def segment(self, s: int) -> Sites:
        a, b = int(self.offsets[s]), int(self.offsets[s + 1])
        f = self.flat
        return Sites(f.cells[a:b], f.xy[a:b], f.noise_var[a:b], f.frac[a:b])


#: Lattice-move tables by (sensor geometry, lattice, action set); a process holds a few.
_LATTICE_TABLES: dict[tuple, _SegmentTable] = {}


def _lattice_table(sensor: Sensor, lattice, actions) -> _SegmentTable:
    """Sites of every move of ``actions`` from every lattice point, segment index
    ``(i * n + j) * n_actions + action``."""
    key = (sensor.geometry(), lattice, actions)
    table = _LATTICE_TABLES.get(key)
    if table is None:
        n = lattice.n
        ij = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 1, 2)
        dest = ij + actions.moves[None, :, :]  # (n*n, A, 2)
        start = np.broadcast_to(ij, dest.shape).reshape(-1, 2)
        sites, seg = sensor.segments_sites(lattice.position_m(start),
                                           lattice.position_m(dest.reshape(-1, 2)))
        table = _SegmentTable(sites, seg, len(start))
        if len(_LATTICE_TABLES) >= 16:
            _LATTICE_TABLES.pop(next(iter(_LATTICE_TABLES)))
        _LATTICE_TABLES[key] = table
    return table
