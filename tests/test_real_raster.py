"""The DEM-Jacksboro mission: a real raster that ships with matplotlib."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from ippbench.config import MissionConfig, ProtocolConfig
from ippbench.rasters import prepare_raster, read_array, resolve_path
from missions.builders import build_mission

pytestmark = pytest.mark.unit


def dem_config() -> MissionConfig:
    base = OmegaConf.structured(MissionConfig)
    cfg = OmegaConf.merge(base, {"name": "dem_jacksboro", "terrain": {
        "source": "raster", "path": "mpl-data:sample_data/jacksboro_fault_dem.npz",
        "npz_key": "elevation"}})
    return OmegaConf.to_object(cfg)


def test_mpl_data_path_resolves_to_the_shipped_file():
    p = resolve_path("mpl-data:sample_data/jacksboro_fault_dem.npz")
    assert p.is_file()
    assert read_array(p, "elevation").shape == (344, 403)


def test_dem_mission_uses_the_cropped_normalised_raster():
    mission = build_mission(dem_config(), ProtocolConfig(), 0, 0)
    raw = read_array("mpl-data:sample_data/jacksboro_fault_dem.npz", "elevation")
    expected = prepare_raster(raw, feature="continuous", grid_size=32)
    np.testing.assert_array_equal(mission.truth, expected.ravel())
    # normalised on the cropped square, then bilinear resampling can only shrink the range
    assert 0.0 <= mission.truth.min() < 0.1 and 0.9 < mission.truth.max() <= 1.0
    # central-square crop: the raster's first rows/cols beyond the square are dropped
    crop = raw[:, (403 - 344) // 2:(403 - 344) // 2 + 344]
    assert expected[0, 0] == pytest.approx((crop[:11, :11].mean() - raw.min()) /
                                           (raw.max() - raw.min()), abs=0.1)
    other = build_mission(dem_config(), ProtocolConfig(), 0, 1)
    np.testing.assert_array_equal(other.truth, mission.truth)  # same terrain, other start
