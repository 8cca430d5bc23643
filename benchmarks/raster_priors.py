"""Map priors of the real-raster missions from their field distribution.

For a continuous raster mission the map prior's mean and variance (``prior_mean``,
``signal_var`` of ``conf/mission/<name>.yaml``) are the mean and variance of the ground
truth as the missions see it: the normalised field pooled over the valid map cells of
``--windows`` missions (default 300) built exactly as ``ippbench run`` builds them, with the
calibration root seed 1000 (never the evaluation seeds 0-5) under the Static protocol
(window positions come from the mission's terrain stream). For a discrete one it prints the
share of each class over the same cells (what a uniform categorical prior faces).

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
            print(f"{head}: prior_mean {v.mean():.3f}  signal_var {v.var():.4f}")
        else:
            shares = np.bincount(v.astype(int), minlength=cfg.n_classes) / v.size
            print(f"{head}: class shares " + "  ".join(f"{c}: {s:.3f}"
                                                       for c, s in enumerate(shares)))


if __name__ == "__main__":
    main()
