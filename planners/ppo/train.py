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
with (``out_dir/train_config.yaml``; :func:`~ippbench.planners.ppo.records.check_resume`
refuses changed ones, and a fresh training refuses a folder holding another one's
``resume.zip``); the env streams are then
re-seeded with ``seed + num_timesteps``, so a resumed run is reproducible but not identical
to an uninterrupted one. ``resume.zip`` is SB3's own format, which SB3 loads with pickle:
resume only from files you made.

:func:`train` reads in four steps: settings and folders; envs and model; the SB3 callbacks
(:mod:`ippbench.planners.ppo.callbacks`: held-out evaluation with keep-best as its
``callback_on_new_best``, resume saves, progress bar); learning, the final evaluation and the
choice of the exported policy. The files it writes are :mod:`ippbench.planners.ppo.records`'.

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

import logging
import math
import random
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ippbench.atomic import atomic_write_bytes
from ippbench.errors import IppbenchError
from ippbench.gym_env import IPPEnv
from ippbench.missions.sampler import MissionSampler
from ippbench.planners.ppo.records import (
    RECORD_NAME,
    best_so_far,
    check_resume,
    copy_checkpoint,
    read_run_record,
    save_resume_file,
    select_best,
    write_eval_row,
    write_run_yaml,
)

# The settings live in ippbench.planners.ppo.settings (below the imitation stage, which
# uses them too); they are imported here for this module and for the callers that know
# them as ippbench.planners.ppo.train's.
from ippbench.planners.ppo.settings import (  # noqa: F401 - re-exported
    EVAL_SEED_OFFSET,
    MIXED_DISCRETE_WEIGHT,
    RESIDUAL_PLANNERS,
    RETIRED_OPTIONS,
    TEACHERS,
    TRAINING_DISTRIBUTIONS,
    TrainConfig,
    check_config,
    config_dict,
    config_from_record,
    discrete_reward_weight,
    network_of,
    training_formulation,
    training_sampler,
)
from ippbench.threads import one_blas_thread

log = logging.getLogger(__name__)

def make_env(cfg: TrainConfig, sampler: MissionSampler | None = None) -> IPPEnv:
    """One training env of ``cfg.planner``."""
    form = TRAINING_DISTRIBUTIONS[cfg.planner][0]
    return IPPEnv(sampler or training_sampler(cfg.planner, cfg.seed), form,
                  obs_size=cfg.obs_size, pose_channel=cfg.pose_channel,
                  teacher_scores=cfg.teacher_scores, reward_scale=cfg.reward_scale,
                  feature_weights={"discrete": discrete_reward_weight(cfg)},
                  formulation_params=training_formulation(cfg))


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
    from ippbench.planners.ppo.network import actor_state_dict

    sig = model.get_env().get_attr("signature", indices=[0])[0]
    return save_checkpoint(path, planner=cfg.planner,
                           feature_types=TRAINING_DISTRIBUTIONS[cfg.planner][2],
                           observation_signature=sig, network=network_of(cfg, sig),
                           state_dict=actor_state_dict(model.policy), train_config=config_dict(cfg),
                           training=training)


def evaluate(checkpoint: Path, cfg: TrainConfig) -> dict[str, float]:
    """Mean information integral of the policy in ``checkpoint`` on held-out missions
    (:func:`held_out_ii`)."""
    from ippbench.registry import registry

    return held_out_ii(registry.make(cfg.planner, checkpoint=str(checkpoint)), cfg)


def held_out_ii(planner, cfg: TrainConfig) -> dict[str, float]:
    """Mean information integral of ``planner`` on the held-out missions of ``cfg``
    (a learned policy's, or a teacher's for comparison).

    Mission ``i`` is mission ``i // n_sources`` of source ``i % n_sources`` under root seed
    ``10_000 + seed``; each runs with the mission's own belief via ``run_episode``. A
    mission whose true area of interest is empty has no II (NaN; a Varying ``f_th`` near
    the top of its range can do that) and is left out of the means, as the results'
    summaries leave it out; ``n_unscored`` counts such missions.
    """
    from ippbench.episode import run_episode
    from ippbench.formulations import make_formulation
    from ippbench.seeding import mission_seed

    root = EVAL_SEED_OFFSET + int(cfg.seed)
    sampler = training_sampler(cfg.planner, root)
    form = TRAINING_DISTRIBUTIONS[cfg.planner][0]
    per: dict[str, list[float]] = {}
    for i in range(cfg.n_eval_missions):
        mission = sampler(i)
        spec = mission.spec
        key = (root, spec.protocol, spec.feature, spec.mission_index)
        res = run_episode(mission, planner, make_formulation(form, spec,
                                                             **training_formulation(cfg)),
                          mission_seed(*key, "sensor"), mission_seed(*key, "planner"))
        per.setdefault(spec.feature, []).append(float(res.summary["ii"]))
    def mean(values: list[float]) -> float:
        scored = [v for v in values if math.isfinite(v)]
        return float(np.mean(scored)) if scored else float("nan")

    out = {"ii": mean([v for vs in per.values() for v in vs])}
    out.update({f"ii_{f}": mean(v) for f, v in per.items()})
    out["n_unscored"] = sum(not math.isfinite(v) for vs in per.values() for v in vs)
    return out


def new_model(cfg: TrainConfig, env):
    """A fresh ``MaskablePPO`` with the IMPALA-CNN policy of ``cfg``."""
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

    from ippbench.planners.ppo.network import (
        ACTIVATIONS,
        IPPFeaturesExtractor,
        TeacherResidualPolicy,
    )

    policy = TeacherResidualPolicy if cfg.teacher_scores else MaskableActorCriticPolicy
    return MaskablePPO(
        policy, env, learning_rate=cfg.learning_rate,
        n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
        gamma=cfg.gamma, gae_lambda=cfg.gae_lambda, clip_range=cfg.clip_range,
        ent_coef=cfg.ent_coef, vf_coef=cfg.vf_coef, max_grad_norm=cfg.max_grad_norm,
        seed=int(cfg.seed), device="cpu", verbose=0,
        policy_kwargs={"features_extractor_class": IPPFeaturesExtractor,
                       "features_extractor_kwargs": {"cnn_channels": list(cfg.cnn_channels),
                                                     "cnn_features": cfg.cnn_features,
                                                     "vector_features": cfg.vector_features},
                       "net_arch": {"pi": list(cfg.head_units), "vf": list(cfg.head_units)},
                       "activation_fn": ACTIVATIONS[cfg.activation]})


def resumed_model(cfg: TrainConfig, env, resume_file: Path):
    """The ``MaskablePPO`` saved in ``resume_file``, re-seeded with ``seed + num_timesteps``."""
    from sb3_contrib import MaskablePPO

    try:
        model = MaskablePPO.load(resume_file, env=env, device="cpu")
    except Exception as exc:  # zipfile, torch and pickle errors of a bad file
        raise IppbenchError(
            f"cannot resume from {str(resume_file)!r}: it is damaged or not a training save "
            f"({type(exc).__name__}: {exc}); restore it, or delete it to train from "
            "scratch") from None
    model.set_random_seed(int(cfg.seed) + int(model.num_timesteps))
    return model


@contextmanager
def reproducible_torch(cfg: TrainConfig):
    """Deterministic torch with ``cfg.seed`` and ``cfg.torch_threads``, one BLAS thread, and
    the global RNGs SB3 reseeds restored on exit."""
    import torch

    threads = torch.get_num_threads()
    deterministic = torch.are_deterministic_algorithms_enabled()
    with preserved_global_rng(), one_blas_thread():
        torch.set_num_threads(int(cfg.torch_threads))
        torch.use_deterministic_algorithms(True)
        torch.manual_seed(int(cfg.seed))
        try:
            yield
        finally:
            torch.set_num_threads(threads)
            torch.use_deterministic_algorithms(deterministic)


def sb3_logger(log_dir: Path):
    """SB3's logger writing ``progress.csv`` (and TensorBoard events when installed)."""
    import importlib.util

    from stable_baselines3.common.logger import configure

    formats = ["csv"]
    if importlib.util.find_spec("tensorboard") is not None:
        formats.append("tensorboard")
    return configure(str(log_dir), formats)


def imitation_stage(cfg: TrainConfig, out_dir: Path, model, record, resuming: bool,
                    best_file: Path, evaluate_path, on_row) -> tuple[int, Path | None]:
    """Run (or, on resume, find) the DAgger stage and start ``model``'s actor from its best
    policy; returns the env steps it flew (its rows), for the PPO rows' ``env_steps``, and
    that policy's file (None when PPO resumes).

    A fresh training clears ``out_dir/imitation``; ``resume=true`` before PPO started
    continues the DAgger iterations from their files. The imitation-best policy becomes the
    keep-best candidate PPO has to beat (``best_file``), so the selection is over both
    stages on the same held-out missions.
    """
    from ippbench.planners.ppo.checkpoint import load_checkpoint
    from ippbench.planners.ppo.imitation import imitate
    from ippbench.planners.ppo.network import load_actor_state
    from ippbench.planners.ppo.records import copy_checkpoint

    folder = out_dir / "imitation"
    if resuming:  # PPO had started: the imitation rows are in the record already
        rows = [r for r in record.evals if r.get("stage") == "imitation"]
        return (int(rows[-1]["rows"]) if rows else 0), None
    if not cfg.resume:
        shutil.rmtree(folder, ignore_errors=True)
    sig = model.get_env().get_attr("signature", indices=[0])[0]
    policy = imitate(cfg, out_dir, sig, evaluate_path, record, on_row)
    load_actor_state(model.policy, load_checkpoint(policy)["state_dict"])
    if cfg.keep_best and (folder / "best.pt").is_file():
        copy_checkpoint(folder / "best.pt", best_file)
    rows = [r for r in record.evals if r.get("stage") == "imitation"]
    return (int(rows[-1]["rows"]) if rows else 0), policy


def train(cfg: TrainConfig) -> Path:
    """Train ``cfg.planner`` and return the path of its exported checkpoint."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList

    from ippbench.planners.ppo.callbacks import (
        HeldOutEvaluation,
        ProgressBar,
        ResumeSaves,
        SaveBestPolicy,
        TrainingRecord,
        ValueWarmup,
    )

    # 1. settings, folders, and what an earlier training left there
    check_config(cfg)
    config = config_dict(cfg)
    out_dir = Path(cfg.out_dir).expanduser()
    out_dir.mkdir(parents=True, exist_ok=True)
    ckpt = Path(cfg.export_dir or out_dir).expanduser() / f"{cfg.planner}.pt"
    resume_file, best_file = out_dir / "resume.zip", out_dir / "best" / f"{cfg.planner}.pt"
    check_resume(config, out_dir, ckpt)
    resuming = cfg.resume and resume_file.is_file()
    if not resuming:
        atomic_write_bytes(out_dir / RECORD_NAME, yaml.safe_dump(config, sort_keys=False).encode())
        shutil.rmtree(out_dir / "best", ignore_errors=True)  # never a stale best

    with reproducible_torch(cfg):
        # 2. envs and model
        env = make_vec_env(cfg)
        if resuming:
            model = resumed_model(cfg, env, resume_file)
            prev = read_run_record(ckpt)
            record = TrainingRecord(evals=prev.get("eval", []),
                                    wall_s_before=float(prev.get("wall_time_s", 0.0)),
                                    best=best_so_far(best_file))
            model.set_logger(sb3_logger(out_dir / f"resumed-{model.num_timesteps}"))
        else:
            model = new_model(cfg, env)
            record = TrainingRecord()
            model.set_logger(sb3_logger(out_dir))

        # 2b. imitation stage (DAgger), whose policy PPO starts from; skipped when PPO
        # resumes (it ran before the first resume save)
        imitation_steps, imitation_policy = 0, None
        if cfg.imitation_teacher is not None:
            def imitation_row(row: dict[str, Any]) -> None:
                write_eval_row(out_dir / "eval.csv", row)
                write_run_yaml(ckpt, config, record.training(0))

            imitation_steps, imitation_policy = imitation_stage(
                cfg, out_dir, model, record, resuming, best_file,
                (lambda path: evaluate(path, cfg)) if cfg.n_eval_missions else None,
                imitation_row)
            torch.set_num_threads(cfg.torch_threads)  # evaluation pinned one thread

        # 3. callbacks: held-out evaluation (+ keep-best), resume saves, progress bar
        resume_saves = ResumeSaves(cfg.resume_every_steps,
                                   lambda m: save_resume_file(m, resume_file))

        def held_out_ii() -> dict[str, float]:
            scores = evaluate(ckpt, cfg)
            torch.set_num_threads(cfg.torch_threads)  # the RL planner pinned one thread
            return scores

        def after_eval(m, row: dict[str, Any]) -> None:
            resume_saves.save_now(m)
            write_eval_row(out_dir / "eval.csv", row)
            write_run_yaml(ckpt, config, record.training(m.num_timesteps))

        evaluation = HeldOutEvaluation(
            cfg.eval_every_steps, record,
            export=lambda m, training: export_policy(m, cfg, ckpt, training),
            evaluate=held_out_ii if cfg.n_eval_missions else None, after_eval=after_eval,
            callback_on_new_best=SaveBestPolicy(lambda: copy_checkpoint(ckpt, best_file))
            if cfg.keep_best else None, label=cfg.planner, verbose=cfg.progress,
            env_steps_before=imitation_steps)
        callbacks = [evaluation, resume_saves]
        if cfg.value_warmup_steps:
            callbacks.insert(0, ValueWarmup(cfg.value_warmup_steps))
        if cfg.progress:
            callbacks.append(ProgressBar(cfg.total_timesteps, f"train {cfg.planner}"))

        # 4. learn, evaluate the final policy, keep the best
        remaining = int(cfg.total_timesteps) - int(model.num_timesteps)
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=CallbackList(callbacks),
                        reset_num_timesteps=not (resuming and model.num_timesteps > 0))
        last = record.evals[-1]["num_timesteps"] if record.evals else -1
        if imitation_policy is not None and int(cfg.total_timesteps) == 0:
            # imitation only: its last policy is the exported one (keep-best may swap it)
            copy_checkpoint(out_dir / "imitation" / f"policy-{cfg.imitation_iterations - 1}.pt",
                            ckpt)
            write_run_yaml(ckpt, config, record.training(0))
        elif last != model.num_timesteps:
            evaluation.init_callback(model)  # a no-op run never initialised it
            evaluation.evaluate_now()
        if cfg.keep_best:
            select_best(ckpt, out_dir, config, record)
        env.close()
    return ckpt
