"""Metrics (DESIGN.md §8) on hand-computed fixtures and against scikit-learn."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import entropy as scipy_entropy
from sklearn.metrics import f1_score, jaccard_score

from ippbench import metrics
from ippbench.config import ProtocolConfig
from ippbench.conformance import small_mission_config
from ippbench.episode import run_episode
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.registry import registry

pytestmark = pytest.mark.unit

ROI4 = np.array([True, True, False, True])


def test_roi_masks():
    truth = np.array([0.1, 0.4, 0.39999, 0.9])
    np.testing.assert_array_equal(metrics.roi_continuous(truth, 0.4), [False, True, False, True])
    labels = np.array([0, 1, 2, 2, 1])
    np.testing.assert_array_equal(metrics.roi_discrete(labels, np.array([0, 2])),
                                  [True, False, True, True, False])


def test_unc_continuous_log1p_ratio():
    var_t = np.array([0.5, 0.2, 0.0, 0.3])
    var_0 = np.array([1.0, 1.0, 5.0, 1.0])
    # ROI cells 0, 1, 3: tr Σ_t = 0.5 + 0.2 + 0.3 = 1.0, tr Σ_0 = 3.0
    # Unc = log(1 + 1) / log(1 + 3) = ln 2 / ln 4 = 0.5 (cell 2 is outside the ROI)
    assert metrics.unc_continuous(var_t, var_0, ROI4) == pytest.approx(0.5, abs=1e-12)
    # the prior itself has Unc = 1
    assert metrics.unc_continuous(var_0, var_0, ROI4) == pytest.approx(1.0, abs=1e-12)


def test_unc_continuous_small_trace_stays_defined():
    # tr Σ_0 = 0.5 < 1 would make a plain log ratio negative/undefined; log1p keeps it:
    # log(1.25) / log(1.5) = 0.2231436 / 0.4054651 = 0.5503397
    var_0 = np.array([0.25, 0.25])
    var_t = np.array([0.125, 0.125])
    got = metrics.unc_continuous(var_t, var_0, np.array([True, True]))
    assert got == pytest.approx(0.5503397, abs=1e-6)


def test_unc_discrete_entropy_ratio():
    h_t = np.array([0.2, 0.4, 1.0, 0.1])
    h_0 = np.array([0.5, 0.5, 9.0, 1.0])
    # (0.2 + 0.4 + 0.1) / (0.5 + 0.5 + 1.0) = 0.7 / 2.0 = 0.35
    assert metrics.unc_discrete(h_t, h_0, ROI4) == pytest.approx(0.35, abs=1e-12)


def test_information_integral_hold_at_last_value():
    # curve (0, 1) -> (50, 0.5), held at 0.5 until B = 100:
    # ∫ = 0.75·50 + 0.5·50 = 62.5 -> II = 1 - 62.5/100 = 0.375
    ii = metrics.information_integral(np.array([0.0, 50.0]), np.array([1.0, 0.5]), 100.0)
    assert ii == pytest.approx(0.375, abs=1e-12)


def test_information_integral_three_segments():
    # (0,1) -> (10,0.6) -> (30,0.2), held to 100:
    # 0.8·10 + 0.4·20 + 0.2·70 = 8 + 8 + 14 = 30 -> II = 0.7
    ii = metrics.information_integral(np.array([0.0, 10.0, 30.0]),
                                      np.array([1.0, 0.6, 0.2]), 100.0)
    assert ii == pytest.approx(0.7, abs=1e-12)


def test_information_integral_uses_fixed_grid_trapezoid():
    # Unc drops 1 -> 0 at b = 0.5 s, B = 2 s. On the 1 s grid b = (0, 1, 2) the curve is
    # (1, 0, 0): trapezoid = 0.5·(1 + 0)·1 + 0 = 0.5 -> II = 1 - 0.5/2 = 0.75.
    # (the exact integral 0.25 would give 0.875: the 1 s grid is what is specified)
    used, unc = np.array([0.0, 0.5]), np.array([1.0, 0.0])
    assert metrics.information_integral(used, unc, 2.0) == pytest.approx(0.75, abs=1e-12)
    # on a 0.5 s grid (0, .5, 1, 1.5, 2) -> (1, 0, 0, 0, 0): 0.25 -> II = 0.875
    assert metrics.information_integral(used, unc, 2.0, step_s=0.5) == pytest.approx(
        0.875, abs=1e-12)


def test_information_integral_partial_last_step_and_no_progress():
    # B = 2.5 s with a 1 s grid: nodes (0, 1, 2, 2.5); constant Unc = 1 -> ∫ = 2.5 -> II = 0
    used, unc = np.array([0.0, 1.7]), np.array([1.0, 1.0])
    assert metrics.information_integral(used, unc, 2.5) == pytest.approx(0.0, abs=1e-12)
    # Unc = 1 -> 0.5 linearly over 0..2.5: ∫ = 0.75·2.5 = 1.875 -> II = 0.25 (exact on nodes)
    ii = metrics.information_integral(np.array([0.0, 2.5]), np.array([1.0, 0.5]), 2.5)
    assert ii == pytest.approx(0.25, abs=1e-12)


def test_information_integral_hold_hand():
    # camera images: each Unc. holds from its capture until the next one, the last to B.
    # records (0, 1), (10, 0.5), (30, 0.2), B = 100:
    # ∫ = 1·10 + 0.5·20 + 0.2·70 = 10 + 10 + 14 = 34 -> II = 1 - 34/100 = 0.66
    used, unc = np.array([0.0, 10.0, 30.0]), np.array([1.0, 0.5, 0.2])
    assert metrics.information_integral(used, unc, 100.0, hold=True) == pytest.approx(
        0.66, abs=1e-12)
    # the same records interpolated linearly: 0.75·10 + 0.35·20 + 0.2·70 = 28.5 -> 0.715
    assert metrics.information_integral(used, unc, 100.0) == pytest.approx(0.715, abs=1e-12)
    # two images at the same time (zero-width hold): (0,1), (10,0.5), (10,0.4), (30,0.2):
    # 1·10 + 0.5·0 + 0.4·20 + 0.2·70 = 32 -> 0.68
    ii = metrics.information_integral(np.array([0.0, 10.0, 10.0, 30.0]),
                                      np.array([1.0, 0.5, 0.4, 0.2]), 100.0, hold=True)
    assert ii == pytest.approx(0.68, abs=1e-12)
    # held exactly, not on the 1 s grid: a drop 1 -> 0 at 0.5 s, B = 2: ∫ = 0.5 -> 0.75
    ii = metrics.information_integral(np.array([0.0, 0.5]), np.array([1.0, 0.0]), 2.0,
                                      hold=True)
    assert ii == pytest.approx(0.75, abs=1e-12)
    # a drop at 0.3 s: ∫ = 0.3 -> II = 0.85 (a 1 s grid could not resolve 0.3 s)
    ii = metrics.information_integral(np.array([0.0, 0.3]), np.array([1.0, 0.0]), 2.0,
                                      hold=True)
    assert ii == pytest.approx(0.85, abs=1e-12)


def _discrete_unc_by_hand(probs: np.ndarray, roi: np.ndarray) -> float:
    """Unc. = Σ_ROI H_t / Σ_ROI H_0 with scipy's Shannon entropy and the uniform prior."""
    h_t = scipy_entropy(probs[roi], axis=1)
    return float(h_t.sum() / (roi.sum() * np.log(probs.shape[1])))


def test_episode_ii_counts_each_camera_image_from_its_capture():
    """The II of a real camera episode equals the hand-integrated per-image Unc. curve."""
    cfg = small_mission_config("discrete", budget_s=20.0)
    mission = build_mission(cfg, ProtocolConfig(), 0, 0)
    spec = mission.spec
    assert spec.sensor.kind == "camera"
    res = run_episode(mission, registry.make("greedy"), make_formulation("ours", spec),
                      sensor_seed=11, planner_seed=12)
    actions = [r["action"] for r in res.steps[1:]]
    assert len(actions) >= 2
    # replay the same actions with the same sensor stream and record every image by hand
    roi = np.isin(mission.truth, spec.interesting_classes)
    mission.reset(seed=11)
    times, uncs = [0.0], [1.0]  # the prior: Unc. = 1 at budget 0

    def on_capture(t: float) -> None:
        times.append(t)
        uncs.append(_discrete_unc_by_hand(np.asarray(mission.belief.probs), roi))

    step_ends, last_image = [], []
    for a in actions:
        t_before = mission.budget_used_s
        out = mission.step(a, on_capture)
        step_ends.append(mission.budget_used_s)
        last_image.append(len(uncs) - 1)
        # this step's images happen during this step, the last on arrival
        assert t_before < out.capture_times_s[0]
        assert out.capture_times_s[-1] == pytest.approx(mission.budget_used_s, abs=1e-9)
    assert len(times) - 1 == res.summary["n_measurements"] > len(actions)
    np.testing.assert_allclose(times[1:], np.sort(times[1:]))
    # step rows report the Unc. after the step's last image
    np.testing.assert_allclose([r["unc"] for r in res.steps[1:]],
                               [uncs[i] for i in last_image], atol=1e-12)
    # hand integral of the step-hold curve: each image's Unc. holds to the next, last to B
    b = spec.budget_s
    area = 0.0
    for i, u in enumerate(uncs):
        t_next = times[i + 1] if i + 1 < len(times) else b
        area += u * (t_next - times[i])
    assert res.summary["ii"] == pytest.approx(1.0 - area / b, abs=1e-12)
    # counting the images only at the end of each step would give another number
    step_only = [1.0, *[r["unc"] for r in res.steps[1:]]]
    area_steps = sum(u * ((step_ends[i] if i < len(step_ends) else b)
                          - (0.0 if i == 0 else step_ends[i - 1]))
                     for i, u in enumerate(step_only))
    assert abs((1.0 - area_steps / b) - res.summary["ii"]) > 1e-3


def test_information_integral_nan_propagates():
    ii = metrics.information_integral(np.array([0.0, 5.0]), np.array([1.0, np.nan]), 10.0)
    assert math.isnan(ii)


def test_rmse_hand():
    mean = np.array([0.5, 0.7, 0.2, 0.9])
    truth = np.array([0.6, 0.4, 0.9, 0.9])
    # ROI errors -0.1, 0.3, 0.0 -> squares 0.01, 0.09, 0 -> mean 0.1/3 -> √ = 0.1825742
    assert metrics.rmse(mean, truth, ROI4) == pytest.approx(0.1825742, abs=1e-7)


def test_mll_divides_by_two_sigma_squared():
    mean, var, truth = np.array([0.5, 0.7]), np.array([0.04, 0.25]), np.array([0.7, 0.2])
    roi = np.array([True, True])
    # cell 0: 0.5 ln(2π·0.04) + 0.2²/(2·0.04) = -0.6904994 + 0.5 = -0.1904994
    # cell 1: 0.5 ln(2π·0.25) + 0.5²/(2·0.25) =  0.2257914 + 0.5 =  0.7257914
    # mean = 0.2676460
    got = metrics.mll(mean, var, truth, roi)
    assert got == pytest.approx(0.2676460, abs=1e-6)
    # the published bug multiplies: 0.04·0.08 = 0.0032 and 0.25·0.5 = 0.125 instead of 0.5
    wrong = np.mean(0.5 * np.log(2 * np.pi * var) + (truth - mean) ** 2 * (2 * var))
    assert abs(got - wrong) > 0.3


def test_miou_f1_hand():
    truth = np.array([0, 0, 1, 2])
    pred = np.array([0, 1, 1, 1])
    roi = np.ones(4, bool)
    # class 0: tp 1 fp 0 fn 1 -> IoU 1/2, F1 2/3
    # class 1: tp 1 fp 2 fn 0 -> IoU 1/3, F1 2/4
    # class 2: tp 0 fp 0 fn 1 -> IoU 0,   F1 0
    every = np.arange(3)
    assert metrics.miou(pred, truth, roi, 3, every) == pytest.approx((1 / 2 + 1 / 3) / 3,
                                                                     abs=1e-12)
    assert metrics.f1(pred, truth, roi, 3, every) == pytest.approx((2 / 3 + 1 / 2) / 3,
                                                                   abs=1e-12)
    # macro over labels {0, 2} only: IoU (1/2 + 0)/2, F1 (2/3 + 0)/2
    sub = np.array([0, 2])
    assert metrics.miou(pred, truth, roi, 3, sub) == pytest.approx(1 / 4, abs=1e-12)
    assert metrics.f1(pred, truth, roi, 3, sub) == pytest.approx(1 / 3, abs=1e-12)


def test_miou_f1_hand_interesting_classes_only():
    # K = 3, F_I = {0, 2}; every cell is scored. Predicting the uninteresting class 1 on an
    # interesting cell is a miss of the interesting one.
    truth = np.array([0, 0, 2, 2, 1])
    pred = np.array([0, 1, 2, 0, 1])
    every = np.ones(5, bool)
    # class 0: tp 1 (cell 0), fp 1 (cell 3), fn 1 (cell 1) -> IoU 1/3, F1 2/4
    # class 2: tp 1 (cell 2), fp 0,          fn 1 (cell 3) -> IoU 1/2, F1 2/3
    # miou = (1/3 + 1/2)/2 = 5/12; f1 = (1/2 + 2/3)/2 = 7/12 (class 1 is not averaged)
    assert metrics.miou(pred, truth, every, 3, np.array([0, 2])) == pytest.approx(5 / 12,
                                                                                  abs=1e-12)
    assert metrics.f1(pred, truth, every, 3, np.array([0, 2])) == pytest.approx(7 / 12,
                                                                                abs=1e-12)
    # the uninteresting cell 4 called class 2: a false positive outside the true ROI
    # class 2 now: tp 1, fp 1, fn 1 -> IoU 1/3, F1 1/2; miou = 1/3, f1 = 1/2
    pred[4] = 2
    assert metrics.miou(pred, truth, every, 3, np.array([0, 2])) == pytest.approx(1 / 3,
                                                                                  abs=1e-12)
    assert metrics.f1(pred, truth, every, 3, np.array([0, 2])) == pytest.approx(1 / 2,
                                                                                abs=1e-12)


def test_false_positives_outside_the_roi_cost():
    # K = 3, F_I = {1}: a map that calls every cell the interesting class finds the whole
    # ROI (2 cells) and 4 false positives: IoU 2/6, F1 4/8 -- not 1, as an ROI-only score
    # would give.
    truth = np.array([1, 1, 0, 0, 2, 2])
    pred = np.ones(6, np.int64)
    every = np.ones(6, bool)
    assert metrics.miou(pred, truth, every, 3, np.array([1])) == pytest.approx(1 / 3,
                                                                               abs=1e-12)
    assert metrics.f1(pred, truth, every, 3, np.array([1])) == pytest.approx(1 / 2,
                                                                             abs=1e-12)
    # the ROI-only score the metric must not be
    roi = metrics.roi_discrete(truth, np.array([1]))
    assert jaccard_score(truth[roi], pred[roi], labels=[1], average="macro") == 1.0
    # a cell left out of scoring (no data) is not a false positive
    valid = np.array([True, True, True, False, False, False])
    assert metrics.miou(pred, truth, valid, 3, np.array([1])) == pytest.approx(2 / 3,
                                                                               abs=1e-12)


@pytest.mark.parametrize("interesting", [(0, 2), (1,), (0, 1)])
def test_perfect_map_scores_one_and_false_positives_lower_it(interesting):
    # |F_I| < K = 3. A map equal to the truth on every cell scores 1 (averaged over all K
    # classes the uninteresting ones would not be scored at all). Right on the ROI but
    # calling every other cell the first interesting class: lower, and equal to sklearn.
    rng = np.random.default_rng(7)
    truth = rng.integers(0, 3, 200)
    labels = np.array(interesting)
    every = np.ones(200, bool)
    assert metrics.miou(truth, truth, every, 3, labels) == pytest.approx(1.0, abs=1e-12)
    assert metrics.f1(truth, truth, every, 3, labels) == pytest.approx(1.0, abs=1e-12)
    roi = metrics.roi_discrete(truth, labels)
    assert 0 < roi.sum() < len(roi)
    pred = np.where(roi, truth, interesting[0])
    kw = {"labels": sorted(interesting), "average": "macro", "zero_division": 0}
    got = metrics.miou(pred, truth, every, 3, labels)
    assert got == pytest.approx(jaccard_score(truth, pred, **kw), abs=1e-12)
    assert got < 0.75
    assert metrics.f1(pred, truth, every, 3, labels) == pytest.approx(
        f1_score(truth, pred, **kw), abs=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_miou_f1_match_sklearn_over_valid_cells_with_absent_class(seed):
    rng = np.random.default_rng(seed)
    k = 4
    # F_I = {0, 2, 3}: class 3 never appears in truth or prediction (0/0: left out of the
    # mean); class 2 appears in truth only (counts, as 0); the uninteresting class 1
    # appears in predictions
    interesting = (3, 0, 2)  # unsorted on purpose
    n = 300
    truth = rng.integers(0, 3, n)
    pred = np.where(rng.random(n) < 0.6, truth, rng.integers(0, 3, n))
    pred[pred == 2] = rng.choice([0, 1], size=(pred == 2).sum())  # class 2: truth only
    valid = rng.random(n) < 0.7
    labels = np.array(interesting)
    # independent reference: sklearn over the interesting classes that occur in truth or
    # prediction on the valid cells (3 is absent from both)
    kw = {"labels": [0, 2], "average": "macro", "zero_division": 0}
    ref_iou = jaccard_score(truth[valid], pred[valid], **kw)
    ref_f1 = f1_score(truth[valid], pred[valid], **kw)
    assert metrics.miou(pred, truth, valid, k, labels) == pytest.approx(ref_iou, abs=1e-12)
    assert metrics.f1(pred, truth, valid, k, labels) == pytest.approx(ref_f1, abs=1e-12)
    # counting the absent class 3 as 0 (sklearn's zero_division=0 over F_I) would differ
    capped = jaccard_score(truth[valid], pred[valid], labels=sorted(interesting),
                           average="macro", zero_division=0)
    assert metrics.miou(pred, truth, valid, k, labels) != pytest.approx(capped, abs=1e-9)
    # scoring the ROI only would differ too
    roi = metrics.roi_discrete(truth, labels) & valid
    assert metrics.miou(pred, truth, roi, k, labels) != pytest.approx(ref_iou, abs=1e-9)


def test_miou_is_nan_when_no_interesting_class_occurs():
    truth = np.array([1, 1, 0])
    assert math.isnan(metrics.miou(truth, truth, np.ones(3, bool), 3, np.array([2])))
    assert math.isnan(metrics.f1(truth, truth, np.ones(3, bool), 3, np.array([2])))


def test_empty_roi_gives_nan_for_every_metric():
    n = 5
    roi = np.zeros(n, bool)
    x = np.linspace(0.1, 0.9, n)
    lab = np.arange(n) % 3
    assert math.isnan(metrics.unc_continuous(x, x + 1, roi))
    assert math.isnan(metrics.unc_discrete(x, x + 1, roi))
    assert math.isnan(metrics.rmse(x, x[::-1], roi))
    assert math.isnan(metrics.mll(x, x, x[::-1], roi))
    assert math.isnan(metrics.miou(lab, lab, roi, 3, np.array([0, 2])))
    assert math.isnan(metrics.f1(lab, lab, roi, 3, np.array([0, 2])))
