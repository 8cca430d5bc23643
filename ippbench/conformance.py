"""Planner conformance checks as library functions (like Gymnasium's ``check_env`` and
scikit-learn's ``check_estimator``); they need no pytest.

:func:`check_planner` runs every check on a planner class and raises one
:class:`ConformanceError` listing all failures; each ``check_*`` function runs one check
and raises :class:`CheckFailed` (an ``AssertionError``) naming what went wrong. The pytest
mixin :class:`ippbench.testing.PlannerConformance` calls the same functions, one test each.

The rules: only valid actions, the budget is never exceeded, the same seed gives the same
trajectory, global RNG state (``random``, ``np.random``) is untouched, the live belief is
never mutated by ``plan``, parameters round-trip, the planner pickles before and after a
mission (the joblib launcher needs it), and missions of unsupported feature types are
refused with :class:`~ippbench.errors.IppbenchError`. Every check flies small, fast missions
(:func:`small_mission`: 20 m terrain, 12×12 map, 40 s budget).
"""

from __future__ import annotations

import copy
import pickle
import random
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig
from ippbench.episode import EpisodeResult, run_episode
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.mission import FEATURES, Mission
from ippbench.seeding import mission_seed

#: Formulations a planner is checked under, in this order, unless it declares fewer.
FORMULATIONS = ("ours", "prev")


class CheckFailed(AssertionError):
    """One conformance check failed; the message says what the planner did."""


class ConformanceError(IppbenchError):
    """A planner failed conformance checks; :attr:`failures` holds ``(check, message)``."""

    def __init__(self, message: str, failures: list[tuple[str, str]]) -> None:
        super().__init__(message)
        self.failures = failures


def small_mission_config(feature: str, grid_size: int = 12, budget_s: float = 40.0
                         ) -> MissionConfig:
    """A small, fast mission of either feature type for tests (20 m terrain, 4 m lattice)."""
    if feature == "continuous":
        return MissionConfig(name="continuous", feature=feature, side_m=20.0,
                             grid_size=grid_size, lattice_spacing_m=4.0, budget_s=budget_s,
                             map="kf", sensor=SensorConfig(kind="point", spacing_m=2.0))
    return MissionConfig(name="discrete", feature=feature, side_m=20.0, grid_size=grid_size,
                         lattice_spacing_m=4.0, budget_s=budget_s, map="categorical",
                         sensor=SensorConfig(kind="camera", altitude_m=4.0))


def small_mission(feature: str, index: int = 0, seed: int = 0, **kw) -> Mission:
    """Mission ``index`` of root seed ``seed`` on :func:`small_mission_config` (Static)."""
    from ippbench.missions.builders import build_mission

    return build_mission(small_mission_config(feature, **kw), ProtocolConfig(), seed, index)


def belief_fingerprint(belief) -> tuple:
    """Arrays that define a belief's state, copied (for "not mutated" checks)."""
    if belief.feature == "continuous":
        return (np.array(belief.mean, copy=True), np.array(belief.variance, copy=True),
                getattr(belief, "version", None))
    return (np.array(belief.probs, copy=True), getattr(belief, "version", None))


def _fail(message: str) -> None:
    raise CheckFailed(message)


def supported_features(cls: type) -> list[str]:
    """The feature types ``cls`` declares it serves, sorted."""
    return sorted(cls.feature_types)


def served_formulations(cls: type) -> tuple[str, ...]:
    """The formulations of :data:`FORMULATIONS` that ``cls`` accepts (its
    ``formulations`` attribute; ``None``: all)."""
    accepted = getattr(cls, "formulations", None)
    return tuple(f for f in FORMULATIONS if accepted is None or f in accepted)


def _episode(cls: type, params: Mapping[str, Any], feature: str, formulation: str,
             index: int = 0, planner=None, planner_seed: int = 7
             ) -> tuple[EpisodeResult, Mission]:
    mission = small_mission(feature, index)
    planner = cls(**params) if planner is None else planner
    return run_episode(mission, planner, make_formulation(formulation, mission.spec),
                       mission_seed(0, "static", feature, index, "sensor"),
                       planner_seed), mission


def _started(cls: type, params: Mapping[str, Any], feature: str, formulation: str,
             index: int, sensor_seed: int, planner_seed: int):
    """Mission ``index`` of ``feature`` reset with ``sensor_seed``, and a fresh planner reset
    on it with ``planner_seed``: ``(mission, planner, ctx)``, for checks that step by hand."""
    mission = small_mission(feature, index)
    planner = cls(**params)
    ctx = mission.reset(seed=sensor_seed)
    planner.reset(mission.spec, make_formulation(formulation, mission.spec),
                  np.random.default_rng(planner_seed))
    return mission, planner, ctx


# --- the checks: each raises CheckFailed (or whatever the planner raised) -----------------
def check_valid_actions_and_budget(cls: type, params: Mapping[str, Any] | None = None,
                                   formulation: str = "ours") -> None:
    """Every action ``plan`` returns is an integer the mission's ``valid_mask`` allows,
    and a whole mission of each supported feature type never exceeds the budget."""
    params = dict(params or {})
    for feature in supported_features(cls):
        mission, planner, ctx = _started(cls, params, feature, formulation, 1, 1, 3)
        n = 0
        while not mission.done:
            a = planner.plan(ctx)
            if not isinstance(a, int | np.integer):
                _fail(f"plan() returned {type(a).__name__} {a!r}, not an int ({feature})")
            if not (0 <= a < len(ctx.valid_mask)) or not ctx.valid_mask[a]:
                _fail(f"invalid action {a} at step {n} ({feature}, {formulation}); valid: "
                      f"{np.flatnonzero(ctx.valid_mask).tolist()}")
            mission.step(a)
            ctx = mission.context()
            n += 1
            if mission.budget_left_s < -1e-9:
                _fail(f"budget exceeded at step {n} ({feature}): "
                      f"{mission.budget_used_s} s of {mission.spec.budget_s} s")
        if n < 1:
            _fail(f"no action was planned on a fresh mission ({feature})")


def check_same_seed_same_trajectory(cls: type, params: Mapping[str, Any] | None = None,
                                    formulation: str = "ours") -> None:
    """Two runs with the same mission and planner seed give the same actions and metrics."""
    params = dict(params or {})
    for feature in supported_features(cls):
        a, _ = _episode(cls, params, feature, formulation, planner_seed=11)
        b, _ = _episode(cls, params, feature, formulation, planner_seed=11)
        actions_a, actions_b = [r["action"] for r in a.steps], [r["action"] for r in b.steps]
        if actions_a != actions_b:
            _fail(f"the same seed gave two trajectories ({feature}): {actions_a} and "
                  f"{actions_b}")
        for k in ("ii", "unc", "n_steps", "budget_used_s"):
            x, y = a.summary[k], b.summary[k]
            if not (x == y or (np.isnan(x) and np.isnan(y))):
                _fail(f"the same seed gave {k} = {x} and {y} ({feature})")


def check_global_rng_untouched(cls: type, params: Mapping[str, Any] | None = None,
                               formulation: str = "ours") -> None:
    """Missions flown by the planner leave ``random``'s and ``np.random``'s global state as
    they were (all randomness comes from the ``rng`` given to ``reset``). Restores the
    states it found."""
    params = dict(params or {})
    py_state, np_state = random.getstate(), np.random.get_state()  # noqa: NPY002
    try:
        random.seed(123)
        np.random.seed(123)  # noqa: NPY002 - checking that the legacy global state is unused
        py_seeded, np_seeded = random.getstate(), np.random.get_state()  # noqa: NPY002
        for feature in supported_features(cls):
            _episode(cls, params, feature, formulation)
        if random.getstate() != py_seeded:
            _fail("the planner drew from Python's global random state (use the rng given "
                  "to reset)")
        after = np.random.get_state()  # noqa: NPY002
        if not all(np.array_equal(x, y) for x, y in zip(np_seeded, after, strict=True)):
            _fail("the planner drew from numpy's global random state (np.random.*; use the "
                  "rng given to reset)")
    finally:
        random.setstate(py_state)
        np.random.set_state(np_state)  # noqa: NPY002


def check_plan_does_not_mutate_belief(cls: type, params: Mapping[str, Any] | None = None,
                                      formulation: str = "ours") -> None:
    """``plan`` leaves the live belief as it found it (look-ahead uses ``simulate``)."""
    params = dict(params or {})
    for feature in supported_features(cls):
        mission, planner, ctx = _started(cls, params, feature, formulation, 2, 2, 0)
        for step in range(3):
            if mission.done:
                break
            before = belief_fingerprint(mission.belief)
            a = planner.plan(ctx)
            after = belief_fingerprint(mission.belief)
            if not all(np.array_equal(x, y) for x, y in zip(before, after, strict=True)):
                _fail(f"plan() mutated the live belief at step {step} ({feature}); look "
                      "ahead with belief.simulate(...) instead")
            mission.step(a)
            ctx = mission.context()


def check_params_round_trip(cls: type, params: Mapping[str, Any] | None = None,
                            formulation: str = "ours") -> None:
    """``cls(**p.get_params())`` has the same parameters as ``p``, and an unknown
    parameter is refused with an :class:`IppbenchError`."""
    planner = cls(**dict(params or {}))
    got = planner.get_params()
    clone = cls(**got)
    if clone.get_params() != got:
        _fail(f"get_params() does not round-trip: {got} -> {clone.get_params()}")
    try:
        cls(not_a_parameter=1)
    except IppbenchError as exc:
        if "no parameter" not in str(exc):
            _fail(f"an unknown parameter was refused with {exc!r}, not the base class's "
                  "'has no parameter' error")
    else:
        _fail("an unknown parameter (not_a_parameter=1) was accepted")


def check_picklable(cls: type, params: Mapping[str, Any] | None = None,
                    formulation: str = "ours") -> None:
    """The planner pickles before and after a mission, and a copy of a used planner flies
    the same mission the same way (the joblib launcher ships planners to workers)."""
    params = dict(params or {})
    planner = cls(**params)
    try:
        clone = pickle.loads(pickle.dumps(planner))
    except Exception as exc:
        _fail(f"a fresh planner does not pickle: {type(exc).__name__}: {exc}")
    if clone.get_params() != planner.get_params():
        _fail(f"pickling changed the parameters: {planner.get_params()} -> "
              f"{clone.get_params()}")
    feature = supported_features(cls)[0]
    res, _ = _episode(cls, params, feature, formulation, planner=planner)
    try:
        used = pickle.loads(pickle.dumps(planner))
    except Exception as exc:
        _fail(f"a planner does not pickle after a mission: {type(exc).__name__}: {exc}")
    res2, _ = _episode(cls, params, feature, formulation, planner=copy.deepcopy(used))
    if [r["action"] for r in res.steps] != [r["action"] for r in res2.steps]:
        _fail(f"an unpickled copy of a used planner flies the mission differently ({feature})")


def check_refuses_unsupported_missions(cls: type, params: Mapping[str, Any] | None = None,
                                       formulation: str = "ours") -> None:
    """A mission of a feature type the planner does not declare is refused, by
    ``check_supports`` and by ``reset``, with an :class:`IppbenchError` naming the planner.
    (Nothing to check for a planner that serves every feature type.)"""
    params = dict(params or {})
    for feature in (f for f in FEATURES if f not in cls.feature_types):
        mission = small_mission(feature)
        try:
            cls.check_supports(mission.spec)
        except IppbenchError as exc:
            if cls.name not in str(exc):
                _fail(f"check_supports refused a {feature} mission without naming the "
                      f"planner: {exc}")
        else:
            _fail(f"check_supports accepted a {feature} mission although feature_types = "
                  f"{supported_features(cls)}")
        try:
            cls(**params).reset(mission.spec, make_formulation(formulation, mission.spec),
                                np.random.default_rng(0))
        except IppbenchError:
            pass
        else:
            _fail(f"reset() accepted a {feature} mission although feature_types = "
                  f"{supported_features(cls)} (call super().reset)")


#: Every check, in the order :func:`check_planner` runs them: (name, function, whether it
#: runs once per served formulation).
CHECKS: tuple[tuple[str, Callable[..., None], bool], ...] = (
    ("valid_actions_and_budget", check_valid_actions_and_budget, True),
    ("same_seed_same_trajectory", check_same_seed_same_trajectory, False),
    ("global_rng_untouched", check_global_rng_untouched, False),
    ("plan_does_not_mutate_belief", check_plan_does_not_mutate_belief, False),
    ("params_round_trip", check_params_round_trip, False),
    ("picklable", check_picklable, False),
    ("refuses_unsupported_missions", check_refuses_unsupported_missions, False),
)


#: Checks with nothing to check for some planners: name -> ``reason(cls)``, the reason to
#: skip the check for ``cls`` (``None``: run it). :func:`check_planner` runs them anyway
#: (they pass trivially); the pytest mixin reports them as skipped.
NOT_APPLICABLE: dict[str, Callable[[type], str | None]] = {
    "refuses_unsupported_missions": lambda cls: (
        f"{cls.name} supports every feature type"
        if set(supported_features(cls)) >= set(FEATURES) else None),
}


def check_planner(cls: type, params: Mapping[str, Any] | None = None) -> list[str]:
    """Run every conformance check on the planner class ``cls``; no pytest needed.

    Args:
        cls: A :class:`~ippbench.planner.Planner` subclass (registered or not).
        params: Hyperparameters to build it with (small values keep the checks fast).

    Returns:
        The names of the checks that ran, all passed (``valid_actions_and_budget[ours]``
        and so on: the per-formulation check runs under each formulation ``cls`` accepts).

    Raises:
        ConformanceError: Listing every failed check with its message, after running all.
    """
    from ippbench.planner import Planner

    label = f"planner {getattr(cls, 'name', None)!r} ({getattr(cls, '__module__', '?')}." \
            f"{getattr(cls, '__qualname__', cls)!s})"
    if not (isinstance(cls, type) and issubclass(cls, Planner)):
        raise ConformanceError(f"{cls!r} is not a subclass of ippbench.planner.Planner",
                               [("is_planner", "not a Planner subclass")])
    if not cls.name:
        raise ConformanceError(f"{label} declares no name (set the class attribute name)",
                               [("has_name", "no name")])
    params = dict(params or {})
    try:
        cls(**params)
    except Exception as exc:
        raise ConformanceError(f"{label} cannot be built with {params}: {exc}",
                               [("construct", str(exc))]) from exc
    formulations = served_formulations(cls)
    ran: list[str] = []
    failures: list[tuple[str, str]] = []
    for name, check, per_formulation in CHECKS:
        for form in formulations if per_formulation else formulations[:1]:
            label_ = f"{name}[{form}]" if per_formulation else name
            ran.append(label_)
            try:
                check(cls, params, form)
            except CheckFailed as exc:
                failures.append((label_, str(exc)))
            except Exception as exc:  # the planner itself crashed: that fails the check too
                failures.append((label_, f"raised {type(exc).__name__}: {exc}"))
    if failures:
        lines = "\n".join(f"  - {check}: {msg}" for check, msg in failures)
        raise ConformanceError(f"{label} failed {len(failures)} of {len(ran)} conformance "
                               f"checks:\n{lines}", failures)
    return ran
