"""Batched path look-ahead (``simulate_paths``) and CMA-ES's batched objective against the
one-path-at-a-time definitions they replace."""

from __future__ import annotations

import numpy as np
import pytest

from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.registry import registry
from ippbench.sensors import PathSites, Sites

MISSIONS = {
    "kf": MissionConfig(),
    "gp": MissionConfig(map="gp"),
    "discrete": MissionConfig(name="discrete", feature="discrete", map="categorical",
                              sensor=SensorConfig(kind="camera")),
}


def flown(kind: str, steps: int = 3):
    """A mission after ``steps`` real moves (so the belief is not the prior)."""
    mission = build_mission(MISSIONS[kind], ProtocolConfig(), 0, 1)
    ctx = mission.reset(seed=1)
    for _ in range(steps):
        mission.step(int(np.flatnonzero(ctx.valid_mask)[-1]))
        ctx = mission.context()
    return mission, ctx


def random_paths(ctx, rng, b=9, h=4):
    paths = np.clip(ctx.position_m + rng.normal(0.0, 8.0, (b, h, 2)), 0.0, 50.0)
    paths[1, 2] = paths[1, 1]  # a zero-length segment
    paths[2] = [[0.0, 0.0], [50.0, 50.0], [0.0, 50.0], [50.0, 0.0]]  # runs over the budget
    return paths


def as_path_sites(ctx, paths):
    b, h = paths.shape[:2]
    starts = np.concatenate([np.broadcast_to(ctx.position_m, (b, 1, 2)), paths[:, :-1]], 1)
    path, step = np.nonzero(np.ones((b, h), bool))
    sites, seg = ctx.sensor.segments_sites(starts[path, step], paths[path, step])
    return PathSites(sites, path[seg], step[seg], b, h), starts


@pytest.mark.parametrize("kind", ["kf", "gp", "discrete"])
@pytest.mark.parametrize("from_view", [False, True])
def test_simulate_paths_equals_chained_simulate(kind, from_view):
    _, ctx = flown(kind)
    rng = np.random.default_rng(4)
    paths = random_paths(ctx, rng)
    ps, starts = as_path_sites(ctx, paths)
    origin = ctx.belief
    if from_view:  # a look-ahead of a look-ahead (an earlier simulated move)
        east = ctx.position_m + np.array([5.0, 0.0])
        origin = origin.simulate(ctx.sensor.sites(ctx.position_m, east))
    states = origin.simulate_paths(ps)
    measure = "variance" if kind != "discrete" else "exp_entropy"
    for b in range(len(paths)):
        view = origin
        np.testing.assert_allclose(states.step(0).uncertainty(measure)[b],
                                   view.uncertainty(measure), rtol=0, atol=1e-12)
        for j in range(paths.shape[1]):
            view = view.simulate(ctx.sensor.sites(starts[b, j], paths[b, j]))
            np.testing.assert_allclose(states.step(j + 1).uncertainty(measure)[b],
                                       view.uncertainty(measure), rtol=0, atol=1e-10)
            p_i = states.step(j + 1).interest_probability()  # (B, n), or (n,) if shared
            np.testing.assert_allclose(np.broadcast_to(p_i, (len(paths), p_i.shape[-1]))[b],
                                       view.interest_probability(), rtol=0, atol=1e-9)


def test_padded_slots_add_nothing():
    """A path with no sites next to a long one: its states stay the belief's."""
    _, ctx = flown("kf")
    long = ctx.sensor.sites(ctx.position_m, ctx.position_m + np.array([10.0, 0.0]))
    ps = PathSites(long, np.ones(len(long), np.int64), np.zeros(len(long), np.int64), 2, 1)
    states = ctx.belief.simulate_paths(ps)
    np.testing.assert_array_equal(states.variance[0, 1], ctx.belief.variance)
    assert np.all(states.variance[1, 1] <= ctx.belief.variance)
    assert (states.variance[1, 1] < ctx.belief.variance - 1e-6).any()
    assert isinstance(long, Sites)


@pytest.mark.parametrize(("kind", "form"), [("kf", "ours"), ("kf", "prev"), ("gp", "ours"),
                                            ("discrete", "ours"), ("discrete", "prev")])
def test_cmaes_batched_objective_equals_path_value(kind, form):
    mission, ctx = flown(kind)
    planner = registry.make("cmaes")
    planner.reset(mission.spec, make_formulation(form, mission.spec), np.random.default_rng(0))
    paths = random_paths(ctx, np.random.default_rng(5))
    got = planner.path_values(ctx, paths)
    want = np.array([planner.path_value(ctx, p) for p in paths])
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-13)
    assert want[2] != 0.0 or want.any()  # the truncated path still scores its prefix


def test_first_best_breaks_ties_below_round_off_to_the_lowest_index():
    from ippbench.planner import first_best

    assert first_best(np.array([1.0, 3.0, 3.0 * (1 + 1e-13), 2.0])) == 1  # fp noise: a tie
    assert first_best(np.array([1.0, 3.0, 3.0 * (1 + 1e-6), 2.0])) == 2  # a real difference
    assert first_best(np.array([-2.0, -1.0, -1.0 - 1e-14])) == 1
    assert first_best(np.array([0.0, 0.0])) == 0


@pytest.mark.parametrize("kind", ["kf", "discrete"])
def test_one_step_rewards_equal_the_views_rewards(kind):
    from ippbench.planner import one_step_rewards

    mission, ctx = flown(kind)
    form = make_formulation("ours", mission.spec)
    valid = np.flatnonzero(ctx.valid_mask)
    views = ctx.belief.simulate_many([ctx.sites(int(a)) for a in valid])
    np.testing.assert_allclose(one_step_rewards(ctx, form, valid, ctx.belief),
                               form.rewards(ctx.belief, views), rtol=1e-12, atol=1e-12)


def test_repeated_cells_of_a_segment_are_merged_exactly():
    """A kf site is its cell: repeats within a segment merge into one site (fewer sites
    to factorise), and the states equal the unmerged chain of simulate() calls."""
    from ippbench.maps.gaussian import _merge_repeated_cells

    _, ctx = flown("kf")
    paths = random_paths(ctx, np.random.default_rng(8))
    ps, starts = as_path_sites(ctx, paths)
    merged = _merge_repeated_cells(ps)
    assert len(merged.sites) < len(ps.sites)  # 1.25 m samples on 1.56 m cells repeat
    states = ctx.belief.simulate_paths(ps)
    for b in (0, 3):
        view = ctx.belief
        for j in range(paths.shape[1]):
            view = view.simulate(ctx.sensor.sites(starts[b, j], paths[b, j]))
        np.testing.assert_allclose(states.variance[b, -1], view.variance, rtol=0, atol=1e-12)


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_one_step_batches_equal_one_step_batch(feature):
    """one_step_batches (the fans of several points together) builds, point by point, the
    batch one_step_batch builds: the same sites to the bit, paths and steps."""
    from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig
    from ippbench.missions.builders import build_mission
    from ippbench.planner import one_step_batch, one_step_batches

    cfg = MissionConfig(grid_size=16) if feature == "continuous" else MissionConfig(
        name="discrete", feature="discrete", map="categorical", grid_size=16,
        sensor=SensorConfig(kind="camera"))
    mission = build_mission(cfg, ProtocolConfig(), 0, 0)
    ctx = mission.reset(seed=0)
    lattice, moves = mission.spec.lattice, mission.spec.actions.moves
    rng = np.random.default_rng(1)
    points = rng.integers(0, lattice.n, (9, 2))
    carries = [0.0 if k % 3 == 0 else float(rng.random() * 4) for k in range(len(points))]
    sets = [np.flatnonzero(lattice.contains(p + moves)) for p in points]
    for got, p, c, acts in zip(one_step_batches(ctx, sets, points, carries), points, carries,
                               sets, strict=True):
        want = one_step_batch(ctx, acts, p, c)
        assert (got.n_paths, got.n_steps) == (want.n_paths, want.n_steps)
        np.testing.assert_array_equal(got.path, want.path)
        np.testing.assert_array_equal(got.step, want.step)
        for name in ("cells", "xy", "frac", "noise_var"):
            assert getattr(got.sites, name).tobytes() == getattr(want.sites, name).tobytes()


@pytest.mark.parametrize("first", ["step", "batch"])
def test_categorical_step_uncertainty_equals_its_batch_slice(first):
    """A step of an expected categorical batch asked before its batch looks up its own
    states only; either way round, its uncertainty is the batch's slice to the bit."""
    _, ctx = flown("discrete")
    rng = np.random.default_rng(2)
    ps, _ = as_path_sites(ctx, random_paths(ctx, rng))
    view = ctx.belief.simulate(ctx.sites(int(np.flatnonzero(ctx.valid_mask)[0])))
    for measure in ("entropy", "exp_entropy"):
        states, fresh = view.simulate_paths(ps), view.simulate_paths(ps)
        if first == "step":
            got = states.step(2).uncertainty(measure)
            want = fresh.uncertainty(measure)[:, 2]
        else:
            want = states.uncertainty(measure)[:, 2]
            got = states.step(2).uncertainty(measure)
        assert got.shape == want.shape
        assert got.tobytes() == want.tobytes()
