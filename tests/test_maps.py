"""Map beliefs against independent references (DESIGN.md §5).

Gaussian maps are checked against scikit-learn's ``GaussianProcessRegressor`` with the same
fixed Matérn-3/2 kernel; the low-rank look-ahead against dense Kalman updates and against
really updating a copy; categorical maps against hand-computed Bayes updates and a
brute-force enumeration of label outcomes.
"""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest
from scipy.stats import entropy as scipy_entropy
from scipy.stats import norm
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern

from ippbench.geometry import Grid
from ippbench.maps import CategoricalBelief, CategoricalView, GPBelief, KalmanBelief, matern32
from ippbench.sensors import CameraSensor, Measurement, Sites, confusion_matrix

from oracles import DenseKalmanBelief, dense_lookahead_variance

pytestmark = pytest.mark.unit

GRID = Grid(20.0, 8)  # 64 cells
LENGTHSCALE = 0.3
SIGNAL_VAR = 1.3
PRIOR_MEAN = 0.5
F_TH = 0.45


def sklearn_gpr(noise_var: np.ndarray) -> GaussianProcessRegressor:
    kernel = ConstantKernel(SIGNAL_VAR, "fixed") * Matern(LENGTHSCALE, "fixed", nu=1.5)
    return GaussianProcessRegressor(kernel, alpha=noise_var, optimizer=None)


def centre_sites(cells: np.ndarray, noise_var: float | np.ndarray) -> Sites:
    cells = np.asarray(cells, dtype=np.int64)
    return Sites(cells, GRID.centres[cells], np.broadcast_to(noise_var, cells.shape).astype(float))


def raw_sites(rng: np.random.Generator, m: int, noise_var: float | np.ndarray) -> Sites:
    """``m`` sites at random (non-centre) normalised locations."""
    xy = rng.random((m, 2))
    cells = GRID.cell_of(xy * GRID.side_m)
    return Sites(cells, xy, np.broadcast_to(noise_var, (m,)).astype(float))


def kf() -> KalmanBelief:
    return KalmanBelief(GRID.centres, LENGTHSCALE, SIGNAL_VAR, PRIOR_MEAN, F_TH)


def gp() -> GPBelief:
    return GPBelief(GRID.centres, LENGTHSCALE, SIGNAL_VAR, PRIOR_MEAN, F_TH)


# --- kernel -----------------------------------------------------------------------------------
def test_matern32_matches_sklearn_kernel():
    rng = np.random.default_rng(0)
    xa, xb = rng.random((7, 2)), rng.random((5, 2))
    ref = SIGNAL_VAR * Matern(LENGTHSCALE, nu=1.5)(xa, xb)
    np.testing.assert_allclose(matern32(xa, xb, LENGTHSCALE, SIGNAL_VAR), ref, rtol=0, atol=1e-12)


def test_matern32_hand_values():
    # r = 0 -> σ_f²; r = l -> σ_f² (1 + √3) e^{-√3} = 1.3 * 2.7320508 * 0.1769212 = 0.6283650
    x0 = np.array([[0.0, 0.0]])
    x1 = np.array([[LENGTHSCALE, 0.0]])
    k = matern32(x0, np.vstack([x0, x1]), LENGTHSCALE, SIGNAL_VAR)
    assert k[0, 0] == pytest.approx(1.3, abs=1e-12)
    assert k[0, 1] == pytest.approx(1.3 * (1 + np.sqrt(3)) * np.exp(-np.sqrt(3)), abs=1e-12)
    assert k[0, 1] == pytest.approx(0.6283650, abs=1e-6)


# --- Kalman filter vs sklearn -----------------------------------------------------------------
def test_kalman_equals_sklearn_with_repeated_cells():
    rng = np.random.default_rng(1)
    belief = kf()
    cells_all, vals_all, nv_all = [], [], []
    for b in range(4):
        cells = rng.integers(0, GRID.n_cells, 7)
        cells[1] = cells[0]  # a cell measured twice in one batch
        cells[5] = cells[0]  # ... three times
        nv = np.full(7, 0.01 * (b + 1))
        vals = rng.random(7)
        belief.update(Measurement(centre_sites(cells, nv), vals))
        cells_all.append(cells)
        vals_all.append(vals)
        nv_all.append(nv)
    assert belief.version == 4
    cells = np.concatenate(cells_all)
    vals = np.concatenate(vals_all)
    gpr = sklearn_gpr(np.concatenate(nv_all)).fit(GRID.centres[cells], vals - PRIOR_MEAN)
    mean, cov = gpr.predict(GRID.centres, return_cov=True)
    np.testing.assert_allclose(belief.mean, mean + PRIOR_MEAN, rtol=0, atol=1e-8)
    np.testing.assert_allclose(belief.covariance, cov, rtol=0, atol=1e-8)
    np.testing.assert_allclose(belief.variance, np.diag(cov), rtol=0, atol=1e-8)


def test_kalman_in_place_update_equals_dense_textbook_update():
    """Over a whole mission's worth of batches (repeats within a batch, camera-sized and
    point-sized), the in-place filter equals the textbook dense update to 1e-10."""
    grid = Grid(50.0, 32)
    rng = np.random.default_rng(11)
    fast = KalmanBelief(grid.centres, 0.35, 1 / 12, 0.5, 0.4)
    dense = DenseKalmanBelief(grid.centres, 0.35, 1 / 12, 0.5, 0.4)
    for _ in range(60):
        m = int(rng.choice([1, 4, 8, 49]))
        cells = rng.integers(0, grid.n_cells, m)
        meas = Measurement(Sites(cells, grid.centres[cells], np.full(m, 0.05**2)), rng.random(m))
        fast.update(meas)
        dense.update(meas)
    np.testing.assert_allclose(fast.mean, dense.mean, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fast.covariance, dense.covariance, rtol=0, atol=1e-10)
    assert np.abs(fast.covariance - fast.covariance.T).max() <= 1e-12
    sites = Sites(np.array([5, 6, 6]), grid.centres[[5, 6, 6]], np.full(3, 0.01))
    np.testing.assert_allclose(fast.simulate(sites).variance, dense.simulate(sites).variance,
                               rtol=0, atol=1e-10)


def test_kalman_prior_is_gp_prior():
    belief = kf()
    np.testing.assert_allclose(belief.mean, PRIOR_MEAN)
    np.testing.assert_allclose(belief.variance, SIGNAL_VAR)
    ref = SIGNAL_VAR * Matern(LENGTHSCALE, nu=1.5)(GRID.centres)
    np.testing.assert_allclose(belief.covariance, ref, rtol=0, atol=1e-12)


# --- GP regression vs sklearn -----------------------------------------------------------------
def test_gp_equals_sklearn_single_batch_raw_locations():
    rng = np.random.default_rng(2)
    belief = gp()
    sites = raw_sites(rng, 15, 0.02)
    vals = rng.random(15)
    belief.update(Measurement(sites, vals))
    gpr = sklearn_gpr(sites.noise_var).fit(sites.xy, vals - PRIOR_MEAN)
    mean, std = gpr.predict(GRID.centres, return_std=True)
    np.testing.assert_allclose(belief.mean, mean + PRIOR_MEAN, rtol=0, atol=1e-8)
    np.testing.assert_allclose(belief.variance, std**2, rtol=0, atol=1e-8)


def test_gp_equals_sklearn_after_many_incremental_heteroscedastic_batches():
    rng = np.random.default_rng(3)
    belief = gp()
    xy_all, vals_all, nv_all = [], [], []
    for b in range(12):
        m = 1 + b % 5
        nv = rng.uniform(0.005, 0.05, m)  # heteroscedastic noise per site
        sites = raw_sites(rng, m, nv)
        vals = rng.random(m)
        belief.update(Measurement(sites, vals))
        xy_all.append(sites.xy)
        vals_all.append(vals)
        nv_all.append(nv)
        if b in (0, 5, 11):  # compare along the way, not only at the end
            gpr = sklearn_gpr(np.concatenate(nv_all)).fit(np.vstack(xy_all),
                                                          np.concatenate(vals_all) - PRIOR_MEAN)
            mean, std = gpr.predict(GRID.centres, return_std=True)
            np.testing.assert_allclose(belief.mean, mean + PRIOR_MEAN, rtol=0, atol=1e-8)
            np.testing.assert_allclose(belief.variance, std**2, rtol=0, atol=1e-8)
    assert belief.n_measurements == sum(len(v) for v in vals_all)
    assert belief.version == 12


def test_gp_at_centres_equals_kalman():
    rng = np.random.default_rng(4)
    a, b = kf(), gp()
    for _ in range(3):
        cells = rng.integers(0, GRID.n_cells, 5)
        meas = Measurement(centre_sites(cells, 0.01), rng.random(5))
        a.update(meas)
        b.update(meas)
    np.testing.assert_allclose(a.mean, b.mean, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.variance, b.variance, rtol=0, atol=1e-8)


# --- low-rank look-ahead ----------------------------------------------------------------------
def _updated_kf(rng: np.random.Generator) -> KalmanBelief:
    belief = kf()
    cells = rng.integers(0, GRID.n_cells, 6)
    belief.update(Measurement(centre_sites(cells, 0.01), rng.random(6)))
    return belief


def test_kalman_lookahead_equals_dense_reference():
    rng = np.random.default_rng(5)
    belief = _updated_kf(rng)
    s1 = centre_sites([3, 4, 5, 4], 0.01)  # repeated cell within a batch
    s2 = centre_sites([4, 12, 20], 0.02)  # overlaps s1
    s3 = centre_sites(rng.integers(0, GRID.n_cells, 5), 0.005)
    view = belief.simulate(s1).simulate(s2).simulate(s3)
    ref = dense_lookahead_variance(np.array(belief.covariance), [s1, s2, s3])
    np.testing.assert_allclose(view.variance, ref, rtol=0, atol=1e-10)
    assert view.n_simulated == 4 + 3 + 5
    # intermediate views agree too
    np.testing.assert_allclose(belief.simulate(s1).variance,
                               dense_lookahead_variance(np.array(belief.covariance), [s1]),
                               rtol=0, atol=1e-10)


def test_kalman_lookahead_equals_real_update_of_copy():
    rng = np.random.default_rng(6)
    belief = _updated_kf(rng)
    s1, s2 = centre_sites([1, 2, 9], 0.01), centre_sites([2, 10], 0.03)
    view = belief.simulate(s1).simulate(s2)
    twin = copy.deepcopy(belief)
    for s in (s1, s2):
        twin.update(Measurement(s, rng.random(len(s))))
    np.testing.assert_allclose(view.variance, twin.variance, rtol=0, atol=1e-10)


def test_gp_lookahead_equals_real_update_of_copy():
    rng = np.random.default_rng(7)
    belief = gp()
    belief.update(Measurement(raw_sites(rng, 8, 0.01), rng.random(8)))
    batches = [raw_sites(rng, m, rng.uniform(0.005, 0.03, m)) for m in (3, 1, 4)]
    view = belief
    twin = copy.deepcopy(belief)
    for s in batches:
        view = view.simulate(s)
        twin.update(Measurement(s, rng.random(len(s))))
        np.testing.assert_allclose(view.variance, twin.variance, rtol=0, atol=1e-9)
    # the simulated mean is the current mean (its expectation)
    np.testing.assert_array_equal(view.mean, belief.mean)


def test_gp_lookahead_from_prior():
    rng = np.random.default_rng(8)
    belief = gp()
    s = raw_sites(rng, 4, 0.01)
    twin = copy.deepcopy(belief)
    twin.update(Measurement(s, np.zeros(4)))
    np.testing.assert_allclose(belief.simulate(s).variance, twin.variance, rtol=0, atol=1e-9)


def start_k(view) -> int:
    """Simulated sites so far (0 for a live belief)."""
    return getattr(view, "n_simulated", 0)


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
def test_simulate_many_equals_individual_simulations(make):
    rng = np.random.default_rng(11)
    belief = make()
    belief.update(Measurement(raw_sites(rng, 6, 0.01), rng.random(6)))
    # mixed batch sizes (the implementation pads them to the largest) and a repeated cell
    cands = [centre_sites([3], 0.01), centre_sites([4, 5, 4], 0.02), raw_sites(rng, 3, 0.01),
             raw_sites(rng, 2, 0.03), centre_sites([40, 41, 42], 0.005)]
    for start in (belief, belief.simulate(raw_sites(rng, 4, 0.01))):  # root and deeper view
        many = start.simulate_many(cands)
        assert len(many) == len(cands)
        for view, s in zip(many, cands, strict=True):
            one = start.simulate(s)
            np.testing.assert_allclose(view.variance, one.variance, rtol=0, atol=1e-12)
            np.testing.assert_allclose(view.interest_probability(), one.interest_probability(),
                                       rtol=0, atol=1e-12)
            assert view.n_simulated == one.n_simulated == start_k(start) + len(s)
    # views from simulate_many chain on like any other view
    s_next = centre_sites([9, 10], 0.01)
    for view, s in zip(belief.simulate_many(cands), cands, strict=True):
        twin = copy.deepcopy(belief)
        for b in (s, s_next):
            twin.update(Measurement(b, np.zeros(len(b))))
        np.testing.assert_allclose(view.simulate(s_next).variance, twin.variance, rtol=0,
                                   atol=1e-9)


def test_gaussian_interest_probability_cache_cannot_be_corrupted():
    belief = kf()
    ref = norm.sf(F_TH, loc=belief.mean, scale=np.sqrt(belief.variance))
    p = belief.interest_probability()
    try:
        p *= 0.0  # a caller doing arithmetic in place
    except ValueError:
        pass  # read-only arrays are the intended protection (as for .mean and .probs)
    np.testing.assert_allclose(belief.interest_probability(), ref, rtol=1e-12)


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
def test_simulate_never_changes_belief(make):
    rng = np.random.default_rng(9)
    belief = make()
    belief.update(Measurement(centre_sites([0, 9, 18], 0.01), rng.random(3)))
    mean0 = np.array(belief.mean, copy=True)
    var0 = np.array(belief.variance, copy=True)
    version0 = belief.version
    view = belief.simulate(centre_sites([1, 2, 3], 0.01))
    view2 = view.simulate(centre_sites([4, 5], 0.01), rng=np.random.default_rng(0))
    _ = view2.variance, view2.mean, view2.interest_probability()
    assert belief.version == version0
    np.testing.assert_array_equal(belief.mean, mean0)
    np.testing.assert_array_equal(belief.variance, var0)
    # and the views do differ from the belief (so the check above is meaningful)
    assert (view2.variance < var0 - 1e-6).any()


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
def test_view_after_update_raises(make):
    belief = make()
    view = belief.simulate(centre_sites([1, 2], 0.01))
    _ = view.variance
    belief.update(Measurement(centre_sites([7], 0.01), np.array([0.9])))
    with pytest.raises(RuntimeError, match="updated"):
        _ = view.mean
    with pytest.raises(RuntimeError, match="updated"):
        view.simulate(centre_sites([3], 0.01))


@pytest.mark.parametrize("make", [kf, gp], ids=["kf", "gp"])
def test_gaussian_interest_probability_is_eq5(make):
    rng = np.random.default_rng(10)
    belief = make()
    belief.update(Measurement(centre_sites(rng.integers(0, GRID.n_cells, 10), 0.01),
                              rng.random(10)))
    for b in (belief, belief.simulate(centre_sites([5, 6], 0.02))):
        ref = norm.sf(F_TH, loc=b.mean, scale=np.sqrt(b.variance))
        np.testing.assert_allclose(b.interest_probability(), ref, rtol=1e-12, atol=1e-14)
    # the prior: mean 0.5 > f_th 0.45 -> p_I = Φ(0.05 / √1.3) ≈ 0.5175
    np.testing.assert_allclose(make().interest_probability(), norm.cdf(0.05 / np.sqrt(1.3)))


def test_gaussian_uncertainty_is_variance_only():
    belief = kf()
    np.testing.assert_array_equal(belief.uncertainty(), belief.variance)
    with pytest.raises(ValueError, match="variance"):
        belief.uncertainty("entropy")


# --- categorical ------------------------------------------------------------------------------
C3 = confusion_matrix(3, 0.2)  # 0.8 on the diagonal, 0.1 off it


def cat(n: int = 6, interesting=(0, 2)) -> CategoricalBelief:
    return CategoricalBelief(n, 3, np.array(interesting), C3)


def label_sites(cells) -> Sites:
    cells = np.asarray(cells, dtype=np.int64)
    return Sites(cells, np.zeros((len(cells), 2)), np.zeros(len(cells)))


def test_categorical_single_observation_hand_bayes():
    # uniform prior (1/3 each) × likelihood C[:, 0] = (0.8, 0.1, 0.1) -> (0.8, 0.1, 0.1)
    b = cat()
    b.update(Measurement(label_sites([2]), np.array([0])))
    np.testing.assert_allclose(b.probs[2], [0.8, 0.1, 0.1], atol=1e-12)
    np.testing.assert_allclose(b.probs[[0, 1, 3, 4, 5]], 1 / 3, atol=1e-12)
    assert b.version == 1


def test_categorical_two_observations_same_cell_one_batch():
    # posterior ∝ (0.8·0.1, 0.1·0.8, 0.1·0.1) = (0.08, 0.08, 0.01) / 0.17
    b = cat()
    b.update(Measurement(label_sites([4, 4]), np.array([0, 1])))
    np.testing.assert_allclose(b.probs[4], np.array([0.08, 0.08, 0.01]) / 0.17, atol=1e-12)


def test_categorical_sequential_updates_equal_batched():
    a, b = cat(), cat()
    a.update(Measurement(label_sites([1, 1, 3]), np.array([2, 2, 0])))
    b.update(Measurement(label_sites([1]), np.array([2])))
    b.update(Measurement(label_sites([3, 1]), np.array([0, 2])))
    np.testing.assert_allclose(a.probs, b.probs, atol=1e-12)
    # two label-2 observations: ∝ (0.01, 0.01, 0.64) / 0.66
    np.testing.assert_allclose(a.probs[1], np.array([0.01, 0.01, 0.64]) / 0.66, atol=1e-12)


def test_categorical_interest_probability_is_eq4():
    b = cat(interesting=(0, 2))
    b.update(Measurement(label_sites([0, 1, 1]), np.array([1, 2, 0])))
    # cell 0: (0.1, 0.8, 0.1) -> p_I = 0.1 + 0.1 = 0.2
    # cell 1: ∝ (0.1·0.8, 0.1·0.1, 0.8·0.1) = (0.08, 0.01, 0.08)/0.17 -> p_I = 0.16/0.17
    p_i = b.interest_probability()
    assert p_i[0] == pytest.approx(0.2, abs=1e-12)
    assert p_i[1] == pytest.approx(0.16 / 0.17, abs=1e-12)
    assert p_i[2] == pytest.approx(2 / 3, abs=1e-12)
    np.testing.assert_allclose(p_i, b.probs[:, 0] + b.probs[:, 2], atol=1e-14)


def test_categorical_entropy_in_nats():
    b = cat()
    b.update(Measurement(label_sites([0, 1, 1, 2, 2, 2]), np.array([1, 2, 0, 0, 0, 0])))
    np.testing.assert_allclose(b.uncertainty("entropy"), scipy_entropy(b.probs, axis=1),
                               atol=1e-12)
    np.testing.assert_allclose(b.uncertainty("exp_entropy"),
                               np.exp(scipy_entropy(b.probs, axis=1)), atol=1e-12)
    # uniform prior over K=3: H = ln 3 nats
    assert cat().uncertainty()[0] == pytest.approx(np.log(3), abs=1e-12)


def _brute_force_expected(p: np.ndarray, n_obs: int, measure: str) -> float:
    """E[H(posterior)] over all ordered label sequences of ``n_obs`` observations."""
    total = 0.0
    for labels in itertools.product(range(3), repeat=n_obs):
        lik = np.prod([C3[:, o] for o in labels], axis=0)  # (K,)
        joint = p * lik
        prob = joint.sum()
        post = joint / prob
        h = scipy_entropy(post)
        total += prob * (np.exp(h) if measure == "exp_entropy" else h)
    return total


@pytest.mark.parametrize("measure", ["entropy", "exp_entropy"])
def test_categorical_expected_lookahead_equals_brute_force(measure):
    b = cat(6)
    # a non-uniform belief so the expectation is not symmetric
    b.update(Measurement(label_sites([0, 1, 1, 2]), np.array([0, 2, 2, 1])))
    probs0 = np.array(b.probs, copy=True)
    h0 = np.array(b.uncertainty(measure), copy=True)
    s_a = label_sites([1, 2, 3])
    s_b = label_sites([1, 2])
    one = b.simulate(s_a)
    two = one.simulate(s_b)  # cells 1, 2 observed twice, cell 3 once
    assert isinstance(two, CategoricalView)
    h1, h2 = one.uncertainty(measure), two.uncertainty(measure)
    for c in (1, 2, 3):
        assert h1[c] == pytest.approx(_brute_force_expected(probs0[c], 1, measure), abs=1e-12)
    for c in (1, 2):
        assert h2[c] == pytest.approx(_brute_force_expected(probs0[c], 2, measure), abs=1e-12)
    assert h2[3] == pytest.approx(_brute_force_expected(probs0[3], 1, measure), abs=1e-12)
    # observing reduces expected entropy (sanity on the direction)
    assert h2[1] < h1[1] < h0[1]
    # cells outside the footprint are unchanged
    np.testing.assert_array_equal(h2[[0, 4, 5]], h0[[0, 4, 5]])
    # the expectation of the posterior is the current belief
    np.testing.assert_allclose(two.probs, probs0, atol=0)
    np.testing.assert_allclose(two.interest_probability(), b.interest_probability(), atol=0)
    # and the belief itself is untouched
    np.testing.assert_array_equal(b.probs, probs0)
    assert b.version == 1


def _expected_after(p: np.ndarray, conf: np.ndarray, n_obs: int, measure: str) -> float:
    """E[H(posterior)] after ``n_obs`` independent looks at a cell with belief ``p``:
    every ordered label sequence enumerated, weighted by its predictive probability."""
    total = 0.0
    for labels in itertools.product(range(len(p)), repeat=n_obs):
        joint = p * np.prod([conf[:, o] for o in labels], axis=0)
        post = joint / joint.sum()
        h = scipy_entropy(post)
        total += joint.sum() * (np.exp(h) if measure == "exp_entropy" else h)
    return total


@pytest.mark.parametrize("measure", ["entropy", "exp_entropy"])
def test_categorical_lookahead_of_overlapping_camera_images(measure):
    # a 10 m move with one image per 5 m: the 6 cells in both footprints are observed twice
    cam = CameraSensor(Grid(30.0, 12), "discrete", spacing_m=5.0, altitude_m=10.0,
                       fov_deg=60.0, noise_std=0.1, flip_prob=None, n_classes=3)
    conf = cam.confusion  # flip probability 0.27 at 10 m
    sites = cam.sites(np.array([2.5, 2.5]), np.array([12.5, 2.5]))
    cells, mult = np.unique(sites.cells, return_counts=True)
    assert sorted(set(mult)) == [1, 2]
    b = CategoricalBelief(144, 3, np.array([0, 2]), conf)
    # a non-uniform belief (so the expectation is not symmetric) inside the footprints
    rng = np.random.default_rng(4)
    obs = rng.choice(cells, 20)
    b.update(Measurement(Sites(obs, np.zeros((20, 2)), np.zeros(20)), rng.integers(0, 3, 20)))
    probs0 = np.array(b.probs, copy=True)
    h = b.simulate(sites).uncertainty(measure)
    for c, m in zip(cells, mult, strict=True):
        assert h[c] == pytest.approx(_expected_after(probs0[c], conf, int(m), measure),
                                     abs=1e-12)
    # a cell seen by two images is not scored as seen once
    twice = cells[mult == 2]
    once = [_expected_after(probs0[c], conf, 1, measure) for c in twice]
    assert np.all(h[twice] < np.array(once) - 1e-6)
    # the other cells are untouched
    rest = np.setdiff1d(np.arange(144), cells)
    np.testing.assert_allclose(h[rest], uncertainty_ref(probs0[rest], measure), atol=1e-12)


def test_categorical_memoised_expectations_follow_the_belief():
    # look-aheads share one memo of E[H] per (count, cell) per belief version: it must
    # grow to larger counts and never serve a value from before an update
    b = cat(6)
    conf = b.confusion
    b.simulate(label_sites([1, 2])).uncertainty("entropy")  # memo: count 1 at cells 1, 2
    b.update(Measurement(label_sites([1, 1, 2]), np.array([0, 0, 2])))
    probs = np.array(b.probs, copy=True)
    view = b.simulate(label_sites([1, 2]))
    for c in (1, 2):
        assert view.uncertainty("entropy")[c] == pytest.approx(
            _expected_after(probs[c], conf, 1, "entropy"), abs=1e-12)
    five = b.simulate(label_sites([2] * 5))  # count 5: beyond the memo's first rows
    assert five.uncertainty("entropy")[2] == pytest.approx(
        _expected_after(probs[2], conf, 5, "entropy"), abs=1e-12)
    counts = np.array([[0, 1, 5], [2, 0, 1]])
    cells = np.array([[0, 1, 2], [2, 3, 1]])
    want = [[b.uncertainty("entropy")[0] if k == 0 else _expected_after(probs[c], conf, k,
                                                                          "entropy")
             for k, c in zip(kr, cr, strict=True)] for kr, cr in zip(counts, cells, strict=True)]
    np.testing.assert_allclose(b.expected_uncertainty_at("entropy", counts, cells), want,
                               atol=1e-12)


def uncertainty_ref(probs: np.ndarray, measure: str) -> np.ndarray:
    h = scipy_entropy(probs, axis=1)
    return np.exp(h) if measure == "exp_entropy" else h


def test_categorical_view_uncertainty_cache_cannot_be_corrupted():
    b = cat(4)
    view = b.simulate(label_sites([1]))
    ref = np.array(view.uncertainty(), copy=True)
    h = view.uncertainty()
    try:
        h += 1.0
    except ValueError:
        pass
    np.testing.assert_array_equal(view.uncertainty(), ref)


def test_categorical_simulate_many():
    b = cat(6)
    b.update(Measurement(label_sites([0, 1]), np.array([0, 2])))
    cands = [label_sites([0]), label_sites([1, 2]), label_sites([3, 4, 5])]
    for view, s in zip(b.simulate_many(cands), cands, strict=True):
        np.testing.assert_array_equal(view.uncertainty(), b.simulate(s).uncertainty())
    a1 = b.simulate_many(cands, rng=np.random.default_rng(5))
    a2 = b.simulate_many(cands, rng=np.random.default_rng(5))
    for x, y in zip(a1, a2, strict=True):
        np.testing.assert_array_equal(x.probs, y.probs)


def test_categorical_sampled_lookahead_reproducible_and_local():
    b = cat(8)
    b.update(Measurement(label_sites([0, 5]), np.array([1, 2])))
    probs0 = np.array(b.probs, copy=True)
    sites = label_sites([2, 3, 5, 5])
    v1 = b.simulate(sites, rng=np.random.default_rng(42))
    v2 = b.simulate(sites, rng=np.random.default_rng(42))
    np.testing.assert_array_equal(v1.probs, v2.probs)
    outside = [0, 1, 4, 6, 7]
    np.testing.assert_array_equal(v1.probs[outside], probs0[outside])
    inside = [2, 3, 5]
    assert not np.allclose(v1.probs[inside], probs0[inside])
    # cells 2 and 3 (listed once) got exactly one Bayes update with some label ...
    for c in (2, 3):
        cands = [probs0[c] * C3[:, o] / (probs0[c] * C3[:, o]).sum() for o in range(3)]
        assert any(np.allclose(v1.probs[c], q, atol=1e-12) for q in cands)
    # ... and cell 5 (listed twice: two overlapping images) exactly two
    cands = [probs0[5] * C3[:, o1] * C3[:, o2] / (probs0[5] * C3[:, o1] * C3[:, o2]).sum()
             for o1, o2 in itertools.product(range(3), repeat=2)]
    assert any(np.allclose(v1.probs[5], q, atol=1e-12) for q in cands)
    once = [probs0[5] * C3[:, o] / (probs0[5] * C3[:, o]).sum() for o in range(3)]
    assert not any(np.allclose(v1.probs[5], q, atol=1e-6) for q in once)
    np.testing.assert_allclose(v1.probs.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(b.probs, probs0)
    assert b.version == 1


def test_categorical_sampled_labels_follow_predictive():
    # one cell at the uniform prior: q(o) = Σ_k p(k) C[k, o] = 1/3 each; with 1 cell
    # per draw, the sampled posterior reveals the label (its arg-max).
    rng = np.random.default_rng(123)
    b = cat(1)
    counts = np.zeros(3)
    n = 3000
    for _ in range(n):
        counts[np.argmax(b.simulate(label_sites([0]), rng=rng).probs[0])] += 1
    np.testing.assert_allclose(counts / n, 1 / 3, atol=0.03)


def test_categorical_view_after_update_raises():
    b = cat()
    expected = b.simulate(label_sites([1]))
    sampled = b.simulate(label_sites([1]), rng=np.random.default_rng(0))
    b.update(Measurement(label_sites([2]), np.array([0])))
    with pytest.raises(RuntimeError, match="updated"):
        expected.uncertainty()
    with pytest.raises(RuntimeError, match="updated"):
        _ = sampled.probs


def test_categorical_expected_lookahead_from_sampled_view_refused():
    b = cat()
    sampled = b.simulate(label_sites([1]), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="sampled"):
        sampled.simulate(label_sites([2]))
