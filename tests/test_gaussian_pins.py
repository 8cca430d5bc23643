"""The Gaussian maps pinned from first principles (DESIGN.md §5): the unified belief after a
real update, the batched look-ahead's edge cases (one or two candidates, candidates that
capture nothing, a large prior variance), the path look-ahead's per-segment states on a
3×3 grid and the slices of a batch of path states.

References are independent of :mod:`ippbench.maps.gaussian`: the dense textbook Kalman
update (``tests/oracles.py``), scikit-learn's ``GaussianProcessRegressor``, scipy's normal
distribution for eq. 5, and sequential dense covariance updates for the look-ahead.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern

from ippbench.geometry import Grid
from ippbench.maps import GPBelief, KalmanBelief
from ippbench.sensors import Measurement, PathSites, Sites

from oracles import DenseKalmanBelief, dense_lookahead_variance

pytestmark = pytest.mark.unit

GRID = Grid(20.0, 3)  # 9 cells, flat index row-major: cell 8 is the last corner
LENGTHSCALE = 0.4
PRIOR_MEAN = 0.5
F_TH = 0.45


def sites(cells, noise_var: float = 0.01) -> Sites:
    cells = np.asarray(cells, np.int64)
    return Sites(cells, GRID.centres[cells], np.full(len(cells), float(noise_var)))


NO_SITES = sites([])  # e.g. a point sample over a no-data cell, or a short camera move


def kf(signal_var: float = 1.0) -> KalmanBelief:
    return KalmanBelief(GRID.centres, LENGTHSCALE, signal_var, PRIOR_MEAN, F_TH)


def gp(signal_var: float = 1.0) -> GPBelief:
    return GPBelief(GRID.centres, LENGTHSCALE, signal_var, PRIOR_MEAN, F_TH)


# --- eq. 5 follows the belief -----------------------------------------------------------------
def test_kf_interest_probability_follows_each_update():
    belief = kf()
    ref = DenseKalmanBelief(GRID.centres, LENGTHSCALE, 1.0, PRIOR_MEAN, F_TH)
    # the prior: p_I = Φ((0.5 − 0.45)/1) in every cell
    np.testing.assert_allclose(belief.interest_probability(), norm.cdf(0.05), rtol=1e-12)
    for cells, values in (([0, 4], [0.1, 0.2]), ([8], [0.95])):
        m = Measurement(sites(cells), np.array(values))
        belief.update(m)
        ref.update(m)
        expected = norm.sf(F_TH, loc=ref.mean, scale=np.sqrt(ref.variance))
        # a low reading pulls p_I of its cell well below the prior's 0.52
        np.testing.assert_allclose(belief.interest_probability(), expected, rtol=1e-9,
                                   atol=1e-12)
    assert belief.interest_probability()[0] < 0.01
    assert belief.interest_probability()[8] > 0.99


def test_gp_interest_probability_follows_each_update():
    belief = gp(signal_var=1.3)
    xs, ys = [], []
    kernel = ConstantKernel(1.3, "fixed") * Matern(LENGTHSCALE, "fixed", nu=1.5)
    _ = belief.interest_probability()  # computed (and cached) on the prior first
    for xy, y in (([[0.2, 0.3]], [0.05]), ([[0.8, 0.7], [0.5, 0.5]], [0.9, 0.1])):
        xy = np.asarray(xy)
        belief.update(Measurement(Sites(GRID.cell_of(xy * GRID.side_m), xy,
                                        np.full(len(xy), 0.01)), np.asarray(y)))
        xs += list(xy)
        ys += y
        gpr = GaussianProcessRegressor(kernel, alpha=0.01, optimizer=None)
        gpr.fit(np.array(xs), np.array(ys) - PRIOR_MEAN)
        mu, sd = gpr.predict(GRID.centres, return_std=True)
        np.testing.assert_allclose(belief.interest_probability(),
                                   norm.sf(F_TH, loc=mu + PRIOR_MEAN, scale=sd), rtol=1e-6,
                                   atol=1e-9)


# --- simulate_many: edge cases of the padded batch ---------------------------------------------
def _updated(make, signal_var: float = 1.0):
    belief = make(signal_var)
    belief.update(Measurement(sites([1, 5]), np.array([0.3, 0.8])))
    return belief


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
@pytest.mark.parametrize("cands", [[[2, 6]], [[2, 6], [7]], [[0], [0, 3, 3]]],
                         ids=["one", "two", "two-repeated"])
def test_simulate_many_of_one_or_two_candidates_equals_simulate(make, cands):
    belief = _updated(make)
    batch = [sites(c) for c in cands]
    many = belief.simulate_many(batch)
    assert len(many) == len(batch)
    for view, s in zip(many, batch, strict=True):
        expected = dense_lookahead_variance(_covariance(belief), [s])
        np.testing.assert_allclose(view.variance, expected, rtol=0, atol=1e-10)
        assert view.n_simulated == len(s)


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
@pytest.mark.parametrize("cands", [[[4], []], [[], [4]], [[]], [[], []]],
                         ids=["site-then-none", "none-then-site", "none", "none-none"])
def test_simulate_many_candidates_that_capture_nothing_change_nothing(make, cands):
    belief = _updated(make)
    prior_var = np.array(belief.variance)
    views = belief.simulate_many([sites(c) if c else NO_SITES for c in cands])
    for view, c in zip(views, cands, strict=True):
        if c:
            expected = dense_lookahead_variance(_covariance(belief), [sites(c)])
            assert expected[4] < 0.02  # the measured cell itself is nearly known
        else:
            expected = prior_var
        np.testing.assert_allclose(view.variance, expected, rtol=0, atol=1e-10)
        assert view.n_simulated == len(c)


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
def test_simulate_many_mixed_sizes_with_a_large_prior_variance(make):
    # σ_f² = 4: a candidate padded to a longer one's size must still contribute its own
    # sites only (its padded slots stay independent of the sites of other candidates)
    belief = _updated(make, signal_var=4.0)
    batch = [sites([0, 2, 3]), sites([0]), sites([6, 6])]
    for start in (belief, belief.simulate(sites([7]))):
        done = [] if start is belief else [sites([7])]
        for view, s in zip(start.simulate_many(batch), batch, strict=True):
            expected = dense_lookahead_variance(_covariance(belief), [*done, s])
            np.testing.assert_allclose(view.variance, expected, rtol=0, atol=1e-9)


def _covariance(belief) -> np.ndarray:
    """The belief's dense posterior covariance of the cell centres, shape ``(n, n)``."""
    if isinstance(belief, KalmanBelief):
        return np.array(belief.covariance)
    every = Sites(np.arange(GRID.n_cells), GRID.centres, np.zeros(GRID.n_cells))
    return belief.cov_sites(every, every)


# --- simulate_paths of a grid filter: segments stay apart ----------------------------------
def _segments_batch(segments: dict[tuple[int, int], list[int]], n_paths: int,
                    n_steps: int) -> PathSites:
    """The batch of ``segments[(path, step)]`` cells (path-major, in flight order)."""
    keys = sorted(segments)
    path = np.array([p for p, j in keys for _ in segments[(p, j)]], np.int64)
    step = np.array([j for p, j in keys for _ in segments[(p, j)]], np.int64)
    return PathSites(sites([c for k in keys for c in segments[k]]), path, step, n_paths,
                     n_steps)


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
def test_path_lookahead_keeps_each_segment_its_own_cells(make):
    # path 0 measures cell 8 twice in segment 0, then cell 1 in segment 1 and cell 0 in
    # segment 2; path 1 cell 7, then nothing, then cells 2 and 7; path 2 nothing until its
    # last segment. A segment's repeated cell is one site of combined precision (grid
    # filter), but never merged with another segment's site (cell 8 of segment 0 and cell 1
    # of segment 1 are different sites), and a segment with nothing before it changes nothing
    belief = make()
    belief.update(Measurement(sites([4]), np.array([0.7])))
    segments = {(0, 0): [8, 8], (0, 1): [1], (0, 2): [0], (1, 0): [7], (1, 2): [2, 7],
                (2, 2): [3]}
    var = belief.simulate_paths(_segments_batch(segments, 3, 3)).variance
    assert var.shape == (3, 4, GRID.n_cells)
    P = _covariance(belief)
    for p in range(3):
        done = []
        np.testing.assert_allclose(var[p, 0], belief.variance, rtol=0, atol=1e-12)
        for j in range(3):
            done += segments.get((p, j), [])
            expected = dense_lookahead_variance(P, [sites(done)]) if done else belief.variance
            np.testing.assert_allclose(var[p, j + 1], expected, rtol=0, atol=1e-10)
    # the states do change along the paths (so the comparisons above are not vacuous)
    assert var[0, 2, 1] < var[0, 1, 1] - 0.1
    assert var[2, 3, 3] < var[2, 2, 3] - 0.1


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
@pytest.mark.parametrize("n_steps", [1, 2])
def test_path_lookahead_of_no_paths_is_an_empty_batch(make, n_steps):
    states = make().simulate_paths(_segments_batch({}, 0, n_steps))
    assert states.variance.shape == (0, n_steps + 1, GRID.n_cells)


def test_kf_update_keeps_the_product_of_a_blas_that_copies(monkeypatch):
    # the rank-m update asks BLAS to overwrite P; a build that hands back a new array
    # instead must still leave the posterior of the textbook update
    import ippbench.maps.gaussian as gaussian

    real_dgemm = gaussian.dgemm

    def copying_dgemm(**kw):
        return real_dgemm(**(kw | dict(overwrite_c=False, c=np.array(kw["c"], order="C"))))

    monkeypatch.setattr(gaussian, "dgemm", copying_dgemm)
    belief = kf()
    ref = DenseKalmanBelief(GRID.centres, LENGTHSCALE, 1.0, PRIOR_MEAN, F_TH)
    for cells, values in (([0, 4], [0.1, 0.2]), ([4, 8], [0.3, 0.9])):
        m = Measurement(sites(cells), np.array(values))
        belief.update(m)
        ref.update(m)
        np.testing.assert_allclose(belief.covariance, ref.covariance, rtol=0, atol=1e-12)
        np.testing.assert_allclose(belief.mean, ref.mean, rtol=0, atol=1e-12)
    assert belief.variance[4] < 0.01


# --- slices of a batch of path states ---------------------------------------------------------
def test_path_state_slices_have_their_own_interest_probability():
    belief = _updated(kf)
    path = np.array([0, 0, 1])
    states = belief.simulate_paths(PathSites(sites([3, 4, 8]), path, np.array([0, 1, 1]), 2, 2))
    mean = np.array(belief.mean)
    full = states.interest_probability()  # (B, H + 1, n), computed before slicing
    assert full.shape == (2, 3, GRID.n_cells)
    for j in (0, 1, 2, slice(None, -1), slice(1, None)):
        part = states.step(j)
        expected = norm.sf(F_TH, loc=mean, scale=np.sqrt(states.variance[:, j]))
        assert part.interest_probability().shape == expected.shape
        np.testing.assert_allclose(part.interest_probability(), expected, rtol=1e-12,
                                   atol=1e-14)
        np.testing.assert_array_equal(part.variance, states.variance[:, j])
    # after two segments of path 0 (cells 3 and 4) its p_I is no longer the current one
    assert np.abs(full[0, 2] - full[0, 0]).max() > 0.05


def test_kf_missions_share_no_state_through_the_kept_prior():
    """The ``kf`` map copies a prior kept from the previous mission with the same grid and
    kernel: each new map starts from the Matérn prior exactly (``matern32`` of its centres,
    independent of the kept copy), whatever an earlier map has measured since."""
    from ippbench.maps.gaussian import matern32

    want = matern32(GRID.centres, GRID.centres, LENGTHSCALE, 1.0)
    first = KalmanBelief(GRID.centres, LENGTHSCALE, 1.0, PRIOR_MEAN, F_TH)
    first.update(Measurement(sites([0, 4, 8]), np.array([0.9, 0.1, 0.7])))
    assert first.covariance[0, 0] < 0.5  # measured: the first map has moved on
    second = KalmanBelief(GRID.centres, LENGTHSCALE, 1.0, PRIOR_MEAN, F_TH)
    np.testing.assert_allclose(second.covariance, want, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(second.mean, PRIOR_MEAN)
    second.update(Measurement(sites([2]), np.array([0.3])))  # its own copy: writable
    other = KalmanBelief(GRID.centres, 2 * LENGTHSCALE, 0.5, PRIOR_MEAN, F_TH)
    np.testing.assert_allclose(other.covariance,
                               matern32(GRID.centres, GRID.centres, 2 * LENGTHSCALE, 0.5),
                               rtol=1e-12, atol=1e-15)
