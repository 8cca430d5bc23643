"""``ippbench data prior``: a raster's prior from random windows, checked against a direct
computation over the same missions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from ippbench.config import ProtocolConfig
from ippbench.errors import IppbenchError
from ippbench.missions.builders import build_mission
from ippbench.missions.priors import PRIOR_SEED, field_prior, matern32, mission_config_for

from cli_helpers import cli


def _raster(tmp_path, feature="continuous"):
    rng = np.random.default_rng(0)
    a = ndimage.gaussian_filter(rng.normal(size=(120, 120)), 6)
    if feature == "discrete":
        a = np.digitize(a, np.quantile(a, [0.5, 0.8]))  # classes 0, 1, 2: 50 / 30 / 20 %
    a = a.astype(float)
    a[:10, :] = np.nan if feature == "continuous" else a[:10, :]  # a no-data strip
    np.save(tmp_path / "r.npy", a)
    return tmp_path / "r.npy"


def test_continuous_prior_equals_the_pooled_cells_of_the_same_missions(tmp_path):
    path = _raster(tmp_path)
    name, cfg = mission_config_for(str(path), feature="continuous", cell_size_m=0.5,
                                   side_m=16.0, grid_size=16, band=None, nodata=None)
    got = field_prior(cfg, windows=12)
    cells = []
    for i in range(12):  # the missions ippbench run builds, Static, root seed 1000
        m = build_mission(cfg, ProtocolConfig(), PRIOR_SEED, i)
        cells.append(m.truth[m.valid])
    v = np.concatenate(cells)
    assert got.cells == v.size
    assert got.mean == pytest.approx(v.mean(), abs=1e-12)
    assert got.variance == pytest.approx(v.var(), abs=1e-12)
    assert 0.01 <= got.lengthscale <= 1.5
    assert got.summary(name).count("mission.prior_mean=") == 1


def test_lengthscale_fit_recovers_a_matern_correlogram():
    # fields whose correlogram is exactly Matérn-3/2 with l = 0.1 of the side: sampled
    # from that GP on a 24x24 grid (many windows, so the empirical correlogram is close)
    from ippbench.missions.priors import correlation_length

    g, ell = 24, 0.1
    xy = np.stack(np.meshgrid(np.arange(g), np.arange(g), indexing="ij"), -1).reshape(-1, 2) / g
    r = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    chol = np.linalg.cholesky(matern32(r, ell) + 1e-9 * np.eye(g * g))
    rng = np.random.default_rng(1)
    fields = (chol @ rng.standard_normal((g * g, 300))).T.reshape(300, g, g)
    fit = correlation_length(fields, np.ones(fields.shape, bool), max_lag=6)
    # per-window standardisation biases the correlogram low at long lags (measured 0.09)
    assert fit == pytest.approx(ell, rel=0.15)
    # and a field twice as smooth fits a longer lengthscale
    chol2 = np.linalg.cholesky(matern32(r, 2 * ell) + 1e-9 * np.eye(g * g))
    smoother = (chol2 @ rng.standard_normal((g * g, 300))).T.reshape(300, g, g)
    assert correlation_length(smoother, np.ones(fields.shape, bool), max_lag=6) > 1.5 * fit


def test_discrete_prior_gives_class_shares(tmp_path, capsys):
    path = _raster(tmp_path, "discrete")
    code, out, err = cli(capsys, "data", "prior", str(path), "--feature", "discrete",
                         "--cell-size-m", "0.5", "--side-m", "16", "--grid-size", "16",
                         "--windows", "8")
    assert code == 0, err
    assert "class shares 0:" in out
    _, cfg = mission_config_for(str(path), feature="discrete", cell_size_m=0.5, side_m=16.0,
                                grid_size=16, band=None, nodata=None)
    got = field_prior(cfg, windows=8)
    assert got.class_shares.sum() == pytest.approx(1.0)
    assert len(got.class_shares) == 3


def test_bad_targets_are_one_clear_error(tmp_path, capsys):
    from cli_helpers import assert_user_error

    code, _, err = cli(capsys, "data", "prior", str(tmp_path / "nope.npy"))
    assert_user_error(code, err, "neither a raster mission")
    with pytest.raises(IppbenchError, match="neither a raster mission"):
        mission_config_for(str(tmp_path / "nope.npy"), feature="continuous", cell_size_m=None,
                           side_m=50.0, grid_size=32, band=None, nodata=None)
    path = _raster(tmp_path)
    _, cfg = mission_config_for(str(path), feature="continuous", cell_size_m=0.5,
                                side_m=16.0, grid_size=16, band=None, nodata=None)
    with pytest.raises(IppbenchError, match="--windows must be an integer >= 1"):
        field_prior(cfg, windows=0)
