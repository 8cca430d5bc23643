"""Pins of CMA-ES behaviour that no other test held: the objective's edge cases, the
sequential greedy initialisation step by step, the search's start, objective, stopping
and choice of the best path, the parameter errors, and two map messages.

The missions are :func:`~ippbench.conformance.small_mission_config`'s (20 m terrain, 4 m
lattice at 2, 6, 10, 14, 18 m, moves of at most 2 lattice steps, v = 5 m/s, a = 3 m/s²:
a move of ``d`` <= 8.3 m takes ``t = 2·sqrt(d/a)``, 2.309 s for 4 m, 3.266 s for 8 m), some
with another lattice or sensor spacing. References are computed one
move at a time from the map's own ``simulate`` and the formulation's ``reward``, the
definition the docstrings give, not through the planner's batched code.
"""

from __future__ import annotations

import dataclasses
import warnings

import cma
import numpy as np
import pytest

from ippbench.config import ProtocolConfig
from ippbench.conformance import small_mission, small_mission_config
from ippbench.errors import IppbenchError
from ippbench.formulations import PrevFormulation, make_formulation
from ippbench.maps.entropy import uncertainty_of
from ippbench.missions.builders import build_mission
from ippbench.planners import cmaes as cmaes_module
from ippbench.registry import registry

pytestmark = pytest.mark.unit


def flight_time(d_m: float) -> float:
    """Rest-to-rest flight time of the small missions below 8.3 m (no cruise), seconds."""
    return 2 * np.sqrt(d_m / 3.0)


def mission(feature: str = "continuous", *, lattice_m: float = 4.0, sensor_m: float = 2.0,
            budget_s: float = 60.0):
    cfg = small_mission_config(feature, budget_s=budget_s)
    cfg = dataclasses.replace(cfg, lattice_spacing_m=lattice_m)
    if feature == "continuous":
        cfg = dataclasses.replace(cfg, sensor=dataclasses.replace(cfg.sensor,
                                                                  spacing_m=sensor_m))
    return build_mission(cfg, ProtocolConfig(), 0, 0)


def context(m, position, *, budget_s=None, carry_m=None, fly=()):
    """``m`` reset with seed 0, the actions ``fly`` flown (a belief with measurements), then
    the pose, budget and carry replaced."""
    ctx = m.reset(seed=0)
    for a in fly:
        m.step(a)
    ctx = m.context()
    budget = ctx.budget_left_s if budget_s is None else budget_s
    ctx = dataclasses.replace(ctx, position=tuple(position), budget_left_s=budget,
                              carry_m=ctx.carry_m if carry_m is None else carry_m)
    return dataclasses.replace(ctx, valid_mask=m.spec.valid_mask(position, budget))


def planner_for(m, formulation=None, **params):
    params = {"horizon": 2, "popsize": 6, "max_iter": 5, **params}
    planner = registry.make("cmaes", **params)
    planner.reset(m.spec, formulation or make_formulation("ours", m.spec),
                  np.random.default_rng(0))
    return planner


def move_index(spec, di: int, dj: int) -> int:
    return int(np.flatnonzero((spec.actions.moves == (di, dj)).all(axis=1))[0])


# --- the objective: path_value and path_values ----------------------------------------------

def segment_values(ctx, formulation, waypoints_m):
    """Reward and flight time of each segment of a path, one simulate at a time."""
    view, prev, carry, out = ctx.belief, ctx.position_m, ctx.carry_m, []
    for wp in np.asarray(waypoints_m, float):
        d = float(np.hypot(*(wp - prev)))
        after = view.simulate(ctx.sensor.sites(prev, wp, carry))
        out.append((formulation.reward(view, after), flight_time(d)))
        view, prev, carry = after, wp, float(ctx.sensor.carry_after(d, carry))
    return out


def test_a_short_hop_is_worth_its_reward_per_second():
    # from (10, 10) with 1.8 m flown since the last sample: a 0.5 m hop samples once
    # (0.2 m in) and takes 2·sqrt(0.5/3) = 0.816 s, under one second
    m = mission()
    ctx = context(m, (2, 2), carry_m=1.8)
    planner = planner_for(m)
    hop = np.array([[10.5, 10.0]])
    [(r, t)] = segment_values(ctx, planner.formulation, hop)
    assert t == pytest.approx(0.8165, abs=1e-4) and r > 0
    assert planner.path_value(ctx, hop) == pytest.approx(r / t, rel=1e-12)
    np.testing.assert_allclose(planner.path_values(ctx, hop[None]), [r / t], rtol=1e-10)


def test_a_path_that_never_moves_is_worth_zero():
    m = mission()
    ctx = context(m, (2, 2), carry_m=1.8)
    planner = planner_for(m)
    still = np.tile(ctx.position_m, (2, 1))
    assert planner.path_value(ctx, still) == 0.0
    values = planner.path_values(ctx, np.stack([still, still, still]))
    assert values.shape == (3,)
    np.testing.assert_array_equal(values, [0.0, 0.0, 0.0])


def test_a_batch_scores_a_still_path_zero_beside_a_moving_one_without_warnings():
    m = mission()
    ctx = context(m, (2, 2), carry_m=1.8)
    planner = planner_for(m)
    still = np.tile(ctx.position_m, (2, 1))
    moving = np.array([[14.0, 10.0], [14.0, 14.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0/0 computed for the still path
        values = planner.path_values(ctx, np.stack([still, moving]))
    (r1, t1), (r2, t2) = segment_values(ctx, planner.formulation, moving)
    np.testing.assert_allclose(values, [0.0, (r1 + r2) / (t1 + t2)], rtol=1e-10)


def test_the_objective_stops_at_the_first_segment_past_the_budget():
    # 4 s: the 4 m move (2.309 s) fits, the next 4 m (4.62 s in all) does not, so the value
    # is the first segment's reward over its own time, in both forms
    m = mission()
    ctx = context(m, (2, 2), budget_s=4.0)
    planner = planner_for(m)
    path = np.array([[14.0, 10.0], [18.0, 10.0]])
    [(r1, t1), _] = segment_values(ctx, planner.formulation, path)
    assert t1 == pytest.approx(2 * np.sqrt(4 / 3))
    assert planner.path_value(ctx, path) == pytest.approx(r1 / t1, rel=1e-12)
    np.testing.assert_allclose(planner.path_values(ctx, path[None]), [r1 / t1], rtol=1e-10)


def test_a_pause_mid_path_costs_no_budget():
    # the second waypoint repeats the first: no flight, no time; the budget fits both
    # moves with 0.5 s to spare, so the third segment counts
    m = mission()
    budget = 2 * flight_time(4.0) + 0.5
    ctx = context(m, (2, 2), budget_s=budget)
    planner = planner_for(m)
    path = np.array([[14.0, 10.0], [14.0, 10.0], [14.0, 14.0]])
    (r1, t1), (r0, _), (r2, t2) = segment_values(ctx, planner.formulation, path)
    assert r0 == 0.0
    want = (r1 + r2) / (t1 + t2)
    assert planner.path_value(ctx, path) == pytest.approx(want, rel=1e-12)
    np.testing.assert_allclose(planner.path_values(ctx, path[None]), [want], rtol=1e-10)


# --- decoding -------------------------------------------------------------------------------

def test_a_waypoint_as_near_to_two_moves_decodes_to_the_cheaper():
    # (16, 10) is 2 m from (14, 10) (one step, 2.309 s) and from (18, 10) (two, 3.266 s)
    m = mission()
    ctx = context(m, (2, 2))
    planner = planner_for(m)
    decoded, first = planner.decode(ctx, np.array([[[16.0, 10.0], [16.0, 10.0]]]))
    assert first.tolist() == [move_index(m.spec, 0, 1)]
    np.testing.assert_array_equal(decoded[0, 0], [14.0, 10.0])


def test_no_move_fits_decodes_to_staying_with_first_move_minus_one():
    m = mission()
    ctx = context(m, (2, 2), budget_s=1.0)  # the cheapest move takes 2.309 s
    planner = planner_for(m)
    decoded, first = planner.decode(ctx, np.array([[[14.0, 10.0], [18.0, 10.0]],
                                                   [[2.0, 2.0], [6.0, 6.0]]]))
    assert first.dtype == np.int64 and first.tolist() == [-1, -1]
    np.testing.assert_array_equal(decoded, np.full((2, 2, 2), 10.0))


# --- the greedy initialisation --------------------------------------------------------------

def greedy_by_hand(ctx, formulation, horizon):
    """The sequential greedy path, one simulate per candidate move: the best reward per
    second from the view after the moves before; where every move is worth 0 (the
    formulation weights nothing in reach), the most uncertainty removed per second.
    Asserts the best is unique (no tie rule needed)."""
    spec = ctx.spec
    view, pos, budget, carry = ctx.belief, np.array(ctx.position), ctx.budget_left_s, ctx.carry_m
    pts = []
    for _ in range(horizon):
        valid = np.flatnonzero(spec.valid_mask(pos, budget))
        if len(valid) == 0:
            break
        afters = [view.simulate(ctx.sites(a, pos, carry)) for a in valid]
        score = np.array([formulation.reward(view, v) for v in afters])
        if not score.any():
            measure, _ = formulation.reward_terms(view)
            score = np.array([(view.uncertainty(measure) - v.uncertainty(measure)).sum()
                              for v in afters])
        score = score / spec.action_costs_s[valid]
        order = np.argsort(score)
        assert score[order[-1]] - score[order[-2]] > 1e-6 * abs(score[order[-1]])
        k = int(order[-1])
        a = int(valid[k])
        view, budget = afters[k], budget - float(spec.action_costs_s[a])
        carry = float(ctx.sensor.carry_after(spec.move_lengths_m[a], carry))
        pos = pos + spec.actions.moves[a]
        pts.append(spec.lattice.position_m(pos))
    while len(pts) < horizon:
        pts.append(pts[-1] if pts else ctx.position_m)
    return np.array(pts)


@pytest.mark.parametrize(("position", "carry", "fly"), [
    ((1, 3), 2.5, (4, 0)),
    ((3, 1), 0.7, (4, 8)),
    ((2, 2), 1.9, (0, 1, 2)),
    ((1, 1), 0.0, (4, 0)),
])
def test_greedy_path_by_hand_with_a_carry_that_changes_every_move(position, carry, fly):
    # samples every 3 m on a 4 m lattice: how many samples a move takes depends on the
    # carry, so every step must be scored from its own pose, carry and look-ahead view
    m = mission(sensor_m=3.0)
    ctx = context(m, position, carry_m=carry, fly=fly)
    planner = planner_for(m, horizon=4)
    want = greedy_by_hand(ctx, planner.formulation, 4)
    np.testing.assert_allclose(planner.greedy_path(ctx), want, rtol=0, atol=1e-12)


class NothingOfInterest(PrevFormulation):
    """prev-C weighting no cell, as with an empty approximate ROI (μ + βσ < f_th
    everywhere), but on a belief with measurements, whose cells differ."""

    def cell_weights(self, before):
        measure, weights = super().cell_weights(before)
        return measure, np.zeros_like(weights)


@pytest.mark.parametrize(("position", "carry"), [((1, 3), 2.5), ((3, 2), 1.1)])
def test_greedy_path_by_hand_when_the_formulation_weights_nothing(position, carry):
    # every move is worth 0, so each step is chosen by the uncertainty it removes (the
    # tie-break), again from the step's own view, pose and carry
    m = mission(sensor_m=3.0)
    formulation = NothingOfInterest(m.spec)
    ctx = context(m, position, carry_m=carry, fly=(4,))
    planner = planner_for(m, formulation, horizon=3)
    want = greedy_by_hand(ctx, formulation, 3)
    np.testing.assert_allclose(planner.greedy_path(ctx), want, rtol=0, atol=1e-12)


def test_greedy_path_stops_where_the_budget_does_and_repeats_its_last_point():
    # 3 s: a two-step move (3.266 s) does not fit, a one-step move (2.309 s) does, and after
    # it 0.69 s are left: the path is that move, then its end point again
    m = mission()
    ctx = context(m, (2, 2), budget_s=3.0)
    planner = planner_for(m, horizon=3)
    path = planner.greedy_path(ctx)
    assert np.hypot(*(path[0] - ctx.position_m)) == pytest.approx(4.0)
    np.testing.assert_array_equal(path[1], path[0])
    np.testing.assert_array_equal(path[2], path[0])


def test_greedy_path_with_no_move_that_fits_stays_at_the_pose():
    m = mission()
    ctx = context(m, (2, 2), budget_s=1.0)
    planner = planner_for(m)
    np.testing.assert_array_equal(planner.greedy_path(ctx), [[10.0, 10.0], [10.0, 10.0]])


# --- the search -----------------------------------------------------------------------------

class Recorder:
    """Patches both engines (``cma.CMAEvolutionStrategy`` and the planner's
    ``VectorisedCMAES``) to keep every strategy made, as ``(x0, sigma0, popsize, strategy)``,
    and every ``tell``."""

    def __init__(self, monkeypatch):
        self.made, self.tells = [], []
        rec = self

        class RecordingCma(cma.CMAEvolutionStrategy):
            def __init__(self, x0, sigma0, opts):
                rec.made.append((np.array(x0, float), sigma0, int(opts["popsize"]), self))
                super().__init__(x0, sigma0, opts)

            def tell(self, xs, fs, *a, **k):
                rec.tells.append((np.array(xs, float), np.array(fs, float)))
                return super().tell(xs, fs, *a, **k)

        class RecordingVectorised(cmaes_module.VectorisedCMAES):
            def __init__(self, x0, sigma0, popsize, *a, **k):
                rec.made.append((np.array(x0, float), sigma0, popsize, self))
                super().__init__(x0, sigma0, popsize, *a, **k)

            def tell(self, xs, fs):
                rec.tells.append((np.array(xs, float), np.array(fs, float)))
                return super().tell(xs, fs)

        monkeypatch.setattr(cma, "CMAEvolutionStrategy", RecordingCma)
        monkeypatch.setattr(cmaes_module, "VectorisedCMAES", RecordingVectorised)


ENGINES = pytest.mark.parametrize("engine", ["vectorised", "pycma"])


SEARCHES = [  # the search beats greedy with a sample not first in its generation; in the
    # discrete one a later sample ties with the best at another path (the first is kept)
    pytest.param("continuous", 4.0, (4, 1), id="continuous"),
    pytest.param("discrete", 4.0, (4, 1), id="discrete"),
    pytest.param("continuous", 1.0, (0, 0), id="1m-lattice-corner"),  # points 0.5 m in
]


@ENGINES
@pytest.mark.parametrize(("feature", "lattice_m", "position"), SEARCHES)
def test_the_search_starts_at_greedy_and_maximises_the_decoded_objective(
        monkeypatch, feature, lattice_m, position, engine):
    m = mission(feature, lattice_m=lattice_m)
    ctx = context(m, position)
    planner = planner_for(m, engine=engine)
    rec = Recorder(monkeypatch)
    action = planner.plan(ctx)
    [(x0, sigma0, popsize, _)] = rec.made
    side = m.spec.grid.side_m
    to_phenotype = cma.transformations.BoxConstraintsLinQuadTransformation([[0.0, side]])
    init = planner.greedy_path(ctx)
    # the start: the mean's phenotype is the greedy path, sigma the parameter
    np.testing.assert_allclose(to_phenotype(x0.copy()), init.ravel(), rtol=0, atol=1e-9)
    assert sigma0 == 5.0 and popsize == 6
    assert 1 <= len(rec.tells) <= 5
    # every fitness told is minus the value of the sample's decoded phenotype (scored in
    # the same batches as the planner did, so the same floats), and the plan is the first
    # path of the highest value seen (greedy's first, then in sample order)
    cache: dict[bytes, float] = {}
    decoded, first = planner.decode(ctx, init[None])
    best = (planner.scored_values(ctx, decoded, cache)[0], decoded[0], int(first[0]))
    greedy_value, ties = best[0], []
    for xs, fs in rec.tells:
        phen = np.array([to_phenotype(x.copy()) for x in xs]).reshape(len(xs), -1, 2)
        decoded, first = planner.decode(ctx, phen)
        values = planner.scored_values(ctx, decoded, cache)
        np.testing.assert_array_equal(fs, -values)
        for v, path, a in zip(values, decoded, first, strict=True):
            if v > best[0]:
                best = (v, path, int(a))
            elif v == best[0] and not np.array_equal(path, best[1]):
                ties.append(int(a))
    assert planner.last_value == best[0]
    np.testing.assert_array_equal(planner.last_path_m, best[1])
    assert action == best[2]
    if lattice_m == 4.0:  # the search improved on greedy in these
        assert best[0] > greedy_value
    if feature == "discrete" and engine == "pycma":
        # a later path of the same value, with another first move (the loop that keeps the
        # first is the same for both engines; this fixture's cma search reaches such a tie)
        assert any(a != action for a in ties)


def stand_in_objective(planner, value_of):
    """Replace the planner's batched objective with ``value_of(decoded path)``."""
    def path_values(ctx, paths):
        return np.array([value_of(p) for p in paths], float)
    planner.path_values = path_values


def test_a_better_sample_is_taken_whatever_its_first_action_index():
    # an objective that prefers paths whose first move ends nearer (14, 6), the end of
    # action 0 (one step along +x) from (10, 6), where greedy starts along +y
    m = mission()
    ctx = context(m, (1, 2))
    planner = planner_for(m)
    assert int(planner.decode(ctx, planner.greedy_path(ctx)[None])[1][0]) != 0
    target = m.spec.lattice.position_m(np.array(ctx.position) + m.spec.actions.moves[0])
    np.testing.assert_array_equal(target, [14.0, 6.0])
    stand_in_objective(planner, lambda path: -float(np.hypot(*(path[0] - target))))
    assert planner.plan(ctx) == 0
    assert planner.last_value == 0.0


@ENGINES
def test_the_search_runs_while_values_differ_and_below_a_metre_of_step_size(monkeypatch,
                                                                             engine):
    # the discrete mission's values differ by far less than 1 per second from generation
    # 2 on, yet the search runs its 5 generations; with σ0 = 2 m the step size falls below
    # 1 m before the search stops on flat values
    m = mission("discrete")
    ctx = context(m, (4, 1))
    rec = Recorder(monkeypatch)
    planner_for(m, engine=engine).plan(ctx)
    assert len(rec.tells) == 5
    assert max(np.ptp(fs) for _, fs in rec.tells[1:]) < 1.0
    m = mission()
    ctx = context(m, (2, 1))
    rec = Recorder(monkeypatch)
    planner_for(m, max_iter=50, sigma0_m=2.0, engine=engine).plan(ctx)
    [(_, _, _, es)] = rec.made
    assert "tolx" not in es.stop() and es.sigma < 1.0


def test_a_cma_signals_file_in_the_working_directory_changes_nothing(monkeypatch, tmp_path):
    """cma reads options from ``cma_signals.in`` in the working directory at every
    ``stop()`` unless told not to; a stray file there must not change a plan (it would cut
    this search from 5 generations to 1). The engine that reads it: ``pycma``."""
    m = mission()
    ctx = context(m, (4, 1))
    rec = Recorder(monkeypatch)
    want = (planner_for(m, engine="pycma").plan(ctx), len(rec.tells))
    assert want[1] == 5
    monkeypatch.chdir(tmp_path)
    (tmp_path / "cma_signals.in").write_text("{'maxiter': 1}\n")
    rec = Recorder(monkeypatch)
    assert (planner_for(m, engine="pycma").plan(ctx), len(rec.tells)) == want


def test_a_strategy_from_the_evaluated_options_is_the_strategy_cma_builds(monkeypatch):
    """``new_strategy`` hands cma its own evaluated options from the second construction on
    (cma's option strings cost 1.7 ms a plan) and keeps no archive of the samples it sent
    (told with ``check_points=False``, as the planner does); the strategy must be the one
    cma builds from the plain options, told as cma recommends: the same evaluated options,
    and the same samples, means and step sizes generation after generation on the same
    random stream."""
    from ippbench.planners import cmaes

    monkeypatch.setattr(cmaes, "_EVALUATED_OPTIONS", {})
    x0 = np.linspace(0.0, 90.0, 8)

    def opts(seed):
        rng = np.random.default_rng(seed)
        return {"popsize": 12, "maxiter": 16, "seed": np.nan, "verbose": -9, "verb_log": 0,
                "verb_disp": 0, "tolfun": 1e-12, "tolx": 1e-6, "signals_filename": "",
                "randn": lambda lam, n: rng.standard_normal((lam, n))}

    def trajectory(es, **tell):
        out = []
        while not es.stop():
            xs = es.ask()
            es.tell(xs, [float(np.sum((x - 40.0) ** 2) + np.sin(x).sum()) for x in xs], **tell)
            out.append((np.array(xs), es.mean.copy(), es.sigma))
        return out, es.opts

    def same(a, b):
        return len(a) == len(b) and all(
            np.array_equal(xs, xs0) and np.array_equal(mean, mean0) and sigma == sigma0
            for (xs, mean, sigma), (xs0, mean0, sigma0) in zip(a, b, strict=True))

    first = cmaes.new_strategy(x0, 5.0, opts(1))  # evaluates and keeps the options
    assert len(cmaes._EVALUATED_OPTIONS) == 1
    want, want_opts = trajectory(cma.CMAEvolutionStrategy(x0, 5.0, opts(7)))
    got, got_opts = trajectory(cmaes.new_strategy(x0, 5.0, opts(7)), check_points=False)
    assert len(got) == len(want) == 16
    assert same(got, want)
    # without the archive, cma's default tell clips the samples it cannot tell from the
    # caller's: this search is one where that changes the trajectory
    assert not same(trajectory(cmaes.new_strategy(x0, 5.0, opts(7)))[0], want)
    assert {k: repr(v) for k, v in got_opts.items() if k != "randn"} == \
        {k: repr(v) for k, v in want_opts.items() if k != "randn"}
    # the kept options are a copy: a search that changed its own options changes no later one
    first.opts["popsize"] = 3
    assert cmaes.new_strategy(x0, 5.0, opts(7)).popsize == 12
    # other fixed options are another key, not the kept ones
    assert cmaes.new_strategy(x0, 5.0, {**opts(7), "popsize": 6}).popsize == 6


# --- parameters and messages ----------------------------------------------------------------

@pytest.mark.parametrize(("params", "message"), [
    ({"horizon": 0}, "planner.params.horizon must be an integer >= 1, got 0"),
    ({"max_iter": 0}, "planner.params.max_iter must be an integer >= 1, got 0"),
    ({"horizon": 2.5}, "planner.params.horizon must be an integer >= 1, got 2.5"),
    ({"popsize": 1}, "planner.params.popsize must be an integer >= 2, got 1"),
    ({"popsize": True}, "planner.params.popsize must be an integer >= 2, got True"),
    ({"max_iter": "32"}, "planner.params.max_iter must be an integer >= 1, got '32'"),
    ({"sigma0_m": 0.0}, "planner.params.sigma0_m must be a finite number > 0, got 0.0"),
    ({"engine": "cma"}, "planner.params.engine must be one of ['vectorised', 'pycma'], "
                        "got 'cma'"),
])
def test_parameter_errors_name_the_value_and_the_range(params, message):
    with pytest.raises(IppbenchError) as err:
        registry.make("cmaes", **params)
    assert str(err.value) == message


def test_the_smallest_parameters_are_accepted():
    planner = registry.make("cmaes", horizon=1, popsize=2, max_iter=1, sigma0_m=1e-3)
    assert (planner.params.horizon, planner.params.popsize, planner.params.max_iter) == (1, 2, 1)


def test_a_view_used_after_its_belief_was_updated_says_what_to_do():
    m = small_mission("continuous")
    ctx = m.reset(seed=0)
    view = ctx.belief.simulate(ctx.sites(0))
    m.step(1)
    with pytest.raises(RuntimeError) as err:
        _ = view.mean
    assert str(err.value) == ("look-ahead view used after its belief was updated; "
                              "simulate again from the updated belief")


def test_an_unknown_categorical_measure_names_it_and_the_known_ones():
    with pytest.raises(ValueError) as err:
        uncertainty_of(np.full((2, 3), 1 / 3), "variance")
    assert str(err.value) == "categorical maps measure 'entropy' or 'exp_entropy', not 'variance'"
