"""Real rasters (DESIGN.md §4, §8, §10): clear errors, file round trips, validity masks,
per-mission windows and the run-level checks of raster missions.

Expected numbers are worked out independently of :mod:`ippbench.rasters`: a window of
``2G`` pixels resampled to ``G`` cells is, bilinearly, the mean of each 2x2 pixel block
(cell centres fall half-way between two pixels) and, by nearest neighbour, the pixel at
odd indices ``2k + 1`` (the pixel containing the cell centre ``2k + 1``).
"""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest
import tifffile
from hydra.core.global_hydra import GlobalHydra
from PIL import Image
from scipy import ndimage

from ippbench.config import (
    MissionConfig,
    PlannerConfig,
    ProtocolConfig,
    RunConfig,
    SensorConfig,
    TerrainConfig,
)
from ippbench.episode import run_episode
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.rasters import load_raster, prepare_raster, read_array
from ippbench.registry import registry
from ippbench.runner import validate_run

pytestmark = pytest.mark.unit


def cont(a, g=6, **kw):
    return prepare_raster(np.asarray(a), feature="continuous", grid_size=g, **kw)[0]


def disc(a, g=6, **kw):
    return prepare_raster(np.asarray(a), feature="discrete", grid_size=g, **kw)[0]


def blocks(a: np.ndarray) -> np.ndarray:
    """Mean of each 2x2 block, shape (H/2, W/2); NaN where a block holds a NaN."""
    h, w = a.shape
    return a.reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))


def normalised(raw: np.ndarray, invalid: np.ndarray) -> np.ndarray:
    """Min–max over the valid pixels of the whole raster; NaN at invalid pixels."""
    v = raw[~invalid]
    return np.where(invalid, np.nan, (raw - v.min()) / (v.max() - v.min()))


def smooth(shape, seed, sigma=6.0) -> np.ndarray:
    return ndimage.gaussian_filter(np.random.default_rng(seed).normal(size=shape), sigma)


def mission_cfg(path, *, feature="continuous", g=12, side_m=20.0, name="test_raster",
                **terrain) -> MissionConfig:
    kw = {}
    if feature == "discrete":
        kw = {"map": "categorical", "sensor": SensorConfig(kind="camera", altitude_m=4.0)}
    return MissionConfig(name=name, feature=feature, side_m=side_m, grid_size=g,
                         lattice_spacing_m=4.0, budget_s=30.0, **kw,
                         terrain=TerrainConfig(source="raster", path=str(path), **terrain))


def window_of(mission) -> tuple[int, int, int, int]:
    """(r0, r1, c0, c1) from the mission's terrain description."""
    m = re.search(r"@r(\d+):(\d+),c(\d+):(\d+)", mission.spec.terrain)
    assert m, mission.spec.terrain
    return tuple(int(v) for v in m.groups())


def run_config(mission: MissionConfig, protocol: ProtocolConfig | None = None) -> RunConfig:
    return RunConfig(planner=PlannerConfig(name="coverage"), mission=mission,
                     protocol=protocol or ProtocolConfig(), n_missions=1, progress=False)


# --- errors -----------------------------------------------------------------------------------
def test_unsupported_suffix(tmp_path):
    p = tmp_path / "field.csv"
    p.write_text("1,2\n3,4\n")
    with pytest.raises(IppbenchError, match=r"unsupported file type '\.csv'.*\.npy"):
        read_array(p)


def test_missing_file(tmp_path):
    with pytest.raises(IppbenchError, match="does not exist"):
        read_array(tmp_path / "nope.npy")


def test_corrupt_file(tmp_path):
    p = tmp_path / "bad.npy"
    p.write_bytes(b"this is not a numpy file")
    with pytest.raises(IppbenchError, match="cannot be read"):
        read_array(p)


def test_npz_key_required_and_checked(tmp_path):
    p = tmp_path / "two.npz"
    np.savez(p, a=np.zeros((3, 3)), b=np.ones((3, 3)))
    with pytest.raises(IppbenchError, match="npz_key"):
        read_array(p)
    with pytest.raises(IppbenchError, match=r"no array 'c'"):
        read_array(p, npz_key="c")


def test_one_dimensional():
    with pytest.raises(IppbenchError, match=r"2-D array.*shape \(10,\)"):
        cont(np.arange(10.0))


def test_too_small():
    with pytest.raises(IppbenchError, match="at least 2x2"):
        cont(np.arange(5.0)[None, :])


def test_three_d_without_band():
    with pytest.raises(IppbenchError, match=r"3 bands.*mission\.terrain\.band"):
        cont(np.random.default_rng(0).random((8, 8, 3)))


def test_band_out_of_range():
    with pytest.raises(IppbenchError, match=r"band 3 out of range 0\.\.2"):
        cont(np.random.default_rng(0).random((8, 8, 3)), band=3)


def test_all_nan():
    with pytest.raises(IppbenchError, match="no valid cells"):
        cont(np.full((4, 4), np.nan))
    with pytest.raises(IppbenchError, match="no valid cells"):
        cont(np.full((4, 4), -9999.0), nodata=-9999.0)


def test_constant_continuous():
    with pytest.raises(IppbenchError, match="constant"):
        cont(np.full((5, 5), 3.0))


def test_non_integer_discrete():
    with pytest.raises(IppbenchError, match="non-integer"):
        disc([[0, 1.5], [2, 1]])


def test_non_integer_discrete_large_values():
    with pytest.raises(IppbenchError, match="non-integer"):
        disc([[10000.05, 1], [1, 10000]], g=2, class_map={"1": 0, "10000": 1})


def test_unmapped_class_values():
    raw = np.array([[1, 2, 7], [2, 1, 1], [1, 2, 2]])
    with pytest.raises(IppbenchError, match=r"values \[7\] missing from mission\.terrain\."
                                            "class_map"):
        disc(raw, g=3, class_map={"1": 0, "2": 1})


def test_class_map_to_out_of_range_id():
    with pytest.raises(IppbenchError, match=r"class_map maps to class ids \[5\]; allowed: 0..2"):
        disc([[1, 2], [2, 1]], g=2, class_map={"1": 0, "2": 5})


def test_class_values_out_of_range_without_map():
    with pytest.raises(IppbenchError, match=r"must lie in 0..2"):
        disc([[0, 1], [3, 1]], g=2)


def test_class_raster_under_continuous_mission_is_refused():
    labels = np.random.default_rng(0).integers(0, 5, (16, 16)) * 10  # land-cover ids 0..40
    with pytest.raises(IppbenchError, match=r"looks like a class map \(5 distinct integer "
                                            r"values \[0, 10, 20, 30, 40\]\).*mission=discrete"
                                            r".*mission\.terrain\.class_map"):
        cont(labels, g=8)
    # the user may insist: a continuous quantity stored in few integer levels
    out = cont(labels, g=16, quantised=True)
    np.testing.assert_allclose(out, labels / 40.0, atol=1e-12)
    # an integer raster with many levels (a DEM in whole metres) is continuous without asking
    many = np.arange(36).reshape(6, 6)  # 36 distinct integer levels > 32
    np.testing.assert_allclose(cont(many, g=6), many / 35.0, atol=1e-12)
    with pytest.raises(IppbenchError, match="looks like a class map"):
        cont(np.arange(25).reshape(5, 5), g=5)  # 25 integer levels


def test_non_square_raster_without_cell_size_is_an_error():
    raw = smooth((30, 40), 0)
    with pytest.raises(IppbenchError, match=r"is 30x40 pixels \(not square\) and mission\."
                                            r"terrain\.cell_size_m is not set: set mission\."
                                            r"terrain\.cell_size_m"):
        cont(raw, g=10)


def test_raster_smaller_than_the_window_names_both_sizes_in_metres():
    raw = smooth((30, 40), 1)
    # 0.5 m pixels: the raster is 15 m x 20 m; a 20 m window needs 40x40 pixels
    with pytest.raises(IppbenchError) as err:
        cont(raw, g=10, side_m=20.0, cell_size_m=0.5, rng=np.random.default_rng(0))
    msg = str(err.value)
    assert "is 30x40 pixels = 15 m x 20 m at mission.terrain.cell_size_m=0.5" in msg
    assert "mission window of mission.side_m=20 m (40x40 pixels)" in msg
    assert "lower mission.side_m to at most 15 m" in msg
    assert "raise mission.terrain.cell_size_m to at least 0.666667" in msg
    # at exactly that cell size the window (30 pixels) fits
    assert cont(raw, g=10, side_m=20.0, cell_size_m=20 / 30,
                rng=np.random.default_rng(0)).shape == (10, 10)
    with pytest.raises(IppbenchError, match=r"mission\.terrain\.cell_size_m must be a finite "
                                            r"number > 0"):
        cont(raw, g=10, side_m=20.0, cell_size_m=0.0, rng=np.random.default_rng(0))


def test_crop_square_option_is_gone():
    assert "crop_square" not in TerrainConfig.__dataclass_fields__
    with pytest.raises(TypeError):
        TerrainConfig(crop_square=True)


# --- conversion and validity masks ------------------------------------------------------------
def test_continuous_normalised_min_max_identity_resample():
    rng = np.random.default_rng(1)
    x = rng.random((6, 6))
    x[0, 0], x[1, 1] = 0.0, 1.0
    # an affine raw field 10 + 5x normalises back to x; same size -> no resampling change
    field, valid = prepare_raster(10.0 + 5.0 * x, feature="continuous", grid_size=6)
    np.testing.assert_allclose(field, x, atol=1e-12)
    assert valid.all() and valid.shape == (6, 6)


@pytest.mark.parametrize("shape", [(5, 5), (12, 12), (40, 40)])
def test_continuous_output_range_and_shape(shape):
    raw = np.random.default_rng(2).normal(100.0, 20.0, shape)
    out = cont(raw, g=12, upsample=shape[0] < 12)
    assert out.shape == (12, 12)
    assert out.min() >= 0.0 and out.max() <= 1.0
    assert out.std() > 0.05


def test_two_to_one_resampling_is_the_block_mean():
    raw = smooth((24, 24), 3)
    np.testing.assert_allclose(cont(raw, g=12), blocks(normalised(raw, raw != raw)),
                               atol=1e-12)


def test_discrete_class_map_applied():
    raw = np.array([[10, 20], [30, 10]])
    out = disc(raw, g=2, class_map={"10": 2, "20": 0, "30": 1})
    np.testing.assert_array_equal(out, [[2, 0], [1, 2]])
    assert out.dtype == np.int64


def test_discrete_nearest_resample():
    raw = np.array([[0, 1], [2, 0]])
    # 2x2 -> 4x4 nearest neighbour: every raw cell becomes a 2x2 block
    np.testing.assert_array_equal(disc(raw, g=4, upsample=True),
                                  np.kron(raw, np.ones((2, 2), int)))


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_upsampling_is_refused_unless_asked_for(feature):
    raw = np.random.default_rng(1).normal(size=(5, 5)) if feature == "continuous" \
        else np.arange(25).reshape(5, 5) % 3
    with pytest.raises(IppbenchError, match=r"5x5 raster has fewer pixels than the 12x12 map "
                                            r"grid.*mission.terrain.upsample=true"):
        prepare_raster(raw, feature=feature, grid_size=12)
    # a window at a cell size: 20 m at 4 m per pixel is 5 pixels for 12 cells
    big = np.random.default_rng(0).normal(size=(40, 40)) if feature == "continuous" \
        else np.arange(1600).reshape(40, 40) % 3
    with pytest.raises(IppbenchError, match=r"5x5-pixel window.*0\.42 pixels per cell"):
        prepare_raster(big, feature=feature, grid_size=12, side_m=20.0, cell_size_m=4.0,
                       rng=np.random.default_rng(0))
    # one pixel per cell is not upsampling
    assert prepare_raster(big, feature=feature, grid_size=5, side_m=20.0, cell_size_m=4.0,
                          rng=np.random.default_rng(0))[0].shape == (5, 5)


def test_nodata_is_masked_not_filled_and_not_normalised_continuous():
    a = np.full((5, 5), 0.5)
    a[4, 4], a[3, 4] = 0.0, 1.0  # min and max of the valid pixels
    a[0, 0] = np.nan
    a[2, 2] = -9999.0  # nodata value (would otherwise become the minimum)
    field, valid = prepare_raster(a, feature="continuous", grid_size=5, nodata=-9999.0)
    expected_valid = np.ones((5, 5), bool)
    expected_valid[0, 0] = expected_valid[2, 2] = False
    np.testing.assert_array_equal(valid, expected_valid)
    # valid cells keep their values: normalised over valid pixels only (identity here)
    np.testing.assert_allclose(field[valid], a[valid], atol=1e-12)
    assert np.isfinite(field).all()  # invalid cells hold some finite fill value


def test_bilinear_validity_every_source_pixel_must_be_valid():
    # 4 -> 8 cells per axis: cell centres at pixel coordinates -0.25 (clamped to 0), 0.25,
    # 0.75, 1.25, 1.75, 2.25, 2.75, 3.25 (clamped to 3); pixel 1 is a source of cells 1..4
    a = smooth((4, 4), 4)
    a[1, 1] = np.nan
    field, valid = prepare_raster(a, feature="continuous", grid_size=8, upsample=True)
    expected = np.ones((8, 8), bool)
    expected[1:5, 1:5] = False
    np.testing.assert_array_equal(valid, expected)
    assert np.isfinite(field).all()
    # identity resampling: only the cell itself; 2:1 downsampling: its 2x2 block's cell
    b = smooth((8, 8), 5)
    b[3, 4] = np.nan
    assert np.flatnonzero(~prepare_raster(b, feature="continuous", grid_size=8)[1]).tolist() \
        == [3 * 8 + 4]
    assert np.flatnonzero(~prepare_raster(b, feature="continuous", grid_size=4)[1]).tolist() \
        == [1 * 4 + 2]


def test_nearest_validity_is_the_source_pixel():
    labels = np.random.default_rng(6).integers(0, 3, (8, 8)).astype(float)
    labels[2, 2] = np.nan  # not a source pixel at 8 -> 4 (sources are odd indices)
    labels[5, 3] = 255  # nodata at a source pixel: cell (2, 1)
    field, valid = prepare_raster(labels, feature="discrete", grid_size=4, nodata=255)
    expected = np.ones((4, 4), bool)
    expected[2, 1] = False
    np.testing.assert_array_equal(valid, expected)
    np.testing.assert_array_equal(field[valid], labels[1::2, 1::2][valid].astype(int))
    assert set(np.unique(field)) <= {0, 1, 2}


# --- file round trips -------------------------------------------------------------------------
def test_round_trip_npy(tmp_path):
    a = np.random.default_rng(3).random((9, 7))
    np.save(tmp_path / "f.npy", a)
    np.testing.assert_array_equal(read_array(tmp_path / "f.npy"), a)
    assert cont(read_array(tmp_path / "f.npy"), g=7, side_m=7.0, cell_size_m=1.0,
                rng=np.random.default_rng(0)).shape == (7, 7)


def test_round_trip_npz_with_key(tmp_path):
    a = np.random.default_rng(4).random((6, 6))
    np.savez_compressed(tmp_path / "f.npz", elevation=a, other=np.zeros(3))
    np.testing.assert_array_equal(read_array(tmp_path / "f.npz", npz_key="elevation"), a)
    np.savez(tmp_path / "single.npz", only=a)
    np.testing.assert_array_equal(read_array(tmp_path / "single.npz"), a)


def test_round_trip_png_grey_and_rgb(tmp_path):
    grey = (np.arange(64).reshape(8, 8) * 4).astype(np.uint8)
    Image.fromarray(grey).save(tmp_path / "g.png")
    got = read_array(tmp_path / "g.png")
    np.testing.assert_array_equal(got, grey)
    np.testing.assert_allclose(cont(got, g=8), grey / 252.0, atol=1e-12)
    rgb = np.stack([grey, 255 - grey, np.full_like(grey, 9)], axis=-1)
    Image.fromarray(rgb).save(tmp_path / "c.png")
    got = read_array(tmp_path / "c.png")
    np.testing.assert_array_equal(got, rgb)
    np.testing.assert_allclose(cont(got, g=8, band=1), 1.0 - grey / 252.0, atol=1e-12)


def test_round_trip_tif_single_and_multiband(tmp_path):
    a = np.random.default_rng(5).random((10, 10)).astype(np.float32)
    tifffile.imwrite(tmp_path / "f.tif", a)
    np.testing.assert_array_equal(read_array(tmp_path / "f.tif"), a)
    bands = np.stack([a, 2 * a, 3 * a])  # (C, H, W) as multi-band GeoTIFFs store them
    tifffile.imwrite(tmp_path / "m.tiff", bands, photometric="minisblack",
                     planarconfig="separate")
    got = read_array(tmp_path / "m.tiff")
    np.testing.assert_array_equal(got, bands)
    np.testing.assert_allclose(cont(got, g=10, band=2), cont(a, g=10), atol=1e-6)
    labels = np.random.default_rng(6).integers(0, 3, (10, 10)).astype(np.uint8)
    tifffile.imwrite(tmp_path / "l.tif", labels)
    np.testing.assert_array_equal(disc(read_array(tmp_path / "l.tif"), g=10), labels)


def test_raster_mission_end_to_end(tmp_path):
    labels = np.random.default_rng(7).integers(0, 3, (12, 12))
    np.save(tmp_path / "classes.npy", labels + 10)
    cfg = mission_cfg(tmp_path / "classes.npy", feature="discrete",
                      class_map={"10": 0, "11": 1, "12": 2})
    m = build_mission(cfg, ProtocolConfig(), 0, 0)
    np.testing.assert_array_equal(m.truth, labels.ravel())
    assert m.valid.all()
    assert m.spec.terrain == "raster(classes.npy)"
    cfg.terrain.path = str(tmp_path / "missing.npy")
    with pytest.raises(IppbenchError, match="does not exist"):
        build_mission(cfg, ProtocolConfig(), 0, 0)


# --- a masked cell is never scored ------------------------------------------------------------
@pytest.mark.parametrize("planner", ["coverage", "greedy"])
@pytest.mark.parametrize("windowed", [False, True], ids=["whole", "window"])
def test_half_masked_raster_never_scores_a_masked_cell(tmp_path, planner, windowed):
    h, w = (24, 24) if not windowed else (24, 48)
    i, j = np.mgrid[0:h, 0:w]
    raw = (w - 1 - j) + 0.1 * i  # highest next to the mask: filling it would make it "ROI"
    invalid = j < (11 if not windowed else 27)  # the left part is outside the survey
    raw[invalid] = np.nan
    raw[5, w - 4] = -9999.0  # plus one nodata pixel inside
    invalid[5, w - 4] = True
    np.save(tmp_path / "half.npy", raw)
    terrain = {"nodata": -9999.0}
    if windowed:  # 20 m windows of 24 pixels, resampled 2:1 to the 12x12 grid
        terrain["cell_size_m"] = 20.0 / 24
    cfg = mission_cfg(tmp_path / "half.npy", **terrain)
    protocol = ProtocolConfig(f_th=0.4)
    mission = build_mission(cfg, protocol, 0, 3)
    norm = normalised(np.where(invalid, 0.0, raw), invalid)
    if windowed:
        r0, r1, c0, c1 = window_of(mission)
        assert (r1 - r0, c1 - c0) == (24, 24)
        norm = norm[r0:r1, c0:c1]
    truth = blocks(norm).ravel()  # NaN where a block touches an invalid pixel
    valid = np.isfinite(truth)
    assert 0 < (~valid).sum() < valid.size
    assert valid.mean() >= 0.5 or not windowed  # windows that are mostly no-data are redrawn
    np.testing.assert_array_equal(mission.valid, valid)
    np.testing.assert_allclose(mission.truth[valid], truth[valid], atol=1e-12)
    roi = valid & (np.nan_to_num(truth, nan=-1.0) >= 0.4)
    assert roi.sum() > 0
    # the masked cells hold values above f_th: scored, they would be in the ROI
    assert (mission.truth[~valid] >= 0.4).any()

    formulation = make_formulation("ours", mission.spec)
    res = run_episode(mission, registry.make(planner), formulation, 11, 12)
    assert res.summary["roi_cells"] == int(roi.sum())
    mu = np.asarray(mission.belief.mean)  # the final map
    assert res.summary["rmse"] == pytest.approx(
        np.sqrt(np.mean((mu[roi] - truth[roi]) ** 2)), rel=1e-9)


def test_window_with_empty_roi_is_a_legitimate_mission(tmp_path):
    raw = np.zeros((48, 48))
    raw[40:, 40:] = smooth((8, 8), 8) + 5.0  # the high ground is in one corner only
    np.save(tmp_path / "corner.npy", raw)
    cfg = mission_cfg(tmp_path / "corner.npy", cell_size_m=20.0 / 24)
    validate_run(run_config(cfg, ProtocolConfig(f_th=0.5)))  # some window reaches it
    empty = next(m for m in (build_mission(cfg, ProtocolConfig(f_th=0.5), 0, i)
                             for i in range(20)) if window_of(m)[1] <= 40)
    res = run_episode(empty, registry.make("coverage"), make_formulation("ours", empty.spec),
                      1, 2)
    assert res.summary["roi_cells"] == 0


# --- per-mission windows ----------------------------------------------------------------------
def test_ten_missions_on_a_large_raster_are_ten_windows(tmp_path):
    raw = smooth((300, 400), 9) * 50.0 + 300.0
    np.save(tmp_path / "large.npy", raw)
    cfg = mission_cfg(tmp_path / "large.npy", cell_size_m=20.0 / 24)
    norm = normalised(raw, np.zeros(raw.shape, bool))  # over the WHOLE raster
    missions = [build_mission(cfg, ProtocolConfig(), 0, i) for i in range(10)]
    windows = [window_of(m) for m in missions]
    assert len(set(windows)) == 10
    for m, (r0, r1, c0, c1) in zip(missions, windows, strict=True):
        assert (r1 - r0, c1 - c0) == (24, 24) and r1 <= 300 and c1 <= 400
        np.testing.assert_allclose(m.truth, blocks(norm[r0:r1, c0:c1]).ravel(), atol=1e-12)
    truths = {m.truth.tobytes() for m in missions}
    assert len(truths) == 10
    # positions spread over the raster, not clustered at one spot
    assert np.ptp([w[0] for w in windows]) > 100 and np.ptp([w[2] for w in windows]) > 150
    # the same mission index is the same window (the terrain stream decides it)
    np.testing.assert_array_equal(build_mission(cfg, ProtocolConfig(), 0, 4).truth,
                                  missions[4].truth)


def test_augment_changes_orientation_only(tmp_path):
    raw = smooth((100, 120), 10)
    np.save(tmp_path / "aug.npy", raw)
    plain = mission_cfg(tmp_path / "aug.npy", cell_size_m=20.0 / 24)
    aug = mission_cfg(tmp_path / "aug.npy", cell_size_m=20.0 / 24, augment=True)
    seen = set()
    for i in range(12):
        a = build_mission(plain, ProtocolConfig(), 0, i)
        b = build_mission(aug, ProtocolConfig(), 0, i)
        assert window_of(a) == window_of(b)
        ga, gb = a.truth.reshape(12, 12), b.truth.reshape(12, 12)
        orient = [k + 4 * f for f in (0, 1) for k in range(4)
                  if np.allclose(gb, np.fliplr(np.rot90(ga, k)) if f else np.rot90(ga, k),
                                 atol=1e-12)]
        assert orient, i
        seen.add(orient[0])
    assert len(seen) >= 4


def test_discrete_windows_are_nearest_neighbour_of_the_source_pixels(tmp_path):
    labels = np.random.default_rng(11).integers(0, 3, (60, 70))
    labels[30:, :] = 7  # nodata: the southern half
    np.save(tmp_path / "lc.npy", labels)
    cfg = mission_cfg(tmp_path / "lc.npy", feature="discrete", cell_size_m=20.0 / 24,
                      nodata=7)
    for i in range(5):
        m = build_mission(cfg, ProtocolConfig(), 0, i)
        r0, r1, c0, c1 = window_of(m)
        src = labels[r0 + 1:r1:2, c0 + 1:c1:2].ravel()
        np.testing.assert_array_equal(m.valid, src != 7)
        np.testing.assert_array_equal(m.truth[m.valid], src[src != 7])
        assert m.valid.mean() >= 0.5  # windows mostly in the no-data half were redrawn


def test_windows_mostly_without_data_are_redrawn_or_refused(tmp_path):
    raw = smooth((24, 240), 12)
    raw[:, :200] = np.nan  # only the last 40 columns were surveyed
    np.save(tmp_path / "strip.npy", raw)
    cfg = mission_cfg(tmp_path / "strip.npy", cell_size_m=20.0 / 24)
    for i in range(5):
        m = build_mission(cfg, ProtocolConfig(), 0, i)
        assert m.valid.mean() >= 0.5 and window_of(m)[2] >= 200 - 12
    raw[:, :236] = np.nan
    np.save(tmp_path / "strip.npy", raw)
    with pytest.raises(IppbenchError, match=r"none of 100 random 24x24-pixel windows has 50% "
                                            r"valid map cells \(the raster has 2% valid"):
        build_mission(cfg, ProtocolConfig(), 0, 0)


# --- run-level checks: reachable area of interest, own mission name ---------------------------
def test_f_th_above_every_reachable_value_is_a_validation_error(tmp_path):
    base = np.random.default_rng(13).random((8, 8)) * 0.5
    base[3, 4] = 1.0  # the only pixel above 0.5, averaged with three others on the grid
    np.save(tmp_path / "peak.npy", base)
    cfg = mission_cfg(tmp_path / "peak.npy", g=4, side_m=20.0)
    # the 4x4 grid cells are the 2x2 block means of the normalised raster
    top = np.nanmax(blocks(normalised(base, np.zeros(base.shape, bool))))
    assert top < 0.7
    validate_run(run_config(cfg, ProtocolConfig(f_th=float(top))))
    with pytest.raises(IppbenchError, match=r"protocol\.f_th=0\.\d+ lies above every value a "
                                            r"valid map cell of raster .*peak\.npy.* reaches"):
        validate_run(run_config(cfg, ProtocolConfig(f_th=float(top) + 1e-6)))
    # Varying: an error only when the whole f_th range lies above it
    validate_run(run_config(cfg, ProtocolConfig(name="varying", f_th=None, l_gp=None,
                                                f_th_range=[0.0, 0.9], l_gp_range=[0.2, 0.4])))
    with pytest.raises(IppbenchError, match=r"protocol\.f_th_range starts at 0\.7"):
        validate_run(run_config(cfg, ProtocolConfig(name="varying", f_th=None, l_gp=None,
                                                    f_th_range=[0.7, 0.9],
                                                    l_gp_range=[0.2, 0.4])))


def test_f_th_reachability_covers_every_window_position(tmp_path):
    raw = np.random.default_rng(14).random((20, 20)) * 0.5
    raw[9, 7] = raw[9, 8] = 1.0  # a peak split between two blocks of any fixed 2x2 tiling
    raw[8, 7] = np.nan  # and the blocks above it are invalid: they never count
    np.save(tmp_path / "win.npy", raw)
    # 8-pixel windows on a 4x4 grid: the cells of all windows are every 2x2 block mean
    # (windows start at any row/column, cells at even offsets within them)
    cfg = mission_cfg(tmp_path / "win.npy", g=4, side_m=20.0, cell_size_m=2.5)
    norm = normalised(np.nan_to_num(raw), np.isnan(raw))
    sliding = (norm[:-1, :-1] + norm[1:, :-1] + norm[:-1, 1:] + norm[1:, 1:]) / 4
    top = np.nanmax(sliding)
    assert top > np.nanmax(blocks(norm))  # (a single fixed tiling would miss it)
    validate_run(run_config(cfg, ProtocolConfig(f_th=float(top))))
    with pytest.raises(IppbenchError, match="lies above every value"):
        validate_run(run_config(cfg, ProtocolConfig(f_th=float(top) + 1e-6)))


def test_discrete_raster_without_the_interesting_classes_is_a_validation_error(tmp_path):
    labels = np.zeros((12, 12), int)
    labels[:, 6:] = 1  # classes 0 and 1 of 0..2
    np.save(tmp_path / "two.npy", labels)
    cfg = mission_cfg(tmp_path / "two.npy", feature="discrete")
    validate_run(run_config(cfg, ProtocolConfig(f_th=0.4)))  # 2 of 3 classes: always one
    with pytest.raises(IppbenchError, match=r"shows classes \[0, 1\] of 0\.\.2; a static "
                                            r"mission \(protocol\.f_th=0\.7\) draws 1 "
                                            r"interesting class\(es\) at random, and drawing "
                                            r"\[2\] would leave no cell of interest"):
        validate_run(run_config(cfg, ProtocolConfig(f_th=0.7)))
    np.save(tmp_path / "one.npy", np.zeros((12, 12), int))
    cfg = mission_cfg(tmp_path / "one.npy", feature="discrete")
    with pytest.raises(IppbenchError, match=r"drawing \[1, 2\] would leave no cell"):
        validate_run(run_config(cfg, ProtocolConfig(f_th=0.4)))


@pytest.mark.parametrize("name", ["continuous", "discrete"])
def test_raster_missions_need_their_own_name(tmp_path, name):
    feature = name
    np.save(tmp_path / "my_field.npy", np.random.default_rng(15).integers(0, 3, (12, 12))
            if feature == "discrete" else smooth((12, 12), 15))
    cfg = mission_cfg(tmp_path / "my_field.npy", feature=feature, name=name)
    with pytest.raises(IppbenchError, match=r"raster missions need their own mission\.name "
                                            rf"\(got '{name}'.*e\.g\. mission\.name=my_field"):
        validate_run(run_config(cfg))
    cfg.name = "my_field"
    validate_run(run_config(cfg))


def test_cli_refuses_a_raster_under_a_synthetic_mission_name(tmp_path, capsys, monkeypatch):
    from ippbench.cli import main

    monkeypatch.setattr(sys, "argv", ["ippbench"])
    np.save(tmp_path / "field.npy", smooth((12, 12), 16))
    GlobalHydra.instance().clear()
    try:
        with pytest.raises(SystemExit) as exc:
            main(["run", f"results_dir={tmp_path / 'results'}", "progress=false",
                  "n_missions=1", "mission.grid_size=12", "mission.side_m=20",
                  "mission.lattice_spacing_m=4", "mission.terrain.source=raster",
                  f"mission.terrain.path={tmp_path / 'field.npy'}"])
    finally:
        GlobalHydra.instance().clear()
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert err.startswith("ippbench: error: raster missions need their own mission.name "
                          "(got 'continuous'"), err
    assert "mission.name=field" in err and "Traceback" not in err


def test_load_raster_normalises_over_the_whole_raster():
    raw = np.arange(64.0).reshape(8, 8)
    raw[0, 0] = -50.0  # the minimum; a window without it still sees the global scale
    r = load_raster(raw, feature="continuous")
    assert r.values[0, 0] == 0.0 and r.values[7, 7] == 1.0
    assert r.values[4, 4] == pytest.approx((36 + 50) / (63 + 50))
