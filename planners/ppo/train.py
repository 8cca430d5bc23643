"""PPO training of the learned planners, readable top to bottom (CleanRL style).

``train(cfg) -> Path`` trains ``cfg.planner`` with sb3-contrib's ``MaskablePPO`` (invalid
actions masked through :meth:`IPPEnv.action_masks`) on its paper training distribution
(:data:`TRAINING_DISTRIBUTIONS`):

========== ============ ============================== ========
planner    formulation  missions                       protocol
========== ============ ============================== ========
rl_ours    ours         continuous + discrete (50/50)  varying
rl_base_c  prev         continuous                     static
rl_base_d  prev         discrete                       static
========== ============ ============================== ========

Missions are those of ``conf/mission/continuous.yaml`` / ``discrete.yaml`` with random
mission indices under root seed ``cfg.seed``. Every ``eval_every_steps`` env steps (at the
end of a rollout) the current policy is exported to the checkpoint file, reloaded as the
RL planner and run with :func:`ippbench.episode.run_episode` on ``n_eval_missions`` held-out
missions (root seed ``10_000 + seed``, the mission's own belief, the usual sensor/planner
streams); the mean information integral is logged (``eval/ii``, per feature too) and
``resume.zip`` (SB3 model + optimiser + step count) is saved, atomically, as it is every
``resume_every_steps`` between evaluations. ``resume=True`` continues from ``resume.zip`` in
``out_dir`` with the step count it had, and only with the settings the training started
with (``out_dir/train_config.yaml``; :func:`check_resume` refuses changed ones, and a fresh
training refuses a folder holding another one's ``resume.zip``); the env streams are then
re-seeded with ``seed + num_timesteps``, so a resumed run is reproducible but not identical
to an uninterrupted one. ``resume.zip`` is SB3's own format, which SB3 loads with pickle:
resume only from files you made.

Outputs in ``out_dir``: ``train_config.yaml``, ``progress.csv`` (SB3 logger; TensorBoard
events as well when ``tensorboard`` is installed), ``eval.csv``, ``resume.zip``, and unless
``export_dir`` says otherwise the policy ``<planner>.pt`` + ``.sha256`` + ``<planner>.yaml``
(resolved config, seed, steps, wall time, evaluations).

Determinism: torch runs with deterministic algorithms and ``torch.manual_seed(seed)``; SB3
seeds Python's and numpy's global generators itself (its minibatch shuffling uses them), so
:func:`train` saves and restores those global states around training. Same config and seed
on one machine give the same policy.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import math
import random
import shutil
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ippbench.errors import IppbenchError, unknown_name_error
from ippbench.gym_env import IPPEnv
from ippbench.missions.sampler import MissionSampler
from ippbench.threads import one_blas_thread

log = logging.getLogger(__name__)

#: planner -> (formulation, [(mission config, protocol config)], feature types)
TRAINING_DISTRIBUTIONS: dict[str, tuple[str, list[tuple[str, str]], list[str]]] = {
    "rl_ours": ("ours", [("continuous", "varying"), ("discrete", "varying")],
                ["continuous", "discrete"]),
    "rl_base_c": ("prev", [("continuous", "static")], ["continuous"]),
    "rl_base_d": ("prev", [("discrete", "static")], ["discrete"]),
}
#: Offset of the held-out evaluation root seed.
EVAL_SEED_OFFSET = 10_000


@dataclass
class TrainConfig:
    """Every knob of a training run (also the schema of ``conf/train/train.yaml``)."""

    planner: str = "rl_ours"  # rl_ours | rl_base_c | rl_base_d: fixes formulation + missions
    total_timesteps: int = 200_000  # env steps in total (a resumed run counts earlier ones)
    n_envs: int = 8  # parallel envs in one DummyVecEnv (SubprocVecEnv is slower on 2 cores)
    n_steps: int = 128  # rollout length per env and PPO iteration
    batch_size: int = 256  # minibatch size of the PPO update
    n_epochs: int = 4  # passes over each rollout
    learning_rate: float = 3e-4  # Adam step size (constant)
    gamma: float = 0.99  # discount per replanning step
    gae_lambda: float = 0.95  # GAE λ
    ent_coef: float = 0.01  # entropy bonus
    clip_range: float = 0.2  # PPO ratio clip
    vf_coef: float = 0.5  # value-loss weight
    max_grad_norm: float = 0.5  # gradient clipping
    obs_size: int = 16  # observation grid side (the 32×32 map is average-pooled to it)
    pose_channel: bool = True  # add a one-hot UAV-position channel to the grid
    reward_scale: float | None = None  # None: 10 / n_cells (ippbench.gym_env)
    discrete_reward_weight: float | None = None  # extra factor on discrete missions' rewards;
    # None: 8 (the measured continuous/discrete return ratio) where the training missions mix
    # both feature types (rl_ours), else 1 (a constant factor on one feature type only
    # rescales the value head)
    cnn_channels: list[int] = field(default_factory=lambda: [16, 32, 32])  # IMPALA stacks
    cnn_features: int = 256  # linear layer after the CNN
    vector_features: int = 64  # linear layer over the state vector
    head_units: list[int] = field(default_factory=lambda: [64])  # policy / value MLP heads
    # MLP head activation: relu | tanh. The IMPALA features are non-negative with a large
    # common offset, so tanh heads start saturated; the shipped rl_ours nevertheless uses
    # tanh (its recipe says so), the baselines relu
    activation: str = "relu"
    beta: float = 1.0  # prev-C confidence factor (formulation prev only)
    undecided_margin: float = 0.05  # prev-D undecided band (formulation prev only)
    normalise: str = "step"  # ours: eq. 6 as printed (step) or prior-normalised (prior)
    seed: int = 0  # training root seed (missions, env streams, torch); eval uses 10_000 + seed
    out_dir: str = "results/train"  # logs, eval.csv, resume.zip
    export_dir: str | None = None  # where <planner>.pt/.sha256/.yaml go; None: out_dir
    eval_every_steps: int = 20_000  # evaluate + checkpoint this often (env steps)
    resume_every_steps: int = 5_000  # also save resume.zip this often between evaluations
    # (env steps; 0: at evaluations only), so a killed run loses at most this much
    n_eval_missions: int = 8  # held-out missions per evaluation (alternating sources)
    keep_best: bool = False  # export the evaluation-best policy, not the last one (model
    # selection on the held-out eval missions, never on the benchmark's seeds)
    resume: bool = False  # continue from out_dir/resume.zip if it exists
    progress: bool = True  # tqdm progress bar on stderr
    torch_threads: int = 1  # torch intra-op threads; 2 is ~1.5x faster on an idle 2-core box
    # but ~100x slower (OpenMP spin-waits) when another process keeps both cores busy


def check_config(cfg: TrainConfig) -> None:
    """Raise :class:`IppbenchError` for a bad training config."""
    if cfg.planner not in TRAINING_DISTRIBUTIONS:
        raise unknown_name_error("trainable planner", cfg.planner, TRAINING_DISTRIBUTIONS)
    for name in ("total_timesteps", "n_envs", "n_steps", "batch_size", "n_epochs", "obs_size",
                 "eval_every_steps", "torch_threads", "cnn_features", "vector_features"):
        v = getattr(cfg, name)
        if int(v) != v or v < 1:
            raise IppbenchError(f"train.{name} must be an integer >= 1, got {v!r}")
    if cfg.n_eval_missions < 0:
        raise IppbenchError(f"train.n_eval_missions must be >= 0, got {cfg.n_eval_missions!r}")
    if int(cfg.resume_every_steps) != cfg.resume_every_steps or cfg.resume_every_steps < 0:
        raise IppbenchError(f"train.resume_every_steps must be an integer >= 0, got "
                            f"{cfg.resume_every_steps!r}")
    if cfg.keep_best and cfg.n_eval_missions == 0:
        raise IppbenchError("train.keep_best needs evaluations to select by: set "
                            "train.n_eval_missions >= 1 (got 0)")
    if cfg.batch_size > cfg.n_envs * cfg.n_steps:
        raise IppbenchError(f"train.batch_size ({cfg.batch_size}) must be <= n_envs * n_steps "
                            f"({cfg.n_envs * cfg.n_steps})")
    for name, lo, hi in (("gamma", 0, 1), ("gae_lambda", 0, 1), ("clip_range", 0, 1)):
        v = getattr(cfg, name)
        if not lo < v <= hi:
            raise IppbenchError(f"train.{name} must be in ({lo}, {hi}], got {v!r}")
    w = cfg.discrete_reward_weight
    if w is not None and not (math.isfinite(w) and w > 0):
        raise IppbenchError(f"train.discrete_reward_weight must be a finite number > 0 or "
                            f"null, got {w!r}")
    if cfg.learning_rate <= 0:
        raise IppbenchError(f"train.learning_rate must be > 0, got {cfg.learning_rate!r}")
    if not cfg.cnn_channels or any(int(c) < 1 for c in cfg.cnn_channels):
        raise IppbenchError(f"train.cnn_channels must be positive integers, "
                            f"got {cfg.cnn_channels!r}")
    if int(cfg.seed) < 0:
        raise IppbenchError(f"train.seed must be >= 0, got {cfg.seed!r}")


#: Options deleted from :class:`TrainConfig` (experiments that lost), with the value that is
#: today's behaviour. Records of older trainings still carry them (the shipped policies'
#: ``<planner>.yaml``); :func:`config_from_record` accepts a record only where they hold it.
RETIRED_OPTIONS: dict[str, Any] = {"egocentric": False, "reward_objective": "step",
                                   "warmstart_steps": 0, "warmstart_teacher": "greedy",
                                   "warmstart_epochs": 10}


def config_from_record(record: dict[str, Any]) -> TrainConfig:
    """The :class:`TrainConfig` of a recorded training (``train_config`` of a
    ``<planner>.yaml`` or ``train_config.yaml``).

    Raises:
        IppbenchError: If the record used a retired option with another value than today's
            behaviour (this version cannot reproduce that training) or has unknown keys.
    """
    retired = {k: v for k, v in record.items() if k in RETIRED_OPTIONS}
    changed = {k: v for k, v in retired.items() if v != RETIRED_OPTIONS[k]}
    if changed:
        raise IppbenchError(f"the training was recorded with retired options {changed} "
                            f"(this version supports only {RETIRED_OPTIONS}); use the "
                            "ippbench version that trained it")
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = sorted(set(record) - known - set(RETIRED_OPTIONS))
    if unknown:
        raise IppbenchError(f"unknown training settings {unknown} in the record")
    return TrainConfig(**{k: v for k, v in record.items() if k in known})


def config_dict(cfg: TrainConfig) -> dict[str, Any]:
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


def formulation_params(cfg: TrainConfig) -> dict[str, Any]:
    form = TRAINING_DISTRIBUTIONS[cfg.planner][0]
    if form == "ours":
        return {"normalise": cfg.normalise}
    return {"beta": cfg.beta, "undecided_margin": cfg.undecided_margin}


#: Default discrete reward weight of mixed-feature training (see TrainConfig).
MIXED_DISCRETE_WEIGHT = 8.0


def discrete_reward_weight(cfg: TrainConfig) -> float:
    """The reward factor of discrete missions for ``cfg`` (resolves ``None``)."""
    if cfg.discrete_reward_weight is not None:
        return float(cfg.discrete_reward_weight)
    return MIXED_DISCRETE_WEIGHT if len(TRAINING_DISTRIBUTIONS[cfg.planner][2]) > 1 else 1.0


def training_sampler(planner: str, root_seed: int) -> MissionSampler:
    """The paper's training (or, with another root seed, evaluation) missions of ``planner``."""
    if planner not in TRAINING_DISTRIBUTIONS:
        raise unknown_name_error("trainable planner", planner, TRAINING_DISTRIBUTIONS)
    return MissionSampler.from_names(TRAINING_DISTRIBUTIONS[planner][1], root_seed)


def make_env(cfg: TrainConfig, sampler: MissionSampler | None = None) -> IPPEnv:
    """One training env of ``cfg.planner``."""
    form = TRAINING_DISTRIBUTIONS[cfg.planner][0]
    return IPPEnv(sampler or training_sampler(cfg.planner, cfg.seed), form,
                  obs_size=cfg.obs_size, pose_channel=cfg.pose_channel,
                  reward_scale=cfg.reward_scale,
                  feature_weights={"discrete": discrete_reward_weight(cfg)},
                  formulation_params=formulation_params(cfg))


def make_vec_env(cfg: TrainConfig, n_envs: int | None = None):
    """``n_envs`` (default ``cfg.n_envs``) training envs in an SB3 ``DummyVecEnv``, each
    wrapped in SB3's ``Monitor`` so that episode returns are logged (``rollout/ep_rew_mean``).
    """
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    sampler = training_sampler(cfg.planner, cfg.seed)
    return DummyVecEnv([lambda: Monitor(make_env(cfg, sampler))] * int(n_envs or cfg.n_envs))


@contextmanager
def preserved_global_rng():
    """Restore Python's, numpy's and torch's global RNG states on exit (SB3 reseeds them)."""
    import torch

    py, npy, th = random.getstate(), np.random.get_state(), torch.get_rng_state()  # noqa: NPY002
    try:
        yield
    finally:
        random.setstate(py)
        np.random.set_state(npy)  # noqa: NPY002
        torch.set_rng_state(th)


def export_policy(model, cfg: TrainConfig, path: Path, training: dict[str, Any]) -> Path:
    """Write the actor of ``model`` as an ``ippbench-policy-v1`` checkpoint."""
    from ippbench.planners.ppo.checkpoint import save_checkpoint
    from ippbench.planners.ppo.network import actor_state_dict, network_config

    sig = model.get_env().get_attr("signature", indices=[0])[0]
    net = network_config(len(sig["channels"]), int(sig["obs_size"]), sig["vector_dim"],
                         sig["n_actions"], cfg.cnn_channels, cfg.cnn_features,
                         cfg.vector_features, cfg.head_units, cfg.activation)
    return save_checkpoint(path, planner=cfg.planner,
                           feature_types=TRAINING_DISTRIBUTIONS[cfg.planner][2],
                           observation_signature=sig, network=net,
                           state_dict=actor_state_dict(model.policy), train_config=config_dict(cfg),
                           training=training)


def evaluate(checkpoint: Path, cfg: TrainConfig) -> dict[str, float]:
    """Mean information integral of the policy in ``checkpoint`` on held-out missions.

    Mission ``i`` is mission ``i // n_sources`` of source ``i % n_sources`` under root seed
    ``10_000 + seed``; each runs with the mission's own belief via ``run_episode``. A
    mission whose true area of interest is empty has no II (NaN; a Varying ``f_th`` near
    the top of its range can do that) and is left out of the means, as the results'
    summaries leave it out; ``n_unscored`` counts such missions.
    """
    from ippbench.episode import run_episode
    from ippbench.formulations import make_formulation
    from ippbench.registry import registry
    from ippbench.seeding import mission_seed

    root = EVAL_SEED_OFFSET + int(cfg.seed)
    sampler = training_sampler(cfg.planner, root)
    form = TRAINING_DISTRIBUTIONS[cfg.planner][0]
    planner = registry.make(cfg.planner, checkpoint=str(checkpoint))
    per: dict[str, list[float]] = {}
    for i in range(cfg.n_eval_missions):
        mission = sampler(i)
        spec = mission.spec
        key = (root, spec.protocol, spec.feature, spec.mission_index)
        res = run_episode(mission, planner, make_formulation(form, spec,
                                                             **formulation_params(cfg)),
                          mission_seed(*key, "sensor"), mission_seed(*key, "planner"))
        per.setdefault(spec.feature, []).append(float(res.summary["ii"]))
    def mean(values: list[float]) -> float:
        scored = [v for v in values if math.isfinite(v)]
        return float(np.mean(scored)) if scored else float("nan")

    out = {"ii": mean([v for vs in per.values() for v in vs])}
    out.update({f"ii_{f}": mean(v) for f, v in per.items()})
    out["n_unscored"] = sum(not math.isfinite(v) for vs in per.values() for v in vs)
    return out


def _callbacks(cfg: TrainConfig, out_dir: Path, ckpt: Path, state: dict[str, Any]):
    """Evaluation/checkpoint callback and the tqdm progress callback."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    class EvalCheckpoint(BaseCallback):
        """At the end of a rollout past the next multiple of ``eval_every_steps``: export,
        evaluate, log, save ``resume.zip``; past ``resume_every_steps`` since the last
        save: save ``resume.zip``."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = None
            self.next_resume = None

        def _on_training_start(self) -> None:
            n = self.model.num_timesteps
            self.next_eval = (n // cfg.eval_every_steps + 1) * cfg.eval_every_steps
            self.next_resume = n + cfg.resume_every_steps

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            n = self.model.num_timesteps
            if n >= self.next_eval:
                checkpoint_now(self.model, self.logger)
                self.next_eval = (n // cfg.eval_every_steps + 1) * cfg.eval_every_steps
                self.next_resume = n + cfg.resume_every_steps
            elif cfg.resume_every_steps and n >= self.next_resume:
                # between evaluations: the policy, optimiser and step count only; the
                # evaluation record a resume reads is the last evaluation's, as before
                save_resume_file(self.model, out_dir / "resume.zip")
                self.next_resume = n + cfg.resume_every_steps

    def checkpoint_now(model, logger=None) -> dict[str, float]:
        n = int(model.num_timesteps)
        elapsed = state["wall_s_before"] + time.perf_counter() - state["t0"]
        training = {"num_timesteps": n, "wall_time_s": elapsed, "eval": state["evals"]}
        export_policy(model, cfg, ckpt, training)
        res = evaluate(ckpt, cfg) if cfg.n_eval_missions else {}
        torch.set_num_threads(cfg.torch_threads)  # the planner pinned one thread
        row = {"num_timesteps": n, "wall_time_s": round(elapsed, 3), **res}
        state["evals"].append(row)
        training["eval"] = state["evals"]
        export_policy(model, cfg, ckpt, training)  # again, now with this evaluation
        save_resume_file(model, out_dir / "resume.zip")
        write_eval_row(out_dir / "eval.csv", row)
        ii = res.get("ii", float("nan"))
        if cfg.keep_best and math.isfinite(ii) and (state.get("best") is None
                                                    or ii > state["best"]["ii"]):
            state["best"] = row
            copy_checkpoint(ckpt, out_dir / "best" / ckpt.name)
        write_run_yaml(ckpt, cfg, training)
        if logger is not None:
            for k, v in res.items():
                logger.record(f"eval/{k}", v)
        if cfg.progress:
            msg = ", ".join(f"{k} {v:.3f}" for k, v in res.items())
            log.info("[%s] step %d: eval %s", cfg.planner, n, msg)
        return res

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            from tqdm import tqdm

            self.bar = tqdm(total=cfg.total_timesteps, initial=self.model.num_timesteps,
                            unit="step", desc=f"train {cfg.planner}", file=sys.stderr,
                            smoothing=0.05)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    cbs = [EvalCheckpoint()]
    if cfg.progress:
        cbs.append(Progress())
    return cbs, checkpoint_now


def copy_checkpoint(src: Path, dst: Path) -> None:
    """Copy a checkpoint and its ``.sha256`` sidecar (each file atomically, sidecar last)."""
    from ippbench.planners.ppo.checkpoint import sidecar

    dst.parent.mkdir(parents=True, exist_ok=True)
    for a, b in ((src, dst), (sidecar(src), sidecar(dst))):
        tmp = b.with_name(b.name + ".tmp")
        shutil.copyfile(a, tmp)
        tmp.replace(b)


def write_eval_row(path: Path, row: dict[str, Any]) -> None:
    new = not path.is_file()
    fields = ["num_timesteps", "wall_time_s", "ii", "ii_continuous", "ii_discrete",
              "n_unscored"]
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerow(row)


def write_run_yaml(ckpt: Path, cfg: TrainConfig, training: dict[str, Any]) -> Path:
    """``<planner>.yaml`` beside the checkpoint: resolved config, seed and training record."""
    from omegaconf import OmegaConf

    from ippbench.provenance import code_version

    n = max(int(training.get("num_timesteps", 0)), 1)
    wall = float(training.get("wall_time_s", 0.0))
    doc = {"planner": cfg.planner, "seed": int(cfg.seed), "checkpoint": ckpt.name,
           "train_config": config_dict(cfg),
           "training": {**training, "steps_per_s": round(n / wall, 1) if wall else None},
           "code_version": code_version()}
    path = ckpt.with_suffix(".yaml")
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(OmegaConf.to_yaml(OmegaConf.create(json.loads(json.dumps(doc)))))
    tmp.replace(path)
    if training.get("eval"):
        from ippbench.planners.ppo.curves import plot_training_curve

        plot_training_curve(path)  # <planner>.png: held-out II against env steps
    return path


#: Settings a resumed training may change: how long it runs, how it reports, where its
#: folder is. Any other change would train the rest of the run with other settings than
#: its record shows, so :func:`check_resume` refuses it.
RESUMABLE_KEYS = ("total_timesteps", "resume", "progress", "torch_threads", "out_dir")
#: The training's settings, written into ``out_dir`` when it starts.
RECORD_NAME = "train_config.yaml"


def check_resume(cfg: TrainConfig, out_dir: Path, ckpt: Path) -> None:
    """Refuse to mix two trainings in one ``out_dir``.

    ``resume=true`` continues only with the settings recorded when the training started
    (``out_dir/train_config.yaml``; for runs older than that record, the config in the
    exported ``<planner>.yaml``), except :data:`RESUMABLE_KEYS`. A fresh training
    (``resume=false``) refuses an ``out_dir`` that holds another training's ``resume.zip``.

    Raises:
        IppbenchError: Naming the changed settings, or the folder in use, and what to do.
    """
    from omegaconf import OmegaConf

    resume_file = out_dir / "resume.zip"
    if not resume_file.is_file():
        return
    if not cfg.resume:
        raise IppbenchError(
            f"out_dir {str(out_dir)!r} holds another training (resume.zip): continue it with "
            "resume=true, or choose another out_dir (or hydra.run.dir), or remove the folder "
            "to start again")
    record = out_dir / RECORD_NAME
    try:
        if record.is_file():
            old = OmegaConf.to_container(OmegaConf.load(record))
        else:
            doc = OmegaConf.to_container(OmegaConf.load(ckpt.with_suffix(".yaml")))
            old = doc["train_config"]
    except Exception as exc:  # a missing or damaged record: nothing to check against
        raise IppbenchError(
            f"cannot resume the training in {str(out_dir)!r}: neither {RECORD_NAME} nor "
            f"{ckpt.with_suffix('.yaml').name} records its settings ({type(exc).__name__}); "
            "start it again in another out_dir") from None
    new = config_dict(cfg)
    changed = [f"{k}: {old.get(k)!r} -> {new[k]!r}" for k in new
               if k not in RESUMABLE_KEYS and old.get(k, new[k]) != new[k]]
    if changed:
        raise IppbenchError(
            f"cannot resume the training in {str(out_dir)!r} with changed settings "
            f"({'; '.join(changed)}): the rest of the run would train with other settings "
            "than its record shows; resume with the recorded values, or train afresh in "
            "another out_dir")


def save_resume_file(model, path: Path) -> None:
    """Save the SB3 model (policy, optimiser, step count) atomically: a run killed while
    saving keeps its previous ``resume.zip``."""
    import io

    from ippbench.atomic import atomic_write_bytes

    buf = io.BytesIO()
    model.save(buf)
    atomic_write_bytes(path, buf.getvalue())


def train(cfg: TrainConfig) -> Path:
    """Train ``cfg.planner`` and return the path of its exported checkpoint."""
    import torch
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
    from stable_baselines3.common.logger import configure

    from ippbench.planners.ppo.network import ACTIVATIONS, IPPFeaturesExtractor

    check_config(cfg)
    out_dir = Path(cfg.out_dir).expanduser()
    out_dir.mkdir(parents=True, exist_ok=True)
    ckpt = Path(cfg.export_dir or out_dir).expanduser() / f"{cfg.planner}.pt"
    resume_file = out_dir / "resume.zip"
    check_resume(cfg, out_dir, ckpt)
    if not (cfg.resume and resume_file.is_file()):
        from ippbench.atomic import atomic_write_bytes

        atomic_write_bytes(out_dir / RECORD_NAME, yaml.safe_dump(
            config_dict(cfg), sort_keys=False).encode())
    threads = torch.get_num_threads()
    deterministic = torch.are_deterministic_algorithms_enabled()
    with preserved_global_rng(), one_blas_thread():
        torch.set_num_threads(int(cfg.torch_threads))
        torch.use_deterministic_algorithms(True)
        torch.manual_seed(int(cfg.seed))
        try:
            vec = make_vec_env(cfg)
            state: dict[str, Any] = {"evals": [], "wall_s_before": 0.0}
            if cfg.resume and resume_file.is_file():
                try:
                    model = MaskablePPO.load(resume_file, env=vec, device="cpu")
                except Exception as exc:  # zipfile, torch and pickle errors of a bad file
                    raise IppbenchError(
                        f"cannot resume from {str(resume_file)!r}: it is damaged or not a "
                        f"training save ({type(exc).__name__}: {exc}); restore it, or delete "
                        "it to train from scratch") from None
                model.set_random_seed(int(cfg.seed) + int(model.num_timesteps))
                prev = read_run_record(ckpt)
                state["evals"] = prev.get("eval", [])
                state["wall_s_before"] = float(prev.get("wall_time_s", 0.0))
                state["best"] = best_so_far(out_dir / "best" / ckpt.name)
                log_dir = out_dir / f"resumed-{model.num_timesteps}"
            else:
                shutil.rmtree(out_dir / "best", ignore_errors=True)  # never a stale best
                model = MaskablePPO(
                    MaskableActorCriticPolicy, vec, learning_rate=cfg.learning_rate,
                    n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
                    gamma=cfg.gamma, gae_lambda=cfg.gae_lambda, clip_range=cfg.clip_range,
                    ent_coef=cfg.ent_coef, vf_coef=cfg.vf_coef, max_grad_norm=cfg.max_grad_norm,
                    seed=int(cfg.seed), device="cpu", verbose=0,
                    policy_kwargs={"features_extractor_class": IPPFeaturesExtractor,
                                   "features_extractor_kwargs": {
                                       "cnn_channels": list(cfg.cnn_channels),
                                       "cnn_features": cfg.cnn_features,
                                       "vector_features": cfg.vector_features},
                                   "net_arch": {"pi": list(cfg.head_units),
                                                "vf": list(cfg.head_units)},
                                   "activation_fn": ACTIVATIONS[cfg.activation]})
                log_dir = out_dir
            formats = ["csv"]
            import importlib.util

            if importlib.util.find_spec("tensorboard") is not None:
                formats.append("tensorboard")
            model.set_logger(configure(str(log_dir), formats))
            callbacks, checkpoint_now = _callbacks(cfg, out_dir, ckpt, state)
            remaining = int(cfg.total_timesteps) - int(model.num_timesteps)
            state["t0"] = time.perf_counter()
            if remaining > 0:
                model.learn(total_timesteps=remaining, callback=callbacks,
                            reset_num_timesteps=not (cfg.resume and resume_file.is_file()
                                                     and model.num_timesteps > 0))
            last = state["evals"][-1]["num_timesteps"] if state["evals"] else -1
            if last != model.num_timesteps:
                checkpoint_now(model)
            if cfg.keep_best:
                select_best(ckpt, out_dir, cfg, state)
            vec.close()
        finally:
            torch.set_num_threads(threads)
            torch.use_deterministic_algorithms(deterministic)
    return ckpt


def best_so_far(best: Path) -> dict[str, Any] | None:
    """The evaluation row of the policy saved in ``best`` (None if there is none): the last
    row of the training record it was exported with."""
    if not best.is_file():
        return None
    from ippbench.planners.ppo.checkpoint import load_checkpoint

    evals = (load_checkpoint(best).get("training") or {}).get("eval") or []
    return evals[-1] if evals and math.isfinite(evals[-1].get("ii", float("nan"))) else None


def select_best(ckpt: Path, out_dir: Path, cfg: TrainConfig, state: dict[str, Any]) -> None:
    """Replace the exported policy by the evaluation-best one and record which it is
    (``training.num_timesteps`` stays the length of the run, ``selected`` names the policy)."""
    best, chosen, evals = out_dir / "best" / ckpt.name, state.get("best"), state["evals"]
    if chosen is None or not best.is_file() or not evals:
        return
    copy_checkpoint(best, ckpt)
    last = evals[-1]
    write_run_yaml(ckpt, cfg, {"num_timesteps": last["num_timesteps"],
                               "wall_time_s": last["wall_time_s"], "eval": evals,
                               "selected": {"num_timesteps": chosen["num_timesteps"],
                                            "ii": chosen["ii"],
                                            "rule": "highest held-out eval II"}})


def read_run_record(ckpt: Path) -> dict[str, Any]:
    """The ``training`` record of ``<planner>.yaml`` beside ``ckpt`` (empty if none)."""
    path = ckpt.with_suffix(".yaml")
    if not path.is_file():
        return {}
    from omegaconf import OmegaConf

    doc = OmegaConf.to_container(OmegaConf.load(path))
    return dict(doc.get("training", {}) or {})
