"""SB3 callbacks of a training run: held-out evaluation, keep-best, resume saves, progress.

They follow stable-baselines3's own evaluation pattern (``EvalCallback`` with a
``callback_on_new_best`` child): :class:`HeldOutEvaluation` is an ``EventCallback`` whose
event is "this policy scored the best held-out II so far", and :class:`SaveBestPolicy` is
the child it triggers. SB3's ``EvalCallback`` itself does not fit: it selects by mean
episode *return*, while a policy is selected here by the paper's metric, the information
integral, on held-out training-distribution missions (:func:`evaluate`), and it evaluates in
the middle of a rollout, while here the policy is exported after the PPO update of a
rollout (the policy a ``total_timesteps`` run ends with). SB3 calls ``on_rollout_end``
*before* that update, so evaluations and resume saves happen at the start of the next
rollout (``on_rollout_start``, after the update), and once more when training ends.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback, EventCallback

log = logging.getLogger(__name__)


@dataclass
class TrainingRecord:
    """What a training has done so far, as written into ``<planner>.yaml``.

    ``evals`` holds one row per evaluation (``num_timesteps``, ``wall_time_s``, ``ii``, …);
    ``wall_s_before`` is the wall time of the invocations before a resume; ``best`` the row
    of the best evaluation so far (keep-best).
    """

    evals: list[dict[str, Any]] = field(default_factory=list)
    wall_s_before: float = 0.0
    best: dict[str, Any] | None = None
    t0: float = field(default_factory=time.perf_counter)

    def elapsed_s(self) -> float:
        """Wall time of the training in seconds, over all invocations."""
        return self.wall_s_before + time.perf_counter() - self.t0

    def training(self, num_timesteps: int) -> dict[str, Any]:
        """The ``training`` section of the run record at ``num_timesteps``."""
        return {"num_timesteps": int(num_timesteps), "wall_time_s": self.elapsed_s(),
                "eval": self.evals}


class HeldOutEvaluation(EventCallback):
    """Export the policy, evaluate it on held-out missions and record it.

    After the update of the first rollout past each multiple of ``every_steps`` env steps (and
    once more by :meth:`evaluate_now` when training ends elsewhere): export the actor to
    ``checkpoint`` (``export``), evaluate it (``evaluate``, returning ``{"ii": …, …}``),
    append the row to the :class:`TrainingRecord`, export again with the row, call
    ``after_eval(model, row)`` (``resume.zip``, ``eval.csv``, the run yaml), log the
    scores to SB3's logger (``eval/*``) and, when the II is the best so far, trigger
    ``callback_on_new_best``.
    """

    def __init__(self, every_steps: int, record: TrainingRecord, *,
                 export: Callable[[Any, dict[str, Any]], Any],
                 evaluate: Callable[[], dict[str, float]] | None,
                 after_eval: Callable[[Any, dict[str, Any]], None],
                 callback_on_new_best: BaseCallback | None = None, label: str = "",
                 verbose: bool = True, env_steps_before: int = 0) -> None:
        super().__init__(callback_on_new_best)
        #: env steps flown before PPO (the imitation stage), so that a row's ``env_steps``
        #: counts the whole training's experience
        self.env_steps_before = int(env_steps_before)
        self.every_steps = int(every_steps)
        self.record = record
        self._export, self._evaluate, self._after = export, evaluate, after_eval
        self.label, self.report = label, verbose
        self.next_eval = 0

    def _on_training_start(self) -> None:
        super()._on_training_start()
        self.next_eval = self._next_multiple(self.model.num_timesteps)

    def _next_multiple(self, n: int) -> int:
        return (int(n) // self.every_steps + 1) * self.every_steps

    def _on_rollout_start(self) -> None:
        n = self.model.num_timesteps
        if n >= self.next_eval:
            self.evaluate_now()
            self.next_eval = self._next_multiple(n)

    def evaluate_now(self) -> dict[str, float]:
        """Export, evaluate and record the current policy; returns its scores."""
        model, rec = self.model, self.record
        n = int(model.num_timesteps)
        self._export(model, rec.training(n))
        scores = self._evaluate() if self._evaluate is not None else {}
        row = {"stage": "ppo", "num_timesteps": n, "env_steps": self.env_steps_before + n,
               "wall_time_s": round(rec.elapsed_s(), 3), **scores}
        rec.evals.append(row)
        self._export(model, rec.training(n))  # again, now with this evaluation
        self._after(model, row)
        ii = scores.get("ii", float("nan"))
        if math.isfinite(ii) and (rec.best is None or ii > rec.best["ii"]):
            rec.best = row
            self._on_event()
        for k, v in scores.items():
            self.logger.record(f"eval/{k}", v)
        if self.report:
            log.info("[%s] step %d: eval %s", self.label, n,
                     ", ".join(f"{k} {v:.3f}" for k, v in scores.items()))
        return scores


class SaveBestPolicy(BaseCallback):
    """Child of :class:`HeldOutEvaluation`: copy the just-exported policy to ``best``."""

    def __init__(self, copy: Callable[[], None]) -> None:
        super().__init__()
        self._copy = copy

    def _on_step(self) -> bool:
        self._copy()
        return True


class ResumeSaves(BaseCallback):
    """Save ``resume.zip`` (policy, optimiser, step count) after the update of the first rollout
    past ``every_steps`` env steps since the last save, so a killed run loses at most that
    much. Evaluations save through :meth:`save_now` (which restarts the count); list this
    callback after the evaluation, so a rollout that evaluated does not save twice."""

    def __init__(self, every_steps: int, save: Callable[[Any], None]) -> None:
        super().__init__()
        self.every_steps, self._save = int(every_steps), save
        self.next_save: int | None = None

    def save_now(self, model) -> None:
        self._save(model)
        self.next_save = int(model.num_timesteps) + self.every_steps

    def _on_training_start(self) -> None:
        self.next_save = self.model.num_timesteps + self.every_steps

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        if self.every_steps and self.model.num_timesteps >= self.next_save:
            self.save_now(self.model)


class ProgressBar(BaseCallback):
    """A tqdm bar of env steps on stderr (SB3's ``ProgressBarCallback`` draws with
    ``rich`` on stdout, which the CLI keeps for results)."""

    def __init__(self, total: int, desc: str) -> None:
        super().__init__()
        self.total, self.desc = int(total), desc

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, initial=self.model.num_timesteps, unit="step",
                        desc=self.desc, file=sys.stderr, smoothing=0.05)

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


class ValueWarmup(BaseCallback):
    """Freeze the actor (encoder, policy head, action layer) for the first ``steps`` env
    steps of PPO, so that the value head learns the returns of an imitation policy before
    PPO's advantages, computed with it, move that policy (a fresh value head's advantages
    are noise, and the first updates would otherwise undo what imitation taught)."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = int(steps)
        self.frozen = False

    def _actor_parameters(self):
        p = self.model.policy
        for module in (p.features_extractor, p.mlp_extractor.policy_net, p.action_net):
            yield from module.parameters()

    def _set_frozen(self, frozen: bool) -> None:
        for param in self._actor_parameters():
            param.requires_grad_(not frozen)
        self.frozen = frozen

    def _on_training_start(self) -> None:
        if self.model.num_timesteps < self.steps:
            self._set_frozen(True)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        # called after a rollout and before the update that uses it: that update still
        # trains the value head alone if the rollout ended within the warm-up
        if self.frozen and self.model.num_timesteps > self.steps:
            self._set_frozen(False)

    def _on_training_end(self) -> None:
        if self.frozen:
            self._set_frozen(False)
