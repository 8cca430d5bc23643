"""Raster loading and validation (DESIGN.md §4, §10): clear errors and file round trips."""

from __future__ import annotations

import numpy as np
import pytest
import tifffile
from PIL import Image

from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig, TerrainConfig
from ippbench.errors import IppbenchError
from ippbench.rasters import prepare_raster, read_array
from missions.builders import build_mission

pytestmark = pytest.mark.unit


def cont(a, g=6, **kw):
    return prepare_raster(np.asarray(a), feature="continuous", grid_size=g, **kw)


def disc(a, g=6, **kw):
    return prepare_raster(np.asarray(a), feature="discrete", grid_size=g, **kw)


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


# --- conversion -------------------------------------------------------------------------------
def test_continuous_normalised_min_max_identity_resample():
    rng = np.random.default_rng(1)
    x = rng.random((6, 6))
    x[0, 0], x[1, 1] = 0.0, 1.0
    # an affine raw field 10 + 5x normalises back to x; same size -> no resampling change
    np.testing.assert_allclose(cont(10.0 + 5.0 * x), x, atol=1e-12)


@pytest.mark.parametrize("shape", [(40, 30), (5, 5), (12, 12)])
def test_continuous_output_range_and_shape(shape):
    raw = np.random.default_rng(2).normal(100.0, 20.0, shape)
    out = cont(raw, g=12)
    assert out.shape == (12, 12)
    assert out.min() >= 0.0 and out.max() <= 1.0
    assert out.std() > 0.05


def test_discrete_class_map_applied():
    raw = np.array([[10, 20], [30, 10]])
    out = disc(raw, g=2, class_map={"10": 2, "20": 0, "30": 1})
    np.testing.assert_array_equal(out, [[2, 0], [1, 2]])
    assert out.dtype == np.int64


def test_discrete_nearest_resample():
    raw = np.array([[0, 1], [2, 0]])
    # 2x2 -> 4x4 nearest neighbour: every raw cell becomes a 2x2 block
    np.testing.assert_array_equal(disc(raw, g=4), np.kron(raw, np.ones((2, 2), int)))


def test_nodata_filled_with_nearest_valid_value_continuous():
    a = np.full((5, 5), 0.5)
    a[4, 4], a[3, 4] = 0.0, 1.0  # min and max stay 0 and 1: normalisation is the identity
    a[0, 1] = a[1, 0] = 0.7  # both nearest neighbours of the corner hole
    a[0, 0] = np.nan
    a[1, 2] = a[3, 2] = a[2, 1] = a[2, 3] = 0.3  # the 4-neighbours of the centre hole
    a[2, 2] = -9999.0  # nodata value (would otherwise become the minimum)
    out = cont(a, g=5, nodata=-9999.0)
    assert out[0, 0] == pytest.approx(0.7, abs=1e-12)
    assert out[2, 2] == pytest.approx(0.3, abs=1e-12)
    assert np.isfinite(out).all()


def test_nodata_filled_with_nearest_valid_value_discrete():
    a = np.zeros((5, 5))
    a[0, 1] = a[1, 0] = 2
    a[0, 0] = 255  # nodata
    a[4, 4] = np.nan
    a[3, 4] = a[4, 3] = 1
    out = disc(a, g=5, nodata=255)
    assert out[0, 0] == 2
    assert out[4, 4] == 1
    assert set(np.unique(out)) <= {0, 1, 2}


# --- file round trips -------------------------------------------------------------------------
def test_round_trip_npy(tmp_path):
    a = np.random.default_rng(3).random((9, 7))
    np.save(tmp_path / "f.npy", a)
    np.testing.assert_array_equal(read_array(tmp_path / "f.npy"), a)
    assert cont(read_array(tmp_path / "f.npy"), g=8).shape == (8, 8)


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
    cfg = MissionConfig(name="discrete", feature="discrete", side_m=20.0, grid_size=12,
                        lattice_spacing_m=4.0, budget_s=20.0, map="categorical",
                        sensor=SensorConfig(kind="camera", altitude_m=4.0),
                        terrain=TerrainConfig(source="raster", path=str(tmp_path / "classes.npy"),
                                              class_map={"10": 0, "11": 1, "12": 2}))
    m = build_mission(cfg, ProtocolConfig(), 0, 0)
    np.testing.assert_array_equal(m.truth, labels.ravel())
    assert m.spec.terrain == "raster(classes.npy)"
    cfg.terrain.path = str(tmp_path / "missing.npy")
    with pytest.raises(IppbenchError, match="does not exist"):
        build_mission(cfg, ProtocolConfig(), 0, 0)
