"""Formulations ``ours`` and ``prev`` (DESIGN.md §7, paper eqs. 3–6), recomputed with numpy."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import entropy as scipy_entropy
from scipy.stats import norm

from ippbench.config import ProtocolConfig
from ippbench.conformance import small_mission, small_mission_config
from ippbench.errors import IppbenchError
from ippbench.formulations import OursFormulation, PrevFormulation, make_formulation
from ippbench.geometry import ActionSet, Grid, Kinematics, Lattice
from ippbench.maps import KalmanBelief
from ippbench.maps.arrays import BeliefArrays
from ippbench.mission import MissionSpec, SensorSpec
from ippbench.missions.builders import build_mission
from ippbench.sensors import Measurement, Sites

pytestmark = pytest.mark.unit

G = 12  # small_mission grid size


def advanced(feature: str, n_steps: int = 3, index: int = 0):
    """A small mission after ``n_steps`` real steps (first valid action each time)."""
    mission = small_mission(feature, index)
    ctx = mission.reset(seed=4)
    for _ in range(n_steps):
        ctx = mission.context()
        a = int(np.flatnonzero(ctx.valid_mask)[-1])
        mission.step(a)
    return mission, mission.context()


def first_valid_view(ctx, rng=None):
    a = int(np.flatnonzero(ctx.valid_mask)[0])
    return ctx.belief.simulate(ctx.sites(a), rng=rng)


# --- ours -------------------------------------------------------------------------------------
def test_ours_reward_continuous_is_eq6_with_variance():
    mission, ctx = advanced("continuous")
    b = ctx.belief
    view = first_valid_view(ctx)
    mu, var_b, var_a = np.asarray(b.mean), np.asarray(b.variance), np.asarray(view.variance)
    p_i = norm.sf(mission.spec.f_th, loc=mu, scale=np.sqrt(var_b))  # eq. 5
    expected = np.sum((var_b - var_a) / var_b * p_i)
    got = OursFormulation(mission.spec).reward(b, view)
    assert expected > 0
    assert got == pytest.approx(expected, rel=1e-10)


def test_ours_reward_discrete_is_eq6_with_exp_entropy():
    mission, ctx = advanced("discrete")
    b = ctx.belief
    # a sampled view has concrete probabilities, so H_{t+1} can be recomputed independently
    view = first_valid_view(ctx, rng=np.random.default_rng(3))
    h_b = np.exp(scipy_entropy(b.probs, axis=1))
    h_a = np.exp(scipy_entropy(view.probs, axis=1))
    p_i = b.probs[:, list(mission.spec.interesting_classes)].sum(axis=1)  # eq. 4
    expected = np.sum((h_b - h_a) / h_b * p_i)
    got = OursFormulation(mission.spec).reward(b, view)
    assert got == pytest.approx(expected, rel=1e-10)
    # with plain entropy instead of its exponential the value would differ
    e_b, e_a = scipy_entropy(b.probs, axis=1), scipy_entropy(view.probs, axis=1)
    assert got != pytest.approx(np.sum((e_b - e_a) / e_b * p_i), rel=1e-3)


def test_ours_reward_discrete_expected_view():
    mission, ctx = advanced("discrete")
    b = ctx.belief
    view = first_valid_view(ctx)
    h_b = np.exp(scipy_entropy(b.probs, axis=1))
    h_a = view.uncertainty("exp_entropy")
    p_i = b.probs[:, list(mission.spec.interesting_classes)].sum(axis=1)
    got = OursFormulation(mission.spec).reward(b, view)
    assert got > 0
    assert got == pytest.approx(np.sum((h_b - h_a) / h_b * p_i), rel=1e-10)


def test_ours_state_continuous():
    mission, ctx = advanced("continuous")
    spec = mission.spec
    st = OursFormulation(spec).state(ctx.belief, ctx.position_m, ctx.budget_left_s)
    assert st.grid.shape == (2, G, G)
    b = ctx.belief
    p_i = norm.sf(spec.f_th, loc=b.mean, scale=np.sqrt(b.variance))
    np.testing.assert_allclose(st.grid[0], p_i.reshape(G, G), rtol=1e-12)
    np.testing.assert_allclose(st.grid[1], np.asarray(b.variance).reshape(G, G))
    x, y = ctx.position_m / spec.grid.side_m
    np.testing.assert_allclose(st.vector, [x, y, ctx.budget_left_s / spec.budget_s, 0.35, 0.4])
    assert 0 < st.vector[2] < 1


def test_ours_state_discrete_encodes_hyperparameters():
    mission, ctx = advanced("discrete")
    spec = mission.spec
    assert spec.interesting_classes == (0, 2) and spec.n_classes == 3
    st = OursFormulation(spec).state(ctx.belief, ctx.position_m, ctx.budget_left_s)
    assert st.grid.shape == (2, G, G)
    probs = ctx.belief.probs
    np.testing.assert_allclose(st.grid[0], (probs[:, 0] + probs[:, 2]).reshape(G, G))
    # the state channel is the Shannon entropy (nats), not its exponential
    np.testing.assert_allclose(st.grid[1], scipy_entropy(probs, axis=1).reshape(G, G),
                               atol=1e-12)
    x, y = ctx.position_m / spec.grid.side_m
    # l_GP = 0 for occupancy maps; f_th = 1 - |F_I|/K = 1 - 2/3
    np.testing.assert_allclose(st.vector, [x, y, ctx.budget_left_s / spec.budget_s, 0.0, 1 / 3])


def _tiny_kf_spec():
    # 3×3 cells of a 10 m terrain (centres (i + 0.5)/3 in normalised units)
    return MissionSpec(feature="continuous", grid=Grid(10.0, 3), lattice=Lattice(10.0, 5.0),
                       actions=ActionSet(1.0), kinematics=Kinematics(), budget_s=30.0,
                       map_kind="kf", sensor=SensorSpec(spacing_m=1.25), start=(0, 0),
                       signal_var=0.2, l_gp=0.4, f_th=0.45, prior_mean=0.5)


def _kf_by_hand(spec, batches):
    """Dense Kalman filter from the Matérn-3/2 prior, written out: returns (μ, P)."""
    c = spec.grid.centres
    r = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
    s3 = np.sqrt(3.0) * r / spec.l_gp
    p = spec.signal_var * (1.0 + s3) * np.exp(-s3)
    mu = np.full(len(c), spec.prior_mean)
    for cells, z, noise in batches:
        h = np.eye(len(c))[cells]
        gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + np.diag(noise))
        mu = mu + gain @ (z - h @ mu)
        p = p - gain @ h @ p
    return mu, p


def test_ours_prior_normalised_reward_on_tiny_kf():
    spec = _tiny_kf_spec()
    belief = spec.make_belief(spec.make_sensor())
    cells1, z1, n1 = np.array([0, 4]), np.array([0.9, 0.2]), np.array([0.01, 0.01])
    belief.update(Measurement(Sites(cells1, spec.grid.centres[cells1], n1), z1))
    cells2, n2 = np.array([4, 5, 8]), np.full(3, 0.0025)
    view = belief.simulate(Sites(cells2, spec.grid.centres[cells2], n2))
    mu1, p1 = _kf_by_hand(spec, [(cells1, z1, n1)])
    _, p2 = _kf_by_hand(spec, [(cells1, z1, n1), (cells2, np.zeros(3), n2)])
    h_t, h_next = np.diag(p1), np.diag(p2)
    # (the library adds 1e-10 jitter to innovation covariances: ~1e-8 relative here)
    np.testing.assert_allclose(belief.variance, h_t, rtol=1e-6)
    np.testing.assert_allclose(view.variance, h_next, rtol=1e-6)
    p_i = norm.sf(spec.f_th, loc=mu1, scale=np.sqrt(h_t))  # eq. 5
    # prior-normalised: Σ (H_t − H_{t+1}) p_I / H_0 with H_0 = σ_f² = 0.2
    expected = np.sum((h_t - h_next) * p_i) / 0.2
    form = OursFormulation(spec, normalise="prior")
    assert form.variant == "ours-H0" and form.prior_uncertainty == 0.2
    assert form.reward(belief, view) == pytest.approx(expected, rel=1e-6)
    # eq. 6 as printed divides by H_t instead, a different number here
    step = np.sum((h_t - h_next) / h_t * p_i)
    assert OursFormulation(spec).variant == "ours"
    assert OursFormulation(spec).reward(belief, view) == pytest.approx(step, rel=1e-6)
    assert abs(step - expected) > 0.1 * expected
    assert make_formulation("ours", spec, normalise="prior").reward(belief, view) == \
        pytest.approx(expected, rel=1e-6)


def test_ours_prior_normalised_reward_discrete_divides_by_k():
    mission, ctx = advanced("discrete")
    b = ctx.belief
    view = first_valid_view(ctx, rng=np.random.default_rng(3))
    h_b = np.exp(scipy_entropy(b.probs, axis=1))
    h_a = np.exp(scipy_entropy(view.probs, axis=1))
    p_i = b.probs[:, list(mission.spec.interesting_classes)].sum(axis=1)
    # H_0 = exp(ln K) = K = 3 for the uniform prior
    expected = np.sum((h_b - h_a) * p_i) / 3.0
    got = OursFormulation(mission.spec, normalise="prior").reward(b, view)
    assert got == pytest.approx(expected, rel=1e-10)


def test_ours_unknown_normalise_names_the_allowed_values():
    spec = _tiny_kf_spec()
    with pytest.raises(IppbenchError, match=r"normalise.*'H0'.*known: prior, step"):
        OursFormulation(spec, normalise="H0")
    with pytest.raises(IppbenchError, match="known: prior, step"):
        make_formulation("ours", spec, normalise="none")


# --- prev-C -----------------------------------------------------------------------------------
@pytest.mark.parametrize("beta", [0.0, 1.0])
def test_prev_c_reward_is_variance_reduction_over_ucb_region(beta):
    # mission 2 has low-valued terrain near the path, so some posterior means fall below
    # f_th (with σ_f² = 1/12 the prior alone never leaves Î)
    mission, ctx = advanced("continuous", n_steps=5, index=2)
    spec = mission.spec
    b = ctx.belief
    view = first_valid_view(ctx)
    mu, var_b, var_a = np.asarray(b.mean), np.asarray(b.variance), np.asarray(view.variance)
    region = mu + beta * np.sqrt(var_b) >= spec.f_th
    if beta == 0.0:
        assert 0 < region.sum() < len(region), "fixture must make Î a proper subset"
    expected = np.sum((var_b - var_a)[region])
    form = PrevFormulation(spec, beta=beta)
    assert form.variant == "prev-C"
    np.testing.assert_array_equal(form.interest_weights(b), region.astype(float))
    assert form.reward(b, view) == pytest.approx(expected, rel=1e-10)


def test_prev_c_uses_standard_deviation_not_variance():
    mission, ctx = advanced("continuous", n_steps=5, index=2)
    b = ctx.belief
    mu, var = np.asarray(b.mean), np.asarray(b.variance)
    beta = 0.5
    with_sigma = mu + beta * np.sqrt(var) >= mission.spec.f_th
    with_var = mu + beta * var >= mission.spec.f_th
    assert (with_sigma != with_var).any(), "fixture must distinguish σ from σ²"
    w = PrevFormulation(mission.spec, beta=beta).interest_weights(b)
    np.testing.assert_array_equal(w, with_sigma.astype(float))


def test_prev_c_state():
    mission, ctx = advanced("continuous")
    st = PrevFormulation(mission.spec).state(ctx.belief, ctx.position_m, ctx.budget_left_s)
    assert st.grid.shape == (2, G, G)
    np.testing.assert_allclose(st.grid[0], np.asarray(ctx.belief.mean).reshape(G, G))
    np.testing.assert_allclose(st.grid[1], np.asarray(ctx.belief.variance).reshape(G, G))
    x, y = ctx.position_m / 20.0
    np.testing.assert_allclose(st.vector, [x, y, ctx.budget_left_s / 40.0])


# --- prev-D -----------------------------------------------------------------------------------
def test_prev_d_weights_around_prior():
    spec = small_mission("discrete").spec  # |F_I| = 2, K = 3 -> prior p_I,0 = 2/3
    form = PrevFormulation(spec, undecided_margin=0.05)
    assert form.variant == "prev-D"
    # band: (2/3 - 0.05, 2/3 + 0.05) = (0.6167, 0.7167)
    p_i = np.array([0.98, 0.72, 0.7, 2 / 3, 0.62, 0.61, 0.1])
    fake = SimpleNamespace(interest_probability=lambda: p_i)
    np.testing.assert_array_equal(form.interest_weights(fake), [1, 1, 0.5, 0.5, 0.5, 0, 0])
    wide = PrevFormulation(spec, undecided_margin=0.3)  # band (0.3667, 0.9667)
    np.testing.assert_array_equal(wide.interest_weights(fake), [1, 0.5, 0.5, 0.5, 0.5, 0.5, 0])


def test_prev_d_reward_is_weighted_entropy_reduction():
    mission, ctx = advanced("discrete")
    spec = mission.spec
    b = ctx.belief
    view = first_valid_view(ctx, rng=np.random.default_rng(8))
    p_i = b.probs[:, [0, 2]].sum(axis=1)
    prior = 2 / 3
    w = np.where(p_i > prior + 0.05, 1.0, np.where(p_i < prior - 0.05, 0.0, 0.5))
    assert len(np.unique(w)) >= 2, "fixture must have more than one weight class"
    h_b, h_a = scipy_entropy(b.probs, axis=1), scipy_entropy(view.probs, axis=1)
    expected = np.sum(w * (h_b - h_a))
    assert PrevFormulation(spec).reward(b, view) == pytest.approx(expected, rel=1e-10)


def test_prev_d_state():
    mission, ctx = advanced("discrete")
    st = PrevFormulation(mission.spec).state(ctx.belief, ctx.position_m, ctx.budget_left_s)
    k = mission.spec.n_classes
    assert st.grid.shape == (k + 1, G, G)
    probs = ctx.belief.probs
    for c in range(k):
        np.testing.assert_allclose(st.grid[c], probs[:, c].reshape(G, G))
    np.testing.assert_allclose(st.grid[k], scipy_entropy(probs, axis=1).reshape(G, G),
                               atol=1e-12)
    assert st.vector.shape == (3,)


# --- batched rewards --------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["ours", "prev"])
@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_rewards_equal_individual_rewards(feature, name):
    mission, ctx = advanced(feature, index=1)
    form = make_formulation(name, mission.spec)
    valid = np.flatnonzero(ctx.valid_mask)
    afters = [ctx.belief.simulate(ctx.sites(int(a))) for a in valid]
    batched = form.rewards(ctx.belief, afters)
    assert batched.shape == (len(valid),)
    single = [form.reward(ctx.belief, v) for v in afters]
    np.testing.assert_allclose(batched, single, rtol=1e-12, atol=1e-15)
    assert len(set(np.round(batched, 9))) > 1  # the candidates really differ


# --- factory ----------------------------------------------------------------------------------
def test_make_formulation_unknown_name():
    spec = small_mission("continuous").spec
    with pytest.raises(IppbenchError, match=r"unknown formulation 'our'.*Did you mean 'ours'"):
        make_formulation("our", spec)


def test_prev_rejects_negative_beta():
    spec = small_mission("continuous").spec
    with pytest.raises(IppbenchError, match="beta"):
        PrevFormulation(spec, beta=-0.1)
    assert make_formulation("prev", spec, beta=0.0).beta == 0.0
    assert make_formulation("ours", spec).id == "ours-v1"


# --- one interest threshold -------------------------------------------------------------------
VARYING = ProtocolConfig(name="varying", f_th=None, l_gp=None, f_th_range=[0.0, 0.8],
                         l_gp_range=[0.15, 0.55])


@pytest.mark.parametrize("map_kind", ["kf", "gp"])
@pytest.mark.parametrize("protocol", [ProtocolConfig(), VARYING], ids=["static", "varying"])
def test_f_th_has_one_source(map_kind, protocol):
    """The mission's f_th is its belief's, its views' and its snapshots'; prev-C's Î with
    β = 0 is ``μ >= f_th``, i.e. ``p_I = Φ((μ − f_th)/σ) >= 1/2``: both formulations score
    interest with that one threshold."""
    cfg = dataclasses.replace(small_mission_config("continuous"), map=map_kind)
    mission = build_mission(cfg, protocol, 0, 3)
    spec = mission.spec
    ctx = mission.reset(seed=1)
    mission.step(int(np.flatnonzero(ctx.valid_mask)[0]))
    belief = mission.belief
    view = first_valid_view(mission.context())
    for b in (belief, view, BeliefArrays.of(belief), BeliefArrays.of(view)):
        assert b.f_th == spec.f_th
        prev = make_formulation("prev", spec, beta=0.0)
        np.testing.assert_array_equal(prev.interest_weights(b),
                                      b.interest_probability() >= 0.5)
    make_formulation("ours", spec).state(belief, ctx.position_m, spec.budget_s)


@pytest.mark.parametrize("name", ["ours", "prev"])
def test_a_belief_with_another_threshold_is_refused(name):
    spec = small_mission("continuous").spec
    foreign = KalmanBelief(spec.grid.centres, spec.l_gp, spec.signal_var, spec.prior_mean,
                           spec.f_th + 0.1)
    with pytest.raises(IppbenchError, match=r"belief's interest threshold f_th=0\.5 is not the "
                                            r"mission's f_th=0\.4"):
        make_formulation(name, spec).state(foreign, np.zeros(2), spec.budget_s)
