"""The PPO planners: training, checkpoints, loading errors, inference, conformance."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from ippbench.conformance import small_mission
from ippbench.episode import run_episode
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.observations import observation_signature
from ippbench.planners.rl import shipped_checkpoint
from ippbench.registry import registry
from ippbench.seeding import mission_seed
from ippbench.testing import PlannerConformance

pytestmark = pytest.mark.unit

torch = pytest.importorskip("torch")

from ippbench.planners.ppo.checkpoint import (  # noqa: E402 - after the torch check
    load_checkpoint,
    save_checkpoint,
    sidecar,
)
from ippbench.planners.ppo.network import PolicyNet, network_config  # noqa: E402
from ippbench.planners.ppo.train import TRAINING_DISTRIBUTIONS, TrainConfig, train  # noqa: E402

TINY = {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1, "cnn_channels": [4, 8],
        "cnn_features": 32, "vector_features": 16, "head_units": [16], "progress": False}


def tiny_config(tmp: Path, planner: str = "rl_ours", **kw) -> TrainConfig:
    opts = {**TINY, "total_timesteps": 256, "eval_every_steps": 128, "n_eval_missions": 2,
            "out_dir": str(tmp), **kw}
    return TrainConfig(planner=planner, **opts)


def random_checkpoint(path: Path, planner: str, obs_size: int = 8, seed: int = 0,
                      **override) -> Path:
    """An untrained policy file for ``planner`` (fast fixture for loading and conformance)."""
    from ippbench.planners.ppo.train import RESIDUAL_PLANNERS

    form, _, features = TRAINING_DISTRIBUTIONS[planner]
    spec = small_mission(features[0]).spec
    residual = planner in RESIDUAL_PLANNERS
    sig = {**observation_signature(spec, form, obs_size, True, residual), **override}
    net = network_config(len(sig["channels"]), obs_size, sig["vector_dim"], sig["n_actions"],
                         [4, 8], 16, 8, [16], teacher_scores=residual)
    torch.manual_seed(seed)
    state = PolicyNet(net).state_dict()
    return save_checkpoint(path, planner=planner, feature_types=features,
                           observation_signature=sig, network=net, state_dict=state)


@pytest.fixture(scope="session")
def rl_checkpoints(tmp_path_factory) -> dict[str, Path]:
    """The shipped policies where they exist, else untrained stand-ins."""
    tmp = tmp_path_factory.mktemp("ckpt")
    return {name: shipped_checkpoint(name) if shipped_checkpoint(name).is_file()
            else random_checkpoint(tmp / f"{name}.pt", name) for name in TRAINING_DISTRIBUTIONS}


@pytest.fixture(scope="session")
def trained(tmp_path_factory) -> Path:
    """A tiny real training run of rl_ours (256 steps, 2 envs, tiny network)."""
    out = tmp_path_factory.mktemp("train")
    return train(tiny_config(out))


# --- import hygiene ---------------------------------------------------------------------------
def test_imports_do_not_load_torch():
    code = ("import sys, ippbench, ippbench.gym_env, ippbench.planners.rl, ippbench.planners.ppo\n"
            "from ippbench.registry import registry\n"
            "for n in registry.names(): registry.get(n)\n"
            "import gymnasium; gymnasium.spec('ippbench/IPP-v0')\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('torch', 'stable_baselines3', 'sb3_contrib'))\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


# --- training ---------------------------------------------------------------------------------
def test_tiny_training_writes_loadable_checkpoint(trained):
    assert trained.name == "rl_ours.pt" and sidecar(trained).is_file()
    assert trained.stat().st_size < 5 * 2**20
    data = load_checkpoint(trained)
    assert data["format"] == "ippbench-policy-v1" and data["planner"] == "rl_ours"
    assert data["training"]["num_timesteps"] == 256
    assert [e["num_timesteps"] for e in data["training"]["eval"]] == [128, 256]
    assert 0.0 <= data["training"]["eval"][-1]["ii"] <= 1.0
    assert data["train_config"]["seed"] == 0 and data["code_version"]["ippbench"]
    out = trained.parent
    for name in ("eval.csv", "progress.csv", "resume.zip", "rl_ours.yaml"):
        assert (out / name).is_file(), name
    assert "seed: 0" in (out / "rl_ours.yaml").read_text()


def assert_exported_policy_acts_like_sb3(checkpoint: Path, cfg: TrainConfig, steps: int) -> None:
    """The exported plain torch policy in ``checkpoint`` picks the SB3 model's action (the
    ``resume.zip`` beside it) at every step of ``steps`` env steps from ``cfg``'s envs."""
    from sb3_contrib import MaskablePPO

    from ippbench.planners.ppo.train import make_env

    model = MaskablePPO.load(checkpoint.parent / "resume.zip", device="cpu")
    planner = registry.make(cfg.planner, checkpoint=str(checkpoint))
    env = make_env(cfg)
    obs, _ = env.reset(seed=4)
    planner.reset(env.mission.spec, env.formulation, np.random.default_rng(0))
    for _ in range(steps):
        a_sb3, _ = model.predict(obs, action_masks=env.action_masks(), deterministic=True)
        a_plan = planner.plan(env.mission.context())
        assert int(a_sb3) == a_plan
        obs, _, term, _, _ = env.step(a_plan)
        if term:
            obs, _ = env.reset()
            planner.reset(env.mission.spec, env.formulation, np.random.default_rng(0))


def test_sb3_policy_and_plain_policy_agree(trained):
    """Save/load round trip: the shipped plain torch policy acts exactly like the SB3 one."""
    assert_exported_policy_acts_like_sb3(trained, tiny_config(trained.parent), steps=40)


def test_resume_continues_step_count(trained, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(trained.parent, out)
    cfg = tiny_config(out, total_timesteps=384, resume=True)
    path = train(cfg)
    data = load_checkpoint(path)
    assert data["training"]["num_timesteps"] == 384
    assert [e["num_timesteps"] for e in data["training"]["eval"]] == [128, 256, 384]
    rows = (out / "eval.csv").read_text().strip().splitlines()
    assert len(rows) == 4  # header + 3 evaluations


def test_keep_best_exports_the_evaluation_best_policy(tmp_path, monkeypatch):
    """Evaluations score 0.3, 0.5, 0.2: the policy of the second one (step 256) ships."""
    from omegaconf import OmegaConf

    import ippbench.planners.ppo.train as train_module

    scores = iter([0.3, 0.5, 0.2])
    monkeypatch.setattr(train_module, "evaluate", lambda ckpt, cfg: {"ii": next(scores)})
    path = train(tiny_config(tmp_path, "rl_base_d", total_timesteps=384, keep_best=True))
    data = load_checkpoint(path)
    assert data["training"]["num_timesteps"] == 256
    assert data["tensor_sha256"] == load_checkpoint(tmp_path / "best" / path.name)["tensor_sha256"]
    record = OmegaConf.to_container(OmegaConf.load(path.with_suffix(".yaml")))["training"]
    assert record["selected"] == {"stage": "ppo", "env_steps": 256, "num_timesteps": 256,
                                  "ii": 0.5, "rule": "highest held-out eval II"}
    assert [e["num_timesteps"] for e in record["eval"]] == [128, 256, 384]  # ran to the end


def test_keep_best_skips_failed_evaluations_and_survives_resume(tmp_path, monkeypatch):
    """A NaN evaluation is never selected; resuming keeps the best-so-far policy."""
    import ippbench.planners.ppo.train as train_module

    scores = iter([float("nan"), 0.4, 0.1, 0.3])
    monkeypatch.setattr(train_module, "evaluate", lambda ckpt, cfg: {"ii": next(scores)})
    cfg = tiny_config(tmp_path, "rl_base_d", total_timesteps=384, keep_best=True)
    assert load_checkpoint(train(cfg))["training"]["num_timesteps"] == 256
    resumed = train(tiny_config(tmp_path, "rl_base_d", total_timesteps=512, keep_best=True,
                                resume=True))  # its one new evaluation (0.3) is worse
    assert load_checkpoint(resumed)["training"]["num_timesteps"] == 256


def test_keep_best_needs_evaluations(tmp_path):
    with pytest.raises(IppbenchError, match="keep_best needs evaluations"):
        train(tiny_config(tmp_path, keep_best=True, n_eval_missions=0))


def test_training_is_deterministic(tmp_path):
    kw = {"total_timesteps": 128, "eval_every_steps": 128, "n_eval_missions": 0}
    a = load_checkpoint(train(tiny_config(tmp_path / "a", "rl_base_d", **kw)))
    b = load_checkpoint(train(tiny_config(tmp_path / "b", "rl_base_d", **kw)))
    assert a["tensor_sha256"] == b["tensor_sha256"]


def test_training_leaves_global_rng_alone(tmp_path):
    import random

    random.seed(1)
    np.random.seed(1)  # noqa: NPY002 - checking the global state is restored
    before = (random.getstate(), np.random.get_state()[1].copy())  # noqa: NPY002
    train(tiny_config(tmp_path, "rl_base_d", total_timesteps=64, n_steps=32, batch_size=32,
                      eval_every_steps=64, n_eval_missions=0))
    assert random.getstate() == before[0]
    assert np.array_equal(np.random.get_state()[1], before[1])  # noqa: NPY002


def test_bad_training_config(tmp_path):
    with pytest.raises(IppbenchError, match="Did you mean 'rl_base_c'"):
        train(TrainConfig(planner="rl_bsae_c", out_dir=str(tmp_path)))
    with pytest.raises(IppbenchError, match="batch_size"):
        train(TrainConfig(batch_size=4096, n_envs=2, n_steps=64, out_dir=str(tmp_path)))
    with pytest.raises(IppbenchError, match="discrete_reward_weight"):
        train(TrainConfig(discrete_reward_weight=-1.0, out_dir=str(tmp_path)))


def test_discrete_reward_weight_balances_mixed_training_only():
    from ippbench.planners.ppo.train import MIXED_DISCRETE_WEIGHT, discrete_reward_weight, make_env

    assert discrete_reward_weight(TrainConfig(planner="rl_ours")) == MIXED_DISCRETE_WEIGHT
    assert discrete_reward_weight(TrainConfig(planner="rl_base_d")) == 1.0
    assert discrete_reward_weight(TrainConfig(planner="rl_ours",
                                              discrete_reward_weight=2.5)) == 2.5
    env = make_env(TrainConfig(planner="rl_ours", discrete_reward_weight=3.0))
    assert env.feature_weights == {"discrete": 3.0}


def test_shipped_policies_record_a_config_that_rebuilds():
    """Each shipped yaml's train_config is a valid TrainConfig of its own planner (so the
    `ippbench train` recipe of docs/training.md reproduces it), with the reward weight it
    resolves to; a record with a retired option at another value than today's behaviour is
    refused."""
    import yaml

    from ippbench.planners.ppo.train import (
        MIXED_DISCRETE_WEIGHT,
        check_config,
        config_from_record,
        discrete_reward_weight,
    )

    for name in TRAINING_DISTRIBUTIONS:
        meta = shipped_checkpoint(name).with_suffix(".yaml")
        if not meta.is_file():
            continue
        cfg = config_from_record(yaml.safe_load(meta.read_text())["train_config"])
        check_config(cfg)
        assert cfg.planner == name
        mixed = len(TRAINING_DISTRIBUTIONS[name][2]) > 1  # rl_ours, rl_ours_residual
        want = MIXED_DISCRETE_WEIGHT if mixed else 1.0
        assert discrete_reward_weight(cfg) == want
    with pytest.raises(IppbenchError, match=r"retired options \{'warmstart_steps': 100\}"):
        config_from_record({"planner": "rl_ours", "warmstart_steps": 100})
    with pytest.raises(IppbenchError, match="unknown training settings"):
        config_from_record({"planner": "rl_ours", "symmetrise": True})


def test_train_cli_rejects_bad_values(tmp_path, capsys):
    from ippbench.planners.ppo.cli import train_app

    out = tmp_path / "runs" / "new"
    with pytest.raises(SystemExit) as exc:
        train_app(["planner=rl_bse_d", f"out_dir={out}"])
    assert exc.value.code == 2
    assert "unknown trainable planner 'rl_bse_d'" in capsys.readouterr().err
    assert not out.exists()  # no empty run folder left behind
    # an existing run folder with results in it is left exactly as it was
    keep = tmp_path / "kept"
    keep.mkdir()
    (keep / "eval.csv").write_text("step,ii\n")
    with pytest.raises(SystemExit):
        train_app(["planner=rl_bse_d", f"out_dir={keep}"])
    assert (keep / "eval.csv").read_text() == "step,ii\n"


# --- checkpoint loading errors -------------------------------------------------------------
def reset_planner(name: str, path: Path, feature: str | None = None):
    form, _, features = TRAINING_DISTRIBUTIONS[name]
    mission = small_mission(feature or features[0])
    mission.reset(seed=0)
    planner = registry.make(name, checkpoint=str(path))
    planner.reset(mission.spec, make_formulation(form, mission.spec), np.random.default_rng(0))
    return planner, mission


def test_missing_checkpoint(tmp_path):
    with pytest.raises(IppbenchError, match="does not exist"):
        reset_planner("rl_ours", tmp_path / "nope.pt")


def test_corrupted_checkpoint(tmp_path):
    path = random_checkpoint(tmp_path / "p.pt", "rl_ours")
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(IppbenchError, match="corrupted: its SHA-256"):
        reset_planner("rl_ours", path)
    sidecar(path).unlink()  # without the sidecar the damage is found on reading
    with pytest.raises(IppbenchError, match="corrupted"):
        reset_planner("rl_ours", path)
    path.write_bytes(b"not a checkpoint at all")
    with pytest.raises(IppbenchError, match="corrupted or not a checkpoint"):
        reset_planner("rl_ours", path)


def test_tampered_tensors_and_wrong_format(tmp_path):
    path = random_checkpoint(tmp_path / "p.pt", "rl_ours")
    data = torch.load(path, weights_only=True)
    key = next(iter(data["state_dict"]))
    data["state_dict"][key] += 1.0
    torch.save(data, path)
    sidecar(path).unlink()
    with pytest.raises(IppbenchError, match="tensors do not match"):
        reset_planner("rl_ours", path)
    torch.save({"format": "someone-else-v3", "weights": torch.zeros(3)}, path)
    with pytest.raises(IppbenchError, match="format 'someone-else-v3'"):
        reset_planner("rl_ours", path)


def test_wrong_signature(tmp_path):
    path = random_checkpoint(tmp_path / "p.pt", "rl_ours", n_actions=8)
    with pytest.raises(IppbenchError, match=r"signature \(n_actions: checkpoint 8, mission 12"):
        reset_planner("rl_ours", path)
    other = random_checkpoint(tmp_path / "d.pt", "rl_base_d")
    with pytest.raises(IppbenchError, match="trained for planner 'rl_base_d', not 'rl_base_c'"):
        reset_planner("rl_base_c", other)
    # a prev-D file relabelled for continuous missions: channel layout mismatch
    from ippbench.observations import observation_signature as sig_of

    d_sig = sig_of(small_mission("discrete").spec, "prev", 8, True)
    fake = random_checkpoint(tmp_path / "c.pt", "rl_base_d", **d_sig)
    data = torch.load(fake, weights_only=True)
    save_checkpoint(fake, planner="rl_base_c", feature_types=["continuous"],
                    observation_signature=data["observation_signature"],
                    network=data["network"], state_dict=data["state_dict"])
    with pytest.raises(IppbenchError, match="channels: checkpoint"):
        reset_planner("rl_base_c", fake)


def test_network_grid_side_must_match_its_signature(tmp_path):
    """A network built for a 12-cell grid cannot serve an 8-cell observation signature."""
    form, _, features = TRAINING_DISTRIBUTIONS["rl_ours"]
    sig = observation_signature(small_mission(features[0]).spec, form, 8, True)
    net = network_config(len(sig["channels"]), 12, sig["vector_dim"], sig["n_actions"],
                         [4, 8], 16, 8, [16])
    path = save_checkpoint(tmp_path / "p.pt", planner="rl_ours", feature_types=features,
                           observation_signature=sig, network=net,
                           state_dict=PolicyNet(net).state_dict())
    with pytest.raises(IppbenchError, match="inconsistent: its network"):
        reset_planner("rl_ours", path)


def test_base_c_refuses_discrete_and_ours_refuses_prev(rl_checkpoints):
    with pytest.raises(IppbenchError, match="rl_base_c"):
        reset_planner("rl_base_c", rl_checkpoints["rl_base_c"], feature="discrete")
    mission = small_mission("continuous")
    planner = registry.make("rl_ours", checkpoint=str(rl_checkpoints["rl_ours"]))
    with pytest.raises(IppbenchError, match="formulation ours only"):
        planner.reset(mission.spec, make_formulation("prev", mission.spec),
                      np.random.default_rng(0))


def test_pure_and_residual_policies_refuse_each_others_checkpoints(tmp_path):
    """rl_ours is the pure policy: a residual checkpoint (teacher scores in its input) is
    refused, and the residual variant refuses a pure one."""
    pure = random_checkpoint(tmp_path / "pure.pt", "rl_ours")
    residual = random_checkpoint(tmp_path / "residual.pt", "rl_ours_residual")
    import torch as th

    data = th.load(residual, weights_only=True)
    data["planner"] = "rl_ours"  # a residual policy relabelled as rl_ours
    th.save(data, tmp_path / "relabelled.pt")
    with pytest.raises(IppbenchError, match="teacher_scores: checkpoint True, mission None"):
        reset_planner("rl_ours", tmp_path / "relabelled.pt")
    data = th.load(pure, weights_only=True)
    data["planner"] = "rl_ours_residual"
    th.save(data, tmp_path / "relabelled2.pt")
    with pytest.raises(IppbenchError, match="teacher_scores: checkpoint None, mission True"):
        reset_planner("rl_ours_residual", tmp_path / "relabelled2.pt")


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_pure_policy_plans_without_any_look_ahead(rl_checkpoints, monkeypatch, feature):
    """rl_ours's plan() is the state encoding and one forward pass: with every belief
    simulation disabled it still plans, while the residual variant (one look-ahead per
    valid move) cannot."""
    from ippbench.maps.categorical import CategoricalBelief
    from ippbench.maps.gaussian import GaussianBelief, GaussianView

    pure, _ = reset_planner("rl_ours", rl_checkpoints["rl_ours"], feature=feature)
    residual, mission = reset_planner("rl_ours_residual", rl_checkpoints["rl_ours_residual"],
                                      feature=feature)

    def forbidden(*args, **kwargs):
        raise AssertionError("belief look-ahead at inference")

    for cls in (GaussianBelief, GaussianView, CategoricalBelief):
        for name in ("simulate", "simulate_many", "simulate_paths"):
            if hasattr(cls, name):
                monkeypatch.setattr(cls, name, forbidden)
    ctx = mission.context()
    assert ctx.valid_mask[pure.plan(ctx)]
    with pytest.raises(AssertionError, match="look-ahead"):
        residual.plan(ctx)


# --- inference -------------------------------------------------------------------------------
def test_same_seed_same_actions_and_sampling(rl_checkpoints):
    path = str(rl_checkpoints["rl_ours"])

    def actions(**params):
        mission = small_mission("discrete", 3)
        planner = registry.make("rl_ours", checkpoint=path, **params)
        res = run_episode(mission, planner, make_formulation("ours", mission.spec),
                          mission_seed(0, "static", "discrete", 3, "sensor"), 5)
        return [r["action"] for r in res.steps]

    assert actions() == actions()
    assert actions(deterministic=False) == actions(deterministic=False)


def test_planner_pickles_without_torch_modules(rl_checkpoints):
    import pickle

    planner, mission = reset_planner("rl_ours", rl_checkpoints["rl_ours"])
    a = planner.plan(mission.context())
    blob = pickle.dumps(planner)
    assert b"torch" not in blob
    clone = pickle.loads(blob)
    assert clone.plan(mission.context()) == a  # reloads the cached policy on demand


# --- conformance -----------------------------------------------------------------------------
class _RLConformance(PlannerConformance):
    """Conformance with the shipped (or stand-in) checkpoint, under the planner's formulation."""

    @pytest.fixture(autouse=True)
    def _checkpoint(self, rl_checkpoints):
        self.planner_params = {**type(self).planner_params,
                               "checkpoint": str(rl_checkpoints[self.planner_name])}


class TestRLOurs(_RLConformance):
    planner_name = "rl_ours"
    formulations: ClassVar[tuple[str, ...]] = ("ours",)
    planner_params: ClassVar[dict[str, Any]] = {}


class TestRLOursResidual(_RLConformance):
    planner_name = "rl_ours_residual"
    formulations: ClassVar[tuple[str, ...]] = ("ours",)
    planner_params: ClassVar[dict[str, Any]] = {}


class TestRLBaseC(_RLConformance):
    planner_name = "rl_base_c"
    formulations: ClassVar[tuple[str, ...]] = ("prev",)
    planner_params: ClassVar[dict[str, Any]] = {}


class TestRLBaseD(_RLConformance):
    planner_name = "rl_base_d"
    formulations: ClassVar[tuple[str, ...]] = ("prev",)
    planner_params: ClassVar[dict[str, Any]] = {}


# --- resuming: one training per folder, with the settings it started with --------------------
def test_resume_refuses_changed_settings(trained, tmp_path):
    """The issue's case: resume=true learning_rate=0.1 kept the old rate but recorded 0.1."""
    out = tmp_path / "run"
    shutil.copytree(trained.parent, out)
    with pytest.raises(IppbenchError, match=r"changed settings \(learning_rate: 0\.0003 -> 0\.1\)"):
        train(tiny_config(out, total_timesteps=384, resume=True, learning_rate=0.1))
    with pytest.raises(IppbenchError, match="holds another training"):
        train(tiny_config(out, total_timesteps=384))  # a fresh training into its folder


def test_resume_file_is_saved_between_evaluations_and_atomically(tmp_path, monkeypatch):
    """With resume_every_steps=64 and 64-step rollouts, resume.zip is saved after every
    rollout, not only at the evaluation at step 256; a failing save leaves the old file."""
    import ippbench.planners.ppo.train as train_mod

    saves: list[int] = []
    real = train_mod.save_resume_file
    monkeypatch.setattr(train_mod, "save_resume_file",
                        lambda model, path: (saves.append(int(model.num_timesteps)),
                                             real(model, path)))
    train(tiny_config(tmp_path, "rl_base_d", total_timesteps=256, eval_every_steps=256,
                      n_eval_missions=0, n_envs=1, n_steps=64, batch_size=64,
                      resume_every_steps=64))
    assert saves == [64, 128, 192, 256]
    assert (tmp_path / "resume.zip").is_file() and not list(tmp_path.glob(".resume.zip*"))


def test_train_lives_in_hydra_run_dir(tmp_path, monkeypatch, capsys):
    """hydra.run.dir decides where a training lives (it was ignored: two trainings met in the
    default out_dir and resumed each other's resume.zip)."""
    from cli_helpers import cli

    monkeypatch.chdir(tmp_path)  # the default out_dir is relative: keep it in tmp_path
    here = tmp_path / "mine"
    code, _, err = cli(capsys, "train", "planner=rl_base_d", f"hydra.run.dir={here}",
                       "n_envs=2", "n_steps=32", "batch_size=32", "n_epochs=1",
                       "cnn_channels=[4,8]", "cnn_features=32", "vector_features=16",
                       "head_units=[16]", "progress=false", "total_timesteps=64",
                       "eval_every_steps=64", "n_eval_missions=0")
    assert code == 0, err
    assert (here / "resume.zip").is_file() and (here / "rl_base_d.pt").is_file()
    assert not (tmp_path / "results").exists()


def test_truncated_resume_file_is_one_error(trained, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(trained.parent, out)
    data = (out / "resume.zip").read_bytes()
    (out / "resume.zip").write_bytes(data[: len(data) // 3])
    with pytest.raises(IppbenchError, match=r"cannot resume from .*resume\.zip'?: it is damaged"):
        train(tiny_config(out, total_timesteps=384, resume=True))


def test_held_out_evaluation_leaves_empty_roi_missions_out(monkeypatch):
    """A held-out mission with an empty area of interest has II = NaN; the evaluation means
    (which keep_best selects by) skip it and count it, instead of turning NaN."""
    import ippbench.episode
    from ippbench.episode import EpisodeResult
    from ippbench.planners.ppo.train import TrainConfig, evaluate
    from ippbench.resources import package_path

    values = iter([0.2, float("nan"), 0.4])
    monkeypatch.setattr(ippbench.episode, "run_episode",
                        lambda *a, **k: EpisodeResult({"ii": next(values)}))
    cfg = TrainConfig(planner="rl_base_d", n_eval_missions=3)
    out = evaluate(package_path("ippbench.planners", "checkpoints", "rl_base_d.pt"), cfg)
    assert out["ii"] == pytest.approx(0.3) and out["ii_discrete"] == pytest.approx(0.3)
    assert out["n_unscored"] == 1


def test_training_curve_is_drawn_beside_the_policy(tmp_path):
    """The curve figure plots the record's evaluations: one point per evaluation."""
    import matplotlib.image
    import yaml

    from ippbench.planners.ppo.curves import plot_training_curve

    record = {"planner": "rl_ours", "seed": 0, "training": {
        "eval": [{"num_timesteps": 50_000 * (i + 1), "ii": 0.1 + 0.01 * i,
                  "ii_continuous": 0.2, "ii_discrete": 0.05 * i} for i in range(4)],
        "selected": {"num_timesteps": 150_000, "ii": 0.12}}}
    run_yaml = tmp_path / "rl_ours.yaml"
    run_yaml.write_text(yaml.safe_dump(record))
    png = plot_training_curve(run_yaml)
    assert png == tmp_path / "rl_ours.png"
    h, w, _ = matplotlib.image.imread(png).shape
    assert (w, h) == (600, 384)  # 5 x 3.2 inches at 120 dpi


# --- residual policies over the greedy teacher (teacher_scores) -------------------------------
@pytest.fixture(scope="session")
def trained_residual(tmp_path_factory) -> Path:
    """A tiny real training run of the residual variant (teacher scores in the observation)."""
    out = tmp_path_factory.mktemp("train_residual")
    return train(tiny_config(out, planner="rl_ours_residual", teacher_scores=True))


def test_teacher_scores_are_greedys_ranking():
    from ippbench.observations import teacher_scores
    from ippbench.planner import one_step_scores

    for feature in ("continuous", "discrete"):
        mission = small_mission(feature)
        ctx = mission.reset(seed=1)
        form = make_formulation("ours", mission.spec)
        s = teacher_scores(ctx, form)
        valid = np.flatnonzero(ctx.valid_mask)
        greedy = registry.make("greedy")
        greedy.reset(mission.spec, form, np.random.default_rng(0))
        assert s.dtype == np.float32 and s.shape == (mission.spec.n_actions,)
        assert s[greedy.plan(ctx)] == 1.0 and s.max() == 1.0
        assert np.all(s[~ctx.valid_mask] == 0.0)
        raw = one_step_scores(ctx, form, valid)
        np.testing.assert_allclose(s[valid], raw / raw.max(), rtol=1e-6)


def test_untrained_residual_policy_plays_the_teachers_moves(tmp_path):
    """Before any update the residual policy's arg-max is greedy's move (up to moves within
    1 % of it): the logits start as TEACHER_LOGIT_SCALE x scores plus a near-zero head."""
    from ippbench.observations import teacher_scores
    from ippbench.planners.ppo.train import export_policy, make_vec_env, new_model

    cfg = tiny_config(tmp_path, planner="rl_ours_residual", teacher_scores=True)
    model = new_model(cfg, make_vec_env(cfg, n_envs=1))
    path = export_policy(model, cfg, tmp_path / "rl_ours_residual.pt", training={})
    planner = registry.make("rl_ours_residual", checkpoint=str(path))
    mission = small_mission("discrete")
    ctx = mission.reset(seed=3)
    form = make_formulation("ours", mission.spec)
    planner.reset(mission.spec, form, np.random.default_rng(0))
    steps = 0
    while not mission.done:
        a = planner.plan(ctx)
        assert teacher_scores(ctx, form)[a] >= 0.99
        mission.step(a)
        ctx = mission.context()
        steps += 1
    assert steps >= 5


def test_residual_env_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    from ippbench.planners.ppo.train import make_env

    env = make_env(tiny_config(Path("unused"), planner="rl_ours_residual", teacher_scores=True))
    assert env.observation_space["scores"].shape == (env.action_space.n,)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs) and obs["scores"].max() == 1.0


def test_residual_sb3_policy_and_plain_policy_agree(trained_residual):
    data = load_checkpoint(trained_residual)
    assert data["network"]["teacher_scores"] and data["observation_signature"]["teacher_scores"]
    cfg = tiny_config(trained_residual.parent, planner="rl_ours_residual", teacher_scores=True)
    assert_exported_policy_acts_like_sb3(trained_residual, cfg, steps=30)


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_residual_policy_sees_the_teacher_scores_it_was_trained_with(feature):
    """The shipped rl_ours_residual was trained under ``ours`` normalised by H_0; its
    ``scores`` input comes from that formulation under either run formulation, so it acts
    the same under both, while the two formulations' own scores differ once the map has
    learned something (H_t < H_0)."""
    from ippbench.observations import teacher_scores

    mission = small_mission(feature, budget_s=80.0)
    ctx = mission.reset(seed=2)
    for a in (0, 1, 4, 0):  # fly a few moves so that H_t differs from H_0
        if ctx.valid_mask[a]:
            mission.step(a)
            ctx = mission.context()
    step = make_formulation("ours", mission.spec, normalise="step")
    prior = make_formulation("ours", mission.spec, normalise="prior")
    assert not np.allclose(teacher_scores(ctx, step), teacher_scores(ctx, prior), atol=1e-4)
    logp = {}
    for name, form in (("step", step), ("prior", prior)):
        planner = registry.make("rl_ours_residual")
        planner.reset(mission.spec, form, np.random.default_rng(0))
        assert planner._teacher.normalise == "prior"
        logp[name] = planner.action_log_probs(ctx)
    np.testing.assert_array_equal(logp["step"], logp["prior"])


def _module_call_reference(net, grid, vector, scores=None):
    """The network of docs/training.md composed with ordinary module calls (``module(x)``),
    the reference for PolicyNet's direct ``forward`` calls."""
    x = grid
    for stack in net.encoder.cnn:
        x = stack.pool(stack.conv(x))
        for block in (stack.res0, stack.res1):
            x = x + block.conv1(torch.relu(block.conv0(torch.relu(x))))
    x = torch.relu(x).flatten(1)
    f = torch.cat([torch.relu(net.encoder.cnn_head(x)),
                   torch.relu(net.encoder.vec_head(vector))], 1)
    if scores is None:
        return net.action_net(net.pi(f))
    f = torch.cat([f, scores], 1)
    return net.action_net(torch.cat([net.pi(f), scores], 1))


def _random_inputs(net, batch: int, gen: torch.Generator):
    """Random ``(grid, vector, scores)`` of ``net``'s input shapes (``scores`` None for a
    pure policy), grid values in [0, 2) to reach past the observation's [0, 1]."""
    c = net.config
    grid = torch.rand(batch, c["in_channels"], c["obs_size"], c["obs_size"], generator=gen) * 2
    vector = torch.rand(batch, c["vector_dim"], generator=gen)
    scores = torch.rand(batch, c["n_actions"], generator=gen) if net.n_scores else None
    return grid, vector, scores


@pytest.mark.parametrize("name", ["rl_ours", "rl_ours_residual", "rl_base_c", "rl_base_d"])
def test_policy_forward_equals_the_network_composed_with_module_calls(name):
    """PolicyNet's layers call each other's forward directly (less per-call overhead);
    every shipped policy gives the logits of the same network composed with module calls,
    bit for bit."""
    from ippbench.planners.ppo.checkpoint import build_policy, load_checkpoint

    net = build_policy(load_checkpoint(shipped_checkpoint(name)))
    c = net.config
    gen = torch.Generator().manual_seed(0)
    for batch in (1, 7):
        grid, vector, scores = _random_inputs(net, batch, gen)
        args = (grid, vector) if scores is None else (grid, vector, scores)
        with torch.inference_mode():
            got, want = net(*args), _module_call_reference(net, grid, vector, scores)
        assert got.shape == (batch, c["n_actions"])
        assert torch.equal(got, want)


@pytest.mark.parametrize("name", ["rl_ours", "rl_ours_residual", "rl_base_c", "rl_base_d"])
def test_frozen_inference_graph_gives_the_eager_logits_bit_for_bit(name):
    """The planners run the frozen TorchScript graph (load_policy(frozen=True)); on every
    shipped policy it gives the eager network's logits bit for bit, on its first calls
    (TorchScript's profiling runs) and after them, at batch 1 and at other batch sizes."""
    from ippbench.planners.rl import load_policy

    path = shipped_checkpoint(name)
    _, net = load_policy(path)
    _, frozen = load_policy(path, frozen=True)
    assert frozen is not net and load_policy(path, frozen=True)[1] is frozen  # built once
    gen = torch.Generator().manual_seed(3)
    for batch in (1, 1, 1, 1, 5):
        grid, vector, scores = _random_inputs(net, batch, gen)
        args = (grid, vector) if scores is None else (grid, vector, scores)
        with torch.inference_mode():
            assert torch.equal(frozen(*args), net(*args))


def test_frozen_inference_falls_back_to_the_eager_network_where_tracing_fails(monkeypatch):
    from ippbench.planners.ppo import network
    from ippbench.planners.ppo.checkpoint import build_policy, load_checkpoint

    net = build_policy(load_checkpoint(shipped_checkpoint("rl_ours")))

    def no_trace(*args, **kwargs):
        raise RuntimeError("cannot trace")

    monkeypatch.setattr(network.torch.jit, "trace", no_trace)
    assert network.frozen_for_inference(net) is net and not net.training


def test_eval_mode_parameter_tuple_follows_in_place_updates_and_mode_changes():
    """PolicyNet keeps its parameter tuple in eval mode: loading other weights in place
    changes its logits to the other network's, and train() / eval() rebuild the tuple."""
    from ippbench.planners.ppo.checkpoint import build_policy, load_checkpoint

    a = build_policy(load_checkpoint(shipped_checkpoint("rl_ours")))
    b_data = load_checkpoint(shipped_checkpoint("rl_ours"))
    b_state = {k: v + 0.01 * torch.ones_like(v) for k, v in b_data["state_dict"].items()}
    c = a.config
    grid = torch.rand(2, c["in_channels"], c["obs_size"], c["obs_size"],
                      generator=torch.Generator().manual_seed(1))
    vector = torch.rand(2, c["vector_dim"], generator=torch.Generator().manual_seed(2))
    with torch.inference_mode():
        before = a(grid, vector)
    a.load_state_dict(b_state)  # in place: the kept tuple holds the same tensors
    with torch.inference_mode():
        after = a(grid, vector)
        want = _module_call_reference(a, grid, vector)
    assert not torch.equal(before, after) and torch.equal(after, want)
    kept = a.layers()
    a.train()
    assert a._layers is None and a.layers() is not kept
    a.eval()
    assert a.layers() is a.layers()
