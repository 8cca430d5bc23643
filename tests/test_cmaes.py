"""CMA-ES scores the lattice path the UAV can fly (``CMAESPlanner.decode``).

The small test mission: 20 m terrain, 4 m lattice of 5×5 points at 2, 6, 10, 14, 18 m,
moves of at most 2 lattice steps. Flight time with v = 5 m/s, a = 3 m/s² (no cruise below
2·v²/(2a) = 8.3 m): ``t = 2·sqrt(d/a)``, so a 1-step move (4 m) costs 2·sqrt(4/3) = 2.309 s
and a 2-step move (8 m) 2·sqrt(8/3) = 3.266 s.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ippbench.conformance import small_mission
from ippbench.formulations import make_formulation
from ippbench.registry import registry

pytestmark = pytest.mark.unit

ONE_STEP_S, TWO_STEP_S = 2 * np.sqrt(4 / 3), 2 * np.sqrt(8 / 3)


def planner_at(feature: str, position=(2, 2), budget_s: float | None = None):
    """A reset CMA-ES planner and a context at lattice point ``position`` (centre: 10, 10 m)."""
    mission = small_mission(feature, budget_s=60.0)
    ctx = mission.reset(seed=0)
    ctx = dataclasses.replace(ctx, position=position,
                              budget_left_s=ctx.budget_left_s if budget_s is None else budget_s)
    ctx = dataclasses.replace(ctx, valid_mask=mission.spec.valid_mask(position,
                                                                     ctx.budget_left_s))
    planner = registry.make("cmaes", horizon=2, popsize=6, max_iter=5)
    planner.reset(mission.spec, make_formulation("ours", mission.spec), np.random.default_rng(0))
    return planner, ctx


def move_index(spec, di: int, dj: int) -> int:
    return int(np.flatnonzero((spec.actions.moves == (di, dj)).all(axis=1))[0])


def test_costs_of_the_worked_examples():
    planner, _ = planner_at("continuous")
    costs = planner.spec.action_costs_s
    assert costs[move_index(planner.spec, 0, 1)] == pytest.approx(ONE_STEP_S)
    assert costs[move_index(planner.spec, 0, 2)] == pytest.approx(TWO_STEP_S)


@pytest.mark.parametrize(("waypoint", "move"), [
    ((10.01, 10.0), (0, 1)),   # a hop of 1 cm: the nearest flyable move is one step along +x
    ((10.0, 10.0), (0, 1)),    # no hop at all: four 1-step moves tie at 4 m; index 0 is +x
    ((40.0, 10.0), (0, 2)),    # 30 m away: as far as one move reaches, 2 steps along +x
    ((10.0, 15.0), (1, 0)),    # +y is +row: (10, 14) is 1 m away
    ((13.0, 13.0), (1, 1)),    # the diagonal (14, 14) is 1.4 m away
])
def test_a_waypoint_decodes_to_the_nearest_flyable_move(waypoint, move):
    planner, ctx = planner_at("continuous")
    path = np.array([[waypoint, waypoint]], float)
    decoded, first = planner.decode(ctx, path)
    assert first[0] == move_index(planner.spec, *move)
    want = planner.spec.lattice.position_m(np.array([2, 2]) + np.array(move))
    np.testing.assert_allclose(decoded[0, 0], want)


def test_the_budget_limits_every_decoded_move():
    # 3 s: a 2-step move (3.27 s) no longer fits, a 1-step move (2.31 s) does, and after it
    # nothing fits (0.69 s left), so the second waypoint leaves the path where it is
    planner, ctx = planner_at("continuous", budget_s=3.0)
    decoded, first = planner.decode(ctx, np.array([[[40.0, 10.0], [40.0, 40.0]]]))
    assert first[0] == move_index(planner.spec, 0, 1)
    np.testing.assert_allclose(decoded[0], [[14.0, 10.0], [14.0, 10.0]])
    # the objective counts the one move: its reward over its 2.31 s
    value = planner.path_values(ctx, decoded)[0]
    assert value == pytest.approx(planner.path_value(ctx, decoded[0, :1]), rel=1e-12)


def test_chained_moves_start_from_the_previous_decoded_point():
    # from (18, 10) the second waypoint (18, 18) is 2 steps along +y (+row)
    planner, ctx = planner_at("continuous", budget_s=TWO_STEP_S + ONE_STEP_S + 0.2)
    decoded, _ = planner.decode(ctx, np.array([[[40.0, 10.0], [18.0, 18.0]]]))
    np.testing.assert_allclose(decoded[0], [[18.0, 10.0], [18.0, 14.0]])  # 2.5 s left: 1 step


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_decoded_random_paths_are_flyable(feature):
    planner, ctx = planner_at(feature, position=(0, 4), budget_s=20.0)
    spec, rng = planner.spec, np.random.default_rng(3)
    paths = rng.uniform(-5.0, 25.0, size=(50, 4, 2))
    decoded, first = planner.decode(ctx, paths)
    ij = np.rint((decoded[..., ::-1] - spec.lattice.origin_m) / spec.lattice.spacing_m)
    ij = np.concatenate([np.tile([[0, 4]], (50, 1, 1)), ij.astype(int)], axis=1)
    np.testing.assert_allclose(spec.lattice.position_m(ij[:, 1:]), decoded)  # on the lattice
    moves = {tuple(m) for m in spec.actions.moves}
    for b in range(50):
        spent = 0.0
        for k in range(4):
            step = tuple(ij[b, k + 1] - ij[b, k])
            if step == (0, 0):  # stays only when no move fits any more
                assert not spec.valid_mask(ij[b, k], 20.0 - spent).any()
                continue
            assert step in moves
            spent += spec.action_costs_s[move_index(spec, *step)]
        assert spent <= 20.0 + 1e-9
        assert first[b] == move_index(spec, *(ij[b, 1] - ij[b, 0]))


def nearest_flyable(spec, position, budget_s: float, waypoints) -> tuple[list, int]:
    """The decoding by its definition, one path and one waypoint at a time: the valid move
    (``spec.valid_mask``) whose destination lies nearest, ties to the cheaper move, then the
    lower index; no move when none is valid."""
    pos, points, first = np.asarray(position), [], -1
    for k, wp in enumerate(waypoints):
        valid = np.flatnonzero(spec.valid_mask(pos, budget_s))
        if len(valid):
            dist = [np.hypot(*(spec.lattice.position_m(pos + spec.actions.moves[a]) - wp))
                    for a in valid]
            a = int(valid[min(range(len(valid)), key=lambda i: (dist[i] * 1e3
                                                                 + spec.action_costs_s[valid[i]],
                                                                 i))])
            pos, budget_s = pos + spec.actions.moves[a], budget_s - spec.action_costs_s[a]
            first = a if k == 0 else first
        points.append(spec.lattice.position_m(pos))
    return points, first


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
@pytest.mark.parametrize(("position", "budget_s"), [((2, 2), 60.0), ((0, 4), 20.0),
                                                     ((4, 0), 5.0), ((1, 3), 2.0)])
def test_the_batched_decoding_is_the_definition_bit_for_bit(feature, position, budget_s):
    """``decode`` looks the lattice up in per-mission tables; it gives exactly the points
    and first moves of the decoding written out path by path."""
    planner, ctx = planner_at(feature, position=position, budget_s=budget_s)
    paths = np.random.default_rng(7).uniform(-5.0, 25.0, size=(40, 3, 2))
    decoded, first = planner.decode(ctx, paths)
    for b in range(len(paths)):
        points, want_first = nearest_flyable(planner.spec, position, budget_s, paths[b])
        assert np.array_equal(decoded[b], np.array(points)), b
        assert first[b] == want_first, b


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_the_greedy_initialisation_decodes_to_itself(feature):
    planner, ctx = planner_at(feature, position=(1, 3))
    init = planner.greedy_path(ctx)
    decoded, _ = planner.decode(ctx, init[None])
    np.testing.assert_allclose(decoded[0], init)


@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_the_plan_scored_is_the_plan_flown(feature):
    planner, ctx = planner_at(feature, position=(2, 1))
    action = planner.plan(ctx)
    assert ctx.valid_mask[action]
    spec = planner.spec
    flown_first = spec.lattice.position_m(spec.destination(ctx.position, action))
    np.testing.assert_allclose(planner.last_path_m[0], flown_first)
    decoded, _ = planner.decode(ctx, planner.last_path_m[None])
    np.testing.assert_allclose(decoded[0], planner.last_path_m)  # a flyable path already
    assert planner.last_value == pytest.approx(planner.path_value(ctx, planner.last_path_m),
                                               rel=1e-10)



def test_scored_values_runs_the_look_ahead_once_per_distinct_path(monkeypatch):
    planner, ctx = planner_at("continuous")
    rng = np.random.default_rng(3)
    decoded, _ = planner.decode(ctx, rng.uniform(0, 20, (4, 2, 2)))
    batch = decoded[[0, 1, 0, 2, 3, 1]]  # six samples, four distinct paths
    reference = planner.path_values(ctx, batch)
    scored = []
    original = planner.path_values

    def counting(ctx_, paths):
        scored.append(len(paths))
        return original(ctx_, paths)

    monkeypatch.setattr(planner, "path_values", counting)
    cache: dict[bytes, float] = {}
    got = planner.scored_values(ctx, batch, cache)
    np.testing.assert_allclose(got, reference, rtol=1e-12, atol=0)
    assert got[0] == got[2] and got[1] == got[5]
    assert scored == [len({row.tobytes() for row in batch})]
    planner.scored_values(ctx, decoded[[3, 2]], cache)  # all seen: no look-ahead at all
    assert scored == [4]


@pytest.mark.parametrize(("lb", "ub"), [(0.0, 160.0), (0.0, 100.0), (0.0, 0.5), (-3.0, 7.0),
                                       (2.0, 2.05)])
def test_population_box_transform_equals_cmas_own_bit_for_bit(lb, ub):
    """The planner maps the whole population with cma's box transformation at once; every
    value equals cma's per-solution result, inside, in the margins, at every boundary of
    its pieces and far outside, for bounds off 0 and narrower than cma's margins too."""
    import cma
    from cma.transformations import linquad_margin_width

    from ippbench.planners.cmaes import box_transform

    side = ub - lb
    al = min(side / 2, linquad_margin_width(lb))
    au = min(side / 2, linquad_margin_width(ub))
    edges = [lb, ub, lb + al, ub - au, lb - al, ub + au, lb - 2 * al - side / 2,
             ub + 2 * au + side / 2]
    rng = np.random.default_rng(0)
    genotypes = rng.normal((lb + ub) / 2, side * 3, size=(400, 8))
    genotypes[0] = [lb, ub, (lb + ub) / 2, lb - 1e-300, ub + 1e-12, lb - 10 * side,
                    ub + 10 * side, lb + side / 40]
    genotypes[1] = edges
    genotypes[2] = np.nextafter(edges, np.inf)
    genotypes[3] = np.nextafter(edges, -np.inf)
    cma_tf = cma.transformations.BoxConstraintsLinQuadTransformation([[lb, ub]])
    want = np.array([cma_tf(g.copy()) for g in genotypes])
    got = box_transform(genotypes, lb, ub)
    np.testing.assert_array_equal(got, want)
    assert got.min() >= lb and got.max() <= ub
    # integer genotypes are transformed as floats, as cma does
    ints = np.array([[int(lb) - 7, int(ub) + 3, int((lb + ub) / 2), 0]])
    np.testing.assert_array_equal(box_transform(ints, lb, ub),
                                  [cma_tf(list(map(int, ints[0])))])
    # the start: the inverse of a point in the bounds maps back onto it
    start = rng.uniform(lb, ub, size=8)
    np.testing.assert_allclose(box_transform(np.array([cma_tf.inverse(start)]), lb, ub)[0],
                               start, rtol=0, atol=1e-9 * max(side, 1.0))
