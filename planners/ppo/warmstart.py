"""Warm start for PPO: behaviour cloning of a search planner before reinforcement learning.

PPO from a random policy has to discover, from the reward alone, what a one-step look-ahead
planner computes directly. With ``warmstart_steps > 0`` :func:`ippbench.planners.ppo.train.train`
first flies ``warmstart_steps`` env steps with a *teacher* planner (``greedy`` by default)
on the planner's own training distribution, then fits the fresh PPO policy to them:

* the policy head by maximum likelihood of the teacher's action under the action mask
  (masked cross-entropy), and
* the value head by regression on the teacher's discounted returns (the same scaled,
  weighted reward and ``γ`` that PPO's value targets use), so that the first PPO updates
  see sensible advantages instead of undoing the cloned policy.

PPO then starts from that policy. The demonstrations come from root seed
``DEMO_SEED_OFFSET + seed``, disjoint from the training (``seed``) and held-out evaluation
(``10_000 + seed``) missions; the teacher gets the usual per-mission planner stream. With
``keep_best`` an evaluation right after cloning (step 0) takes part in the model selection,
so a run never exports a policy that held-out missions rate below its warm start.

Measured on ``rl_base_d`` (relu heads, 50 000 greedy steps = 1 819 episodes collected in
233 s, 10 epochs): the clone agrees with greedy on 75 % of the demonstration states and
scores held-out II 0.180 against greedy's 0.181 on the same 24 missions, where PPO from
scratch needed 250k steps to reach 0.176. PPO fine-tuning then *lowered* it (0.168 after
1 024 steps at PPO's defaults; with learning rate 1e-4, entropy 0.001 and clip 0.1 the
clone itself came out at 0.170, then 0.162 / 0.161 at 25k / 50k steps), so the shipped
policies are trained from scratch and this stays off by default. Note that the cloning
uses the PPO optimiser, i.e. ``learning_rate``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ippbench.errors import IppbenchError

#: Offset of the demonstrations' root seed (training uses ``seed``, evaluation 10_000 + seed).
DEMO_SEED_OFFSET = 20_000


@dataclass
class Demonstrations:
    """Teacher transitions: observations, masks, actions and discounted returns.

    Shapes: ``grid (N, C, S, S)``, ``vector (N, d)``, ``masks (N, A)`` (bool),
    ``actions (N,)`` (int), ``returns (N,)`` (float, in PPO's reward units).
    """

    grid: np.ndarray
    vector: np.ndarray
    masks: np.ndarray
    actions: np.ndarray
    returns: np.ndarray
    episodes: int

    def __len__(self) -> int:
        return len(self.actions)


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``G_t = Σ_{k≥t} γ^{k−t} r_k`` of one episode, shape ``(T,)``."""
    out = np.zeros(len(rewards))
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = float(rewards[t]) + gamma * acc
        out[t] = acc
    return out


def collect_demonstrations(env, n_steps: int, teacher: str, root: int,
                           gamma: float) -> Demonstrations:
    """Fly ``teacher`` in ``env`` for at least ``n_steps`` steps (whole episodes) and record
    what it saw and did.

    Args:
        env: A training :class:`~ippbench.gym_env.IPPEnv`, whose sampler draws from root
            seed ``root`` (the trainer's :func:`~ippbench.planners.ppo.train.demonstrations`
            builds it, from ``DEMO_SEED_OFFSET + seed``); the caller closes it.
        n_steps: Minimum number of recorded steps.
        teacher: Registered name of the planner to clone.
        root: Root seed of the env's first reset and of the teacher's per-mission streams.
        gamma: Discount of the recorded returns (PPO's ``gamma``).
    """
    from ippbench.registry import registry
    from ippbench.seeding import mission_seed

    planner = registry.make(teacher)
    grids, vectors, masks, actions, returns = [], [], [], [], []
    episodes = 0
    while len(actions) < n_steps:
        # seeded once: later resets continue the env's generator (Gymnasium semantics)
        obs, _ = env.reset(seed=root if episodes == 0 else None)
        spec = env.mission.spec
        planner.reset(spec, env.formulation,
                      np.random.default_rng(mission_seed(root, spec.protocol, spec.feature,
                                                         episodes, "planner")))
        rewards, done = [], False
        while not done:
            a = int(planner.plan(env.mission.context()))
            grids.append(obs["grid"])
            vectors.append(obs["vector"])
            masks.append(env.action_masks())
            actions.append(a)
            obs, r, terminated, truncated, _ = env.step(a)
            rewards.append(r)
            done = terminated or truncated
        returns.append(discounted_returns(np.asarray(rewards), float(gamma)))
        episodes += 1
    return Demonstrations(np.stack(grids), np.stack(vectors), np.stack(masks),
                          np.asarray(actions, dtype=np.int64), np.concatenate(returns),
                          episodes)


def behaviour_clone(policy, demos: Demonstrations, epochs: int, batch_size: int,
                    vf_coef: float, seed: int) -> dict[str, Any]:
    """Fit an SB3 maskable actor-critic ``policy`` to ``demos`` in place.

    Loss per minibatch: ``−mean log π(a_teacher | s, mask) + vf_coef · mean (V(s) − G)²``,
    minimised with the policy's own optimiser (PPO's Adam and learning rate).

    Returns:
        ``{"demo_steps", "demo_episodes", "epochs", "accuracy", "nll", "value_mse"}``, the
        last three measured on all demonstrations after the last epoch (accuracy: share of
        states where the policy's most likely action is the teacher's).
    """
    import torch

    if len(demos) == 0:
        raise IppbenchError("behaviour cloning needs at least one demonstration step")
    grid = torch.as_tensor(demos.grid, dtype=torch.float32)
    vector = torch.as_tensor(demos.vector, dtype=torch.float32)
    masks = torch.as_tensor(demos.masks, dtype=torch.bool)
    actions = torch.as_tensor(demos.actions)
    returns = torch.as_tensor(demos.returns, dtype=torch.float32)
    gen = torch.Generator().manual_seed(int(seed))
    policy.set_training_mode(True)
    n = len(demos)
    for _ in range(int(epochs)):
        order = torch.randperm(n, generator=gen)
        for start in range(0, n, int(batch_size)):
            idx = order[start:start + int(batch_size)]
            values, log_prob, _ = policy.evaluate_actions(
                {"grid": grid[idx], "vector": vector[idx]}, actions[idx],
                action_masks=masks[idx].numpy())
            loss = -log_prob.mean() + vf_coef * torch.mean((values.flatten() - returns[idx]) ** 2)
            policy.optimizer.zero_grad()
            loss.backward()
            policy.optimizer.step()
    policy.set_training_mode(False)
    with torch.no_grad():
        values, log_prob, _ = policy.evaluate_actions(
            {"grid": grid, "vector": vector}, actions, action_masks=masks.numpy())
        dist = policy.get_distribution({"grid": grid, "vector": vector},
                                       action_masks=masks.numpy())
        best = dist.distribution.probs.argmax(dim=1)
    return {"demo_steps": n, "demo_episodes": demos.episodes, "epochs": int(epochs),
            "accuracy": round(float((best == actions).float().mean()), 4),
            "nll": round(float(-log_prob.mean()), 4),
            "value_mse": round(float(torch.mean((values.flatten() - returns) ** 2)), 6)}


__all__ = ["DEMO_SEED_OFFSET", "Demonstrations", "behaviour_clone", "collect_demonstrations",
           "discounted_returns"]
