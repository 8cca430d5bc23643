"""The Gymnasium env over missions: API conformance, spaces, masks, seeding, fast KF."""

from __future__ import annotations

import copy
import dataclasses

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from ippbench.conformance import small_mission
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.gym_env import (
    ENV_ID,
    BeliefSnapshot,
    IPPEnv,
    LowRankKalmanBelief,
    MissionSampler,
    _resample_matrix,
    build_observation,
)
from ippbench.maps import KalmanBelief
from ippbench.mission import Mission
from ippbench.sensors import Measurement

pytestmark = pytest.mark.unit

CASES = [("ours", "continuous", "varying"), ("ours", "discrete", "varying"),
         ("prev", "continuous", "static"), ("prev", "discrete", "static")]


def sampler(feature: str, protocol: str = "static", root_seed: int = 0) -> MissionSampler:
    return MissionSampler.from_names([(feature, protocol)], root_seed)


@dataclasses.dataclass(frozen=True)
class CentredStart:
    """Missions of ``inner`` started at the lattice centre, where any two moves are valid,
    so ``check_env``'s unmasked random actions never hit the invalid-action error."""

    inner: MissionSampler

    def __call__(self, key) -> Mission:
        m = self.inner(key)
        c = m.spec.lattice.n // 2
        return Mission(dataclasses.replace(m.spec, start=(c, c)), m.truth)


def rollout(env: IPPEnv, seed: int, n: int = 200, policy_seed: int = 0):
    """Observations, rewards and terminations of ``n`` masked random steps."""
    rng = np.random.default_rng(policy_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards, terms = [], []
    for _ in range(n):
        a = int(rng.choice(np.flatnonzero(env.action_masks())))
        obs, r, term, trunc, _ = env.step(a)
        assert not trunc
        out.append(obs)
        rewards.append(r)
        terms.append(term)
        if term:
            obs, _ = env.reset()
            out.append(obs)
    return out, rewards, terms


@pytest.mark.parametrize(("formulation", "feature", "protocol"), CASES)
def test_check_env(formulation, feature, protocol):
    env = IPPEnv(CentredStart(sampler(feature, protocol)), formulation)
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize(("formulation", "feature", "protocol"), CASES)
def test_observations_in_space_and_masks(formulation, feature, protocol):
    env = IPPEnv(sampler(feature, protocol), formulation)
    c = 3 if formulation == "ours" or feature == "continuous" else 5
    d = 5 if formulation == "ours" else 3
    assert env.observation_space["grid"].shape == (c, 16, 16)
    assert env.observation_space["vector"].shape == (d,)
    assert env.signature["channels"][-1] == "pose"
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=3)
    episodes = 0
    while episodes < 2:
        assert env.observation_space.contains(obs), "observation outside its declared space"
        assert obs["grid"][-1].sum() == 1.0  # one-hot pose
        mask = env.action_masks()
        assert np.array_equal(mask, env.mission.valid_mask())
        obs, r, term, _, info = env.step(int(rng.choice(np.flatnonzero(mask))))
        assert np.isfinite(r) and r == pytest.approx(info["raw_reward"] * env.reward_scale)
        if term:
            assert not env.action_masks().any()
            assert env.observation_space.contains(obs)
            episodes += 1
            obs, _ = env.reset()


def test_invalid_action_raises():
    env = IPPEnv(sampler("discrete"), "ours")
    env.reset(seed=0)
    mask = env.action_masks()
    if mask.all():  # move to a corner so some action is invalid
        env.mission.position = (0, 0)
        mask = env.action_masks()
    bad = int(np.flatnonzero(~mask)[0])
    with pytest.raises(IppbenchError, match=r"invalid action .* valid actions"):
        env.step(bad)
    with pytest.raises(IppbenchError, match="invalid action"):
        env.step(env.action_space.n)
    with pytest.raises(IppbenchError, match="integer"):
        env.step("left")


@pytest.mark.parametrize(("formulation", "feature", "protocol"), CASES)
def test_same_seed_same_rollout(formulation, feature, protocol):
    a = rollout(IPPEnv(sampler(feature, protocol), formulation), seed=5, n=30)
    b = rollout(IPPEnv(sampler(feature, protocol), formulation), seed=5, n=30)
    c = rollout(IPPEnv(sampler(feature, protocol), formulation), seed=6, n=30)
    assert a[1] == b[1] and a[2] == b[2]
    for x, y in zip(a[0], b[0], strict=True):
        assert np.array_equal(x["grid"], y["grid"]) and np.array_equal(x["vector"], y["vector"])
    assert a[1] != c[1]


def test_reward_from_snapshot_equals_deepcopy_and_formulation():
    """The snapshot reward is the formulation's reward between the beliefs before/after."""
    for feature, form in (("continuous", "ours"), ("discrete", "ours"),
                          ("continuous", "prev"), ("discrete", "prev")):
        env = IPPEnv(sampler(feature), form, fast_kf=False)
        env.reset(seed=0)
        for _ in range(3):
            before = copy.deepcopy(env.mission.belief)
            snap = BeliefSnapshot(env.mission.belief)
            a = int(np.flatnonzero(env.action_masks())[0])
            _, r, *_ = env.step(a)
            f = make_formulation(form, env.mission.spec)
            want = f.reward(before, env.mission.belief) * env.reward_scale
            assert r == pytest.approx(want, rel=1e-12, abs=1e-12)
            assert f.reward(snap, env.mission.belief) * env.reward_scale == pytest.approx(want)
            # the snapshot is frozen: it still holds the pre-step belief
            np.testing.assert_array_equal(snap.uncertainty(f.reward_measure
                                          if form == "ours" else
                                          ("variance" if feature == "continuous"
                                           else "entropy")),
                                          before.uncertainty(f.reward_measure
                                          if form == "ours" else
                                          ("variance" if feature == "continuous"
                                           else "entropy")))


def test_low_rank_kalman_matches_dense():
    m = small_mission("continuous", 0, grid_size=16)
    spec = m.spec
    dense = KalmanBelief(spec.grid.centres, spec.l_gp, spec.signal_var, spec.prior_mean,
                         spec.f_th)
    fast = LowRankKalmanBelief(spec.grid.centres, spec.l_gp, spec.signal_var,
                               spec.prior_mean, spec.f_th)
    rng = np.random.default_rng(0)
    lat = spec.lattice
    pos = np.array(spec.start)
    for _ in range(12):  # more sites than the preallocated 64 rows: exercises growth
        valid = np.flatnonzero(spec.valid_mask(pos, 1e9))
        dest = spec.destination(pos, int(rng.choice(valid)))
        sites = m.sensor.sites(lat.position_m(pos), lat.position_m(dest))
        meas = Measurement(sites, rng.random(len(sites)))
        dense.update(meas)
        fast.update(meas)
        pos = dest
    np.testing.assert_allclose(fast.mean, dense.mean, atol=1e-10)
    np.testing.assert_allclose(fast.variance, dense.variance, atol=1e-10)
    np.testing.assert_allclose(fast.covariance, dense.covariance, atol=1e-10)
    np.testing.assert_allclose(fast.interest_probability(), dense.interest_probability(),
                               atol=1e-8)
    sites = m.sensor.sites(lat.position_m(pos), lat.position_m(spec.destination(pos, 0)))
    np.testing.assert_allclose(fast.simulate(sites).variance, dense.simulate(sites).variance,
                               atol=1e-10)
    np.testing.assert_allclose(fast.cov_sites(sites, sites), dense.cov_sites(sites, sites),
                               atol=1e-10)


def test_fast_kf_env_matches_mission_belief():
    a = rollout(IPPEnv(sampler("continuous", "varying"), "ours", fast_kf=True), 2, n=25)
    b = rollout(IPPEnv(sampler("continuous", "varying"), "ours", fast_kf=False), 2, n=25)
    np.testing.assert_allclose(a[1], b[1], rtol=1e-7, atol=1e-9)
    for x, y in zip(a[0], b[0], strict=True):
        np.testing.assert_allclose(x["grid"], y["grid"], atol=1e-5)


def test_resample_matrix():
    a = _resample_matrix(32, 16)
    x = np.random.default_rng(0).random((32, 32))
    pooled = x.reshape(16, 2, 16, 2).mean(axis=(1, 3))  # exact 2×2 average pooling
    np.testing.assert_allclose(a @ x @ a.T, pooled, atol=1e-12)
    up = _resample_matrix(8, 16)  # upsampling repeats each cell 2×2
    np.testing.assert_allclose(up @ x[:8, :8] @ up.T, np.kron(x[:8, :8], np.ones((2, 2))))
    odd = _resample_matrix(12, 16)
    np.testing.assert_allclose(odd.sum(axis=1), 1.0)


def test_observation_is_grid_size_independent():
    """A small 12×12 mission gives the same observation layout as a 32×32 one."""
    big = IPPEnv(sampler("continuous"), "ours").signature
    m = small_mission("continuous")
    m.reset(seed=0)
    f = make_formulation("ours", m.spec)
    obs = build_observation(f, m.belief, m.position, m.budget_left_s, 16, True)
    assert obs["grid"].shape == (3, 16, 16)
    assert obs["vector"].shape == (big["vector_dim"],)
    # the unified vector carries (l_GP, f_th)
    assert obs["vector"][3:] == pytest.approx([m.spec.l_gp, m.spec.f_th], abs=1e-6)


def test_prev_with_mixed_feature_types_is_refused():
    mixed = MissionSampler.from_names([("continuous", "static"), ("discrete", "static")])
    env = IPPEnv(mixed, "prev")  # built for the probe mission's feature type
    own = 0 if env.signature["variant"] == "prev-C" else 1
    env.reset(seed=0, options={"index": own})
    with pytest.raises(IppbenchError, match="one feature type per env"):
        env.reset(options={"index": 1 - own})  # prev-C has 2 channels, prev-D K+1


def test_sampler_enumerates_and_draws():
    s = MissionSampler.from_names([("continuous", "varying"), ("discrete", "varying")], 3)
    assert [s(i).spec.feature for i in range(4)] == ["continuous", "discrete"] * 2
    assert s(2).spec.mission_index == 1 and s(2).spec.root_seed == 3
    a = s(np.random.default_rng(0)).spec
    b = s(np.random.default_rng(0)).spec
    assert (a.feature, a.mission_index, a.start) == (b.feature, b.mission_index, b.start)
    with pytest.raises(IppbenchError, match="unknown mission"):
        MissionSampler.from_names([("continous", "static")])
    with pytest.raises(IppbenchError, match="weights"):
        MissionSampler(s.sources, weights=(1.0,))


def test_bad_arguments():
    with pytest.raises(IppbenchError, match="formulation"):
        IPPEnv(sampler("continuous"), "mine")
    with pytest.raises(IppbenchError, match="obs_size"):
        IPPEnv(sampler("continuous"), "ours", obs_size=1)
    with pytest.raises(IppbenchError, match="reset"):
        IPPEnv(sampler("continuous"), "ours").step(0)


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_egocentric_observation_is_the_map_shifted_to_the_uav(feature):
    mission = small_mission(feature, 2)
    mission.reset(3)
    mission.step(int(np.flatnonzero(mission.valid_mask())[0]))
    form = make_formulation("ours", mission.spec)
    args = (form, mission.belief, mission.position, mission.budget_left_s, 8)
    plain = build_observation(*args, pose_channel=True)
    ego = build_observation(*args, pose_channel=True, egocentric=True)
    assert ego["grid"].shape == (3, 15, 15)
    np.testing.assert_array_equal(ego["vector"], plain["vector"])
    row, col = np.argwhere(plain["grid"][-1] == 1.0)[0]  # the UAV's cell in the map frame
    inside = ego["grid"][-1]
    assert inside.sum() == 64  # the whole 8x8 map is in view
    r0, c0 = 7 - row, 7 - col  # the UAV's cell lands on the window centre (7, 7)
    np.testing.assert_array_equal(ego["grid"][:2, r0:r0 + 8, c0:c0 + 8], plain["grid"][:2])
    assert np.all(inside[r0:r0 + 8, c0:c0 + 8] == 1.0)
    assert np.all(ego["grid"][:, inside == 0] == 0.0)
    env = IPPEnv(CentredStart(sampler(feature)), "ours", egocentric=True)
    assert env.signature["channels"][-1] == "inside" and env.signature["egocentric"]
    assert env.observation_space["grid"].shape == (3, 31, 31)
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_feature_weights_scale_only_their_feature(feature):
    plain = IPPEnv(sampler(feature), "ours")
    weighted = IPPEnv(sampler(feature), "ours", feature_weights={"discrete": 8.0})
    factor = 8.0 if feature == "discrete" else 1.0
    for env in (plain, weighted):
        env.reset(seed=4)
    for _ in range(3):
        a = int(np.flatnonzero(plain.action_masks())[0])
        _, r_plain, _, _, info = plain.step(a)
        _, r_weighted, _, _, info_w = weighted.step(a)
        assert info_w["raw_reward"] == info["raw_reward"]  # same mission, same noise
        assert r_weighted == pytest.approx(factor * r_plain)


def test_integral_reward_weighs_by_the_budget_share_held():
    step = IPPEnv(sampler("discrete"), "ours")
    integral = IPPEnv(sampler("discrete"), "ours", reward_objective="integral")
    for env in (step, integral):
        env.reset(seed=5)
    budget = step.mission.spec.budget_s
    for _ in range(3):
        a = int(np.flatnonzero(step.action_masks())[0])
        b_before = step.mission.budget_left_s
        _, r_step, _, _, _ = step.step(a)
        _, r_int, _, _, _ = integral.step(a)
        cost = b_before - step.mission.budget_left_s
        assert r_int == pytest.approx(r_step * (b_before - cost / 2) / budget)
    with pytest.raises(IppbenchError, match="reward_objective"):
        IPPEnv(sampler("discrete"), "ours", reward_objective="rate")


@pytest.mark.parametrize("weights", [{"discrete": 0.0}, {"discrete": float("nan")},
                                     {"discret": 2.0}])
def test_bad_feature_weights(weights):
    with pytest.raises(IppbenchError, match="feature_weights"):
        IPPEnv(sampler("discrete"), "ours", feature_weights=weights)


def test_gymnasium_make():
    env = gymnasium.make(ENV_ID, sampler=sampler("discrete"), formulation="prev")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.unwrapped.signature["variant"] == "prev-D"
