"""Map priors of the real-raster missions from their field distribution.

For a continuous raster mission the map prior's mean and variance (``prior_mean``,
``signal_var`` of ``conf/mission/<name>.yaml``) are the mean and variance of the ground
truth as the missions see it: the normalised field pooled over the valid map cells of
``--windows`` missions (default 300) built exactly as ``ippbench run`` builds them, with the
calibration root seed 1000 (never the evaluation seeds 0-5) under the Static protocol
(window positions come from the mission's terrain stream), and, to compare with the
protocol's ``l_GP``, a Matérn-3/2 lengthscale fitted to the fields' correlogram. For a
discrete one it prints the share of each class over the same cells.

Usage (the raster must be cached: ``ippbench data fetch NAME``)::

    python benchmarks/raster_priors.py                  # every raster mission config
    python benchmarks/raster_priors.py ndvi_raleigh dem_rmnp --windows 300
"""

from __future__ import annotations

import argparse

import numpy as np

from ippbench.config import ProtocolConfig
from ippbench.missions.builders import build_mission
from ippbench.missions.sampler import load_mission_config
from ippbench.resources import conf_dir

#: The calibration root seed (benchmarks/calibration.py): disjoint from evaluation seeds.
PRIOR_SEED = 1000


def pooled_cells(name: str, windows: int, seed: int = PRIOR_SEED) -> np.ndarray:
    """Ground-truth values of the valid map cells of ``windows`` missions of ``name``,
    pooled: shape ``(n_valid_cells,)`` (float, or class ids for a discrete mission)."""
    cfg = load_mission_config(name)
    protocol = ProtocolConfig()  # Static: f_th = 0.4, l_GP = 0.35
    cells = []
    for i in range(windows):
        m = build_mission(cfg, protocol, seed, i)
        cells.append(m.truth[m.valid] if m.valid is not None else m.truth)
    return np.concatenate(cells)


def matern32(r: np.ndarray, lengthscale: float) -> np.ndarray:
    """Matérn-3/2 correlation at distances ``r`` (the map prior's kernel, unit variance)."""
    a = np.sqrt(3.0) * r / lengthscale
    return (1.0 + a) * np.exp(-a)


def correlation_length(name: str, windows: int, seed: int = PRIOR_SEED,
                       max_lag: int = 12) -> float:
    """Matérn-3/2 lengthscale (fraction of the mission side) fitted by least squares to the
    empirical correlogram of the ground truth, pooled over ``windows`` missions.

    The correlogram at lag ``d`` map cells (rows and columns, valid pairs only) uses each
    window's own mean and variance (the spatial structure within a mission, not the spread
    between windows, which ``signal_var`` covers); the fit is over a grid of lengthscales
    0.01..1.5.
    """
    cfg = load_mission_config(name)
    g = int(cfg.grid_size)
    fields, masks = [], []
    for i in range(windows):
        m = build_mission(cfg, ProtocolConfig(), seed, i)
        fields.append(m.truth.reshape(g, g))
        masks.append(np.ones((g, g), bool) if m.valid is None else m.valid.reshape(g, g))
    f, ok = np.array(fields), np.array(masks)
    z = np.zeros_like(f)
    for i in range(len(f)):
        v = f[i][ok[i]]
        if v.std() > 0:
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
        rho.append(prods / n)
    lags = np.arange(1, max_lag + 1) / g  # in units of the mission side
    grid = np.linspace(0.01, 1.5, 1491)
    err = [np.sum((matern32(lags, ell) - rho) ** 2) for ell in grid]
    return float(grid[int(np.argmin(err))])


def raster_missions() -> list[str]:
    """Names of the mission configs whose terrain is a raster."""
    names = []
    for p in sorted((conf_dir() / "mission").glob("*.yaml")):
        cfg = load_mission_config(p.stem)
        if cfg.terrain.source == "raster":
            names.append(p.stem)
    return names


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("missions", nargs="*", help="mission configs (default: every raster one)")
    ap.add_argument("--windows", type=int, default=300, help="missions pooled per raster")
    ns = ap.parse_args()
    for name in ns.missions or raster_missions():
        cfg = load_mission_config(name)
        v = pooled_cells(name, ns.windows)
        head = f"{name}: {ns.windows} windows, root seed {PRIOR_SEED}, {v.size} valid cells"
        if cfg.feature == "continuous":
            # population variance (ddof=0): the prior's marginal variance of one cell
            ell = correlation_length(name, ns.windows)
            print(f"{head}: prior_mean {v.mean():.3f}  signal_var {v.var():.4f}  "
                  f"fitted Matern-3/2 l {ell:.2f} of the side")
        else:
            shares = np.bincount(v.astype(int), minlength=cfg.n_classes) / v.size
            print(f"{head}: class shares " + "  ".join(f"{c}: {s:.3f}"
                                                       for c, s in enumerate(shares)))


if __name__ == "__main__":
    main()
