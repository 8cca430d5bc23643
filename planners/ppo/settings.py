"""The settings of a training and the training distributions of the learned planners.

:class:`TrainConfig` is every knob of ``ippbench train`` (the schema of
``conf/train/train.yaml``), checked by :func:`check_config`;
:data:`TRAINING_DISTRIBUTIONS` fixes each planner's formulation and training missions.
Both training stages use them: imitation (:mod:`ippbench.planners.ppo.imitation`) and PPO
(:mod:`ippbench.planners.ppo.train`), which imports the imitation stage, so they live below
both.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from typing import Any

from ippbench.errors import IppbenchError, check_integer, unknown_name_error
from ippbench.identity import formulation_params
from ippbench.missions.sampler import MissionSampler

#: Teachers the imitation stage accepts (registered search planners).
TEACHERS = ("mcts", "greedy")

#: planner -> (formulation, [(mission config, protocol config)], feature types)
TRAINING_DISTRIBUTIONS: dict[str, tuple[str, list[tuple[str, str]], list[str]]] = {
    "rl_ours": ("ours", [("continuous", "varying"), ("discrete", "varying")],
                ["continuous", "discrete"]),
    "rl_base_c": ("prev", [("continuous", "static")], ["continuous"]),
    "rl_base_d": ("prev", [("discrete", "static")], ["discrete"]),
    "rl_ours_residual": ("ours", [("continuous", "varying"), ("discrete", "varying")],
                         ["continuous", "discrete"]),
}
#: Planners whose observation holds the teacher scores (residual policies); every other
#: learned planner is a pure policy and must be trained without them.
RESIDUAL_PLANNERS = frozenset({"rl_ours_residual"})
#: Offset of the held-out evaluation root seed.
EVAL_SEED_OFFSET = 10_000


@dataclass
class TrainConfig:
    """Every knob of a training run (also the schema of ``conf/train/train.yaml``)."""

    planner: str = "rl_ours"  # rl_ours | rl_base_c | rl_base_d | rl_ours_residual: fixes
    # the formulation and the training missions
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
    # residual policy over the greedy teacher (rl_ours_residual only, a named variant): the
    # observation gains every action's one-step score and the logits start as a multiple
    # of it (ippbench.planners.ppo.network), so PPO starts from greedy's moves
    teacher_scores: bool = False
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
    # common offset, so tanh heads start saturated; rl_ours_residual nevertheless uses tanh
    # (its recipe says so), the pure policies relu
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
    # imitation stage (DAgger of a search planner, ippbench.planners.ppo.imitation) before
    # PPO: None skips it; "mcts" / "greedy" under the planner's own formulation
    imitation_teacher: str | None = None
    imitation_iterations: int = 4  # DAgger iterations (iteration i flies the teacher w.p. 0.5^i)
    imitation_episodes: int = 100  # training missions collected per iteration
    imitation_epochs: int = 8  # passes over the aggregated rows after each iteration
    imitation_batch_size: int = 256  # minibatch of the supervised fit
    imitation_learning_rate: float = 1e-3  # Adam step size of the supervised fit
    imitation_workers: int = 2  # processes collecting episodes (the result does not depend on it)
    # PPO env steps at its start during which only the value head learns (the actor stays
    # the imitation policy until the advantages mean something); 0: none
    value_warmup_steps: int = 0


def check_config(cfg: TrainConfig) -> None:
    """Raise :class:`IppbenchError` for a bad training config."""
    if cfg.planner not in TRAINING_DISTRIBUTIONS:
        raise unknown_name_error("trainable planner", cfg.planner, TRAINING_DISTRIBUTIONS)
    for name in ("total_timesteps", "n_envs", "n_steps", "batch_size", "n_epochs", "obs_size",
                 "eval_every_steps", "torch_threads", "cnn_features", "vector_features"):
        v = getattr(cfg, name)
        # with an imitation stage, PPO may be skipped (total_timesteps = 0)
        lowest = 0 if name == "total_timesteps" and cfg.imitation_teacher is not None else 1
        check_integer(f"train.{name}", v, lowest)
    if bool(cfg.teacher_scores) != (cfg.planner in RESIDUAL_PLANNERS):
        raise IppbenchError(
            f"train.teacher_scores={cfg.teacher_scores!r} does not fit planner {cfg.planner!r}: "
            f"only {sorted(RESIDUAL_PLANNERS)} observe the teacher scores (set true for them, "
            "false for the pure policies)")
    if cfg.imitation_teacher is not None:
        if cfg.imitation_teacher not in TEACHERS:
            raise unknown_name_error("imitation teacher", cfg.imitation_teacher, TEACHERS)
        if cfg.planner in RESIDUAL_PLANNERS:
            raise IppbenchError(f"train.imitation_teacher is for pure policies; "
                                f"{cfg.planner!r} already starts as its teacher")
        for name in ("imitation_iterations", "imitation_episodes", "imitation_epochs",
                     "imitation_batch_size", "imitation_workers"):
            check_integer(f"train.{name}", getattr(cfg, name), 1)
        lr = cfg.imitation_learning_rate
        if not (math.isfinite(lr) and lr > 0):
            raise IppbenchError(f"train.imitation_learning_rate must be > 0, got {lr!r}")
    check_integer("train.value_warmup_steps", cfg.value_warmup_steps, 0)
    if cfg.n_eval_missions < 0:
        raise IppbenchError(f"train.n_eval_missions must be >= 0, got {cfg.n_eval_missions!r}")
    check_integer("train.resume_every_steps", cfg.resume_every_steps, 0)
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


def training_formulation(cfg: TrainConfig) -> dict[str, Any]:
    """The parameters of the formulation ``cfg`` trains with
    (:func:`ippbench.identity.formulation_params` of its settings)."""
    return formulation_params({"name": TRAINING_DISTRIBUTIONS[cfg.planner][0],
                               **dataclasses.asdict(cfg)})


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


def network_of(cfg: TrainConfig, signature: dict[str, Any]) -> dict[str, Any]:
    """The :func:`~ippbench.planners.ppo.network.network_config` of ``cfg``'s network for
    observation ``signature`` (with the teacher-score input where the signature has it)."""
    from ippbench.planners.ppo.network import network_config

    return network_config(len(signature["channels"]), int(signature["obs_size"]),
                          signature["vector_dim"], signature["n_actions"], cfg.cnn_channels,
                          cfg.cnn_features, cfg.vector_features, cfg.head_units, cfg.activation,
                          teacher_scores=bool(signature.get("teacher_scores")))
