"""A raster's map prior from its field distribution: what ``ippbench data prior`` prints.

For a continuous raster the map prior's mean and variance (``mission.prior_mean``,
``mission.signal_var``) are the mean and variance of the ground truth as the missions see
it: the normalised field pooled over the valid map cells of ``windows`` missions built
exactly as ``ippbench run`` builds them, with the calibration root seed 1000 (never an
evaluation seed 0-5) under the Static protocol (window positions come from the mission's
terrain stream). To compare with the protocol's ``l_GP`` it also fits a Matérn-3/2
lengthscale to the fields' correlogram. For a discrete raster it gives the share of each
class over the same cells.

Works for a shipped raster mission (``conf/mission/<name>.yaml``) and for a user's raster
file, given the options its mission would be run with (cell size, side, grid).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig, TerrainConfig
from ippbench.errors import IppbenchError, check_integer
from ippbench.missions.builders import build_mission
from ippbench.missions.sampler import load_mission_config
from ippbench.resources import conf_dir

#: The calibration root seed (benchmarks/calibration.py): disjoint from evaluation seeds.
PRIOR_SEED = 1000
#: Lengthscales tried by the correlogram fit, as fractions of the mission side.
LENGTHSCALES = np.linspace(0.01, 1.5, 1491)


@dataclass(frozen=True)
class FieldPrior:
    """What the windows of a raster show a mission.

    Attributes:
        windows: Missions pooled.
        cells: Valid map cells pooled.
        mean, variance: Of the normalised field over those cells (population variance: the
            prior's marginal variance of one cell); continuous only, else NaN.
        lengthscale: Fitted Matérn-3/2 lengthscale, fraction of the mission side; NaN for
            discrete rasters.
        class_shares: Share of each class id (discrete), shape ``(K,)``; empty otherwise.
    """

    windows: int
    cells: int
    mean: float
    variance: float
    lengthscale: float
    class_shares: np.ndarray

    def summary(self, name: str) -> str:
        head = f"{name}: {self.windows} windows, root seed {PRIOR_SEED}, {self.cells} valid cells"
        if self.class_shares.size:
            return head + ": class shares " + "  ".join(
                f"{c}: {s:.3f}" for c, s in enumerate(self.class_shares))
        return (f"{head}: mission.prior_mean={self.mean:.3f} mission.signal_var="
                f"{self.variance:.4f}  (fitted Matern-3/2 l = {self.lengthscale:.2f} of the side)")


def matern32(r: np.ndarray, lengthscale: float) -> np.ndarray:
    """Matérn-3/2 correlation at distances ``r`` (the map prior's kernel, unit variance)."""
    a = np.sqrt(3.0) * r / lengthscale
    return (1.0 + a) * np.exp(-a)


def window_fields(cfg: MissionConfig, windows: int, seed: int = PRIOR_SEED
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Ground truth and validity of ``windows`` missions of ``cfg``, shapes ``(W, G, G)``."""
    g = int(cfg.grid_size)
    fields, masks = [], []
    for i in range(windows):
        m = build_mission(cfg, ProtocolConfig(), seed, i)  # Static: f_th 0.4, l_GP 0.35
        fields.append(m.truth.reshape(g, g))
        masks.append(np.asarray(m.valid).reshape(g, g))
    return np.array(fields), np.array(masks)


def correlation_length(fields: np.ndarray, valid: np.ndarray, max_lag: int = 12) -> float:
    """Matérn-3/2 lengthscale (fraction of the side) fitted by least squares to the
    correlogram of ``fields`` (``(W, G, G)``), pooled over windows.

    The correlogram at lag ``d`` map cells (rows and columns, valid pairs only) uses each
    window's own mean and variance: the spatial structure within a mission, not the spread
    between windows (which the variance covers).
    """
    f, ok = fields.astype(float), valid.copy()
    g = f.shape[-1]
    max_lag = min(max_lag, g - 1)
    z = np.zeros_like(f)
    for i in range(len(f)):
        v = f[i][ok[i]]
        if v.size > 1 and v.std() > 0:
            z[i] = (f[i] - v.mean()) / v.std()
        else:
            ok[i] = False  # a flat window has no correlogram
    rho = []
    for d in range(1, max_lag + 1):
        prods, n = 0.0, 0
        for a, b, va, vb in ((z[:, d:, :], z[:, :-d, :], ok[:, d:, :], ok[:, :-d, :]),
                             (z[:, :, d:], z[:, :, :-d], ok[:, :, d:], ok[:, :, :-d])):
            both = va & vb
            prods += float((a * b)[both].sum())
            n += int(both.sum())
        rho.append(prods / n if n else np.nan)
    rho = np.array(rho)
    lags = np.arange(1, max_lag + 1) / g  # in units of the mission side
    use = np.isfinite(rho)
    if not use.any():
        return float("nan")
    err = [np.sum((matern32(lags[use], ell) - rho[use]) ** 2) for ell in LENGTHSCALES]
    return float(LENGTHSCALES[int(np.argmin(err))])


def field_prior(cfg: MissionConfig, windows: int = 300, seed: int = PRIOR_SEED) -> FieldPrior:
    """The :class:`FieldPrior` of mission config ``cfg`` (a raster terrain)."""
    if cfg.terrain.source != "raster":
        raise IppbenchError(f"mission {cfg.name!r} has a synthetic terrain (its prior is the "
                            "map's own); data prior needs a raster mission or file")
    check_integer("--windows", windows, 1)
    fields, valid = window_fields(cfg, int(windows), seed)
    v = fields[valid]
    if cfg.feature == "continuous":
        return FieldPrior(int(windows), int(v.size), float(v.mean()), float(v.var()),
                          correlation_length(fields, valid), np.zeros(0))
    shares = np.bincount(v.astype(int), minlength=cfg.n_classes) / v.size
    return FieldPrior(int(windows), int(v.size), float("nan"), float("nan"), float("nan"),
                      shares)


def raster_missions() -> list[str]:
    """Names of the shipped mission configs whose terrain is a raster."""
    return [p.stem for p in sorted((conf_dir() / "mission").glob("*.yaml"))
            if load_mission_config(p.stem).terrain.source == "raster"]


def mission_config_for(target: str, *, feature: str, cell_size_m: float | None,
                       side_m: float, grid_size: int, band: int | None,
                       nodata: float | None) -> tuple[str, MissionConfig]:
    """``(name, config)`` of a shipped raster mission ``target`` or of a raster file."""
    if target in raster_missions():
        cfg = load_mission_config(target)
        return target, cfg
    path = Path(target)
    if not path.exists():
        names = ", ".join(raster_missions())
        raise IppbenchError(f"{target!r} is neither a raster mission ({names}) nor an "
                            "existing raster file")
    kw = {}
    if feature == "discrete":
        kw = {"map": "categorical", "sensor": SensorConfig(kind="camera")}
    cfg = MissionConfig(name=path.stem, feature=feature, side_m=float(side_m),
                        grid_size=int(grid_size), **kw,
                        terrain=TerrainConfig(source="raster", path=str(path.resolve()),
                                              cell_size_m=cell_size_m, band=band,
                                              nodata=nodata))
    return path.stem, replace(cfg)


def add_prior_arguments(ap: argparse.ArgumentParser) -> None:
    """The arguments of ``ippbench data prior`` (:func:`run_prior`)."""
    ap.add_argument("raster", help="a raster mission (e.g. ndvi_raleigh) or a raster file")
    ap.add_argument("--windows", type=int, default=300, help="missions pooled (default 300)")
    ap.add_argument("--feature", choices=("continuous", "discrete"), default="continuous",
                    help="for a file: its feature type (default continuous)")
    ap.add_argument("--cell-size-m", type=float, default=None,
                    help="for a file: ground metres per pixel (default: the whole raster)")
    ap.add_argument("--side-m", type=float, default=50.0, help="for a file: mission side")
    ap.add_argument("--grid-size", type=int, default=32, help="for a file: map cells a side")
    ap.add_argument("--band", type=int, default=None, help="for a file: band of a multi-band")
    ap.add_argument("--nodata", type=float, default=None, help="for a file: no-data value")


def run_prior(ns: argparse.Namespace) -> str:
    """The summary line of ``ippbench data prior`` for parsed arguments ``ns``."""
    name, cfg = mission_config_for(ns.raster, feature=ns.feature, cell_size_m=ns.cell_size_m,
                                   side_m=ns.side_m, grid_size=ns.grid_size, band=ns.band,
                                   nodata=ns.nodata)
    return field_prior(cfg, ns.windows).summary(name)
