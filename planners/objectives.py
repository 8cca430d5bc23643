"""Planning objectives: how a search planner turns a formulation's step rewards into a value.

A formulation's reward ``r`` measures the information one move adds. The information
integral (II, DESIGN §8) does not score that information once: it scores it for every second
of budget left after it arrived, so the same ``r`` is worth more early than late, and a slow
move costs the information the remaining budget could have gathered meanwhile. Two
objectives:

* ``rate`` (the reference planners'): ``r / c`` per move of flight time ``c``; a
  path's value is the (discounted) sum over its moves.
* ``integral``: each move's reward is held from the middle of the move to the end of the
  mission, ``r · (b − c/2) / b₀``, with ``b`` the budget left before the move and ``b₀`` the
  budget left at the planning root. A path that ends (at the search horizon) with ``b`` seconds
  left is credited ``ρ · b² / (2 b₀)``: information arriving at a constant rate ``ρ`` for the
  rest of the mission, each piece held to its end. ``ρ = opportunity × (the best one-step
  reward rate at the root)``; ``opportunity`` < 1 because the rate falls as the map fills up.

With ``integral`` the time a path takes is traded against the information it gathers on the
same scale as the II; for a single move it ranks ``r·(b − c/2) + ρ·(b − c)²/2``.
"""

from __future__ import annotations

import numpy as np

from ippbench.errors import IppbenchError, check_positive

OBJECTIVES = ("rate", "integral")

#: ``opportunity`` when a planner leaves it unset (``None``), per feature type. The
#: information rate falls fast on continuous maps (one pass nearly pins a neighbourhood
#: down) and slowly on discrete ones (a noisy camera needs repeated looks), so the time left
#: is worth more on discrete missions. The two values were chosen with depth-2 MCTS on
#: missions of root seeds 0 and 6–8 before the calibration (never the evaluation seeds) and
#: have not been re-derived since.
DEFAULT_OPPORTUNITY = {"continuous": 0.5, "discrete": 1.0}


def check_objective(objective: str, opportunity: float | None) -> None:
    """Raise :class:`IppbenchError` for an unknown objective or a negative opportunity."""
    if objective not in OBJECTIVES:
        raise IppbenchError(f"planner.params.objective must be one of {', '.join(OBJECTIVES)}, "
                            f"got {objective!r}")
    if opportunity is not None:
        check_positive("planner.params.opportunity", opportunity, allow_zero=True)


def resolve_opportunity(opportunity: float | None, feature: str) -> float:
    """``opportunity``, or the feature type's default from :data:`DEFAULT_OPPORTUNITY`."""
    return DEFAULT_OPPORTUNITY[feature] if opportunity is None else float(opportunity)


def step_values(objective: str, rewards, costs_s, budget_before_s, budget0_s: float):
    """Value of moves with formulation rewards ``rewards`` and flight times ``costs_s``.

    Args:
        objective: ``"rate"`` or ``"integral"`` (module docstring).
        rewards: Formulation rewards, scalar or shape ``(m,)``.
        costs_s: Flight times in seconds, same shape.
        budget_before_s: Budget left before each move, seconds (scalar or same shape).
        budget0_s: Budget left at the planning root, seconds (> 0).

    Returns:
        Values, same shape as ``rewards``.
    """
    if objective == "integral":
        return rewards * (budget_before_s - 0.5 * costs_s) / budget0_s
    return rewards / costs_s


def terminal_value(objective: str, rho: float, budget_left_s, budget0_s: float):
    """Value of ``budget_left_s`` seconds left after the horizon: ``ρ·b²/(2 b₀)`` for
    ``integral``, zero for ``rate``."""
    if objective != "integral":
        return 0.0 * np.asarray(budget_left_s, float)
    return rho * np.square(budget_left_s) / (2.0 * budget0_s)


def opportunity_rate(opportunity: float, rates) -> float:
    """``ρ``: ``opportunity`` times the best of the root moves' reward ``rates`` (reward per
    second of flight), never negative."""
    return float(opportunity) * max(float(np.max(rates, initial=0.0)), 0.0)


__all__ = [
    "DEFAULT_OPPORTUNITY",
    "OBJECTIVES",
    "check_objective",
    "opportunity_rate",
    "resolve_opportunity",
    "step_values",
    "terminal_value",
]
