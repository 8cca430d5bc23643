"""Behaviour-cloning warm start of PPO (ippbench.planners.ppo.warmstart)."""

from __future__ import annotations

import numpy as np
import pytest

from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.registry import registry

pytestmark = pytest.mark.unit

torch = pytest.importorskip("torch")

from ippbench.planners.ppo.checkpoint import load_checkpoint  # noqa: E402 - after the torch check
from ippbench.planners.ppo.train import (  # noqa: E402
    TrainConfig,
    check_config,
    demonstrations,
    make_env,
    train,
    training_sampler,
)
from ippbench.planners.ppo.warmstart import (  # noqa: E402
    DEMO_SEED_OFFSET,
    behaviour_clone,
    discounted_returns,
)

TINY = {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1, "cnn_channels": [4, 8],
        "cnn_features": 32, "vector_features": 16, "head_units": [16], "progress": False,
        "obs_size": 8, "activation": "relu"}  # TrainConfig.activation: tanh heads saturate


def test_discounted_returns_by_hand():
    # G2 = 3, G1 = 2 + 0.5·3 = 3.5, G0 = 1 + 0.5·3.5 = 2.75
    np.testing.assert_allclose(discounted_returns(np.array([1.0, 2.0, 3.0]), 0.5),
                               [2.75, 3.5, 3.0])
    np.testing.assert_allclose(discounted_returns(np.array([1.0, 1.0]), 1.0), [2.0, 1.0])


def test_demonstrations_are_the_teachers_own_episodes():
    """Replaying each recorded episode with the teacher gives the recorded actions, every
    recorded action was valid, and the returns are the env's discounted rewards."""
    cfg = TrainConfig(planner="rl_base_d", **TINY)
    demos = demonstrations(cfg, 40, "greedy")
    assert len(demos) >= 40 and demos.episodes >= 1
    assert demos.masks[np.arange(len(demos)), demos.actions].all()
    again = demonstrations(cfg, 40, "greedy")
    np.testing.assert_array_equal(again.actions, demos.actions)  # reproducible
    np.testing.assert_array_equal(again.grid, demos.grid)
    # the first episode by hand: a fresh env under the same seed, greedy on its context
    root = DEMO_SEED_OFFSET + cfg.seed
    env = make_env(cfg, training_sampler("rl_base_d", root))
    obs, _ = env.reset(seed=root)
    greedy = registry.make("greedy")
    greedy.reset(env.mission.spec, make_formulation("prev", env.mission.spec,
                                                    beta=cfg.beta,
                                                    undecided_margin=cfg.undecided_margin),
                 np.random.default_rng(0))
    rewards, t, done = [], 0, False
    while not done:
        np.testing.assert_array_equal(obs["grid"], demos.grid[t])
        a = greedy.plan(env.mission.context())
        assert a == demos.actions[t]
        obs, r, done, _, _ = env.step(a)
        rewards.append(r)
        t += 1
    np.testing.assert_allclose(demos.returns[:t], discounted_returns(np.array(rewards),
                                                                     cfg.gamma))


def _fresh_policy(cfg: TrainConfig):
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

    from ippbench.planners.ppo.network import ACTIVATIONS, IPPFeaturesExtractor
    from ippbench.planners.ppo.train import make_vec_env

    torch.manual_seed(0)
    return MaskablePPO(MaskableActorCriticPolicy, make_vec_env(cfg), n_steps=cfg.n_steps,
                       batch_size=cfg.batch_size, seed=0, device="cpu", learning_rate=1e-3,
                       policy_kwargs={"features_extractor_class": IPPFeaturesExtractor,
                                      "features_extractor_kwargs": {
                                          "cnn_channels": cfg.cnn_channels,
                                          "cnn_features": cfg.cnn_features,
                                          "vector_features": cfg.vector_features},
                                      "net_arch": {"pi": cfg.head_units,
                                                   "vf": cfg.head_units},
                                      "activation_fn": ACTIVATIONS[cfg.activation]}).policy


def test_cloning_fits_the_teacher():
    """Cloning a handful of episodes for many epochs: the policy's argmax agrees with the
    teacher far more often than before, and its likelihood and value error both fall."""
    cfg = TrainConfig(planner="rl_base_d", **TINY)
    demos = demonstrations(cfg, 60, "greedy")
    policy = _fresh_policy(cfg)
    before = behaviour_clone(policy, demos, epochs=0, batch_size=32, vf_coef=0.5, seed=0)
    after = behaviour_clone(policy, demos, epochs=200, batch_size=32, vf_coef=0.5, seed=0)
    assert after["accuracy"] >= 0.8 > before["accuracy"] + 0.3
    assert after["nll"] < 0.5 * before["nll"]
    assert after["value_mse"] < before["value_mse"]
    with pytest.raises(IppbenchError, match="at least one"):
        behaviour_clone(policy, demos.__class__(demos.grid[:0], demos.vector[:0],
                                                demos.masks[:0], demos.actions[:0],
                                                demos.returns[:0], 0),
                        epochs=1, batch_size=32, vf_coef=0.5, seed=0)


def test_training_with_warm_start_records_it_and_evaluates_the_clone(tmp_path):
    cfg = TrainConfig(planner="rl_base_d", **TINY, total_timesteps=128, eval_every_steps=128,
                      n_eval_missions=2, keep_best=True, warmstart_steps=30,
                      warmstart_epochs=2, out_dir=str(tmp_path))
    data = load_checkpoint(train(cfg))
    ws = data["training"]["warmstart"]
    assert ws["teacher"] == "greedy" and ws["demo_steps"] >= 30 and ws["epochs"] == 2
    assert data["training"]["eval"][0]["num_timesteps"] == 0  # the clone, at step 0
    assert "warmstart" in (tmp_path / "rl_base_d.yaml").read_text()


@pytest.mark.parametrize(("kw", "match"), [
    ({"warmstart_steps": -1}, "warmstart_steps must be an integer >= 0"),
    ({"warmstart_steps": 10, "warmstart_epochs": 1.5}, "warmstart_epochs"),
    ({"warmstart_steps": 10, "warmstart_teacher": "gredy"}, "Did you mean 'greedy'"),
    ({"warmstart_steps": 10, "warmstart_teacher": "rl_ours"}, "search planner"),
])
def test_bad_warm_start_config(kw, match):
    with pytest.raises(IppbenchError, match=match):
        check_config(TrainConfig(planner="rl_base_d", **kw))
