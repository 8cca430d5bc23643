"""Build missions from configs: the continuous and discrete mission builders.

:func:`build_mission` turns a mission config, a protocol and ``(root_seed, index)`` into a
:class:`~ippbench.mission.Mission`. Its hyperparameters, terrain and start come from the
mission's own ``hyper``/``terrain``/``start`` streams (:mod:`ippbench.seeding`), so every
planner sees the same missions.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ippbench.config import MissionConfig, ProtocolConfig
from ippbench.errors import IppbenchError
from ippbench.geometry import ActionSet, Grid, Kinematics, Lattice
from ippbench.mission import Mission, MissionSpec, SensorSpec
from ippbench.rasters import prepare_raster, read_array, resolve_path
from ippbench.seeding import mission_rng
from missions.protocols import sample_hyperparameters
from missions.terrains import continuous_field, discrete_field, gp_field

#: Synthetic terrain generators per feature type, the default first (:mod:`missions.terrains`).
GENERATORS = {"continuous": ("gp", "spectral"), "discrete": ("spectral",)}


@lru_cache(maxsize=16)
def _raster_field(path: str, mtime: float, feature: str, grid_size: int, npz_key: str | None,
                  band: int | None, nodata: float | None, class_map: tuple | None,
                  n_classes: int, crop_square: bool) -> np.ndarray:
    field = prepare_raster(read_array(path, npz_key), feature=feature, grid_size=grid_size,
                           name=path, band=band, nodata=nodata,
                           class_map=dict(class_map) if class_map else None, n_classes=n_classes,
                           crop_square=crop_square)
    field.flags.writeable = False
    return field


def terrain_field(cfg: MissionConfig, rng: np.random.Generator, l_gp: float
                  ) -> tuple[np.ndarray, str]:
    """The ground-truth field ``(G, G)`` of one mission and its description.

    Synthetic continuous fields from the ``gp`` generator are samples with the mission's
    own map lengthscale ``l_gp`` (:func:`missions.terrains.gp_field`), so the map prior is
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
            return gp_field(cfg.grid_size, l_gp, rng)
        if not 0 < t.alpha_min <= t.alpha_max:
            raise IppbenchError(f"mission.terrain.alpha_min/alpha_max must satisfy 0 < min <= "
                                f"max, got {t.alpha_min!r}, {t.alpha_max!r}")
        rng_alpha = (float(t.alpha_min), float(t.alpha_max))
        if cfg.feature == "continuous":
            return continuous_field(cfg.grid_size, rng, rng_alpha)
        return discrete_field(cfg.grid_size, cfg.n_classes, rng, rng_alpha)
    if t.source == "raster":
        if not t.path:
            raise IppbenchError("mission.terrain.source='raster' needs mission.terrain.path")
        p = resolve_path(t.path).resolve()
        mtime = p.stat().st_mtime if p.is_file() else -1.0
        cmap = tuple(sorted((str(k), int(v)) for k, v in t.class_map.items())) \
            if t.class_map else None
        field = _raster_field(str(p), mtime, cfg.feature, cfg.grid_size, t.npz_key, t.band,
                              t.nodata, cmap, cfg.n_classes, bool(t.crop_square))
        return field, f"raster({p.name})"
    raise IppbenchError(f"mission.terrain.source must be 'synthetic' or 'raster', "
                        f"got {t.source!r}")


def build_mission(cfg: MissionConfig, protocol: ProtocolConfig, root_seed: int,
                  index: int) -> Mission:
    """Build mission number ``index`` of a run with root seed ``root_seed``."""
    if int(root_seed) < 0:
        raise IppbenchError(f"seed must be a non-negative integer, got {root_seed!r}")

    def stream(name: str) -> np.random.Generator:
        return mission_rng(root_seed, protocol.name, cfg.feature, index, name)

    if cfg.feature not in ("continuous", "discrete"):
        raise IppbenchError(f"mission.feature must be 'continuous' or 'discrete', "
                            f"got {cfg.feature!r}")
    hyper = sample_hyperparameters(protocol, cfg.feature, cfg.n_classes, stream("hyper"))
    grid = Grid(float(cfg.side_m), int(cfg.grid_size))
    lattice = Lattice(float(cfg.side_m), float(cfg.lattice_spacing_m))
    field, desc = terrain_field(cfg, stream("terrain"), hyper.l_gp)
    start = tuple(int(v) for v in stream("start").integers(0, lattice.n, size=2))
    s = cfg.sensor
    spec = MissionSpec(
        feature=cfg.feature, grid=grid, lattice=lattice,
        actions=ActionSet(float(cfg.move_radius_steps)),
        kinematics=Kinematics(float(cfg.v_max), float(cfg.a_max)),
        budget_s=float(cfg.budget_s), map_kind=cfg.map,
        sensor=SensorSpec(s.kind, float(s.spacing_m), float(s.noise_std), float(s.altitude_m),
                          float(s.fov_deg), None if s.flip_prob is None else float(s.flip_prob)),
        start=start, f_th=hyper.f_th, l_gp=hyper.l_gp,
        interesting_classes=hyper.interesting_classes, n_classes=int(cfg.n_classes),
        signal_var=float(cfg.signal_var), prior_mean=float(cfg.prior_mean),
        protocol=protocol.name, mission_index=int(index), root_seed=int(root_seed),
        terrain=desc)
    return Mission(spec, np.asarray(field).ravel())
