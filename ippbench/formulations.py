"""Formulations: how a belief becomes the planning state and what a step is worth.

Planners call only the formulation and never branch on the map type.

``ours`` (the paper's unified, map-agnostic formulation):
    * unified belief ``p_I(x)``: eq. 5 (continuous) or eq. 4 (discrete), from the belief.
    * state (eq. 3): grid channels ``(p_I, H)`` with ``H`` = variance or Shannon entropy,
      and the vector ``(x, y, B_t/B, l_GP, f_th)``; occupancy maps encode ``l_GP = 0`` and
      discrete missions encode ``f_th = 1 − |F_I|/K``.
    * reward (eq. 6): ``Σ_x (H_t(x) − H_{t+1}(x)) / H_t(x) · p_I,t(x)`` with ``H`` the
      variance (continuous) or the exponential of the Shannon entropy (discrete).
      ``normalise="step"`` (default) is eq. 6 as printed. ``normalise="prior"`` divides by
      the prior's ``H_0(x)`` instead (``σ_f²``, or ``K`` for a uniform categorical prior),
      the normalisation of the paper's reward-scaling paragraph (commented out in its
      source): as printed, halving an already tiny variance pays as much as halving the
      prior's; with ``H_0`` a cell pays in proportion to the uncertainty it actually loses.

``prev`` (map-specific baselines; prev-C or prev-D by the mission's feature type):
    * prev-C: state = mean and variance grids; reward = variance reduction summed over the
      approximated interesting area ``Î = {x : μ(x) + β σ(x) >= f_th}`` (σ is the standard
      deviation, not the variance as in the group's earlier code).
    * prev-D: state = the K class layers and their entropy; reward = Shannon-entropy
      reduction weighted by ``w(x) = 1`` where ``p_I(x) > p_I,0 + δ`` (believed
      interesting), ``0`` where ``p_I(x) < p_I,0 − δ`` and ``0.5`` in between (undecided),
      with ``p_I,0 = |F_I|/K`` the prior.

The interest threshold ``f_th`` of a continuous mission has one source, the mission's
:attr:`~ippbench.mission.MissionSpec.f_th`, which builds the belief
(:meth:`~ippbench.mission.MissionSpec.make_belief`). The belief keeps that value because it
computes ``p_I`` itself (eq. 5) and is used on its own as well; its look-ahead views and
snapshots carry their belief's. Both formulations read the threshold through the belief they
score (``ours``: ``p_I``; prev-C: ``Î``), and :meth:`Formulation.state`, where ``p_I`` meets the
state vector's ``f_th``, refuses a belief whose threshold is not the mission's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippbench.errors import IppbenchError, check_positive, check_range, unknown_name_error


@dataclass(frozen=True)
class PlanningState:
    """The formulation's state: ``grid`` channels ``(C, G, G)`` and a ``vector`` ``(d,)``."""

    grid: np.ndarray
    vector: np.ndarray


class Formulation:
    """Base class. Subclasses define :meth:`reward` and :meth:`state`."""

    name = ""
    version = 1

    def __init__(self, spec) -> None:  # spec: ippbench.mission.MissionSpec
        self.spec = spec

    @property
    def id(self) -> str:
        return f"{self.name}-v{self.version}"

    @property
    def label(self) -> str:
        """What results call this formulation (its ``formulation`` column)."""
        return self.name

    def reward(self, before, after) -> float:
        """Reward of moving from belief/view ``before`` to look-ahead ``after``."""
        return float(self.rewards(before, [after])[0])

    def rewards(self, before, afters: list) -> np.ndarray:
        """Rewards from ``before`` to each look-ahead in ``afters``, shape ``(len(afters),)``."""
        measure, weights = self.reward_terms(before)
        h_a = np.stack([a.uncertainty(measure) for a in afters])  # (g, n)
        return (before.uncertainty(measure) - h_a) @ weights

    def pair_rewards(self, before, after) -> np.ndarray:
        """Rewards from each state of ``before`` to the matching state of ``after``.

        Both are batches of states (e.g. :class:`~ippbench.maps.arrays.BeliefArrays` of
        shape ``(B, H, n)``: the states before and after every segment of ``B`` paths).
        Returns shape ``(B, H)``, equal to :meth:`reward` per pair up to round-off.
        """
        measure, weights = self.reward_terms(before)
        gain = before.uncertainty(measure) - after.uncertainty(measure)
        if weights.ndim == 1:  # one state before all: the same product as rewards()
            return gain @ weights
        return np.einsum("...n,...n->...", gain, weights)

    def reward_terms(self, before) -> tuple[str, np.ndarray]:
        """The uncertainty measure ``H`` and the per-cell weights ``w`` (shape ``(..., n)``)
        of the reward ``Σ_x (H_before(x) − H_after(x)) · w(x)``; ``w = 0`` on the
        mission's no-data cells (:attr:`~ippbench.mission.MissionSpec.observable`)."""
        measure, weights = self.cell_weights(before)
        observable = getattr(self.spec, "observable", None)
        return measure, weights if observable is None else weights * observable

    def cell_weights(self, before) -> tuple[str, np.ndarray]:
        """:meth:`reward_terms` before no-data cells are zeroed: the formulation's own."""
        raise NotImplementedError

    def state(self, belief, position_m: np.ndarray, budget_left_s: float) -> PlanningState:
        """The planning state at the current belief, pose and remaining budget.

        Raises:
            IppbenchError: If ``belief`` holds another interest threshold than the mission
                (:meth:`check_belief`).
        """
        raise NotImplementedError

    def check_belief(self, belief) -> None:
        """Refuse a belief that does not score interest with this mission's threshold.

        Raises:
            IppbenchError: If a continuous mission's ``belief.f_th`` is not ``spec.f_th``
                (a belief built for another mission; build it with ``spec.make_belief``).
        """
        if self.spec.feature == "continuous" and belief.f_th != self.spec.f_th:
            raise IppbenchError(f"the belief's interest threshold f_th={belief.f_th!r} is not "
                                f"the mission's f_th={self.spec.f_th!r}; build the belief "
                                "with MissionSpec.make_belief")

    def _vector(self, position_m: np.ndarray, budget_left_s: float,
                extra: tuple[float, ...]) -> np.ndarray:
        pos = np.asarray(position_m, float) / self.spec.grid.side_m
        return np.array([pos[0], pos[1], budget_left_s / self.spec.budget_s, *extra])

    def _grid(self, *channels: np.ndarray, nothing_to_learn: tuple[int, ...] = ()) -> np.ndarray:
        """The channels (each ``(n,)``) stacked as ``(C, G, G)``.

        The channels indexed by ``nothing_to_learn`` (uncertainty, interest) are 0 on the
        mission's no-data cells (:attr:`~ippbench.mission.MissionSpec.observable`): no sensor
        measures there and the reward ignores them, so the state says there is nothing left
        to learn there. Left at the prior's values, a no-data region (62 % of
        ``soil_meuse``) looks like the most uncertain part of the map to a policy, which
        was only ever trained on fully observable fields.
        """
        g = self.spec.grid.size
        grid = np.stack([np.asarray(c, float).reshape(g, g) for c in channels])
        observable = getattr(self.spec, "observable", None)
        if observable is not None and nothing_to_learn:
            grid[list(nothing_to_learn)] *= np.asarray(observable, float).reshape(g, g)
        return grid


class OursFormulation(Formulation):
    """The unified, map-agnostic formulation (paper eqs. 3–6).

    Args:
        spec: The mission.
        normalise: ``"step"`` (eq. 6 as printed: divide by ``H_t``) or ``"prior"``
            (divide by the prior ``H_0``); see the module docstring.
    """

    name = "ours"
    NORMALISE = ("step", "prior")

    def __init__(self, spec, normalise: str = "step") -> None:
        super().__init__(spec)
        if normalise not in self.NORMALISE:
            raise unknown_name_error("formulation.normalise", normalise, self.NORMALISE)
        self.normalise = normalise

    @property
    def variant(self) -> str:
        """``ours`` (as printed) or ``ours-H0`` (prior-normalised), as results record it."""
        return "ours" if self.normalise == "step" else "ours-H0"

    @property
    def label(self) -> str:
        # the two readings of eq. 6 must never be pooled by a summary or a table
        return self.variant

    @property
    def prior_uncertainty(self) -> float:
        """``H_0`` per cell: ``σ_f²`` (continuous) or ``exp(log K) = K`` (uniform prior)."""
        return float(self.spec.signal_var) if self.spec.feature == "continuous" \
            else float(self.spec.n_classes)

    @property
    def reward_measure(self) -> str:
        return "variance" if self.spec.feature == "continuous" else "exp_entropy"

    @property
    def state_measure(self) -> str:
        return "variance" if self.spec.feature == "continuous" else "entropy"

    def hyper_vector(self) -> tuple[float, float]:
        """``(l_GP, f_th)`` as the policy sees them."""
        return self.spec.l_gp_encoded, self.spec.f_th_encoded

    def cell_weights(self, before) -> tuple[str, np.ndarray]:
        m = self.reward_measure
        scale = before.uncertainty(m) if self.normalise == "step" else self.prior_uncertainty
        return m, before.interest_probability() / scale

    def state(self, belief, position_m: np.ndarray, budget_left_s: float) -> PlanningState:
        self.check_belief(belief)
        grid = self._grid(belief.interest_probability(), belief.uncertainty(self.state_measure),
                          nothing_to_learn=(0, 1))
        return PlanningState(grid, self._vector(position_m, budget_left_s, self.hyper_vector()))


class PrevFormulation(Formulation):
    """The map-specific formulations prev-C / prev-D of the paper's baselines.

    Args:
        spec: The mission.
        beta: prev-C confidence factor β (in standard deviations), >= 0.
        undecided_margin: prev-D half-width δ of the undecided band around the prior.
    """

    name = "prev"

    def __init__(self, spec, beta: float = 1.0, undecided_margin: float = 0.05) -> None:
        super().__init__(spec)
        self.beta = check_positive("formulation.beta", beta, allow_zero=True)
        self.undecided_margin = check_range("formulation.undecided_margin",
                                            undecided_margin, 0.0, 1.0)

    @property
    def variant(self) -> str:
        return "prev-C" if self.spec.feature == "continuous" else "prev-D"

    def interest_weights(self, belief) -> np.ndarray:
        """``Î`` indicator (prev-C) or the ``{0, 0.5, 1}`` weights (prev-D), shape ``(n,)``."""
        if self.spec.feature == "continuous":
            ucb = belief.mean + self.beta * np.sqrt(belief.variance)
            return (ucb >= belief.f_th).astype(float)  # the threshold p_I uses (module doc)
        p_i = belief.interest_probability()
        prior = len(self.spec.interesting_classes) / self.spec.n_classes
        w = np.full(p_i.shape, 0.5)
        w[p_i > prior + self.undecided_margin] = 1.0
        w[p_i < prior - self.undecided_margin] = 0.0
        return w

    def cell_weights(self, before) -> tuple[str, np.ndarray]:
        m = "variance" if self.spec.feature == "continuous" else "entropy"
        return m, self.interest_weights(before)

    def state(self, belief, position_m: np.ndarray, budget_left_s: float) -> PlanningState:
        self.check_belief(belief)
        if self.spec.feature == "continuous":
            grid = self._grid(belief.mean, belief.variance, nothing_to_learn=(1,))
        else:
            k = self.spec.n_classes
            grid = self._grid(*belief.probs.T, belief.uncertainty("entropy"),
                              nothing_to_learn=(k,))
        return PlanningState(grid, self._vector(position_m, budget_left_s, ()))


FORMULATIONS: dict[str, type[Formulation]] = {"ours": OursFormulation, "prev": PrevFormulation}


def make_formulation(name: str, spec, **params) -> Formulation:
    """Build the formulation ``name`` (``ours`` or ``prev``) bound to mission ``spec``."""
    if name not in FORMULATIONS:
        raise unknown_name_error("formulation", name, FORMULATIONS)
    return FORMULATIONS[name](spec, **params)
