"""Build missions from configs: the continuous and discrete mission builders.

:func:`build_mission` turns a mission config, a protocol and ``(root_seed, index)`` into a
:class:`~ippbench.mission.Mission`. Its hyperparameters, terrain and start come from the
mission's own ``hyper``/``terrain``/``start`` streams (:mod:`ippbench.seeding`), so every
planner sees the same missions.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from ippbench import rasters
from ippbench.config import MissionConfig, ProtocolConfig
from ippbench.errors import IppbenchError, check_positive
from ippbench.geometry import ActionSet, Grid, Kinematics, Lattice, move_costs
from ippbench.mission import Mission, MissionSpec, SensorSpec
from ippbench.missions.protocols import fixed_classes, sample_hyperparameters
from ippbench.missions.terrains import continuous_field, discrete_field, gp_field
from ippbench.seeding import mission_rng

#: Synthetic terrain generators per feature type, the default first
#: (:mod:`ippbench.missions.terrains`).
GENERATORS = {"continuous": ("gp", "spectral"), "discrete": ("spectral",)}


def _raster_field(cfg: MissionConfig) -> rasters.Raster:
    """The mission's raster, validated and normalised (cached per file version)."""
    t = cfg.terrain
    if not t.path:
        raise IppbenchError("mission.terrain.source='raster' needs mission.terrain.path")
    p = rasters.resolve_path(t.path).resolve()
    mtime = p.stat().st_mtime if p.is_file() else -1.0
    cmap = tuple(sorted((str(k), int(v)) for k, v in t.class_map.items())) \
        if t.class_map else None
    return rasters.load_raster_file(str(p), mtime, cfg.feature, t.npz_key, t.band, t.nodata,
                                    cmap, int(cfg.n_classes), bool(t.quantised))


#: Names of the synthetic mission types; a raster mission must not reuse them.
SYNTHETIC_NAMES = ("continuous", "discrete")


def check_raster_run(cfg: MissionConfig, protocol: ProtocolConfig) -> None:
    """Run-level checks of a raster mission (``ippbench run`` calls this before running).

    - It carries its own ``mission.name``: results are keyed and pooled by mission name, so a
      raster run as ``continuous``/``discrete`` would be averaged with synthetic terrains.
    - Some mission can have a cell of interest: continuous, the protocol's smallest
      ``f_th`` is reached by a valid map cell of some window
      (:func:`~ippbench.rasters.reaches_threshold`); discrete, under Static, no draw of
      ``|F_I|`` interesting classes can consist only of classes the raster never shows.
      (One window with an empty ROI is a legitimate mission, recorded with 0 ROI cells.)
    """
    t = cfg.terrain
    if t.source != "raster":
        return
    if cfg.name in SYNTHETIC_NAMES:
        stem = rasters.resolve_path(t.path).stem if t.path else "<file stem>"
        raise IppbenchError(f"raster missions need their own mission.name (got {cfg.name!r}, "
                            "a synthetic mission's name, whose results would be pooled with "
                            f"this raster's), e.g. mission.name={stem}")
    raster = _raster_field(cfg)
    n = rasters.window_pixels(raster, cfg.side_m, t.cell_size_m)
    g = int(cfg.grid_size)
    if cfg.feature == "continuous":
        fixed = protocol.f_th is not None
        f_min = float(protocol.f_th if fixed else min(protocol.f_th_range))
        if not rasters.reaches_threshold(raster, g, n, f_min):
            what = f"protocol.f_th={f_min:g}" if fixed else \
                f"protocol.f_th_range starts at {f_min:g}, which"
            raise IppbenchError(
                f"{what} lies above every value a valid map cell of raster {raster.name!r} "
                "reaches (its valid pixels are min–max normalised to [0, 1] over the whole "
                f"raster, then resampled to the {g}x{g} map grid): no mission would have a "
                "cell of interest; lower it")
    elif cfg.interesting_classes is not None:
        k = int(cfg.n_classes)
        wanted = fixed_classes(cfg.interesting_classes, k)
        shown = rasters.reachable_classes(raster, g, n)
        if not set(wanted) & set(shown):
            raise IppbenchError(
                f"raster {raster.name!r} shows classes {shown} of 0..{k - 1}, none of "
                f"mission.interesting_classes={list(wanted)}: no mission would have a cell "
                "of interest")
    elif protocol.f_th is not None:
        k = int(cfg.n_classes)
        n_int = len(sample_hyperparameters(protocol, "discrete", k,
                                           np.random.default_rng(0)).interesting_classes)
        shown = rasters.reachable_classes(raster, g, n)
        absent = sorted(set(range(k)) - set(shown))
        if len(absent) >= n_int:
            raise IppbenchError(
                f"raster {raster.name!r} shows classes {shown} of 0..{k - 1}; a static "
                f"mission (protocol.f_th={protocol.f_th:g}) draws {n_int} interesting "
                f"class(es) at random, and drawing {absent[:n_int]} would leave no cell of "
                "interest anywhere on the raster: set mission.n_classes to the classes it "
                "holds (merging them with mission.terrain.class_map) or lower protocol.f_th")


def terrain_field(cfg: MissionConfig, rng: np.random.Generator, l_gp: float
                  ) -> tuple[np.ndarray, str, np.ndarray | None]:
    """The ground-truth field ``(G, G)`` of one mission, its description and its validity
    mask ``(G, G)`` (``None``: every cell is valid, as on synthetic terrains).

    Raster terrains are windows of the raster (:func:`~ippbench.rasters.cut_terrain`).

    Synthetic continuous fields from the ``gp`` generator are samples with the mission's
    own map lengthscale ``l_gp`` (:func:`ippbench.missions.terrains.gp_field`), so the map prior is
    the field's distribution under both protocols: fixed ``l_GP = 0.35`` (Static) or the
    drawn one (Varying, whose range is the spread of spatial correlations).
    """
    t = cfg.terrain
    if t.source == "synthetic":
        generator = GENERATORS[cfg.feature][0] if t.generator is None else t.generator
        if generator not in GENERATORS[cfg.feature]:
            raise IppbenchError(f"mission.terrain.generator must be one of "
                                f"{GENERATORS[cfg.feature]} for {cfg.feature} missions, "
                                f"got {t.generator!r}")
        if generator == "gp":
            return (*gp_field(cfg.grid_size, l_gp, rng), None)
        if not 0 < t.alpha_min <= t.alpha_max:
            raise IppbenchError(f"mission.terrain.alpha_min/alpha_max must satisfy 0 < min <= "
                                f"max, got {t.alpha_min!r}, {t.alpha_max!r}")
        rng_alpha = (float(t.alpha_min), float(t.alpha_max))
        if cfg.feature == "continuous":
            return (*continuous_field(cfg.grid_size, rng, rng_alpha), None)
        return (*discrete_field(cfg.grid_size, cfg.n_classes, rng, rng_alpha), None)
    if t.source == "raster":
        field, valid, desc = rasters.cut_terrain(_raster_field(cfg), cfg.grid_size, rng,
                                                 side_m=cfg.side_m, cell_size_m=t.cell_size_m,
                                                 augment=bool(t.augment),
                                                 upsample=bool(t.upsample))
        return field, desc, valid
    raise IppbenchError(f"mission.terrain.source must be 'synthetic' or 'raster', "
                        f"got {t.source!r}")


#: The most steps one mission may take: about 250 times a default mission's ~40. A budget
#: that allows more would run for days and write millions of step rows per mission.
MAX_STEPS = 10_000
#: The most classes of a discrete mission: its maps and sensor hold ``K × K`` matrices.
MAX_CLASSES = 1000
#: The most captures (point samples or camera images) one mission may take: 2500 times a
#: default continuous mission's 400 (100 s at 5 m/s, one sample per 1.25 m), above the
#: ~103,000 of the longest budget :data:`MAX_STEPS` allows at the default spacing.
MAX_CAPTURES = 1_000_000
#: The most waypoints per side of the lattice: 1000 times a default mission's 10.
MAX_LATTICE_SIDE = 10_000
#: Bytes per float64 copy of a dense ``n×n`` matrix, and how many such copies a Gaussian map
#: holds at its peak (covariance, the update's ``W Wᵀ`` and the symmetrised result; the
#: prior's distance matrix while it is built).
_F8 = 8
_DENSE_COPIES = 4


def available_memory_bytes() -> int | None:
    """Memory this process could still allocate (Linux ``MemAvailable``, else the physical
    memory), or ``None`` where neither is known."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def sensor_spacing_m(cfg: MissionConfig) -> float:
    """Capture spacing in metres: ``sensor.spacing_m``, or by default a quarter of the
    lattice spacing for point samples and one lattice spacing for camera images."""
    s = cfg.sensor
    if s.spacing_m is not None:
        return float(s.spacing_m)
    return float(cfg.lattice_spacing_m) / (4.0 if s.kind == "point" else 1.0)


def max_steps(cfg: MissionConfig) -> tuple[int, float]:
    """The most steps a mission of ``cfg`` can take, and the shortest move's flight time in
    seconds: ``floor(budget_s / t_min)``, since every step flies at least one move."""
    lattice = Lattice(float(cfg.side_m), float(cfg.lattice_spacing_m))
    kin = Kinematics(float(cfg.v_max), float(cfg.a_max))
    t_min = float(move_costs(lattice, ActionSet(float(cfg.move_radius_steps)), kin).min())
    return int(check_positive("mission.budget_s", cfg.budget_s) // t_min), t_min


def max_captures(cfg: MissionConfig) -> float:
    """The most captures a mission of ``cfg`` can take: its longest flight
    (``v_max · budget_s`` metres) over the capture spacing, plus one per step."""
    spacing = check_positive("mission.sensor.spacing_m", sensor_spacing_m(cfg))
    return float(cfg.v_max) * float(cfg.budget_s) / spacing


def check_prior_mean(cfg: MissionConfig) -> None:
    """Refuse a continuous prior mean outside the field's range ``[0, 1]`` (synthetic fields
    and min-max normalised rasters both lie in it) or not a number.

    Raises:
        IppbenchError: Naming the value and the allowed range.
    """
    if cfg.feature != "continuous":
        return
    try:
        value = float(cfg.prior_mean)
    except (TypeError, ValueError):
        value = float("nan")
    if not 0.0 <= value <= 1.0:  # False for NaN too
        raise IppbenchError(f"mission.prior_mean must be a number in [0, 1] (the range of a "
                            f"continuous field), got {cfg.prior_mean!r}")


def memory_estimate_bytes(cfg: MissionConfig, steps: int) -> int:
    """Peak bytes of one mission's map and ground truth, to the leading order.

    With ``n = grid_size²`` cells: a ``kf`` map holds dense ``n×n`` covariances
    (:data:`_DENSE_COPIES` of them at the peak of an update), and so does the ``gp``
    ground-truth generator (the prior's Cholesky factor); a ``gp`` map holds its ``N×n``
    cross-covariance and ``N×N`` factor for ``N`` measurements (at most one per
    ``sensor.spacing_m`` flown, plus one per step); a categorical map ``O(n K)``.
    """
    n = int(cfg.grid_size) ** 2
    need = 0
    if cfg.feature == "continuous" and cfg.terrain.source == "synthetic" \
            and cfg.terrain.generator in (None, "gp"):
        need = max(need, _DENSE_COPIES * _F8 * n * n)  # gp_field: Cholesky of the n×n prior
    if cfg.map == "kf":
        need = max(need, _DENSE_COPIES * _F8 * n * n)
    elif cfg.map == "gp":
        spacing = sensor_spacing_m(cfg)
        n_meas = float(cfg.v_max) * float(cfg.budget_s) / max(float(spacing), 1e-9) + steps
        need = max(need, _DENSE_COPIES * _F8 * int(n_meas) * (n + int(n_meas)))
    else:
        k = max(int(cfg.n_classes), 1)
        # the probabilities and their look-ahead copies, and the K×K confusion matrix
        need = max(need, 16 * _F8 * n * k + _DENSE_COPIES * _F8 * k * k)
    return need


def check_mission_size(cfg: MissionConfig) -> None:
    """Refuse a mission that could not finish: more than :data:`MAX_STEPS` steps within its
    budget, or a map that does not fit in the memory available
    (:func:`memory_estimate_bytes`). Cheap arithmetic, run before anything is allocated.

    Raises:
        IppbenchError: Naming the value, the estimate and the largest value that fits.
    """
    check_prior_mean(cfg)
    side = check_positive("mission.side_m", cfg.side_m)
    spacing = check_positive("mission.lattice_spacing_m", cfg.lattice_spacing_m)
    n_side = side / spacing
    if n_side > MAX_LATTICE_SIDE:
        raise IppbenchError(
            f"mission.side_m={cfg.side_m:g} with mission.lattice_spacing_m="
            f"{cfg.lattice_spacing_m:g} makes a lattice of {n_side:.4g} waypoints per side, "
            f"more than the "
            f"{MAX_LATTICE_SIDE:,} a mission may have; use mission.side_m <= "
            f"{MAX_LATTICE_SIDE * spacing:.4g}")
    # a move longer than the lattice never fits on it, and the action set grows as r²
    radius = check_positive("mission.move_radius_steps", cfg.move_radius_steps)
    most = max(int(n_side + 1e-9) - 1, 1)
    if radius > most:
        raise IppbenchError(
            f"mission.move_radius_steps={cfg.move_radius_steps:g} exceeds the lattice: "
            f"{int(n_side + 1e-9)} waypoints per side allow moves of at most {most} steps; "
            f"use mission.move_radius_steps <= {most}")
    steps, t_min = max_steps(cfg)
    if steps > MAX_STEPS:
        raise IppbenchError(
            f"mission.budget_s={cfg.budget_s:g} allows up to {steps:,} steps per mission (the "
            f"shortest move flies {t_min:.3g} s), more than the {MAX_STEPS:,} a mission may "
            f"take; use mission.budget_s <= {MAX_STEPS * t_min:.4g}")
    if cfg.feature == "discrete" and isinstance(cfg.n_classes, int) \
            and cfg.n_classes > MAX_CLASSES:
        raise IppbenchError(f"mission.n_classes={cfg.n_classes} is more than the "
                            f"{MAX_CLASSES} classes a discrete mission may have")
    captures = max_captures(cfg)
    if captures > MAX_CAPTURES:
        least = float(cfg.v_max) * float(cfg.budget_s) / MAX_CAPTURES
        raise IppbenchError(
            f"mission.sensor.spacing_m={sensor_spacing_m(cfg):g} allows up to {captures:.4g} "
            f"captures per mission ({float(cfg.v_max) * float(cfg.budget_s):g} m flown at "
            f"most), more than the {MAX_CAPTURES:,} a mission may take; use "
            f"mission.sensor.spacing_m >= {least:.4g}")
    avail = available_memory_bytes()
    need = memory_estimate_bytes(cfg, steps)
    if avail is not None and need > avail:
        g = int(cfg.grid_size)
        while g > 2 and memory_estimate_bytes(replace(cfg, grid_size=g), steps) > avail:
            g = max(2, int(g * 0.9))
        raise IppbenchError(
            f"mission.grid_size={cfg.grid_size} with mission.map={cfg.map!r} needs about "
            f"{need / 2**30:,.1f} GiB of memory ({cfg.grid_size}² cells), more than the "
            f"{avail / 2**30:,.1f} GiB available{_scalable_hint(cfg, steps, avail)}; use "
            f"mission.grid_size <= {g}")


def _scalable_hint(cfg: MissionConfig, steps: int, avail: int) -> str:
    """A hint naming the settings whose memory grows linearly in the cells (the exact
    ``gp`` map, ``O(N n)`` for ``N`` measurements, and the FFT terrain), when they would fit
    where a dense ``n×n`` map or ground-truth factor does not (``docs/scaling.md``)."""
    if cfg.feature != "continuous" or cfg.terrain.source != "synthetic":
        return ""
    alt = replace(cfg, map="gp", terrain=replace(cfg.terrain, generator="spectral"))
    if alt == cfg or memory_estimate_bytes(alt, steps) > avail:
        return ""
    return (" (mission.map=gp mission.terrain.generator=spectral would fit: memory linear "
            "in the cells)")


def build_mission(cfg: MissionConfig, protocol: ProtocolConfig, root_seed: int,
                  index: int) -> Mission:
    """Build mission number ``index`` of a run with root seed ``root_seed``."""
    if int(root_seed) < 0:
        raise IppbenchError(f"seed must be a non-negative integer, got {root_seed!r}")
    if cfg.feature == "discrete" and (int(cfg.n_classes) != cfg.n_classes
                                      or cfg.n_classes < 2):
        raise IppbenchError(f"mission.n_classes must be an integer >= 2 for discrete "
                            f"missions, got {cfg.n_classes!r}")

    def stream(name: str) -> np.random.Generator:
        return mission_rng(root_seed, protocol.name, cfg.feature, index, name)

    if cfg.feature not in ("continuous", "discrete"):
        raise IppbenchError(f"mission.feature must be 'continuous' or 'discrete', "
                            f"got {cfg.feature!r}")
    if cfg.interesting_classes is not None and cfg.feature != "discrete":
        raise IppbenchError("mission.interesting_classes applies to discrete missions only "
                            f"(continuous interest is values >= f_th), got "
                            f"{cfg.interesting_classes!r} on a {cfg.feature} mission")
    hyper = sample_hyperparameters(protocol, cfg.feature, cfg.n_classes, stream("hyper"),
                                   cfg.interesting_classes)
    grid = Grid(float(cfg.side_m), int(cfg.grid_size))
    lattice = Lattice(float(cfg.side_m), float(cfg.lattice_spacing_m))
    field, desc, valid = terrain_field(cfg, stream("terrain"), hyper.l_gp)
    start = tuple(int(v) for v in stream("start").integers(0, lattice.n, size=2))
    s = cfg.sensor
    spec = MissionSpec(
        feature=cfg.feature, grid=grid, lattice=lattice,
        actions=ActionSet(float(cfg.move_radius_steps)),
        kinematics=Kinematics(float(cfg.v_max), float(cfg.a_max)),
        budget_s=float(cfg.budget_s), map_kind=cfg.map,
        sensor=SensorSpec(kind=s.kind, spacing_m=sensor_spacing_m(cfg),
                          noise_std=float(s.noise_std), altitude_m=float(s.altitude_m),
                          fov_deg=float(s.fov_deg),
                          flip_prob=None if s.flip_prob is None else float(s.flip_prob)),
        start=start, f_th=hyper.f_th, l_gp=hyper.l_gp,
        interesting_classes=hyper.interesting_classes, n_classes=int(cfg.n_classes),
        signal_var=float(cfg.signal_var), prior_mean=float(cfg.prior_mean),
        protocol=protocol.name, mission_index=int(index), root_seed=int(root_seed),
        terrain=desc, observable=None if valid is None else np.asarray(valid).ravel())
    return Mission(spec, np.asarray(field).ravel(), valid=spec.observable)
