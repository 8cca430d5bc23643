"""A Gymnasium environment over ippbench missions, for training learned planners.

:class:`IPPEnv` wraps a :class:`~ippbench.mission.Mission` and a formulation (``ours`` or
``prev``) in the Gymnasium API:

* ``reset(seed=…)`` draws a mission from a *mission sampler*
  (:class:`~ippbench.missions.sampler.MissionSampler`) with the env's own
  :attr:`np_random` (standard Gymnasium seeding) and resets it with a sensor seed drawn from
  the same generator, so the same seed gives the same terrain, start, noise and observations.
* ``step(action)`` flies the action with :meth:`Mission.step`; the reward is the
  formulation's reward between a read-only snapshot of the belief before the step and the
  updated belief, times :attr:`IPPEnv.reward_scale` (see :func:`default_reward_scale`).
  :meth:`action_masks` gives the valid actions (the sb3-contrib ``MaskablePPO``
  convention); an agent without masking may still play a masked action, which the env
  *refuses* (see *Invalid actions* below). The episode terminates when no action fits the
  remaining budget (:attr:`Mission.done`); it is never truncated.
* Observations are ``Dict(grid=Box(C, S, S), vector=Box(d,))`` built by
  :func:`~ippbench.observations.build_observation`, the one function the RL planners also
  use at inference time (:mod:`ippbench.observations` describes the channels). Because the
  map is resampled to a fixed resolution and positions are normalised, one policy serves
  missions of any grid size with the same action set.

Invalid actions (actions of the action space that :meth:`IPPEnv.action_masks` rules out:
the move leaves the waypoint lattice or does not fit the remaining budget):
    ``invalid_action="refuse"`` (default): the UAV stays where it is and measures nothing
    (the belief is unchanged), the step charges the shortest move's flight time
    (``min(spec.action_costs_s)``) to the budget, and its formulation reward is
    ``-invalid_action_penalty`` (:data:`INVALID_ACTION_PENALTY`), scaled like any reward
    (``reward_scale``, ``feature_weights``);
    ``info["invalid_action"]`` is True. Why this rule:

    * The budget still binds: every step, refused or flown, costs at least the shortest
      move's time, so any action sequence terminates within ``floor(B / min cost)`` steps,
      the bound of masked play (38 for the shipped missions: 100 s, 2.58 s).
    * Nothing to exploit: a refusal gains no information, buys no extra steps and pays a
      penalty larger than any valid step was seen to lose.
    * Action ``k`` is the same move at every pose; mapping a masked action to a "nearest"
      valid one would make it a different, pose-dependent move.
    * Masked play never meets the rule, so MaskablePPO training is unchanged.

    ``invalid_action="raise"``: a masked action raises
    :class:`~ippbench.errors.IppbenchError`; meant for callers that must only play masked
    actions (MaskablePPO, a search-planner teacher), so that a masking bug fails at once
    instead of training on penalties. Actions outside the action space and steps after the episode
    has ended raise in both modes.

Rendering: ``IPPEnv(render_mode="rgb_array")`` (or ``gymnasium.make(…, render_mode=
"rgb_array")``) makes :meth:`IPPEnv.render` return the mission panel of
:func:`ippbench.figures.panel.plot_mission_panel` (ground truth, map, unified belief ``p_I``,
the path flown so far with its measurement points) as an RGB image, a ``uint8`` array of
shape ``(H, W, 3)`` (:data:`RENDER_SHAPE`).

Registered as the Gymnasium id ``ippbench/IPP-v0`` by ``import ippbench``
(``gymnasium.make("ippbench/IPP-v0", sampler=…)``), with ``max_episode_steps`` the default
mission's :func:`episode_step_bound`. Nothing here imports torch. The observation layout is
documented in ``docs/gym.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ippbench import ENV_ID
from ippbench.errors import IppbenchError, check_integer
from ippbench.formulations import Formulation, make_formulation
from ippbench.geometry import episode_step_bound
from ippbench.maps.arrays import BeliefArrays
from ippbench.mission import FEATURES, Mission
from ippbench.missions.sampler import MissionSampler
from ippbench.observations import (
    build_observation,
    observation_signature,
    observation_space,
    teacher_scores,
)
from ippbench.threads import one_blas_thread

#: What :meth:`IPPEnv.step` does with a masked action (see the module docstring). A refusal
#: costs the shortest move's flight time: then no step is cheaper than a move, so the
#: budget bounds the episode length whatever the agent plays.
INVALID_ACTION_RULES = ("refuse", "raise")
#: Formulation reward of a refused action, negated (``ours`` pays at most 1 per cell): below
#: every valid step seen under a random policy (worst -1.4, discrete; 20 episodes per variant),
#: so refusing is never the better step, yet only about a random step's mean gain on prev-C
#: (1.7) and well below it elsewhere (4.6 to 29), so it does not swamp the return.
INVALID_ACTION_PENALTY = 2.0

#: Shape ``(H, W, 3)`` of a frame of ``render_mode="rgb_array"``: the panel's 15 × 4 in
#: at :data:`ippbench.figures.output.DPI` (100) dots per inch.
RENDER_SHAPE = (400, 1500, 3)

__all__ = ["ENV_ID", "INVALID_ACTION_PENALTY", "INVALID_ACTION_RULES", "RENDER_SHAPE",
           "IPPEnv", "default_reward_scale"]




def default_reward_scale(n_cells: int) -> float:
    """``10 / n_cells``: the eq.-6 reward (a sum over all cells) per tenth of the map.

    A cell whose uncertainty is fully resolved and that is surely interesting is worth
    ``10/n`` (0.0098 at ``G = 32``), so the scale does not depend on the grid resolution.
    Measured under a random policy at ``G = 32`` (``benchmarks/bench_rl.py``), episode
    returns are about 7 (continuous, ``ours``) and 1 (discrete), steps at most ~3: O(1)
    values for PPO's value head without running reward normalisation. On 12 Varying
    missions each (``ours``), random / greedy returns are 7.5 / 12.0 (continuous) and
    0.87 / 1.67 (discrete): ~8x apart, hence :class:`IPPEnv`'s ``feature_weights``.
    """
    return 10.0 / float(n_cells)


# --- the env ----------------------------------------------------------------------------------
class IPPEnv(gym.Env):
    """Gymnasium env over ippbench missions (see the module docstring).

    Args:
        sampler: Callable ``(Generator | int) -> Mission``, e.g. a
            :class:`~ippbench.missions.sampler.MissionSampler`
            (default: continuous missions, static protocol, root seed 0).
        formulation: ``"ours"`` or ``"prev"``.
        obs_size: Side ``S`` of the observation grid.
        pose_channel: Append a one-hot UAV-position channel to the grid.
        reward_scale: Multiplier of the formulation reward (default:
            :func:`default_reward_scale` of the probe mission's grid).
        feature_weights: Extra reward multiplier per feature type (``{"discrete": 8.0}``;
            missing types: 1). For mixed training distributions: the eq.-6 reward of a
            discrete mission is about 8x smaller than a continuous one's (see
            :func:`default_reward_scale`), so without it the continuous missions dominate
            PPO's batch-normalised advantages and the value loss.
        formulation_params: Extra formulation arguments (``normalise`` for ours; ``beta``,
            ``undecided_margin`` for prev).
        probe_seed: Seed of the probe mission that fixes the spaces.
        invalid_action: ``"refuse"`` (a masked action is refused: the UAV stays, the step
            costs the shortest move's flight time and pays ``-invalid_action_penalty``) or
            ``"raise"`` (it raises, for agents that must only play masked actions); see the
            module docstring.
        invalid_action_penalty: Formulation reward of a refused action, negated, >= 0
            (default :data:`INVALID_ACTION_PENALTY`).
        teacher_scores: Add the ``scores`` observation (every action's one-step look-ahead
            score, :func:`~ippbench.observations.teacher_scores`) for residual policies.
        render_mode: ``None`` or ``"rgb_array"`` (:meth:`render` returns the mission panel
            as an ``(H, W, 3)`` ``uint8`` image).

    Raises:
        IppbenchError: For an unknown formulation or invalid-action rule, a negative
            penalty, or (at ``reset``) a drawn mission whose observation signature differs
            from the env's (e.g. ``prev`` over mixed feature types, whose channel counts
            differ).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2}  # noqa: RUF012

    def __init__(self, sampler: Callable[[np.random.Generator | int], Mission] | None = None,
                 formulation: str = "ours", obs_size: int = 16, pose_channel: bool = True,
                 reward_scale: float | None = None,
                 feature_weights: dict[str, float] | None = None,
                 formulation_params: dict[str, Any] | None = None,
                 probe_seed: int = 0, invalid_action: str = "refuse",
                 invalid_action_penalty: float = INVALID_ACTION_PENALTY,
                 teacher_scores: bool = False, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise IppbenchError(f"render_mode must be None or one of "
                                f"{self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        if formulation not in ("ours", "prev"):
            raise IppbenchError(f"formulation must be 'ours' or 'prev', got {formulation!r}")
        check_integer("obs_size", obs_size, 2)
        if invalid_action not in INVALID_ACTION_RULES:
            raise IppbenchError(f"invalid_action must be one of {list(INVALID_ACTION_RULES)}, "
                                f"got {invalid_action!r}")
        if not (math.isfinite(invalid_action_penalty) and invalid_action_penalty >= 0):
            raise IppbenchError(f"invalid_action_penalty must be a finite number >= 0, "
                                f"got {invalid_action_penalty!r}")
        self.invalid_action = invalid_action
        self.invalid_action_penalty = float(invalid_action_penalty)
        self.sampler = sampler if sampler is not None else \
            MissionSampler.from_names([("continuous", "static")])
        self.formulation_name = formulation
        self.formulation_params = dict(formulation_params or {})
        self.obs_size = int(obs_size)
        self.pose_channel = bool(pose_channel)
        self.teacher_scores = bool(teacher_scores)
        probe = self.sampler(np.random.default_rng(probe_seed))
        self.signature = observation_signature(probe.spec, formulation, self.obs_size,
                                               self.pose_channel, self.teacher_scores)
        self.reward_scale = float(reward_scale) if reward_scale is not None \
            else default_reward_scale(probe.spec.grid.n_cells)
        self.feature_weights = {str(k): float(v) for k, v in (feature_weights or {}).items()}
        for k, v in self.feature_weights.items():
            if k not in FEATURES or not (math.isfinite(v) and v > 0):
                raise IppbenchError(f"feature_weights must map {' / '.join(FEATURES)} to a "
                                    f"finite weight > 0, got {k!r}: {v!r}")
        self.observation_space = observation_space(self.signature, probe.spec)
        self.action_space = spaces.Discrete(probe.spec.n_actions)
        #: The probe mission's :func:`episode_step_bound` (missions of another budget may
        #: differ: pass ``max_episode_steps=`` to ``gymnasium.make`` for such a sampler).
        self.max_episode_steps = episode_step_bound(probe.spec.budget_s,
                                                    probe.spec.action_costs_s)
        self.mission: Mission | None = None
        self._path: list[tuple[int, int]] = []
        self._measurements: list[np.ndarray] = []
        self.formulation: Formulation | None = None
        self._before: BeliefArrays | None = None

    # --- gymnasium API ------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Draw a mission and start it.

        Args:
            seed: Seeds the env's generator (Gymnasium semantics).
            options: ``{"index": i}`` builds the sampler's mission ``i`` instead of a random
                one (the sensor seed still comes from the env's generator).
        """
        super().reset(seed=seed)
        with one_blas_thread():
            if options and "index" in options:
                mission = self.sampler(int(options["index"]))
            else:
                mission = self.sampler(self.np_random)
            sig = observation_signature(mission.spec, self.formulation_name, self.obs_size,
                                        self.pose_channel, self.teacher_scores)
            if sig != self.signature:
                raise IppbenchError(
                    f"mission {mission.spec.feature}/{mission.spec.protocol}#"
                    f"{mission.spec.mission_index} has observation signature "
                    f"{_diff(sig, self.signature)} "
                    f"but this env was built for {self.signature['variant']} with "
                    f"{len(self.signature['channels'])} channels and "
                    f"{self.signature['n_actions']} actions; use one feature type per env "
                    f"with formulation 'prev'")
            sensor_seed = int(self.np_random.integers(0, 2**63 - 1))
            mission.reset(seed=sensor_seed)
            spec = mission.spec
            self.mission = mission
            self._path, self._measurements = [tuple(int(v) for v in mission.position)], []
            self.formulation = make_formulation(self.formulation_name, spec,
                                                **self.formulation_params)
            obs = self._observe()
        return obs, self._info()

    def step(self, action):
        """Fly ``action``; returns ``(obs, reward, terminated, truncated, info)``.

        A masked action (see :meth:`action_masks`) is refused or raises, by
        ``invalid_action`` (module docstring). ``info`` holds ``feature``,
        ``budget_left_s``, ``steps`` (moves flown), ``raw_reward`` (the formulation
        reward before scaling) and ``invalid_action``.

        Raises:
            IppbenchError: Before :meth:`reset`, after the episode has ended, for an action
                outside the action space, or for a masked one with ``invalid_action="raise"``.
        """
        if self.mission is None:
            raise IppbenchError("call reset() before step()")
        m = self.mission
        mask = m.valid_mask()
        try:
            a = int(action)
        except (TypeError, ValueError):
            raise IppbenchError(f"action must be an integer index, got {action!r}") from None
        if a != action or not (0 <= a < len(mask)):
            raise IppbenchError(f"action {action!r} is outside the action space "
                                f"Discrete({len(mask)})")
        if not mask.any():
            raise IppbenchError(f"the episode has ended (no move fits at lattice pose "
                                f"{m.position} with {m.budget_left_s:.2f} s of budget left); "
                                f"call reset() before step()")
        if not mask[a]:
            if self.invalid_action == "raise":
                raise IppbenchError(
                    f"invalid action {action!r} at lattice pose {m.position} with "
                    f"{m.budget_left_s:.2f} s of budget left; valid actions: "
                    f"{np.flatnonzero(mask).tolist()} (use action_masks(), or "
                    f"invalid_action='refuse')")
            return self._refuse()
        with one_blas_thread():
            before = self._before
            start_m = m.spec.lattice.position_m(m.position)
            outcome = m.step(a)
            self._record_flight(start_m, outcome)
            raw = float(self.formulation.reward(before, m.belief))
            obs = self._observe()
        terminated = m.done
        return obs, raw * self._scale(), bool(terminated), False, \
            self._info(raw, invalid=False)

    def action_masks(self) -> np.ndarray:
        """Valid actions now, shape ``(n_actions,)``, bool (all False once terminated)."""
        if self.mission is None:
            raise IppbenchError("call reset() before action_masks()")
        return self.mission.valid_mask().copy()

    def render(self) -> np.ndarray | None:
        """The mission panel now (``render_mode="rgb_array"``): an RGB ``uint8`` image of
        shape :data:`RENDER_SHAPE`; ``None`` without a render mode.

        Raises:
            IppbenchError: Before :meth:`reset`.
        """
        if self.render_mode is None:
            return None
        if self.mission is None:
            raise IppbenchError("call reset() before render()")
        from ippbench.figures.panel import plot_mission_panel
        from ippbench.replay import Replay

        m = self.mission
        path_rc = np.asarray(self._path, dtype=np.int64)
        flown = Replay(mission=m, path_rc=path_rc, path_m=m.spec.lattice.position_m(path_rc),
                       measurements_m=np.concatenate(self._measurements)
                       if self._measurements else np.zeros((0, 2)), unc=float("nan"))
        fig = plot_mission_panel(flown, f"{m.spec.feature} mission, step {m.steps}, "
                                        f"{m.budget_left_s:.1f} s of budget left")
        fig.canvas.draw()
        return np.ascontiguousarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])

    # --- internals ------------------------------------------------------------------------
    def _record_flight(self, start_m: np.ndarray, outcome) -> None:
        """Keep the pose and the capture points of a flown step for :meth:`render`."""
        m = self.mission
        self._path.append(tuple(int(v) for v in m.position))
        if self.render_mode is not None:  # the points cost a little; only for frames
            frac = np.unique(outcome.measurement.sites.frac)  # one per sample or image
            end_m = m.spec.lattice.position_m(m.position)
            self._measurements.append(start_m + frac[:, None] * (end_m - start_m))

    def _refuse(self):
        """The step of a refused action: hover for the shortest move's time, no measurement."""
        m = self.mission
        budget_before = m.budget_left_s
        # Mission has no hover move, so the env charges the time. step() checked that some
        # move fits, so the cheapest one does: the clip only absorbs valid_mask's 1e-9 slack.
        m.budget_left_s = max(budget_before - float(m.spec.action_costs_s.min()), 0.0)
        raw = -self.invalid_action_penalty
        with one_blas_thread():
            obs = self._observe()
        return obs, raw * self._scale(), bool(m.done), False, \
            self._info(raw, invalid=True)

    def _scale(self) -> float:
        """Multiplier of the formulation reward of a step of the current mission."""
        return self.reward_scale * self.feature_weights.get(self.mission.spec.feature, 1.0)

    def _observe(self) -> dict[str, np.ndarray]:
        m = self.mission
        scores = teacher_scores(m.context(), self.formulation) if self.teacher_scores else None
        obs = build_observation(self.formulation, m.belief, m.position, m.budget_left_s,
                                self.obs_size, self.pose_channel, scores)
        self._before = BeliefArrays.of(m.belief)
        return obs

    def _info(self, raw_reward: float | None = None,
              invalid: bool | None = None) -> dict[str, Any]:
        m = self.mission
        info: dict[str, Any] = {"feature": m.spec.feature, "budget_left_s": m.budget_left_s,
                                "steps": m.steps}
        if raw_reward is not None:
            info["raw_reward"] = raw_reward
            info["invalid_action"] = bool(invalid)
        return info


def _diff(a: dict, b: dict) -> str:
    keys = [k for k in a if a.get(k) != b.get(k)]
    return "{" + ", ".join(f"{k}={a[k]!r}" for k in keys) + "}"
