"""The imitation stage (DAgger) of the pure learned policies, and PPO started from it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.registry import registry

pytestmark = pytest.mark.unit

torch = pytest.importorskip("torch")

from ippbench.planners.ppo import imitation  # noqa: E402 - after the torch check
from ippbench.planners.ppo.checkpoint import load_checkpoint  # noqa: E402
from ippbench.planners.ppo.train import (  # noqa: E402
    TrainConfig,
    config_dict,
    train,
    training_formulation,
    training_sampler,
)

TINY = {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1, "cnn_channels": [4, 8],
        "cnn_features": 32, "vector_features": 16, "head_units": [16], "progress": False,
        "activation": "relu", "obs_size": 8}


def dagger_config(tmp: Path, planner: str = "rl_base_d", **kw) -> TrainConfig:
    opts = {**TINY, "imitation_teacher": "greedy", "imitation_iterations": 2,
            "imitation_episodes": 2, "imitation_epochs": 2, "imitation_workers": 1,
            "total_timesteps": 0, "eval_every_steps": 128, "n_eval_missions": 2,
            "out_dir": str(tmp), **kw}
    return TrainConfig(planner=planner, **opts)


def test_first_iteration_labels_are_the_teachers_own_flight():
    """Iteration 0 flies the teacher alone: its labels are exactly the actions greedy takes
    when run as a planner on the same mission with the same sensor and planner seeds."""
    from ippbench.episode import run_episode

    cfg = dagger_config(Path("unused"), "rl_ours", normalise="prior")
    batch = imitation.collect(config_dict(cfg), 0, [1], None, None)
    mission = training_sampler("rl_ours", cfg.seed)(0 * cfg.imitation_episodes + 1)
    sensor, planner_seed, _ = np.random.SeedSequence([cfg.seed, 0, 1]).spawn(3)
    form = make_formulation("ours", mission.spec, **training_formulation(cfg))
    res = run_episode(mission, registry.make("greedy"), form, sensor, planner_seed)
    actions = [r["action"] for r in res.steps[1:]]
    assert batch.label.tolist() == actions
    assert batch.agree.all() and len(actions) >= 10
    assert batch.grid.shape == (len(actions), 3, 8, 8) and batch.grid.dtype == np.float32
    assert batch.vector.shape == (len(actions), 5)  # x, y, budget, l_GP, f_th
    assert batch.mask[np.arange(len(actions)), batch.label].all()  # labels are valid moves


def test_later_iterations_fly_the_policy_and_label_its_states():
    """With β = 0.5^3 most moves flown are the policy's (a random network disagrees with
    greedy often), every label is still the teacher's valid move at the state reached, and
    the rows do not depend on how the episodes are split over workers."""
    from ippbench.planners.ppo.network import PolicyNet

    cfg = dagger_config(Path("unused"), imitation_episodes=3)
    sig = imitation_signature(cfg)
    network = imitation.network_of(cfg, sig)
    torch.manual_seed(0)
    state = PolicyNet(network).state_dict()
    one = imitation.collect(config_dict(cfg), 3, [0, 1, 2], network, state)
    split = imitation.Batch.concat([imitation.collect(config_dict(cfg), 3, [0], network, state),
                                    imitation.collect(config_dict(cfg), 3, [1, 2], network,
                                                      state)])
    for k in ("grid", "vector", "mask", "label", "agree"):
        np.testing.assert_array_equal(getattr(one, k), getattr(split, k))
    assert one.mask[np.arange(len(one.label)), one.label].all()
    assert 0.0 < one.agree.mean() < 0.9


def imitation_signature(cfg: TrainConfig) -> dict:
    from ippbench.planners.ppo.train import make_env

    return make_env(cfg).signature


def test_masked_cross_entropy_is_the_log_softmax_over_valid_moves():
    logits = torch.tensor([[2.0, 0.5, -1.0, 3.0]])
    mask = torch.tensor([[True, True, True, False]])
    loss = torch.nn.functional.cross_entropy(imitation.masked_logits(logits, mask),
                                             torch.tensor([1]))
    z = np.array([2.0, 0.5, -1.0])  # by hand: the invalid move 3 takes no probability
    assert float(loss) == pytest.approx(-(0.5 - np.log(np.exp(z).sum())), rel=1e-6)


def test_fit_learns_a_labelling_it_can_represent():
    """Rows whose label is the cell of the grid's bright pixel: the fit reaches full
    agreement, and never prefers a masked move."""
    from ippbench.planners.ppo.network import PolicyNet, network_config

    rng = np.random.default_rng(0)
    n, a = 256, 4
    label = rng.integers(0, a, n)
    grid = np.zeros((n, 1, 4, 4), np.float32)
    grid[np.arange(n), 0, 0, label] = 1.0
    mask = np.ones((n, a), bool)
    mask[np.arange(n), (label + 1) % a] = False
    data = imitation.Batch(grid, np.zeros((n, 1), np.float32), mask, label,
                           np.ones(n, bool))
    torch.manual_seed(0)
    net = PolicyNet(network_config(1, 4, 1, a, [4], 16, 4, [16], "relu"))
    cfg = TrainConfig(imitation_epochs=60, imitation_batch_size=64,
                      imitation_learning_rate=3e-3)
    stats = imitation.fit(net, data, cfg, torch.Generator().manual_seed(0))
    assert stats["train_agreement"] == 1.0
    with torch.no_grad():
        pred = imitation.masked_logits(net(torch.from_numpy(grid), torch.zeros(n, 1)),
                                       torch.from_numpy(mask)).argmax(1).numpy()
    assert mask[np.arange(n), pred].all()


@pytest.fixture(scope="module")
def dagger_run(tmp_path_factory) -> Path:
    """Imitation only (two DAgger iterations of greedy, no PPO), keep-best on."""
    out = tmp_path_factory.mktemp("dagger")
    return train(dagger_config(out, keep_best=True))


def test_imitation_only_training_exports_a_pure_policy(dagger_run):
    data = load_checkpoint(dagger_run)
    assert data["planner"] == "rl_base_d"
    assert "teacher_scores" not in data["observation_signature"]
    record = yaml.safe_load(dagger_run.with_suffix(".yaml").read_text())["training"]
    evals = record["eval"]
    assert [e["stage"] for e in evals] == ["imitation", "imitation"]
    assert [e["iteration"] for e in evals] == [0, 1]
    assert evals[1]["rows"] > evals[0]["rows"] > 0  # aggregated
    selected = record["selected"]
    best = max(evals, key=lambda e: e["ii"])
    assert selected["stage"] == "imitation" and selected["iteration"] == best["iteration"]
    chosen = load_checkpoint(dagger_run.parent / "imitation" / f"policy-{best['iteration']}.pt")
    assert data["tensor_sha256"] == chosen["tensor_sha256"]
    # the exported policy plans: one forward pass, no look-ahead
    planner = registry.make("rl_base_d", checkpoint=str(dagger_run))
    from ippbench.missions.sampler import MissionSampler

    mission = MissionSampler.from_names([("discrete", "static")], 5)(0)
    ctx = mission.reset(seed=0)
    planner.reset(mission.spec, make_formulation("prev", mission.spec),
                  np.random.default_rng(0))
    assert ctx.valid_mask[planner.plan(ctx)]


def test_resume_recollects_only_the_missing_iteration(dagger_run, tmp_path):
    """Deleting iteration 1's files and resuming rebuilds them bit for bit (episodes are
    seeded by (seed, iteration, episode), fits by (seed, iteration))."""
    import shutil

    out = tmp_path / "run"
    shutil.copytree(dagger_run.parent, out)
    before = load_checkpoint(out / "imitation" / "policy-1.pt")["tensor_sha256"]
    for name in ("policy-1.pt", "policy-1.pt.sha256", "data-1.npz"):
        (out / "imitation" / name).unlink()
    (out / "imitation" / "data-0.npz").touch()  # untouched content: still loads
    train(dagger_config(out, keep_best=True, resume=True))
    assert load_checkpoint(out / "imitation" / "policy-1.pt")["tensor_sha256"] == before


def test_value_warmup_keeps_the_imitation_policy(tmp_path):
    """PPO started from the imitation policy, with every update inside the value warm-up,
    exports exactly the imitation policy's actor (the actor was loaded into SB3 and frozen)."""
    cfg = dagger_config(tmp_path, total_timesteps=128, value_warmup_steps=128,
                        n_eval_missions=0, imitation_iterations=1)
    out = train(cfg)
    data = load_checkpoint(out)
    imitated = load_checkpoint(tmp_path / "imitation" / "policy-0.pt")
    for k, v in imitated["state_dict"].items():
        torch.testing.assert_close(data["state_dict"][k], v, rtol=0, atol=0)
    assert data["training"]["num_timesteps"] == 128
    # without the warm-up the same PPO update moves the actor
    moved = load_checkpoint(train(dagger_config(tmp_path / "b", total_timesteps=128,
                                                n_eval_missions=0, imitation_iterations=1)))
    assert moved["tensor_sha256"] != data["tensor_sha256"]


@pytest.mark.parametrize(("overrides", "message"), [
    ({"imitation_teacher": "cmaes"}, "imitation teacher"),
    ({"imitation_iterations": 0}, "imitation_iterations must be an integer >= 1"),
    ({"imitation_learning_rate": 0.0}, "imitation_learning_rate must be > 0"),
    ({"value_warmup_steps": -1}, "value_warmup_steps must be an integer >= 0"),
    ({"teacher_scores": True}, "does not fit planner 'rl_base_d'"),
])
def test_bad_imitation_config(tmp_path, overrides, message):
    with pytest.raises(IppbenchError, match=message):
        train(dagger_config(tmp_path, **overrides))


def test_ppo_from_scratch_still_needs_steps(tmp_path):
    with pytest.raises(IppbenchError, match="total_timesteps must be an integer >= 1"):
        train(dagger_config(tmp_path, imitation_teacher=None))


def test_residual_planner_needs_teacher_scores(tmp_path):
    with pytest.raises(IppbenchError, match="does not fit planner 'rl_ours_residual'"):
        train(TrainConfig(planner="rl_ours_residual", out_dir=str(tmp_path)))
