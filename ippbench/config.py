"""Config schemas (dataclasses) for the Hydra apps.

Every config group option is validated against one of these schemas when the config is
composed, so a misspelled key fails at once, not 40 minutes into a sweep. A choice among
names is a :class:`Choice` (a string enum: :class:`Feature`, :class:`MapKind`, :class:`SensorKind`,
:class:`TerrainSource`, :class:`Generator`, :class:`Normalise`), which OmegaConf checks when
it composes (``mission.sensor.kind=cam``: "Invalid value 'cam', expected one of [point,
camera]"); a member equals its name as a string (``SensorKind.point == "point"``), so code
and plain-string configs compare alike. Values are checked further (ranges, file paths,
combinations such as a camera on a continuous mission) when the mission and planner are
built.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any


class Choice(StrEnum):
    """A config choice: a string enum whose ``repr`` is its value's (``'kf'``), so messages
    quoting a value (``f"{cfg.map!r}"``) read as they did for plain strings."""

    def __repr__(self) -> str:
        return repr(self.value)


class Feature(Choice):
    """The feature type of a mission's field."""

    continuous = "continuous"
    discrete = "discrete"


class MapKind(Choice):
    """The map representation: ``kf``/``gp`` (continuous), ``categorical`` (discrete)."""

    kf = "kf"
    gp = "gp"
    categorical = "categorical"


class SensorKind(Choice):
    """Point samples (continuous) or camera images (discrete)."""

    point = "point"
    camera = "camera"


class TerrainSource(Choice):
    """Where ground truth comes from."""

    synthetic = "synthetic"
    raster = "raster"


class Generator(Choice):
    """Synthetic terrain generator: ``gp`` (samples of the map's own prior; continuous
    only) or ``spectral`` (a Gaussian random field)."""

    gp = "gp"
    spectral = "spectral"


class Normalise(Choice):
    """``ours``'s eq. 6 as printed (``step``: over ``H_t``) or over the prior's ``H_0``."""

    step = "step"
    prior = "prior"


@dataclass
class SensorConfig:
    """Sensor model; see :mod:`ippbench.sensors`."""

    kind: SensorKind = SensorKind.point
    # capture spacing along the flown segment (samples or images); None: a quarter of the
    # lattice spacing (point: 1.25 m, ~one sample per 1.56 m cell) or the lattice spacing
    # (camera: one image per lattice step)
    spacing_m: float | None = None
    noise_std: float = 0.05  # Gaussian measurement noise σ_n (continuous)
    altitude_m: float = 10.0  # camera altitude
    fov_deg: float = 60.0  # camera field of view
    flip_prob: float | None = None  # discrete label flip probability; None: from altitude


@dataclass
class TerrainConfig:
    """Where ground truth comes from."""

    source: TerrainSource = TerrainSource.synthetic
    # synthetic: gp (continuous only: samples of the map's own prior) | spectral (GRF);
    # None: gp for continuous, spectral for discrete missions
    generator: Generator | None = None
    alpha_min: float = 2.5  # GRF spectral exponent range (synthetic)
    alpha_max: float = 5.0
    path: str | None = None  # raster file (.npy/.npz/.png/.tif/.tiff)
    npz_key: str | None = None  # array name inside an .npz
    band: int | None = None  # band of a multi-band raster
    nodata: float | None = None  # raw value meaning "no data"
    class_map: dict[str, int] | None = None  # discrete rasters: raw value -> class id
    # ground metres per raster pixel: each mission cuts a mission.side_m window at a random
    # position; None: the whole raster (square only) is every mission's terrain
    cell_size_m: float | None = None
    # rotate each mission's terrain by a random multiple of 90° and/or mirror it: 8
    # orientations multiply the distinct terrains a small raster yields
    augment: bool = False
    # continuous: accept an integer raster of <= 32 distinct levels (e.g. a DEM in whole
    # metres over low relief), refused by default as a class map run as a continuous field
    quantised: bool = False
    # allow a window of fewer raster pixels a side than map cells (each cell then
    # interpolated from under one pixel: detail the raster lacks); refused by default
    upsample: bool = False


@dataclass
class MissionConfig:
    """Geometry, budget, map and sensor of a mission type."""

    name: str = "continuous"
    feature: Feature = Feature.continuous
    side_m: float = 50.0
    grid_size: int = 32
    lattice_spacing_m: float = 5.0
    move_radius_steps: float = 2.0
    budget_s: float = 100.0
    v_max: float = 5.0
    a_max: float = 3.0
    map: MapKind = MapKind.kf  # kf | gp (continuous); categorical (discrete)
    signal_var: float = 1.0 / 12.0
    prior_mean: float = 0.5
    n_classes: int = 3
    # discrete: the classes the application looks for (a real class map's, e.g. its
    # vegetation); None: the protocol draws F_I per mission from f_th
    interesting_classes: list[int] | None = None
    sensor: SensorConfig = field(default_factory=SensorConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)


@dataclass
class ProtocolConfig:
    """Mission hyperparameters: fixed (Static) or drawn per mission (Varying).

    Exactly one of ``f_th`` / ``f_th_range`` (and of ``l_gp`` / ``l_gp_range``) is set.
    Discrete missions map ``f_th`` to ``|F_I| = round(K (1 − f_th))`` interesting classes
    (clipped to ``1..K``), drawn at random from the mission's hyper stream.
    """

    name: str = "static"
    f_th: float | None = 0.4
    l_gp: float | None = 0.35
    f_th_range: list[float] | None = None
    l_gp_range: list[float] | None = None


@dataclass
class FormulationConfig:
    """``ours`` or ``prev``; ``normalise`` only affects ``ours``, ``beta`` and
    ``undecided_margin`` only ``prev``."""

    name: str = "ours"
    normalise: Normalise = Normalise.step  # ours only
    beta: float = 1.0
    undecided_margin: float = 0.05


@dataclass
class PlannerConfig:
    """A planner and its hyperparameters (schema: the planner's ``Params`` dataclass).

    ``label`` names the variant in summaries and tables (``None``: the planner's name). It
    does not change results, so it is not part of the run directory's hash: re-running a
    finished run with another label relabels its rows without recomputing them.
    """

    name: str = "greedy"
    params: Any = field(default_factory=dict)
    label: str | None = None


@dataclass
class RunConfig:
    """``ippbench run``: which missions, planner and formulation, how many, which seed."""

    planner: PlannerConfig = field(default_factory=PlannerConfig)
    formulation: FormulationConfig = field(default_factory=FormulationConfig)
    mission: MissionConfig = field(default_factory=MissionConfig)
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    n_missions: int = 100
    seed: int = 0
    results_dir: str = "results"
    progress: bool = True
