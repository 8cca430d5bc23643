"""Imitation of a search planner by DAgger: the first stage of a pure learned policy.

The paper trains its policy with PPO and allows "any policy learning method, e.g. imitation
learning" (§IV). A plain PPO policy trained from scratch on this machine's budget stays
below greedy on discrete missions (``docs/training.md``), so the learned planners are first
taught to act like a search planner (the *teacher*, ``imitation_teacher``: MCTS or greedy
under the policy's own formulation and training missions), then fine-tuned by PPO with the
formulation's rewards (:mod:`ippbench.planners.ppo.train`). The policy needs no teacher at
inference: its observation is the formulation's state (:mod:`ippbench.observations`).

DAgger (Ross, Gordon & Bagnell 2011), iteration ``i = 0 … imitation_iterations − 1``:

1. **Collect** ``imitation_episodes`` training missions (mission indices
   ``i·imitation_episodes + j`` of the planner's training distribution, root seed
   ``seed``). At every step the teacher plans from the current state and its move is the
   label; the move flown is the teacher's with probability ``β_i = 0.5^i`` and otherwise
   the current policy's arg-max, so later iterations visit the states the policy itself
   reaches, where its mistakes are made.
2. **Aggregate** the new (observation, valid-action mask, label) rows with all earlier ones.
3. **Fit** the network (the :class:`~ippbench.planners.ppo.network.PolicyNet` PPO uses,
   warm-started from the previous iteration) by ``imitation_epochs`` passes of Adam on the
   masked cross-entropy ``−log softmax(logits over valid actions)[label]``.
4. **Evaluate** it on the held-out missions (:func:`~ippbench.planners.ppo.train.evaluate`:
   root seed ``10 000 + seed``, never the benchmark's) and keep it if its II is the best.

Resumable: each iteration's rows (``imitation/data-<i>.npz``), the network after it
(``imitation/policy-<i>.pt``) and its evaluation are written atomically when the iteration
ends; a resumed training skips finished iterations. Episodes are seeded by
``(seed, i, j)`` alone and fitted in a fixed order, so the policy does not depend on how
many worker processes collected them.
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ippbench.errors import IppbenchError
from ippbench.planners.ppo.settings import network_of
from ippbench.threads import one_blas_thread

log = logging.getLogger(__name__)

#: Share of teacher moves flown in iteration ``i`` is ``BETA_DECAY ** i``.
BETA_DECAY = 0.5
#: Logit given to invalid actions in the loss (finite, so that no NaN reaches a gradient).
MASKED_LOGIT = -1e9


@dataclass
class Batch:
    """Rows of imitation data: ``grid`` (N, C, S, S) float32, ``vector`` (N, d) float32,
    ``mask`` (N, A) bool (valid actions), ``label`` (N,) int64 (the teacher's move),
    ``agree`` (N,) bool (the move flown was the label: a teacher-flown step, or the policy
    chose what the teacher would have)."""

    grid: np.ndarray
    vector: np.ndarray
    mask: np.ndarray
    label: np.ndarray
    agree: np.ndarray

    @classmethod
    def concat(cls, parts: list[Batch]) -> Batch:
        return cls(*(np.concatenate([getattr(p, k) for p in parts])
                     for k in ("grid", "vector", "mask", "label", "agree")))

    def save(self, path: Path) -> None:
        """Write atomically (``np.savez_compressed`` to a temporary file, then rename)."""
        fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp.npz", dir=path.parent)
        os.close(fd)
        try:
            np.savez_compressed(tmp, grid=self.grid, vector=self.vector, mask=self.mask,
                                label=self.label, agree=self.agree)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)

    @classmethod
    def load(cls, path: Path) -> Batch:
        try:
            with np.load(path) as z:
                return cls(z["grid"], z["vector"], z["mask"], z["label"], z["agree"])
        except Exception as exc:  # zipfile / KeyError / ValueError of a damaged file
            raise IppbenchError(f"imitation data {str(path)!r} is damaged "
                                f"({type(exc).__name__}: {exc}); delete it to collect that "
                                "iteration again") from None


def beta(iteration: int) -> float:
    """Probability that a collected step flies the teacher's move in ``iteration``."""
    return BETA_DECAY ** int(iteration)


def masked_logits(logits, mask):
    """``logits`` (torch, (N, A)) with invalid actions (``mask`` False) at
    :data:`MASKED_LOGIT`."""
    import torch

    return torch.where(mask, logits, torch.full_like(logits, MASKED_LOGIT))


def collect(cfg_dict: dict[str, Any], iteration: int, episodes: list[int],
            network: dict[str, Any] | None, state_dict: dict | None) -> Batch:
    """Fly training missions ``episodes`` of ``iteration`` and label every state.

    Runs in a worker process (arguments are plain data). ``network``/``state_dict`` are the
    current policy (None in iteration 0, where only the teacher flies).
    """
    import torch

    from ippbench.formulations import make_formulation
    from ippbench.observations import build_observation
    from ippbench.planners.ppo.network import PolicyNet
    from ippbench.planners.ppo.settings import (
        TRAINING_DISTRIBUTIONS,
        TrainConfig,
        training_formulation,
        training_sampler,
    )
    from ippbench.registry import registry

    cfg = TrainConfig(**cfg_dict)
    torch.set_num_threads(1)
    policy = None
    if network is not None:
        policy = PolicyNet(network)
        policy.load_state_dict(state_dict)
        policy.eval()
    sampler = training_sampler(cfg.planner, cfg.seed)
    form_name = TRAINING_DISTRIBUTIONS[cfg.planner][0]
    teacher = registry.make(cfg.imitation_teacher)
    rows: dict[str, list] = {k: [] for k in ("grid", "vector", "mask", "label", "agree")}
    b = beta(iteration)
    with one_blas_thread():
        for j in episodes:
            sensor_ss, planner_ss, mix_ss = np.random.SeedSequence(
                [int(cfg.seed), int(iteration), int(j)]).spawn(3)
            mission = sampler(int(iteration) * int(cfg.imitation_episodes) + int(j))
            ctx = mission.reset(seed=sensor_ss)
            formulation = make_formulation(form_name, mission.spec, **training_formulation(cfg))
            teacher.reset(mission.spec, formulation, np.random.default_rng(planner_ss))
            mix = np.random.default_rng(mix_ss)
            while not mission.done:
                obs = build_observation(formulation, ctx.belief, ctx.position,
                                        ctx.budget_left_s, cfg.obs_size, cfg.pose_channel)
                label = int(teacher.plan(ctx))
                action = label
                if policy is not None and mix.random() >= b:
                    with torch.inference_mode():
                        logits = policy(torch.from_numpy(obs["grid"][None]),
                                        torch.from_numpy(obs["vector"][None]))[0].numpy()
                    action = int(np.argmax(np.where(ctx.valid_mask, logits, -np.inf)))
                rows["grid"].append(obs["grid"])
                rows["vector"].append(obs["vector"])
                rows["mask"].append(np.asarray(ctx.valid_mask, bool).copy())
                rows["label"].append(label)
                rows["agree"].append(action == label)
                mission.step(action)
                ctx = mission.context()
    return Batch(np.stack(rows["grid"]), np.stack(rows["vector"]), np.stack(rows["mask"]),
                 np.asarray(rows["label"], np.int64), np.asarray(rows["agree"], bool))


def collect_parallel(cfg, iteration: int, network, state_dict, workers: int) -> Batch:
    """:func:`collect` of every episode of ``iteration``, split over ``workers`` processes
    (joblib); the rows come back in episode order whatever the split."""
    from joblib import Parallel, delayed

    from ippbench.planners.ppo.settings import config_dict

    n = int(cfg.imitation_episodes)
    chunks = [list(range(k, min(n, k + 4))) for k in range(0, n, 4)]
    sd = None if state_dict is None else {k: v.clone() for k, v in state_dict.items()}
    parts = Parallel(n_jobs=int(workers), backend="loky")(
        delayed(collect)(config_dict(cfg), iteration, c, network, sd) for c in chunks)
    return Batch.concat(parts)


def fit(net, data: Batch, cfg, generator) -> dict[str, float]:
    """``imitation_epochs`` passes of Adam on the masked cross-entropy over ``data``.

    Returns the last epoch's mean loss and the share of rows whose arg-max is the label.
    """
    import torch

    opt = torch.optim.Adam(net.parameters(), lr=float(cfg.imitation_learning_rate))
    grid, vec = torch.from_numpy(data.grid), torch.from_numpy(data.vector)
    mask, label = torch.from_numpy(data.mask), torch.from_numpy(data.label)
    n, bs = len(label), int(cfg.imitation_batch_size)
    net.train()
    loss_sum = correct = 0.0
    for _ in range(int(cfg.imitation_epochs)):
        loss_sum = correct = 0.0
        for idx in torch.randperm(n, generator=generator).split(bs):
            logits = masked_logits(net(grid[idx], vec[idx]), mask[idx])
            loss = torch.nn.functional.cross_entropy(logits, label[idx])
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), float(cfg.max_grad_norm) * 10)
            opt.step()
            loss_sum += loss.item() * len(idx)
            correct += float((logits.argmax(1) == label[idx]).sum())
    net.eval()
    return {"loss": loss_sum / n, "train_agreement": correct / n}


def imitate(cfg, out_dir: Path, signature: dict[str, Any], evaluate, record,
            on_row=None) -> Path:
    """Run (or resume) the DAgger iterations of ``cfg`` in ``out_dir/imitation``.

    Args:
        cfg: The :class:`~ippbench.planners.ppo.settings.TrainConfig`.
        out_dir: The training folder.
        signature: The training env's observation signature.
        evaluate: ``evaluate(path) -> {"ii": …}`` on the held-out missions, or None.
        record: The training's :class:`~ippbench.planners.ppo.callbacks.TrainingRecord`;
            one row per iteration is appended (``stage: imitation``, ``env_steps``: rows
            collected so far, the fit's loss and agreement, the held-out scores), and
            ``record.best`` follows the best held-out II.
        on_row: Called with each new row (after its policy file is written).

    Returns:
        The path of the policy with the best held-out II (``imitation/best.pt``), or the
        last one when nothing was evaluated.
    """
    import torch

    from ippbench.planners.ppo.checkpoint import load_checkpoint, save_checkpoint
    from ippbench.planners.ppo.network import PolicyNet
    from ippbench.planners.ppo.records import copy_checkpoint
    from ippbench.planners.ppo.settings import TRAINING_DISTRIBUTIONS, config_dict

    folder = out_dir / "imitation"
    folder.mkdir(parents=True, exist_ok=True)
    network = network_of(cfg, signature)
    torch.manual_seed(int(cfg.seed))  # the network's initial weights
    net = PolicyNet(network)
    parts: list[Batch] = []
    best_path, last_path = folder / "best.pt", folder / "policy-0.pt"

    def save(path: Path, training: dict[str, Any]) -> None:
        save_checkpoint(path, planner=cfg.planner,
                        feature_types=TRAINING_DISTRIBUTIONS[cfg.planner][2],
                        observation_signature=signature, network=network,
                        state_dict=net.state_dict(), train_config=config_dict(cfg),
                        training=training)

    def keep(row: dict[str, Any], path: Path) -> None:
        ii = row.get("ii", float("nan"))
        if math.isfinite(ii) and (record.best is None or ii > record.best["ii"]):
            record.best = row
            copy_checkpoint(path, best_path)

    for it in range(int(cfg.imitation_iterations)):
        data_file, policy_file = folder / f"data-{it}.npz", folder / f"policy-{it}.pt"
        last_path = policy_file
        if data_file.is_file() and policy_file.is_file():  # a finished iteration (resume)
            parts.append(Batch.load(data_file))
            done = load_checkpoint(policy_file)
            net.load_state_dict(done["state_dict"])
            row = done["training"]["eval"][-1]
            record.evals.append(row)
            # the wall time of the invocations before this one
            record.wall_s_before = max(record.wall_s_before, float(row["wall_time_s"]))
            keep(row, policy_file)
            continue
        state = None if it == 0 else {k: v.detach().clone() for k, v in
                                      net.state_dict().items()}
        batch = collect_parallel(cfg, it, network if it else None, state,
                                 cfg.imitation_workers)
        batch.save(data_file)
        parts.append(batch)
        data = Batch.concat(parts)
        stats = fit(net, data, cfg, torch.Generator().manual_seed(int(cfg.seed) + it))
        row = {"stage": "imitation", "iteration": it, "num_timesteps": 0,
               "env_steps": len(data.label), "rows": len(data.label),
               "beta": beta(it), "flown_agreement": float(batch.agree.mean()),
               **{k: round(v, 5) for k, v in stats.items()}}
        save(policy_file, {"stage": "imitation", "iteration": it})
        scores = evaluate(policy_file) if evaluate is not None else {}
        row.update(scores, wall_time_s=round(record.elapsed_s(), 3))
        record.evals.append(row)
        # like a PPO export: the record so far, this iteration's row last
        save(policy_file, {**record.training(0), "stage": "imitation", "iteration": it})
        keep(row, policy_file)
        if on_row is not None:
            on_row(row)
        log.info("[%s] imitation %d: %d rows, %s", cfg.planner, it, len(data.label),
                 ", ".join(f"{k} {v:.3f}" for k, v in row.items()
                           if isinstance(v, float)))
    return best_path if best_path.is_file() else last_path
