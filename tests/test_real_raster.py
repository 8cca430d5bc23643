"""The DEM-Jacksboro mission: a real raster that ships with matplotlib, flown as a scaled
terrain model (0.5 m per DEM pixel, 100x100-pixel windows per 50 m mission)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf
from scipy import ndimage

from ippbench.commands import register_configs
from ippbench.config import ProtocolConfig, RunConfig
from ippbench.errors import IppbenchError
from ippbench.missions.builders import build_mission
from ippbench.rasters import read_array, resolve_path
from ippbench.resources import conf_dir
from ippbench.runner import validate_run

pytestmark = pytest.mark.unit

DEM = "mpl-data:sample_data/jacksboro_fault_dem.npz"


def dem_run_config(*overrides: str) -> RunConfig:
    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            cfg = compose(config_name="config",
                          overrides=["mission=dem_jacksboro", "planner=coverage", *overrides])
    finally:
        GlobalHydra.instance().clear()
    return OmegaConf.to_object(cfg)


def test_mpl_data_path_resolves_to_the_shipped_file():
    p = resolve_path(DEM)
    assert p.is_file()
    assert read_array(p, "elevation").shape == (344, 403)


def test_dem_config_is_a_scaled_model_with_its_own_name():
    cfg = dem_run_config()
    assert cfg.mission.name == "dem_jacksboro"
    t = cfg.mission.terrain
    assert (t.source, t.path, t.npz_key, t.cell_size_m) == ("raster", DEM, "elevation", 0.5)
    assert cfg.mission.side_m / t.cell_size_m == 100  # pixels per mission window side
    validate_run(cfg)


def test_dem_missions_are_distinct_windows_of_the_globally_normalised_dem():
    cfg = dem_run_config().mission
    raw = read_array(DEM, "elevation").astype(float)
    norm = (raw - raw.min()) / (raw.max() - raw.min())  # over the whole DEM (no no-data)
    windows = []
    for i in range(10):
        m = build_mission(cfg, ProtocolConfig(), 0, i)
        r0, r1, c0, c1 = (int(v) for v in re.search(r"@r(\d+):(\d+),c(\d+):(\d+)",
                                                     m.spec.terrain).groups())
        assert (r1 - r0, c1 - c0) == (100, 100) and r1 <= 344 and c1 <= 403
        # scipy's own bilinear zoom of the 100x100 window is the independent reference
        ref = ndimage.zoom(norm[r0:r1, c0:c1], 32 / 100, order=1, mode="nearest",
                           grid_mode=True)
        np.testing.assert_allclose(m.truth, ref.ravel(), atol=1e-12)
        assert m.valid.all()
        windows.append((r0, c0))
    assert len(set(windows)) == 10


def test_dem_f_th_no_window_reaches_is_refused():
    # every map cell is a bilinear mix of DEM pixels, so f_th = 1 (the single highest
    # pixel) is reached by no cell of any window
    with pytest.raises(IppbenchError, match=r"protocol\.f_th=1 lies above every value"):
        validate_run(dem_run_config("protocol.f_th=1.0"))
    validate_run(dem_run_config("protocol.f_th=0.95"))
