"""Pins of the metric functions and the episode loop that the mutation pass found unchecked.

Each test recomputes a number a user reads from an episode (its flown distance, measurement
count, replanning-time summary, calibration z-RMS) by hand from the mission's geometry and
its step rows, or a metric's documented edge case. The episode tests run their episode
inside the test (no shared fixture) so mutmut, which runs only the tests that call a
mutated function, selects them for ``run_episode``'s mutants.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ippbench import episode as episode_mod
from ippbench import metrics
from ippbench.conformance import small_mission
from ippbench.episode import MetricRecorder, run_episode
from ippbench.formulations import make_formulation

pytestmark = pytest.mark.unit


class _Clock:
    """A stand-in for ``time.perf_counter`` that moves only when a planner plans."""

    def __init__(self, start: float) -> None:
        self.t = start

    def perf_counter(self) -> float:
        return self.t


#: Move lengths (lattice steps) the scripted planner flies in turn: a diagonal, one step,
#: two steps, a diagonal.
SCRIPT_STEPS = (math.sqrt(2.0), 1.0, 2.0, math.sqrt(2.0))


class _Scripted:
    """Flies the valid move whose length is nearest to the next of :data:`SCRIPT_STEPS`
    (the lowest index among equals) and spends a scripted planning time on the fake clock."""

    id = "scripted-lengths-v1"

    def __init__(self, clock: _Clock, dts: list[float]) -> None:
        self.clock, self.dts, self.calls = clock, list(dts), 0

    def reset(self, spec, formulation, rng) -> None:
        self.spec = spec

    def plan(self, ctx) -> int:
        self.clock.t += self.dts[self.calls % len(self.dts)]
        want = SCRIPT_STEPS[self.calls % len(SCRIPT_STEPS)]
        self.calls += 1
        valid = np.flatnonzero(ctx.valid_mask)
        lengths = np.hypot(*self.spec.actions.moves[valid].T)
        return int(valid[np.argmin(np.abs(lengths - want))])


def _run_with_clock(mission, dts: list[float], monkeypatch):
    # the clock starts far from 0 so that a time computed as t1 + t0 (not t1 - t0) shows
    clock = _Clock(1000.0)
    monkeypatch.setattr(episode_mod, "time", clock)
    planner = _Scripted(clock, dts)
    res = run_episode(mission, planner, make_formulation("ours", mission.spec),
                      sensor_seed=4, planner_seed=7)
    return res, planner


def test_episode_flown_distance_and_point_samples_by_hand(monkeypatch):
    """``flown_m`` sums the flown moves' lengths from 0: 4√2 + 4 + 8 + 4√2 m (4 m lattice,
    12 s budget); a point sensor samples every 2 m along the whole path (the carry runs
    across moves), so ``n_measurements = floor(23.31 / 2) = 11``."""
    mission = small_mission("continuous", budget_s=12.0)
    assert mission.spec.sensor.kind == "point"
    res, _ = _run_with_clock(mission, [0.5], monkeypatch)
    s, rows = res.summary, res.steps
    spacing = mission.spec.lattice.spacing_m
    moves = mission.spec.actions.moves
    assert spacing == 4.0 and mission.spec.sensor.spacing_m == 2.0
    lengths = [math.hypot(*moves[r["action"]]) for r in rows[1:]]
    assert lengths == pytest.approx(SCRIPT_STEPS, abs=1e-12)  # every scripted move flown
    by_hand = 4 * math.sqrt(2) + 4 + 8 + 4 * math.sqrt(2)
    assert s["flown_m"] == pytest.approx(by_hand, abs=1e-9)
    assert s["n_measurements"] == 11


def test_episode_replanning_times_and_their_summary(monkeypatch):
    """Each row's ``replan_time_s`` is its ``plan()`` call's clock difference; the summary's
    median and mean run over every step (not the prior row, not skipping the first step)."""
    mission = small_mission("continuous", budget_s=12.0)
    dts = [0.25, 4.0, 0.5, 1.0]
    res, planner = _run_with_clock(mission, dts, monkeypatch)
    rows, s = res.steps, res.summary
    n = s["n_steps"]
    assert n == planner.calls == len(rows) - 1 == 4
    want = [dts[k % len(dts)] for k in range(n)]
    assert [r["replan_time_s"] for r in rows[1:]] == pytest.approx(want, abs=1e-9)
    assert s["replan_time_median_s"] == pytest.approx(float(np.median(want)), abs=1e-9)
    assert s["replan_time_mean_s"] == pytest.approx(sum(want) / n, abs=1e-9)
    # the scripted times make "without the first step" a different number
    assert float(np.median(want[1:])) != pytest.approx(float(np.median(want)))


def _z_rms_by_hand(truth, mean, var, roi) -> float:
    total, count = 0.0, 0
    for f, m, v, inside in zip(truth, mean, var, roi, strict=True):
        if inside:
            total += (f - m) ** 2 / v
            count += 1
    return math.sqrt(total / count)


def test_episode_summary_reports_the_final_maps_z_rms(monkeypatch):
    """``z_rms`` of a continuous episode: the RMS of ``(F − μ)/σ`` of the final belief over
    the true ROI; NaN for a discrete one."""
    mission = small_mission("continuous", budget_s=12.0)
    res, _ = _run_with_clock(mission, [0.5], monkeypatch)
    b = mission.belief
    roi = np.asarray(mission.truth) >= mission.spec.f_th
    assert 4 <= roi.sum() < roi.size
    want = _z_rms_by_hand(np.asarray(mission.truth), np.asarray(b.mean),
                          np.asarray(b.variance), roi)
    assert res.summary["z_rms"] == pytest.approx(want, rel=1e-9)

    disc = small_mission("discrete", budget_s=8.0)
    res_d, _ = _run_with_clock(disc, [0.5], monkeypatch)
    assert math.isnan(res_d.summary["z_rms"])


def _recorder(truth, f_th: float, feature: str = "continuous") -> MetricRecorder:
    spec = SimpleNamespace(feature=feature, f_th=f_th, interesting_classes=(1,))
    prior = SimpleNamespace(variance=np.ones(len(truth)),
                            uncertainty=lambda kind: np.ones(len(truth)))
    return MetricRecorder(spec, np.asarray(truth, float), prior)


def test_metric_recorder_z_rms_by_hand():
    """ROI = {F ≥ 0.5} = cells 0, 1: z = ((1 − 0.5)/0.5, (2 − 2.5)/1) = (1, −0.5), so
    z_rms = sqrt((1 + 0.25)/2); the cell outside the ROI (a huge error) does not count."""
    rec = _recorder([1.0, 2.0, 0.0], f_th=0.5)
    belief = SimpleNamespace(mean=np.array([0.5, 2.5, 9.0]), variance=np.array([0.25, 1.0, 1.0]))
    assert rec.z_rms(belief) == pytest.approx(math.sqrt(0.625), rel=1e-12)
    # a perfectly calibrated error of one σ everywhere scores 1
    belief1 = SimpleNamespace(mean=np.array([3.0, 0.0, 0.0]), variance=np.array([4.0, 4.0, 1.0]))
    assert rec.z_rms(belief1) == pytest.approx(1.0, rel=1e-12)
    # an empty ROI, or a discrete map, has no z-RMS
    assert math.isnan(_recorder([1.0, 2.0, 0.0], f_th=5.0).z_rms(belief))
    assert math.isnan(_recorder([1.0, 2.0, 0.0], f_th=0.5, feature="discrete").z_rms(belief))


@pytest.mark.parametrize("labels", [[], np.array([], dtype=np.int64)])
def test_no_interesting_class_gives_nan_miou_and_f1(labels):
    """With ``F_I = ∅`` the ROI is empty, so mIoU and F1 are NaN (the module's rule), not an
    indexing error, whatever container the empty label set comes in."""
    truth = np.array([0, 1, 2, 1])
    pred = np.array([0, 1, 1, 1])
    scored = np.ones(4, bool)
    assert not metrics.roi_discrete(truth, np.asarray(labels)).any()
    assert math.isnan(metrics.miou(pred, truth, scored, 3, labels))
    assert math.isnan(metrics.f1(pred, truth, scored, 3, labels))


def test_metric_recorder_discrete_row_scores_valid_cells_by_hand():
    """A discrete row's mIoU / F1 over the valid cells, F_I = {1, 2}: on cells 0–5 class 1
    has TP 1 (cell 0), FP 1 (cell 3, outside the ROI), FN 1 (cell 1): IoU 1/3, F1 1/2;
    class 2 has TP 2, no error: 1 and 1. So mIoU = 2/3, F1 = 3/4; the invalid cell 6 (a
    wrong class 2) does not count. scikit-learn agrees."""
    from sklearn.metrics import f1_score, jaccard_score

    truth = np.array([1, 1, 2, 0, 0, 2, 1])
    pred = np.array([1, 0, 2, 1, 0, 2, 2])
    valid = np.array([True] * 6 + [False])
    spec = SimpleNamespace(feature="discrete", interesting_classes=(1, 2), n_classes=3)
    h0 = np.full(7, math.log(3.0))
    prior = SimpleNamespace(uncertainty=lambda kind: h0)
    rec = MetricRecorder(spec, truth, prior, valid)
    probs = np.full((7, 3), 0.2)
    probs[np.arange(7), pred] = 0.6
    h = np.full(7, 0.5)
    row = rec.record(SimpleNamespace(probs=probs, uncertainty=lambda kind: h))
    assert row["miou"] == pytest.approx(2 / 3, abs=1e-12)
    assert row["f1"] == pytest.approx(3 / 4, abs=1e-12)
    assert row["miou"] == pytest.approx(jaccard_score(truth[valid], pred[valid], labels=[1, 2],
                                                      average="macro"), abs=1e-12)
    assert row["f1"] == pytest.approx(f1_score(truth[valid], pred[valid], labels=[1, 2],
                                               average="macro"), abs=1e-12)
    # Unc. over the true ROI's valid cells (0, 1, 2, 5): the entropy ratio 0.5 / log 3
    assert row["unc"] == pytest.approx(0.5 / math.log(3.0), abs=1e-12)
    assert math.isnan(row["rmse"]) and math.isnan(row["mll"])
