"""Learned planners: PPO policies trained with :mod:`ippbench.planners.ppo` (paper §IV-C).

* ``rl_ours``: the paper's method, a pure policy on the unified state of formulation
  ``ours`` (``p_I``, ``H``, pose, budget and ``(l_GP, f_th)``), trained on mixed continuous
  and discrete missions with Varying hyperparameters. ``plan()`` is the state encoding and
  one network forward pass: no look-ahead, no belief simulation.
* ``rl_base_c`` / ``rl_base_d``: the paper's baselines, pure policies on the prev-C / prev-D
  states and rewards, trained the same way on Static missions of their own feature type.
* ``rl_ours_residual``: a named variant, not the paper's method: a residual policy over the
  greedy teacher, whose observation adds every action's one-step look-ahead score
  (:func:`~ippbench.observations.teacher_scores`, one belief simulation per valid action at
  every step) and whose logits start as a multiple of them.

The pure policies are trained by imitation of a search planner (DAgger,
:mod:`ippbench.planners.ppo.imitation`) followed by PPO fine-tuning (``docs/training.md``).

``plan(ctx)`` builds the observation with :func:`ippbench.observations.build_observation` (the
function the training env uses), runs the policy network (its frozen TorchScript graph,
:func:`~ippbench.planners.ppo.network.frozen_for_inference`: the same logits bit for bit, in
less time at batch 1), masks invalid actions and takes
the arg-max (``deterministic=True``) or samples from the masked softmax with the planner's
own stream.

The checkpoint (default: the shipped ``planners/checkpoints/<name>.pt``) is
loaded lazily at the first ``reset``, cached per process, and checked against every mission
it serves (observation/action signature, feature type); a missing file is reported when
the planner is built. A planner instance follows one policy: the SHA-256 of the file it
first loads is pinned, and a later ``reset`` that finds other bytes at the path is refused
(a policy replaced during a run must not fly the rest of its missions under the first
one's checksum). ``reset`` pins torch to one intra-op thread for the process (batch-1
inference gains nothing from more). Importing this module does not import torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ippbench.digest import cached_sha256_file
from ippbench.errors import IppbenchError
from ippbench.mission import MissionSpec, PlanningContext
from ippbench.planner import Planner
from ippbench.resources import package_path

#: The shipped policies: package data of ``ippbench.planners`` (``planners/checkpoints/``).
CHECKPOINT_DIR = package_path("ippbench.planners", "checkpoints")

#: (resolved path, mtime_ns, size) -> [checkpoint data without tensors, PolicyNet, its
#: frozen inference graph (built at the first ``frozen=True`` request) or None]
_CACHE: dict[tuple[str, int, int], list[Any]] = {}


def shipped_checkpoint(name: str) -> Path:
    """Path of the policy shipped for planner ``name``."""
    return CHECKPOINT_DIR / f"{name}.pt"


def load_policy(path: str | Path, frozen: bool = False) -> tuple[dict[str, Any], Any]:
    """Load (or fetch from the per-process cache) a verified checkpoint and its network.

    With ``frozen`` the network is its frozen inference graph
    (:func:`~ippbench.planners.ppo.network.frozen_for_inference`: the same logits, faster at
    batch 1), built once per checkpoint and process.
    """
    from ippbench.planners.ppo.checkpoint import build_policy, load_checkpoint

    p = Path(path).expanduser()
    try:
        st = p.resolve().stat()
    except OSError:
        raise IppbenchError(f"policy checkpoint {str(p)!r} does not exist") from None
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _CACHE:
        data = load_checkpoint(p)
        net = build_policy(data)
        meta = {k: v for k, v in data.items() if k != "state_dict"}
        if len(_CACHE) >= 16:  # e.g. a long training run re-exporting; keep memory bounded
            _CACHE.clear()
        _CACHE[key] = [meta, net, None]
    entry = _CACHE[key]
    if not frozen:
        return entry[0], entry[1]
    if entry[2] is None:
        from ippbench.planners.ppo.network import frozen_for_inference

        entry[2] = frozen_for_inference(entry[1])
    return entry[0], entry[2]


def masked_log_softmax(logits: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Log-softmax of ``logits`` (shape ``(A,)``) over the actions where ``mask`` (``(A,)``,
    bool) is True; ``-inf`` elsewhere."""
    z = np.where(np.asarray(mask, bool), logits, -np.inf)
    z = z - z.max()
    return z - np.log(np.exp(z).sum())


def teacher_formulation(meta: dict[str, Any], spec: MissionSpec, run_formulation):
    """The formulation a residual policy's ``scores`` input is computed with.

    The scores are part of the policy's observation, so they are computed as in training:
    with the formulation and parameters of the checkpoint's ``train_config`` (``rl_ours``:
    ``ours`` normalised by ``H_0``), not with the run's formulation, which only scores the
    run (the policy never saw scores of another formulation in training). A checkpoint
    without those parameters gets ``run_formulation``.
    """
    from ippbench.formulations import make_formulation
    from ippbench.identity import formulation_params

    name = meta["observation_signature"]["formulation"]
    try:
        params = formulation_params({"name": name, **(meta.get("train_config") or {})})
    except KeyError:
        return run_formulation
    return make_formulation(name, spec, **params)


class RLPlanner(Planner):
    """Base of the PPO planners; subclasses set the name and capabilities."""

    version = 2
    stochastic = False
    needs_checkpoint = True
    extras = ("rl",)  # torch for the policy network
    #: Whether the policy observes the teacher scores (a residual policy); a pure policy
    #: refuses a residual checkpoint and the other way round.
    residual = False

    @dataclass
    class Params:
        """RL planner hyperparameters."""

        checkpoint: str | None = None  # policy file; None: planners/checkpoints/<name>.pt
        deterministic: bool = True  # arg-max action; False: sample with the planner stream

    #: The loaded network, checkpoint metadata and teacher formulation (per instance;
    #: never pickled).
    _policy: Any = None
    _meta: dict[str, Any] | None = None
    _teacher: Any = None
    #: SHA-256 of the policy file this instance first loaded (kept in pickles).
    _pinned_sha256: str | None = None

    @property
    def checkpoint_path(self) -> Path:
        c = self.params.checkpoint
        return Path(c).expanduser() if c else shipped_checkpoint(self.name)

    def checkpoint_sha256(self) -> str:
        """SHA-256 of the checkpoint file (cached per path, mtime and size)."""
        p = self.checkpoint_path
        try:
            return cached_sha256_file(p)
        except FileNotFoundError:
            raise IppbenchError(f"policy checkpoint {str(p)!r} does not exist") from None

    def validate_params(self) -> None:
        # Fail when the planner is built (before a run touches its directory), not at the
        # first mission; loading and the signature check wait for reset().
        path = self.checkpoint_path
        if not path.is_file():
            if self.params.checkpoint is None:
                raise IppbenchError(
                    f"planner {self.name!r} has no trained policy at {str(path)!r}; train one "
                    f"with `ippbench train planner={self.name}` or pass "
                    f"planner.params.checkpoint=PATH")
            raise IppbenchError(f"policy checkpoint {str(path)!r} does not exist")

    def reset(self, spec: MissionSpec, formulation, rng: np.random.Generator) -> None:
        super().reset(spec, formulation, rng)
        self._load(spec, formulation)

    def _load(self, spec: MissionSpec, formulation) -> None:
        """Load the checkpoint and check it against ``spec`` (raises IppbenchError)."""
        from ippbench.observations import observation_signature
        from ippbench.planners.ppo.checkpoint import check_signature

        path = self.checkpoint_path
        sha = self.checkpoint_sha256()
        if self._pinned_sha256 is None:
            self._pinned_sha256 = sha
        elif sha != self._pinned_sha256:
            raise IppbenchError(
                f"policy checkpoint {str(path)!r} changed since planner {self.name!r} first "
                f"loaded it: SHA-256 {sha}, but it loaded {self._pinned_sha256}; restore the "
                "file, or start a new run with the new policy")
        meta, net = load_policy(path, frozen=True)
        sig = meta["observation_signature"]
        expected = observation_signature(spec, formulation.name, sig["obs_size"],
                                         sig["pose_channel"], self.residual)
        check_signature(meta, expected, spec.feature, self.name, path)
        import torch

        torch.set_num_threads(1)  # batch-1 inference: threads only add overhead
        self._policy, self._meta = net, meta
        self._teacher = teacher_formulation(meta, spec, formulation) \
            if sig.get("teacher_scores") else None

    def action_log_probs(self, ctx: PlanningContext) -> np.ndarray:
        """Masked policy log-probabilities for ``ctx``, shape ``(n_actions,)``; ``-inf`` at
        invalid actions."""
        import torch

        from ippbench.observations import build_observation, teacher_scores

        if self._policy is None:
            if getattr(self, "spec", None) is None:
                raise IppbenchError(f"planner {self.name!r}: call reset() before plan()")
            self._load(self.spec, self.formulation)  # unpickled mid-mission
        sig = self._meta["observation_signature"]
        scores = teacher_scores(ctx, self._teacher) if self._teacher is not None else None
        obs = build_observation(self.formulation, ctx.belief, ctx.position, ctx.budget_left_s,
                                sig["obs_size"], sig["pose_channel"], scores)
        with torch.inference_mode():
            inputs = [torch.from_numpy(obs[k][None]) for k in ("grid", "vector", "scores")
                      if k in obs]
            logits = self._policy(*inputs)
        return masked_log_softmax(logits.numpy().astype(float)[0], ctx.valid_mask)

    def plan(self, ctx: PlanningContext) -> int:
        logp = self.action_log_probs(ctx)
        if self.params.deterministic:
            return int(np.argmax(logp))
        p = np.exp(logp - logp.max())
        return int(self.rng.choice(len(p), p=p / p.sum()))

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("_policy", None)  # torch modules stay out of pickles; reloaded by reset()
        state.pop("_meta", None)
        state.pop("_teacher", None)
        return state


class RLOursPlanner(RLPlanner):
    """The pure policy on the unified state (formulation ``ours``), both feature types."""

    name = "rl_ours"
    version = 4
    feature_types = frozenset({"continuous", "discrete"})
    formulations = frozenset({"ours"})


class RLOursResidualPlanner(RLPlanner):
    """The residual policy over greedy's one-step scores on the unified state (a variant
    that searches one step at inference; not the paper's method)."""

    name = "rl_ours_residual"
    version = 2
    residual = True
    feature_types = frozenset({"continuous", "discrete"})
    formulations = frozenset({"ours"})


class RLBaseCPlanner(RLPlanner):
    """PPO baseline on the prev-C state, continuous missions only."""

    name = "rl_base_c"
    feature_types = frozenset({"continuous"})
    formulations = frozenset({"prev"})


class RLBaseDPlanner(RLPlanner):
    """PPO baseline on the prev-D state, discrete missions only."""

    name = "rl_base_d"
    feature_types = frozenset({"discrete"})
    formulations = frozenset({"prev"})
