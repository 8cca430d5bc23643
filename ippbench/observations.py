"""The observation encoder of the learned planners: belief, pose and budget -> policy input.

:func:`build_observation` is the one function that turns a formulation's planning state into
a policy's input, for the training env (:class:`~ippbench.gym_env.IPPEnv`) and the RL
planners at inference time (:mod:`ippbench.planners.rl`) alike; :func:`observation_signature`
names everything a policy's input and output layers depend on, and checkpoints store it
(:mod:`ippbench.planners.ppo.checkpoint`).

Observation (``S = obs_size``):
    ``grid``: the formulation's state channels (:meth:`~ippbench.formulations.Formulation.state`)
    scaled to O(1) (variances divided by the prior variance ``σ_f²``, entropies by ``log K``),
    resampled from the ``G×G`` map grid to ``S×S`` by area averaging (exact 2×2 average
    pooling for ``G = 32, S = 16``; piecewise-constant upsampling when ``G < S``), plus
    optionally a one-hot ``pose`` channel marking the UAV's cell. float32.

    * ``ours``: ``(p_I, H/H_0[, pose])`` for both feature types.
    * ``prev`` continuous (prev-C): ``(mean, variance/σ_f²[, pose])``.
    * ``prev`` discrete (prev-D): ``(p(class 0), …, p(class K−1), entropy/log K[, pose])``.

    ``vector``: the formulation's state vector: ``(x/L, y/L, B_t/B)`` and for ``ours`` the
    hyperparameters ``(l_GP, f_th)`` as the unified state encodes them. float32.

    ``scores`` (only with ``teacher_scores``): the one-step look-ahead score of every action
    (:func:`teacher_scores`: the formulation's reward per second of flight, greedy's ranking),
    divided by the best valid action's, so the greedy move scores 1; 0 at invalid actions.
    ``(n_actions,)`` float32 in ``[0, 1]``. A residual policy adds a multiple of it to its
    logits (:mod:`ippbench.planners.ppo.network`), so it starts as the greedy teacher.

Because the map is resampled to a fixed observation resolution and positions are
normalised, one policy serves missions of any grid size with the same action set. Nothing
here imports torch.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
from gymnasium import spaces

from ippbench.errors import IppbenchError
from ippbench.formulations import Formulation
from ippbench.mission import MissionSpec, PlanningContext
from ippbench.planner import one_step_scores

#: Version of the observation encoding; bump when :func:`build_observation` changes meaning.
OBS_FORMAT = "ippbench-obs-v1"
#: Clip bound of the prev-C mean channel (fields live in [0, 1]).
MEAN_BOUND = 5.0
#: Clip bound of the ``l_GP`` entry (normalised units; the Varying range is [0.15, 0.55]).
MAX_LENGTHSCALE = 5.0

__all__ = ["MAX_LENGTHSCALE", "MEAN_BOUND", "OBS_FORMAT", "build_observation",
           "observation_signature", "observation_space", "teacher_scores"]


def _channel_layout(spec: MissionSpec, formulation: str) -> tuple[list[str], np.ndarray,
                                                                    list[tuple[float, float]]]:
    """Channel names, per-channel scale factors and ``(low, high)`` bounds after scaling."""
    unc_scale = 1.0 / spec.signal_var if spec.feature == "continuous" \
        else 1.0 / math.log(spec.n_classes)
    if formulation == "ours":
        return ["p_interest", "uncertainty"], np.array([1.0, unc_scale]), [(0.0, 1.0)] * 2
    if formulation == "prev":
        if spec.feature == "continuous":
            # the mean of a [0, 1] field stays near it; the bound only guards outliers
            return ["mean", "variance"], np.array([1.0, unc_scale]), \
                [(-MEAN_BOUND, MEAN_BOUND), (0.0, 1.0)]
        k = spec.n_classes
        return [f"p_class{c}" for c in range(k)] + ["entropy"], \
            np.array([1.0] * k + [unc_scale]), [(0.0, 1.0)] * (k + 1)
    raise IppbenchError(f"formulation must be 'ours' or 'prev', got {formulation!r}")


def _vector_layout(formulation: str) -> list[str]:
    base = ["x", "y", "budget_fraction"]
    return [*base, "l_gp", "f_th"] if formulation == "ours" else base


def observation_signature(spec: MissionSpec, formulation: str, obs_size: int,
                          pose_channel: bool, teacher: bool = False) -> dict[str, Any]:
    """Everything a policy's input and output layers depend on, as plain data.

    Two missions with equal signatures can be served by the same policy. ``teacher`` adds
    the ``scores`` input (the key is absent without it, so signatures of policies from
    before it are unchanged).
    """
    names, _, _ = _channel_layout(spec, formulation)
    if pose_channel:
        names = [*names, "pose"]
    variant = formulation if formulation == "ours" else \
        ("prev-C" if spec.feature == "continuous" else "prev-D")
    vec = _vector_layout(formulation)
    return {"format": OBS_FORMAT, "formulation": formulation, "variant": variant,
            "channels": names, "obs_size": int(obs_size), "vector": vec,
            "vector_dim": len(vec), "n_actions": int(spec.n_actions),
            "pose_channel": bool(pose_channel)} | ({"teacher_scores": True} if teacher else {})


def observation_space(signature: dict[str, Any], spec: MissionSpec) -> spaces.Dict:
    """The Gymnasium observation space of ``signature`` (bounds per channel)."""
    _, _, bounds = _channel_layout(spec, signature["formulation"])
    if signature["pose_channel"]:
        bounds = [*bounds, (0.0, 1.0)]
    s = int(signature["obs_size"])
    lo = np.stack([np.full((s, s), b[0], np.float32) for b in bounds])
    hi = np.stack([np.full((s, s), b[1], np.float32) for b in bounds])
    d = signature["vector_dim"]
    vlo = np.zeros(d, np.float32)
    vhi = np.ones(d, np.float32)
    if signature["formulation"] == "ours":
        vhi[3] = MAX_LENGTHSCALE
    space = {"grid": spaces.Box(lo, hi, dtype=np.float32),
             "vector": spaces.Box(vlo, vhi, dtype=np.float32)}
    if signature.get("teacher_scores"):
        space["scores"] = spaces.Box(0.0, 1.0, (signature["n_actions"],), dtype=np.float32)
    return spaces.Dict(space)


def teacher_scores(ctx: PlanningContext, formulation: Formulation) -> np.ndarray:
    """The ``scores`` input: each valid action's formulation reward per second of flight
    from the current belief (:func:`~ippbench.planner.one_step_scores`, what greedy ranks
    by), divided by the largest, so the greedy move scores 1; 0 at invalid actions and
    everywhere when no move gains anything. Shape ``(n_actions,)``, float32.
    """
    out = np.zeros(len(ctx.valid_mask), np.float32)
    valid = np.flatnonzero(ctx.valid_mask)
    if len(valid):
        s = np.maximum(one_step_scores(ctx, formulation, valid), 0.0)  # round-off below 0
        if s.max() > 0:
            out[valid] = s / s.max()
    return out


@lru_cache(maxsize=32)
def _resample_matrix(g: int, s: int) -> np.ndarray:
    """Area-averaging matrix ``A`` (s, g): ``A[i, j]`` = share of output cell ``i`` covered
    by input cell ``j``; rows sum to one. ``A X Aᵀ`` resamples a ``(g, g)`` map to ``(s, s)``."""
    edges_in = np.linspace(0.0, 1.0, g + 1)
    edges_out = np.linspace(0.0, 1.0, s + 1)
    lo = np.maximum(edges_out[:-1, None], edges_in[None, :-1])
    hi = np.minimum(edges_out[1:, None], edges_in[None, 1:])
    a = np.clip(hi - lo, 0.0, None) * s
    a /= a.sum(axis=1, keepdims=True)
    a.flags.writeable = False
    return a


def build_observation(formulation: Formulation, belief, position: tuple[int, int],
                      budget_left_s: float, obs_size: int, pose_channel: bool,
                      scores: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The observation of a policy at the current belief, lattice pose and budget.

    Args:
        formulation: The formulation bound to the mission (its ``spec`` is used).
        belief: The live belief (read only).
        position: Lattice index ``(row, col)`` of the UAV.
        budget_left_s: Remaining flight-time budget in seconds.
        obs_size: Side ``S`` of the observation grid.
        pose_channel: Append a one-hot channel marking the UAV's cell.
        scores: :func:`teacher_scores` of this state, for a policy with the ``scores`` input.

    Returns:
        ``{"grid": (C, S, S) float32, "vector": (d,) float32}`` (and ``"scores"``), fresh
        arrays.
    """
    spec = formulation.spec
    pos_m = spec.lattice.position_m(position)
    st = formulation.state(belief, pos_m, budget_left_s)
    _, scale, bounds = _channel_layout(spec, formulation.name)
    a = _resample_matrix(spec.grid.size, int(obs_size))
    # A X Aᵀ per channel as two matmuls: the same BLAS products, in the same order, as the
    # einsum "ij,cjk,lk->cil" (bit-equal, tested), without einsum's per-call path search
    # (0.19 -> 0.02 ms of a 1.4 ms rl_ours plan() at G = 32).
    grid = (a @ (st.grid * scale[:, None, None])) @ a.T
    lo = np.array([b[0] for b in bounds])[:, None, None]
    hi = np.array([b[1] for b in bounds])[:, None, None]
    grid = np.clip(grid, lo, hi)
    xy = np.clip(np.asarray(pos_m) / spec.grid.side_m, 0.0, 1.0 - 1e-9)
    row, col = int(xy[1] * obs_size), int(xy[0] * obs_size)  # the UAV's cell: row = y, col = x
    if pose_channel:
        pose = np.zeros((1, obs_size, obs_size))
        pose[0, row, col] = 1.0
        grid = np.concatenate([grid, pose])
    vec = np.clip(np.asarray(st.vector, float), 0.0, None)
    vec[:3] = np.minimum(vec[:3], 1.0)
    if formulation.name == "ours":
        vec[3] = min(vec[3], MAX_LENGTHSCALE)
        vec[4] = min(vec[4], 1.0)
    obs = {"grid": grid.astype(np.float32), "vector": vec.astype(np.float32)}
    if scores is not None:
        obs["scores"] = np.asarray(scores, np.float32).copy()
    return obs
