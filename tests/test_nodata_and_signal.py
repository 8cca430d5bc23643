"""No-data cells are out of planning; a formulation that gives no signal is visible; the II
can be recomputed from steps.parquet alone.

Worked by hand or by code independent of the code under test (the II integral below is
written out from its definition, not by calling :func:`ippbench.metrics.information_integral`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from ippbench.conformance import small_mission
from ippbench.episode import run_episode
from ippbench.formulations import make_formulation
from ippbench.mission import Mission
from ippbench.planner import break_ties, exploration_gains, one_step_rewards
from ippbench.registry import registry

from cli_helpers import SMALL, cli, run_dirs


def half_masked(feature: str) -> Mission:
    """A small mission whose left half of the map (columns < G/2) has no data."""
    m = small_mission(feature, index=1)
    g = m.spec.grid.size
    cols = np.arange(g * g) % g
    observable = cols >= g // 2
    return Mission(replace(m.spec, observable=observable), m.truth, valid=observable)


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_no_data_half_is_never_measured_nor_rewarded(feature):
    mission = half_masked(feature)
    observable = mission.spec.observable
    ctx = mission.reset(seed=3)
    for name in ("ours", "prev"):
        form = make_formulation(name, mission.spec)
        _, weights = form.reward_terms(mission.belief)
        assert np.all(weights[~observable] == 0), name
        assert np.any(weights[observable] > 0), name
    # fly greedy to the end: every measurement lies on observable cells
    planner = registry.make("greedy")
    form = make_formulation("ours", mission.spec)
    planner.reset(mission.spec, form, np.random.default_rng(0))
    ctx = mission.context()
    measured = np.zeros(len(observable), bool)
    while not mission.done:
        out = mission.step(planner.plan(ctx))
        measured[out.measurement.sites.cells] = True
        ctx = mission.context()
    assert measured.any()
    assert not measured[~observable].any()
    if feature == "discrete":
        # cells are independent: a cell never measured keeps its prior exactly
        k = mission.spec.n_classes
        np.testing.assert_array_equal(mission.belief.probs[~observable], 1.0 / k)


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
@pytest.mark.parametrize("name", ["ours", "prev"])
def test_policy_state_shows_nothing_to_learn_on_no_data(feature, name):
    """A policy's state: uncertainty (and, under ours, interest) 0 on no-data cells, the
    belief's own values elsewhere; on a fully observable mission, the belief's values."""
    mission = half_masked(feature)
    observable = mission.spec.observable
    mission.reset(seed=3)
    belief = mission.belief
    g = mission.spec.grid.size
    if name == "ours":
        raw = [belief.interest_probability(),
               belief.uncertainty("variance" if feature == "continuous" else "entropy")]
        zeroed = [0, 1]
    elif feature == "continuous":
        raw, zeroed = [belief.mean, belief.variance], [1]
    else:
        raw = [*belief.probs.T, belief.uncertainty("entropy")]
        zeroed = [len(raw) - 1]
    assert np.all(raw[zeroed[-1]][~observable] > 0)  # the prior's uncertainty is there
    pos = np.zeros(2)  # the pose enters the vector only
    masked = make_formulation(name, mission.spec).state(belief, pos, 100.0).grid
    full_spec = replace(mission.spec, observable=None)
    full = make_formulation(name, full_spec).state(belief, pos, 100.0).grid
    for c, channel in enumerate(raw):
        np.testing.assert_array_equal(full[c], channel.reshape(g, g))
        want = np.where(observable, channel, 0.0) if c in zeroed else channel
        np.testing.assert_array_equal(masked[c], want.reshape(g, g))


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_a_move_over_no_data_only_measures_nothing_and_is_worth_nothing(feature):
    mission = half_masked(feature)
    g, lat = mission.spec.grid.size, mission.spec.lattice
    # a move whose whole segment lies above the masked half (x below the grid's middle;
    # the camera footprint at 4 m altitude is narrower than the masked half)
    ctx = mission.reset(seed=0)
    left = np.flatnonzero(lat.position_m(np.array([[0, j] for j in range(lat.n)]))[:, 1]
                          < 0.25 * mission.spec.grid.side_m)
    assert len(left) >= 1 and g >= 8
    origin = (1, int(left[0]))
    moves = mission.spec.actions.moves
    vertical = [a for a, (di, dj) in enumerate(moves) if dj == 0 and di != 0]
    ok = [a for a in vertical if mission.spec.lattice.contains(np.array(origin) + moves[a])]
    assert ok
    for a in ok:
        assert len(ctx.sites(a, origin)) == 0
    for name in ("ours", "prev"):
        form = make_formulation(name, mission.spec)
        r = one_step_rewards(ctx, form, np.array(ok), ctx.belief, origin)
        np.testing.assert_array_equal(r, 0.0)


def test_prev_c_with_an_empty_approximate_roi_warns_and_counts_zero_reward_steps(
        tmp_path, capsys):
    # a synthetic raster, run with a data-derived-looking prior far below f_th: prior mean
    # 0.1, sigma 0.1, beta 1 -> mu + beta sigma = 0.2 < f_th = 0.4 on every cell, so prev-C's
    # approximate ROI is empty and every move is worth 0 -- at least on the first step
    rng = np.random.default_rng(0)
    raster = np.cumsum(np.cumsum(rng.normal(size=(40, 40)), 0), 1)
    np.save(tmp_path / "t.npy", raster)
    code, _, err = cli(capsys, "run", *SMALL, "planner=greedy", "formulation=prev",
                         "mission.name=synthetic_raster", "mission.terrain.source=raster",
                         f"mission.terrain.path={tmp_path}/t.npy",
                         "mission.terrain.cell_size_m=0.5", "mission.prior_mean=0.1",
                         "mission.signal_var=0.01", "n_missions=2",
                         f"results_dir={tmp_path}/r")
    assert code == 0, err
    assert "the formulation gave no signal" in err
    (run,) = run_dirs(tmp_path / "r")
    ep = pd.read_parquet(run / "episodes.parquet")
    st = pd.read_parquet(run / "steps.parquet")
    assert (ep["zero_reward_steps"] >= 1).all()
    assert ep["zero_reward_steps"].tolist() == \
        st[st["step"] > 0].groupby("mission_index")["zero_reward"].sum().tolist()
    assert not st.loc[st["step"] == 0, "zero_reward"].any()


def test_ordinary_run_has_no_zero_reward_steps_and_no_warning(tmp_path, capsys):
    code, _, err = cli(capsys, "run", *SMALL, "planner=greedy", "n_missions=2",
                       f"results_dir={tmp_path}")
    assert code == 0, err
    assert "no signal" not in err
    (run,) = run_dirs(tmp_path)
    assert (pd.read_parquet(run / "episodes.parquet")["zero_reward_steps"] == 0).all()


def test_tie_break_prefers_the_move_that_learns_most_then_the_lowest_index():
    mission = small_mission("continuous", index=2)
    ctx = mission.reset(seed=0)
    form = make_formulation("ours", mission.spec)
    valid = np.flatnonzero(ctx.valid_mask)
    gains = exploration_gains(ctx, form, valid)
    # all formulation scores tied: the exploration gain decides
    assert valid[break_ties(ctx, form, valid, np.zeros(len(valid)))] == \
        valid[int(np.argmax(gains))]
    # a strict best score wins whatever the gains
    scores = np.zeros(len(valid))
    scores[3] = 1.0
    assert break_ties(ctx, form, valid, scores) == 3
    # gains tied too (two copies of one action): the lowest index
    twice = np.array([valid[5], valid[5]])
    assert break_ties(ctx, form, twice, np.zeros(2)) == 0


def _ii_by_hand(budget_s: float, points: list[tuple[float, float]], hold: bool) -> float:
    """1 - (1/B) * integral of the Unc. curve, from the definition: the curve starts at
    (0, points[0]) and is held at its last value up to B; between points it is held
    (camera: an image counts from its capture) or linear (point samples)."""
    area, (b_prev, u_prev) = 0.0, points[0]
    for b, u in points[1:]:
        area += (b - b_prev) * (u_prev if hold else 0.5 * (u_prev + u))
        b_prev, u_prev = b, u
    area += (budget_s - b_prev) * u_prev
    return 1.0 - area / budget_s


def _greedy_tables(capsys, tmp_path, *overrides: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Episodes (indexed by mission) and steps of 3 small greedy missions, from the files."""
    code, _, err = cli(capsys, "run", *SMALL, *overrides, "planner=greedy", "n_missions=3",
                       f"results_dir={tmp_path}")
    assert code == 0, err
    (run,) = run_dirs(tmp_path)
    return (pd.read_parquet(run / "episodes.parquet").set_index("mission_index"),
            pd.read_parquet(run / "steps.parquet"))


def test_camera_ii_is_recomputed_from_steps_parquet(tmp_path, capsys):
    ep, st = _greedy_tables(capsys, tmp_path, "mission=discrete")
    for i, rows in st.groupby("mission_index"):
        rows = rows.sort_values("step")
        points = [(0.0, float(rows["unc"].iloc[0]))]
        for b, u in zip(rows["capture_budget_s"], rows["capture_unc"], strict=True):
            points += list(zip(map(float, b), map(float, u), strict=True))
        n_images = len(points) - 1
        assert n_images >= rows["step"].max()  # at least one image per move
        # an image's Unc. is the step's once the step's last image is in
        last = rows[rows["capture_unc"].map(len) > 0]
        np.testing.assert_allclose([u[-1] for u in last["capture_unc"]], last["unc"])
        budget = float(ep.loc[i, "budget_s"])
        assert ep.loc[i, "ii"] == pytest.approx(_ii_by_hand(budget, points, True), abs=1e-12)
        # counting each step's images at its arrival instead (a real bug) differs
        arrival = [(0.0, points[0][1]), *zip(rows["budget_used_s"].iloc[1:],
                                              rows["unc"].iloc[1:], strict=True)]
        assert abs(ep.loc[i, "ii"] - _ii_by_hand(budget, arrival, True)) > 1e-4


def test_point_sensor_ii_is_recomputed_from_steps_parquet(tmp_path, capsys):
    ep, st = _greedy_tables(capsys, tmp_path)
    for i, rows in st.groupby("mission_index"):
        rows = rows.sort_values("step")
        assert rows["capture_budget_s"].map(len).sum() == 0  # point samples: the steps
        points = list(zip(rows["budget_used_s"].astype(float), rows["unc"].astype(float),
                          strict=True))
        budget = float(ep.loc[i, "budget_s"])
        # the episode integrates on a 1 s grid; the exact integral of the same piecewise
        # linear curve differs by far less than the metric's resolution
        assert ep.loc[i, "ii"] == pytest.approx(_ii_by_hand(budget, points, False), abs=2e-3)
        by_index = [(float(k), u) for k, (_, u) in enumerate(points)]
        assert abs(ep.loc[i, "ii"] - _ii_by_hand(budget, by_index, False)) > 5e-3


def test_run_episode_zero_reward_flag_matches_a_direct_look_ahead():
    mission = small_mission("continuous", index=0)
    form = make_formulation("prev", replace(mission.spec), beta=1.0)
    res = run_episode(mission, registry.make("greedy"), form, 1, 2)
    assert all(r["zero_reward"] is False for r in res.steps)
    assert res.summary["zero_reward_steps"] == 0


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_look_ahead_sites_are_what_the_mission_measures_with_the_carry(feature):
    # fly random valid moves: at every step the context's sites of the chosen move (at the
    # pose's carry) are exactly the sites the mission measures, and the captures over the
    # whole mission are one per spacing of path flown
    mission = small_mission(feature, index=3)
    ctx = mission.reset(seed=0)
    rng = np.random.default_rng(1)
    flown, captures = 0.0, 0
    while not mission.done:
        a = int(rng.choice(np.flatnonzero(ctx.valid_mask)))
        want = ctx.sites(a)
        out = mission.step(a)
        np.testing.assert_array_equal(out.measurement.sites.cells, want.cells)
        np.testing.assert_array_equal(out.measurement.sites.frac, want.frac)
        flown += float(mission.spec.move_lengths_m[a])
        captures += len(np.unique(want.frac))
        ctx = mission.context()
    assert captures == int(flown / mission.sensor.spacing_m + 1e-9)


def test_table_readme_shows_map_calibration_and_steps_without_signal():
    from ippbench.reproduce import calibration_lines, signal_lines

    ep = pd.DataFrame({
        "mission": ["r", "r", "r"], "protocol": ["static"] * 3, "label": ["a", "a", "b"],
        "formulation": ["prev"] * 3, "feature": ["continuous"] * 3,
        "ii": [0.6, 0.7, 0.3], "rmse": [0.3, 0.1, 0.1], "prior_rmse": [0.1, 0.1, 0.2],
        "z_rms": [3.0, 4.0, 1.0], "zero_reward_steps": [5, 0, 0], "n_steps": [10, 10, 10]})
    cal = "\n".join(calibration_lines(ep))
    # a: II (60 + 70)/2 = 65.00, RMSE (0.3 + 0.1)/2 / 0.1 = 2.00, z-RMS 3.50
    assert "| r | static | a | prev | 65.00 | 2.00 | 3.50 |" in cal
    assert "| r | static | b | prev | 30.00 | 0.50 | 1.00 |" in cal
    sig = "\n".join(signal_lines(ep))
    assert "r / static / a / prev: 5 of 20 steps, in 1 of 2 missions" in sig
    assert "/ b /" not in sig
    assert signal_lines(ep.assign(zero_reward_steps=0)) == []


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_gives_no_signal_is_the_all_moves_look_ahead_also_when_the_first_move_is_worthless(
        feature):
    """``gives_no_signal`` answers from one move when that move is clearly worth something;
    its answer must be the definition's (every valid move's one-step reward at most
    ``ZERO_REWARD``) at every pose, including poses whose first valid move is worth nothing
    while another is not (here: the first move points into the no-data half)."""
    from ippbench.episode import ZERO_REWARD, gives_no_signal

    mission = half_masked(feature)
    g = mission.spec.grid.size
    fallback_seen = 0
    for name in ("ours", "prev"):
        form = make_formulation(name, mission.spec)
        ctx = mission.reset(seed=0)
        lattice = mission.spec.lattice
        for lattice_point in np.ndindex(lattice.n, lattice.n):
            pose = np.array(lattice_point)
            if lattice.position_m(pose)[0] > 0.75 * lattice.side_m:
                continue  # far inside the observable half: every move is worth something
            probe = replace(ctx, position=lattice_point,
                            valid_mask=mission.spec.valid_mask(pose, ctx.budget_left_s))
            valid = np.flatnonzero(probe.valid_mask)
            r = one_step_rewards(probe, form, valid, probe.belief)
            assert gives_no_signal(probe, form) == bool(np.all(r <= ZERO_REWARD))
            fallback_seen += bool(r[0] <= 2 * ZERO_REWARD and np.any(r > ZERO_REWARD))
    assert g > 1 and fallback_seen > 0
