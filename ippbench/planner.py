"""The planner contract (scikit-learn-like).

* ``__init__(**params)`` only stores hyperparameters, validated against the planner's
  :attr:`Planner.Params` dataclass (which is also its Hydra config schema).
* ``reset(spec, formulation, rng)`` prepares per-mission state; ``rng`` is the planner's
  own stream and the only randomness a planner may use.
* ``plan(ctx) -> int`` returns a valid action index for the current
  :class:`~ippbench.mission.PlanningContext`.

Capabilities are class attributes; :meth:`Planner.check_supports` refuses a mission the
planner cannot serve with a clear error.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ippbench.errors import IppbenchError, closest_match
from ippbench.mission import FEATURES, MissionSpec, PlanningContext
from ippbench.sensors import PathSites, Sites

#: Relative tolerance under which two planner scores count as tied (see :func:`first_best`).
TIE_RTOL = 1e-9


def first_best(scores: np.ndarray) -> int:
    """Index of the best score, ties going to the lowest index.

    Scores within ``TIE_RTOL`` (relative to the largest magnitude) of the maximum count as
    tied. Symmetric moves on a stationary prior score the same in exact arithmetic; which
    one wins must not depend on the last bits of a sum, which change with the summation
    order, the BLAS kernel and even the memory alignment of the arrays.
    """
    scores = np.asarray(scores, float)
    top = scores.max()
    tol = TIE_RTOL * max(abs(top), np.abs(scores).max(), 1e-300)
    return int(np.flatnonzero(scores >= top - tol)[0])


def tied_best(scores: np.ndarray) -> np.ndarray:
    """Indices of every score tied with the best one (within :data:`TIE_RTOL`, see
    :func:`first_best`), ascending, shape ``(k,)`` with ``k >= 1``."""
    scores = np.asarray(scores, float)
    top = scores.max()
    tol = TIE_RTOL * max(abs(top), np.abs(scores).max(), 1e-300)
    return np.flatnonzero(scores >= top - tol)


def exploration_gains(ctx: PlanningContext, formulation, actions: np.ndarray, view=None,
                      origin=None, carry_m: float | None = None) -> np.ndarray:
    """The formulation-free worth of each action: the uncertainty its look-ahead removes
    from the whole map, summed over the observable cells (the formulation's own reward
    measure ``H``, unweighted), per second of flight. Shape ``(m,)``.

    The tie-break of :func:`break_ties`: when a formulation weights no cell a move can
    inform (prev-C with an empty approximate ROI, prev-D far from any undecided cell), this
    is what is still worth doing -- learning the map, which is also what can make the
    formulation's weights non-zero again.
    """
    view = ctx.belief if view is None else view
    measure, _ = formulation.reward_terms(view)
    after = view.simulate_paths(one_step_batch(ctx, actions, origin, carry_m)).step(1)
    gain = view.uncertainty(measure) - after.uncertainty(measure)
    observable = getattr(ctx.spec, "observable", None)
    if observable is not None:
        gain = gain * observable
    return gain.sum(axis=-1) / ctx.action_costs_s[actions]


def break_ties(ctx: PlanningContext, formulation, actions: np.ndarray, scores: np.ndarray,
               view=None, origin=None, carry_m: float | None = None) -> int:
    """Index into ``actions`` of the best action by ``scores``, ties broken on principle.

    Lexicographic: the formulation's score first; among actions tied at the top (within
    :data:`TIE_RTOL`), the largest :func:`exploration_gains`; among those still tied (a
    symmetric prior), the lowest action index, so the choice is deterministic. Only the
    tied actions are looked ahead again, so a planner pays for this only on ties.
    """
    tied = tied_best(scores)
    if len(tied) == 1:
        return int(tied[0])
    gains = exploration_gains(ctx, formulation, np.asarray(actions)[tied], view, origin,
                              carry_m)
    return int(tied[first_best(gains)])


def one_step_scores(ctx: PlanningContext, formulation, actions: np.ndarray,
                    per_cost: bool = True, view=None, origin=None,
                    carry_m: float | None = None) -> np.ndarray:
    """Formulation reward of each action in ``actions`` from ``view`` (default: the belief).

    Args:
        ctx: The planning context.
        formulation: The bound formulation.
        actions: Action indices, shape ``(m,)``.
        per_cost: Divide each reward by the action's flight time in seconds.
        view: Belief or look-ahead view to score from.
        origin: Lattice index the actions start from (default: the current pose).
        carry_m: The sensor's carry there (default: the current pose's,
            :meth:`~ippbench.mission.PlanningContext.sites`).

    Returns:
        Scores, shape ``(m,)``.
    """
    view = ctx.belief if view is None else view
    scores = one_step_rewards(ctx, formulation, actions, view, origin, carry_m)
    if per_cost:
        scores = scores / ctx.action_costs_s[actions]
    return scores


def one_step_rewards(ctx: PlanningContext, formulation, actions: np.ndarray, view,
                     origin=None, carry_m: float | None = None) -> np.ndarray:
    """Formulation reward of each action in ``actions`` from ``view``, shape ``(m,)``.

    All actions are looked ahead in one batch (``simulate_paths`` with one segment per
    path); no view is built, so a planner that needs the view of one chosen action calls
    ``view.simulate`` for that one. ``origin`` and ``carry_m`` as in :func:`one_step_scores`.
    """
    batch = one_step_batch(ctx, actions, origin, carry_m)
    return formulation.pair_rewards(view, view.simulate_paths(batch).step(1))


def one_step_batch(ctx: PlanningContext, actions: np.ndarray, origin=None,
                   carry_m: float | None = None) -> PathSites:
    """The sites of each action in ``actions`` as a batch of one-segment paths (one path per
    action, in order), for ``simulate_paths``; ``origin`` and ``carry_m`` as in
    :func:`one_step_scores`."""
    sites = ctx.sites_of(actions, origin, carry_m)
    path = np.repeat(np.arange(len(sites)), [len(s) for s in sites])
    return PathSites(Sites.concat(sites), path, np.zeros(len(path), np.int64), len(sites), 1)


def one_step_batches(ctx: PlanningContext, action_sets: list[np.ndarray], origins: np.ndarray,
                     carries_m: list[float]) -> list[PathSites]:
    """``[one_step_batch(ctx, a, o, c) for a, o, c in zip(action_sets, origins, carries_m)]``
    with the same values, from one :meth:`~ippbench.sensors.Sensor.lattice_fans` call
    (``origins`` shape ``(F, 2)``, lattice indices): for a planner that scores every move
    from each of several points, e.g. from every child of a search node."""
    fans = ctx.sensor.lattice_fans(ctx.spec.lattice, ctx.spec.actions, origins, action_sets,
                                   carries_m)
    return [PathSites(sites, move, np.zeros(len(move), np.int64), len(actions), 1)
            for (sites, move), actions in zip(fans, action_sets, strict=True)]


class Planner:
    """Base class of all planners. Subclasses set ``name`` and override :meth:`plan`."""

    #: Registry name.
    name: ClassVar[str] = ""
    #: Bumped whenever the planner's semantics change; recorded as ``planner_id``.
    version: ClassVar[int] = 1
    #: Feature types the planner can serve.
    feature_types: ClassVar[frozenset[str]] = frozenset(FEATURES)
    #: Whether ``plan`` draws from the planner stream.
    stochastic: ClassVar[bool] = False
    #: Whether the planner needs a trained checkpoint.
    needs_checkpoint: ClassVar[bool] = False
    #: The optional dependencies (extras of ``pip install 'ippbench[...]'``, see
    #: :data:`ippbench.errors.EXTRAS`) the planner needs to run; ``ippbench run`` refuses it
    #: in one line, naming the extra, where they are missing.
    extras: ClassVar[tuple[str, ...]] = ()
    #: Formulations the planner accepts (``None``: any).
    formulations: ClassVar[frozenset[str] | None] = None

    @dataclass
    class Params:
        """Hyperparameters (none by default)."""

    def __init__(self, **params: Any) -> None:
        fields = {f.name for f in dataclasses.fields(self.Params)}
        for key in params:
            if key not in fields:
                hint = closest_match(key, fields)
                extra = f". Did you mean {hint!r}?" if hint else ""
                raise IppbenchError(f"planner {self.name!r} has no parameter {key!r}; known: "
                                    f"{', '.join(sorted(fields)) or '(none)'}{extra}")
        self.params = self.Params(**params)
        self.validate_params()

    def validate_params(self) -> None:
        """Raise :class:`IppbenchError` for out-of-range hyperparameters."""

    @property
    def id(self) -> str:
        """Versioned id, e.g. ``greedy-v1``."""
        return f"{self.name}-v{self.version}"

    def get_params(self) -> dict[str, Any]:
        return dataclasses.asdict(self.params)

    def checkpoint_sha256(self) -> str:
        """SHA-256 (hex) of the trained file this planner loads, part of its results'
        identity (a policy replaced at the same path is a different variant); ``""`` for
        planners that load none."""
        return ""

    @classmethod
    def check_supports(cls, spec: MissionSpec, formulation_name: str | None = None) -> None:
        """Raise :class:`IppbenchError` if this planner cannot serve ``spec``."""
        if spec.feature not in cls.feature_types:
            raise IppbenchError(
                f"planner {cls.name!r} supports {'/'.join(sorted(cls.feature_types))} missions "
                f"only, not mission.feature={spec.feature!r}")
        if formulation_name is not None and cls.formulations is not None \
                and formulation_name not in cls.formulations:
            raise IppbenchError(f"planner {cls.name!r} works with formulation "
                                f"{'/'.join(sorted(cls.formulations))} only, not "
                                f"{formulation_name!r}")

    def reset(self, spec: MissionSpec, formulation, rng: np.random.Generator) -> None:
        """Prepare for a new mission."""
        self.check_supports(spec, getattr(formulation, "name", None))
        self.spec = spec
        self.formulation = formulation
        self.rng = rng

    def plan(self, ctx: PlanningContext) -> int:
        """Return the index of a valid action for ``ctx``."""
        raise NotImplementedError
