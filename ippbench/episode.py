"""Run one mission with one planner: a pure function with no I/O.

:func:`run_episode` resets the mission and the planner with their own seed streams, asks
the planner for an action until no action fits the budget, and records the metrics of
:mod:`ippbench.metrics` on the true area of interest after every step (and once for the
prior, at budget 0; the prior's accuracy metrics are kept as ``prior_*`` columns). The II
integrates Unc. as measurements arrive: a camera image counts from its capture time
(:meth:`~ippbench.mission.Mission.step` reports each), point samples are interpolated
between steps. Replanning time is the wall-clock time of each ``plan()`` call; it is
measured and reported but does not consume flight budget.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ippbench import metrics
from ippbench.mission import Mission, MissionSpec, PlanningContext
from ippbench.planner import one_step_rewards

#: Per-step metric columns, in order.
STEP_METRICS = ("unc", "rmse", "mll", "miou", "f1")
#: Metrics also reported for the prior (step 0), so improvement over it is visible.
PRIOR_METRICS = ("rmse", "mll", "miou", "f1")


#: A step whose every valid move has a formulation reward at most this large gives the
#: planner no signal (:func:`gives_no_signal`).
ZERO_REWARD = 1e-12


def gives_no_signal(ctx: PlanningContext, formulation) -> bool:
    """Whether every valid move from ``ctx`` is worth at most :data:`ZERO_REWARD` under
    ``formulation``: the planner's choice then rests on its tie-break alone (e.g. prev-C
    when no cell's ``μ + βσ`` reaches ``f_th``). One move's look-ahead when that move is
    clearly worth something, else one batched one-step look-ahead of every valid move."""
    valid = np.flatnonzero(ctx.valid_mask)
    # Most steps have signal, and one move clearly above the threshold proves it: the
    # look-ahead of one move costs a third of the batch of all (0.18 against 0.52 ms at
    # G = 32, at every step of every mission). The factor 2 covers any round-off between
    # that look-ahead and the batch's (relative 1e-15), so the answer is the same.
    if len(valid):
        a = int(valid[0])
        view = ctx.belief.simulate(ctx.sites(a))
        if formulation.reward(ctx.belief, view) > 2 * ZERO_REWARD:
            return False
    rewards = one_step_rewards(ctx, formulation, valid, ctx.belief)
    return bool(np.all(rewards <= ZERO_REWARD))


class PlannerError(RuntimeError):
    """A planner broke its contract (e.g. returned an invalid action)."""


class MetricRecorder:
    """Computes the per-step metrics of a mission against its ground truth."""

    def __init__(self, spec: MissionSpec, truth: np.ndarray, prior,
                 valid: np.ndarray | None = None) -> None:
        self.spec = spec
        self.truth = truth
        valid = np.ones(truth.shape, bool) if valid is None else np.asarray(valid, bool)
        if spec.feature == "continuous":
            self.roi = metrics.roi_continuous(truth, spec.f_th) & valid
            self.h0 = np.array(prior.variance, copy=True)
        else:
            self.roi = metrics.roi_discrete(truth, np.array(spec.interesting_classes)) & valid
            # mIoU / F1 are scored over every valid cell for the interesting classes, so a
            # false positive outside the ROI costs (metrics.miou)
            self.scored = valid
            self.labels = np.array(spec.interesting_classes, dtype=np.int64)
            self.h0 = np.array(prior.uncertainty("entropy"), copy=True)

    def record(self, belief) -> dict[str, float]:
        nan = float("nan")
        if self.spec.feature == "continuous":
            mean, var = np.asarray(belief.mean), np.asarray(belief.variance)
            return {"unc": self.unc(belief),
                    "rmse": metrics.rmse(mean, self.truth, self.roi),
                    "mll": metrics.mll(mean, var, self.truth, self.roi),
                    "miou": nan, "f1": nan}
        pred = np.argmax(belief.probs, axis=1)
        k, labels = self.spec.n_classes, self.labels
        return {"unc": self.unc(belief), "rmse": nan, "mll": nan,
                "miou": metrics.miou(pred, self.truth, self.scored, k, labels),
                "f1": metrics.f1(pred, self.truth, self.scored, k, labels)}

    def z_rms(self, belief) -> float:
        """RMS of the standardised errors ``(F − μ)/σ`` of a continuous map on the true ROI:
        ≈ 1 when the map's confidence is right, > 1 when it is over-confident (a map can
        score a high II that way). NaN for discrete maps or an empty ROI."""
        if self.spec.feature != "continuous" or not self.roi.any():
            return float("nan")
        mean, var = np.asarray(belief.mean), np.asarray(belief.variance)
        z = (self.truth[self.roi] - mean[self.roi]) / np.sqrt(var[self.roi])
        return float(np.sqrt(np.mean(z**2)))

    def unc(self, belief) -> float:
        """Unc. of ``belief`` alone (cheaper than :meth:`record`; for capture-time curves)."""
        if self.spec.feature == "continuous":
            return metrics.unc_continuous(np.asarray(belief.variance), self.h0, self.roi)
        return metrics.unc_discrete(belief.uncertainty("entropy"), self.h0, self.roi)


@dataclass
class EpisodeResult:
    """Outcome of one mission.

    Attributes:
        summary: One row of ``episodes.parquet`` minus the run-level keys.
        steps: Rows of ``steps.parquet`` (step 0 is the prior, at budget 0).
    """

    summary: dict[str, float | int | str]
    steps: list[dict[str, float | int]] = field(default_factory=list)


def run_episode(mission: Mission, planner, formulation,
                sensor_seed: np.random.SeedSequence | int,
                planner_seed: np.random.SeedSequence | int) -> EpisodeResult:
    """Run ``planner`` on ``mission`` under ``formulation`` and measure it.

    Args:
        mission: The mission (reset here).
        planner: A :class:`~ippbench.planner.Planner`.
        formulation: A :class:`~ippbench.formulations.Formulation` bound to the mission.
        sensor_seed: Seed of the sensor-noise stream.
        planner_seed: Seed of the planner's own stream.

    Returns:
        The episode's summary and per-step records.
    """
    ctx = mission.reset(seed=sensor_seed)
    planner.reset(mission.spec, formulation, np.random.default_rng(planner_seed))
    recorder = MetricRecorder(mission.spec, mission.truth, mission.belief, mission.valid)
    prior = recorder.record(mission.belief)
    rows = [{"step": 0, "budget_used_s": 0.0, **prior, "replan_time_s": float("nan"),
             "action": -1, "row": ctx.position[0], "col": ctx.position[1],
             "zero_reward": False, "capture_budget_s": [], "capture_unc": []}]
    # The Unc.-over-budget curve of the II: one point per camera image (held from its
    # capture), or one point per step for point samples (interpolated along the segment).
    # The camera's points are recorded in the step rows too (capture_budget_s,
    # capture_unc), so the II can be recomputed from steps.parquet alone.
    hold = mission.sensor.kind == "camera"
    curve: list[tuple[float, float]] = [(0.0, prior["unc"])]
    captures: list[tuple[float, float]] = []

    def on_capture(budget_used_s: float) -> None:
        captures.append((budget_used_s, recorder.unc(mission.belief)))

    n_measurements, flown_m = 0, 0.0
    while not mission.done:
        no_signal = gives_no_signal(ctx, formulation)  # before plan(): not in its time
        t0 = time.perf_counter()
        action = planner.plan(ctx)
        dt = time.perf_counter() - t0
        if isinstance(action, bool | np.bool_) or not isinstance(action, int | np.integer) \
                or not (0 <= action < len(ctx.valid_mask)) \
                or not ctx.valid_mask[action]:
            raise PlannerError(f"planner {planner.id} returned invalid action {action!r} at "
                               f"step {ctx.step} (valid: {np.flatnonzero(ctx.valid_mask)})")
        captures.clear()
        flown_m += float(mission.spec.move_lengths_m[int(action)])
        outcome = mission.step(int(action), on_capture if hold else None)
        curve.extend(captures)
        n_measurements += len(outcome.capture_times_s) if hold \
            else len(outcome.measurement.sites)
        ctx = mission.context()
        rows.append({"step": ctx.step, "budget_used_s": mission.budget_used_s,
                     **recorder.record(mission.belief), "replan_time_s": dt,
                     "action": int(action), "row": ctx.position[0], "col": ctx.position[1],
                     "zero_reward": no_signal,
                     "capture_budget_s": [t for t, _ in captures],
                     "capture_unc": [u for _, u in captures]})
        if not hold:
            curve.append((mission.budget_used_s, rows[-1]["unc"]))
    b_curve, unc_curve = (np.array(v) for v in zip(*curve, strict=True))
    times = np.array([r["replan_time_s"] for r in rows[1:]])
    final = rows[-1]
    summary = {
        "ii": metrics.information_integral(b_curve, unc_curve, mission.spec.budget_s,
                                           hold=hold),
        **{k: final[k] for k in STEP_METRICS},
        "z_rms": recorder.z_rms(mission.belief),
        **{f"prior_{k}": prior[k] for k in PRIOR_METRICS},
        "replan_time_median_s": float(np.median(times)) if len(times) else float("nan"),
        "replan_time_mean_s": float(np.mean(times)) if len(times) else float("nan"),
        "n_steps": len(rows) - 1,
        "n_measurements": n_measurements,
        "flown_m": flown_m,
        "zero_reward_steps": int(sum(r["zero_reward"] for r in rows[1:])),
        "roi_cells": int(recorder.roi.sum()),
        "budget_used_s": float(final["budget_used_s"]),
    }
    return EpisodeResult(summary, rows)
