"""The Gymnasium env over missions: API conformance, spaces, masks, seeding, fast KF."""

from __future__ import annotations

import copy
import dataclasses
import math
import random
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from ippbench.commands import register_configs
from ippbench.config import MissionConfig, ProtocolConfig
from ippbench.conformance import small_mission
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.gym_env import ENV_ID, INVALID_ACTION_PENALTY, IPPEnv
from ippbench.maps.arrays import BeliefArrays
from ippbench.mission import FEATURES, Mission
from ippbench.missions.builders import build_mission
from ippbench.missions.sampler import MissionSampler, load_mission_config, load_protocol_config
from ippbench.observations import _channel_layout, _resample_matrix, build_observation
from ippbench.resources import conf_dir
from ippbench.sweep import compose_job

pytestmark = pytest.mark.unit

CASES = [("ours", "continuous", "varying"), ("ours", "discrete", "varying"),
         ("prev", "continuous", "static"), ("prev", "discrete", "static")]


def sampler(feature: str, protocol: str = "static", root_seed: int = 0) -> MissionSampler:
    return MissionSampler.from_names([(feature, protocol)], root_seed)


#: The shipped missions' shortest move: 5 m from rest to rest at a = 3 m/s² (v = 5 m/s is
#: never reached), accelerating over half and braking over half: t = 2·sqrt(5/3) s.
SHORTEST_MOVE_S = 2 * math.sqrt(5 / 3)  # 2.582 s
#: Steps any action sequence can take within the 100 s budget: floor(100 / 2.582) = 38.
MAX_STEPS = 38


@dataclasses.dataclass(frozen=True)
class StartAt:
    """Missions of ``inner`` started at lattice index ``start``. At corner (0, 0) the 7 moves
    with a negative component leave the lattice, so an agent can keep playing them."""

    inner: MissionSampler
    start: tuple[int, int] = (0, 0)

    def __call__(self, key) -> Mission:
        m = self.inner(key)
        return Mission(dataclasses.replace(m.spec, start=self.start), m.truth)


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


class RecordingEnv(IPPEnv):
    """An :class:`IPPEnv` that keeps the ``info`` of every step."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.infos: list[dict] = []

    def step(self, action):
        out = super().step(action)
        self.infos.append(out[4])
        return out


def unmasked_episode(env, seed: int) -> tuple[int, int]:
    """Play ``action_space.sample()`` from a seeded reset to the end of the episode, checking
    every observation; returns ``(steps, refused steps)``."""
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    steps = refused = 0
    while True:
        assert env.observation_space.contains(obs)
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        refused += info["invalid_action"]
        assert np.isfinite(r) and not trunc and steps <= MAX_STEPS
        if term:
            assert env.observation_space.contains(obs)
            return steps, refused


@pytest.mark.parametrize("root_seed", [0, 1, 2])
@pytest.mark.parametrize(("formulation", "feature", "protocol"), CASES)
def test_check_env_and_unmasked_play_from_random_starts(formulation, feature, protocol,
                                                        root_seed):
    """gymnasium's own checker and unmasked random play, on the sampler's random starts."""
    env = IPPEnv(sampler(feature, protocol, root_seed), formulation)
    check_env(env, skip_render_check=True)
    steps, refused = unmasked_episode(env, seed=root_seed)
    assert refused > 0  # the edge moves of random play were refused, not raised
    assert env.mission.steps == steps - refused  # a refusal flies no move


@pytest.mark.parametrize("feature", FEATURES)
def test_check_env_steps_through_a_refusal(feature):
    """check_env's steps play a masked action: started at the corner that the action
    ``check_step_determinism`` draws (action space seeded 123) leads off the lattice."""
    probe = IPPEnv(sampler(feature), "ours")
    probe.action_space.seed(123)
    a = int(probe.action_space.sample())  # what check_step_determinism plays (its seed=123)
    di, dj = sampler(feature)(0).spec.actions.moves[a]
    n = 10  # the shipped missions' lattice side
    env = RecordingEnv(StartAt(sampler(feature), (0 if di < 0 else n - 1,
                                                  0 if dj < 0 else n - 1)), "ours")
    env.reset(seed=123)
    assert env.mission.spec.lattice.n == n
    assert not env.action_masks()[a], "premise: check_env's action is masked"
    env.action_space.seed(123)  # the passive step check draws the same action
    check_env(env, skip_render_check=True)
    assert len(env.infos) >= 2 and all(i["invalid_action"] for i in env.infos)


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
        assert info["invalid_action"] is False
        if term:
            assert not env.action_masks().any()
            assert env.observation_space.contains(obs)
            episodes += 1
            obs, _ = env.reset()


@pytest.mark.parametrize("feature", FEATURES)
def test_all_invalid_agent_terminates_with_the_documented_cost(feature):
    """From a corner, an agent that only plays masked moves is refused every time: the UAV
    stays, the map learns nothing, each step costs 2.582 s and pays -2 × 10/1024, and the
    budget ends the episode after floor(100 / 2.582) = 38 steps."""
    env = IPPEnv(StartAt(sampler(feature)), "ours")
    obs0, _ = env.reset(seed=1)
    assert env.mission.spec.budget_s == 100.0 and env.mission.spec.grid.n_cells == 1024
    rng = np.random.default_rng(0)
    for n in range(1, MAX_STEPS + 1):
        mask = env.action_masks()
        assert (~mask).sum() == 7  # the corner's off-lattice moves stay masked
        obs, r, term, trunc, info = env.step(int(rng.choice(np.flatnonzero(~mask))))
        assert info["invalid_action"] is True and info["raw_reward"] == -2.0
        assert r == pytest.approx(-2.0 * 10 / 1024, rel=1e-12)
        assert info["budget_left_s"] == pytest.approx(100.0 - n * SHORTEST_MOVE_S, abs=1e-9)
        assert env.mission.position == (0, 0) and info["steps"] == 0
        np.testing.assert_array_equal(obs["grid"], obs0["grid"])  # same belief, same pose
        assert obs["vector"][2] == pytest.approx(info["budget_left_s"] / 100.0, abs=1e-6)
        assert not trunc
        assert term == (n == MAX_STEPS)
    assert env.mission.budget_left_s == pytest.approx(1.8844, abs=1e-4)  # 100 - 38 × 2.582
    assert INVALID_ACTION_PENALTY == 2.0
    with pytest.raises(IppbenchError, match=r"episode has ended.*call reset\(\)"):
        env.step(0)


def test_refusing_an_over_budget_move_charges_the_shortest_move():
    """With 3.2 s left the 2-step moves (3.674 s) are masked, the 1-step ones (2.582 s) not:
    refusing a 2-step move leaves 3.2 - 2.582 = 0.618 s, too little for any move. The
    penalty is scaled like any reward: feature weight x 10 / n_cells.
    """
    env = IPPEnv(sampler("discrete"), "ours",
                 invalid_action_penalty=0.5, feature_weights={"discrete": 4.0})
    env.reset(seed=0)
    env.mission.position = (5, 5)  # interior: every move stays on the lattice
    env.mission.budget_left_s = 3.2
    two_step = [i for i, mv in enumerate(env.mission.spec.actions.moves)
                if abs(mv).sum() == 2 and 0 in mv]
    assert env.action_masks().tolist() == [i < 8 for i in range(12)]
    _, r, term, _, info = env.step(two_step[0])
    assert info["invalid_action"] and term
    assert info["budget_left_s"] == pytest.approx(3.2 - SHORTEST_MOVE_S, abs=1e-12)
    assert r == pytest.approx(-0.5 * 4.0 * 10 / 1024, rel=1e-12)


def test_raise_mode_and_actions_outside_the_space():
    strict = IPPEnv(StartAt(sampler("discrete")), "ours", invalid_action="raise")
    refuse = IPPEnv(StartAt(sampler("discrete")), "ours")
    for env in (strict, refuse):
        env.reset(seed=0)
    bad = int(np.flatnonzero(~strict.action_masks())[0])
    with pytest.raises(IppbenchError, match=r"invalid action .* valid actions: \[0, 1, 4, 8, 9\]"):
        strict.step(bad)
    assert strict.mission.budget_left_s == 100.0  # nothing was charged
    for env in (strict, refuse):  # in both modes: caller bugs, not agent choices
        with pytest.raises(IppbenchError, match=r"outside the action space Discrete\(12\)"):
            env.step(env.action_space.n)
        with pytest.raises(IppbenchError, match="outside the action space"):
            env.step(1.5)
        with pytest.raises(IppbenchError, match="integer"):
            env.step("left")
    with pytest.raises(IppbenchError, match="invalid_action must be one of"):
        IPPEnv(sampler("discrete"), "ours", invalid_action="clip")
    with pytest.raises(IppbenchError, match="invalid_action_penalty"):
        IPPEnv(sampler("discrete"), "ours", invalid_action_penalty=-1.0)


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
        env = IPPEnv(sampler(feature), form)
        env.reset(seed=0)
        for _ in range(3):
            before = copy.deepcopy(env.mission.belief)
            snap = BeliefArrays.of(env.mission.belief)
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


def test_resample_matrix():
    a = _resample_matrix(32, 16)
    x = np.random.default_rng(0).random((32, 32))
    pooled = x.reshape(16, 2, 16, 2).mean(axis=(1, 3))  # exact 2×2 average pooling
    np.testing.assert_allclose(a @ x @ a.T, pooled, atol=1e-12)
    up = _resample_matrix(8, 16)  # upsampling repeats each cell 2×2
    np.testing.assert_allclose(up @ x[:8, :8] @ up.T, np.kron(x[:8, :8], np.ones((2, 2))))
    odd = _resample_matrix(12, 16)
    np.testing.assert_allclose(odd.sum(axis=1), 1.0)


@pytest.mark.parametrize("grid_size", [12, 24, 32, 48])
@pytest.mark.parametrize("feature", FEATURES)
@pytest.mark.parametrize("form", ["ours", "prev"])
def test_observation_resampling_equals_the_einsum_it_replaced(feature, form, grid_size):
    """build_observation resamples with two matmuls; they give the einsum
    ``"ij,cjk,lk->cil"`` of A X Aᵀ bit for bit (so policies trained with the einsum see
    the same inputs), on a mission's live states."""
    m = small_mission(feature, grid_size=grid_size)
    m.reset(seed=1)
    f = make_formulation(form, m.spec)
    _, scale, bounds = _channel_layout(m.spec, form)
    a = _resample_matrix(grid_size, 16)
    for _ in range(3):
        st = f.state(m.belief, m.spec.lattice.position_m(m.position), m.budget_left_s)
        want = np.einsum("ij,cjk,lk->cil", a, st.grid * scale[:, None, None], a,
                         optimize=True)
        want = np.clip(want, [[[b[0]]] for b in bounds], [[[b[1]]] for b in bounds])
        obs = build_observation(f, m.belief, m.position, m.budget_left_s, 16, False)
        np.testing.assert_array_equal(obs["grid"], want.astype(np.float32))
        if m.done:
            break
        m.step(int(np.flatnonzero(m.valid_mask())[-1]))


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


@pytest.mark.parametrize(("group", "load"), [("mission", load_mission_config),
                                             ("protocol", load_protocol_config)])
def test_named_configs_are_the_run_commands(group, load):
    """The env's and trainer's missions by name are the run command's: the same Hydra
    composition (a defaults list included: dem_jacksboro extends continuous), the same schema."""
    register_configs()
    for name in sorted(p.stem for p in (conf_dir() / group).glob("*.yaml")):
        run_cfg, _ = compose_job([f"{group}={name}"], conf_dir())
        assert load(name) == getattr(run_cfg, group), name
    assert load_mission_config("dem_jacksboro").terrain.source == "raster"


def test_python_mission_defaults_are_the_continuous_mission():
    """``MissionConfig()`` (benchmarks, tests, library users) and ``mission=continuous``
    (every run) describe one mission: a value changed in one place only fails here. A
    ``None`` default means "resolved per feature" and is compared by what it resolves to."""
    register_configs()
    run_cfg, _ = compose_job([], conf_dir())
    yaml_cfg, py_cfg = run_cfg.mission, MissionConfig()

    def flat(d: dict, prefix: str = "") -> dict:
        out = {}
        for k, v in d.items():
            out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
        return out

    y, p = flat(dataclasses.asdict(yaml_cfg)), flat(dataclasses.asdict(py_cfg))
    assert y.keys() == p.keys()
    resolved = {"sensor.spacing_m", "terrain.generator"}
    for key in sorted(y):
        if key in resolved and p[key] is None:
            continue
        if isinstance(p[key], float):  # the yaml writes σ_f² = 1/12 to 6 digits
            assert y[key] == pytest.approx(p[key], rel=1e-6), key
        else:
            assert y[key] == p[key], key
    a = build_mission(yaml_cfg, ProtocolConfig(), 0, 0)
    b = build_mission(py_cfg, ProtocolConfig(), 0, 0)
    assert a.sensor.spacing_m == b.sensor.spacing_m
    np.testing.assert_allclose(a.truth, b.truth, rtol=1e-5)  # the same terrain generator


def test_bad_arguments():
    with pytest.raises(IppbenchError, match="formulation"):
        IPPEnv(sampler("continuous"), "mine")
    with pytest.raises(IppbenchError, match="obs_size"):
        IPPEnv(sampler("continuous"), "ours", obs_size=1)
    with pytest.raises(IppbenchError, match="reset"):
        IPPEnv(sampler("continuous"), "ours").step(0)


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


def test_import_ippbench_registers_the_env_lazily():
    """A new user's first lines, in a fresh interpreter: ``import ippbench`` registers the id
    without importing the env module (or torch), and ``gymnasium.make`` then loads it."""
    code = ("import importlib, sys, warnings\n"
            "warnings.simplefilter('error')\n"  # gymnasium warns when an id is re-registered
            "import ippbench\n"
            "heavy = sorted(m for m in sys.modules if m == 'ippbench.gym_env' "
            "or m.split('.')[0] in ('torch', 'scipy', 'stable_baselines3'))\n"
            "assert not heavy, heavy\n"
            "import gymnasium as gym\n"
            "env = gym.make('ippbench/IPP-v0')\n"
            "import ippbench.gym_env\n"
            "importlib.reload(ippbench)\n"  # registers again only if the id were missing
            "assert type(env.unwrapped) is ippbench.gym_env.IPPEnv\n"
            "obs, _ = env.reset(seed=0)\n"
            "assert env.observation_space.contains(obs)\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.fixture
def global_state():
    """Restore the global RNGs and torch's thread count that SB3 training changes."""
    torch = pytest.importorskip("torch")
    py, npy, th, threads = random.getstate(), np.random.get_state(), torch.get_rng_state(), \
        torch.get_num_threads()  # noqa: NPY002
    torch.set_num_threads(1)  # a tiny MLP; the test machine's cores are shared
    yield
    random.setstate(py)
    np.random.set_state(npy)  # noqa: NPY002
    torch.set_rng_state(th)
    torch.set_num_threads(threads)


class CountRefusals(gymnasium.Wrapper):
    """Counts the steps whose ``info["invalid_action"]`` is set."""

    refused = 0

    def step(self, action):
        out = self.env.step(action)
        self.refused += out[4]["invalid_action"]
        return out


# slow: gym.make, refusals and SB3 training through episode ends are each tested faster above
# and in test_rl.py (MaskablePPO); this is their composition, docs/gym.md's snippet
@pytest.mark.slow
def test_plain_sb3_ppo_trains_on_gym_make(global_state):
    """SB3's plain PPO (no masking) trains on ``gymnasium.make``'s env through episode ends;
    its untrained policy plays masked moves, which are refused."""
    from stable_baselines3 import PPO

    env = CountRefusals(gymnasium.make(ENV_ID, sampler=sampler("discrete")))
    model = PPO("MultiInputPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0,
                device="cpu", policy_kwargs={"net_arch": [32]})
    model.learn(total_timesteps=128)
    assert model.num_timesteps == 128 and env.refused > 0
    lengths = [e["l"] for e in model.ep_info_buffer]  # SB3's Monitor: finished episodes
    assert len(lengths) >= 128 // MAX_STEPS - 1 and max(lengths) <= MAX_STEPS


@pytest.mark.parametrize("feature", FEATURES)
def test_rgb_array_frames_are_images_of_the_mission_panel(feature):
    """check_env with its render check; frames are (400, 1500, 3) uint8 (the 15 x 4 in panel
    at 100 dpi), and a flown step changes the picture (the path panel and the map)."""
    from ippbench.gym_env import RENDER_SHAPE

    env = IPPEnv(sampler(feature), "ours", render_mode="rgb_array")
    check_env(env)  # includes gymnasium's render checks for rgb_array
    env.reset(seed=0)
    first = env.render()
    assert first.shape == RENDER_SHAPE == (400, 1500, 3) and first.dtype == np.uint8
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 10  # an image, not a blank frame
    for _ in range(3):
        env.step(int(np.flatnonzero(env.action_masks())[0]))
    later = env.render()
    assert later.shape == RENDER_SHAPE and (later != first).mean() > 0.01
    assert len(env._path) == 4 and len(env._measurements) == 3
    assert IPPEnv(sampler(feature), "ours").render() is None  # no render mode: no frame
    with pytest.raises(IppbenchError, match="render_mode must be None or one of"):
        IPPEnv(sampler(feature), "ours", render_mode="human")


def test_registration_bounds_an_episode_by_the_budget():
    """max_episode_steps = ceil(B / cheapest move): 100 s over 2·sqrt(5/3) s (a 5 m move at
    5 m/s, 3 m/s², never reaching cruise speed) = 38.73, so 39. The episode terminates
    first: unmasked play ends within floor(38.73) = 38 steps, never truncated."""
    env = gymnasium.make(ENV_ID, render_mode="rgb_array")
    assert env.spec.max_episode_steps == math.ceil(100 / (2 * math.sqrt(5 / 3))) == 39
    assert env.unwrapped.max_episode_steps == 39  # computed from the probe mission
    env.reset(seed=0)
    env.action_space.seed(0)
    for steps in range(1, 40):  # noqa: B007 - the count after the loop is the check
        *_, term, trunc, _ = env.step(env.action_space.sample())
        assert not trunc
        if term:
            break
    assert term and steps <= 38
    assert env.render().shape == (400, 1500, 3)
