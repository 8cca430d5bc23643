"""Geometry, action set, budget masking and sensor models (DESIGN.md §3, §6)."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from ippbench.config import MissionConfig, ProtocolConfig, SensorConfig
from ippbench.errors import IppbenchError
from ippbench.geometry import ActionSet, Grid, Kinematics, Lattice, move_costs
from ippbench.maps import KalmanBelief
from ippbench.mission import Mission, MissionSpec, SensorSpec
from ippbench.missions.builders import build_mission
from ippbench.sensors import (
    CameraSensor,
    PointSensor,
    Sites,
    capture_count,
    capture_distances,
    carry_after,
    confusion_matrix,
    flip_probability,
)

pytestmark = pytest.mark.unit


# --- kinematics -------------------------------------------------------------------------------
@pytest.mark.parametrize(("d", "t"), [
    # v = a = 2: reaching v_max takes 1 s over 1 m, so for d >= 2 m:
    # t = 1 (accelerate) + 1 (brake) + (d - 2)/2 (cruise) = d/2 + 1
    (2.0, 2.0), (4.0, 3.0), (5.0, 3.5), (8.0, 5.0), (4 * np.sqrt(2), 2 * np.sqrt(2) + 1),
    # d < 2 m: accelerate to the midpoint, d/2 = a t1²/2 -> t1 = √(d/a); t = 2√(d/2)
    (0.5, 1.0), (1.0, 2 * np.sqrt(0.5)), (1.62, 2 * 0.9), (0.0, 0.0),
])
def test_trapezoidal_flight_time_v2_a2(d, t):
    assert Kinematics(2.0, 2.0).flight_time(d) == pytest.approx(t, abs=1e-12)


def test_flight_time_other_profile_and_vector():
    kin = Kinematics(v_max=3.0, a_max=1.0)
    # reaching 3 m/s at 1 m/s² takes 3 s over 4.5 m; d = 20: 2·3 s + (20 - 9)/3 s = 9.6667 s
    assert kin.flight_time(20.0) == pytest.approx(6 + 11 / 3, abs=1e-12)
    # d = 4 < 9: triangle profile, t = 2√(d/a) = 4
    assert kin.flight_time(4.0) == pytest.approx(4.0, abs=1e-12)
    out = Kinematics(2.0, 2.0).flight_time(np.array([1.0, 4.0]))
    assert isinstance(out, np.ndarray)
    np.testing.assert_allclose(out, [np.sqrt(2), 3.0])


def test_flight_time_continuous_at_cruise_threshold():
    kin = Kinematics(2.0, 2.0)
    assert kin.flight_time(2.0 - 1e-9) == pytest.approx(kin.flight_time(2.0 + 1e-9), abs=1e-8)


@pytest.mark.parametrize("d", [0.5, 5.0, 7.5, 8.0, 10.0, 20.0, 4 * np.sqrt(2)])
@pytest.mark.parametrize("kin", [Kinematics(5.0, 3.0), Kinematics(2.0, 2.0)])
def test_time_at_end_midpoint_and_monotone(kin, d):
    # the whole move takes flight_time(d)
    assert kin.time_at(d, d) == pytest.approx(kin.flight_time(d), abs=1e-12)
    assert kin.time_at(0.0, d) == 0.0
    # rest-to-rest trapezoid is symmetric in time: half the distance at half the time
    assert kin.time_at(d / 2, d) == pytest.approx(kin.flight_time(d) / 2, abs=1e-12)
    # and in general t(x) + t(d - x) = T
    x = np.linspace(0.0, d, 401)
    t = kin.time_at(x, d)
    assert isinstance(t, np.ndarray) and t.shape == x.shape
    np.testing.assert_allclose(t + t[::-1], kin.flight_time(d), atol=1e-12)
    # strictly increasing (the UAV never stops mid-move)
    assert np.all(np.diff(t) > 0)
    # independent reference: integrate the speed profile v(t) = min(a t, v_p, a (T - t))
    # (v_p = min(v_max, √(a d)) is the peak speed) and read back when each x is reached
    total = kin.flight_time(d)
    v_p = min(kin.v_max, np.sqrt(kin.a_max * d))
    ts = np.linspace(0.0, total, 200_001)
    v = np.minimum.reduce([kin.a_max * ts, np.full_like(ts, v_p), kin.a_max * (total - ts)])
    xs = np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2 * np.diff(ts))])
    assert xs[-1] == pytest.approx(d, rel=1e-6)
    pick = np.linspace(0, len(ts) - 1, 57).astype(int)
    np.testing.assert_allclose(kin.time_at(xs[pick], d), ts[pick], atol=2e-3)


def test_time_at_hand_values_v5_a3():
    kin = Kinematics(v_max=5.0, a_max=3.0)
    # reaching 5 m/s at 3 m/s² takes t_acc = 5/3 s over d_acc = 25/6 = 4.1667 m.
    # d = 20 m: T = 2·5/3 + (20 - 25/3)/5 = 10/3 + 7/3 = 17/3 s
    assert kin.flight_time(20.0) == pytest.approx(17 / 3, abs=1e-12)
    # accelerating: x = a t²/2 -> t(2 m) = √(2·2/3) = √(4/3)
    assert kin.time_at(2.0, 20.0) == pytest.approx(np.sqrt(4 / 3), abs=1e-12)
    # cruising: t(6 m) = 5/3 + (6 - 25/6)/5 = 5/3 + 11/30 = 61/30 s
    assert kin.time_at(6.0, 20.0) == pytest.approx(61 / 30, abs=1e-12)
    # braking: t(18 m) = T - √(2·2/3) = 17/3 - √(4/3)
    assert kin.time_at(18.0, 20.0) == pytest.approx(17 / 3 - np.sqrt(4 / 3), abs=1e-12)
    # 10 m move (one image at 5 m, one on arrival with 5 m spacing):
    # T = 10/3 + (10 - 25/3)/5 = 11/3 s; t(5 m) = 5/3 + (5 - 25/6)/5 = 11/6 s (cruise)
    assert kin.flight_time(10.0) == pytest.approx(11 / 3, abs=1e-12)
    assert kin.time_at(5.0, 10.0) == pytest.approx(11 / 6, abs=1e-12)
    # 5 m < 2 d_acc: triangle profile, T = 2√(2.5·2/3) = 2√(5/3); half-way at √(5/3)
    assert kin.time_at(2.5, 5.0) == pytest.approx(np.sqrt(5 / 3), abs=1e-12)
    assert kin.time_at(5.0, 5.0) == pytest.approx(2 * np.sqrt(5 / 3), abs=1e-12)


# --- action set -------------------------------------------------------------------------------
def test_action_set_radius_two_has_twelve_ordered_moves():
    moves = ActionSet(2.0).moves
    assert moves.shape == (12, 2)
    assert len({tuple(m) for m in moves}) == 12
    assert not any((m == 0).all() for m in moves)
    # by length, then by angle in the (x ~ dj, y ~ di) plane starting at +x
    expected = [(0, 1), (1, 0), (0, -1), (-1, 0),
                (1, 1), (1, -1), (-1, -1), (-1, 1),
                (0, 2), (2, 0), (0, -2), (-2, 0)]
    assert [tuple(int(v) for v in m) for m in moves] == expected
    # stable across instances
    np.testing.assert_array_equal(ActionSet(2.0).moves, moves)
    assert ActionSet(1.0).n_actions == 4
    assert ActionSet(1.5).n_actions == 8


def test_action_set_rejects_radius_below_one():
    with pytest.raises(IppbenchError, match="move_radius_steps"):
        ActionSet(0.5)


def test_move_costs():
    lat = Lattice(20.0, 4.0)
    costs = move_costs(lat, ActionSet(2.0), Kinematics(2.0, 2.0))
    # 4 m -> 3 s; 4√2 m -> 2√2 + 1 s; 8 m -> 5 s
    np.testing.assert_allclose(costs, [3.0] * 4 + [2 * np.sqrt(2) + 1] * 4 + [5.0] * 4)


# --- grid and lattice -------------------------------------------------------------------------
def test_grid_cell_of_and_centres():
    g = Grid(20.0, 10)  # 2 m cells
    # (x=3, y=15) -> col 1, row 7 -> 7·10 + 1 = 71; far border maps to the last cell
    np.testing.assert_array_equal(g.cell_of(np.array([[3.0, 15.0], [20.0, 20.0], [0, 0]])),
                                  [71, 99, 0])
    np.testing.assert_allclose(g.centres_m[71], [3.0, 15.0])
    np.testing.assert_allclose(g.centres[71], [0.15, 0.75])


def test_lattice_positions():
    lat = Lattice(20.0, 4.0)
    # n = 5 points per axis, origin (20 - 16)/2 = 2 m; (row 1, col 3) -> (x=14, y=6)
    assert lat.n == 5
    np.testing.assert_allclose(lat.position_m((1, 3)), [14.0, 6.0])
    assert lat.contains(np.array([4, 0])) and not lat.contains(np.array([5, 0]))


def _spec(start=(0, 0), budget_s=30.0) -> MissionSpec:
    return MissionSpec(feature="continuous", grid=Grid(20.0, 10), lattice=Lattice(20.0, 4.0),
                       actions=ActionSet(2.0), kinematics=Kinematics(2.0, 2.0),
                       budget_s=budget_s, map_kind="kf", sensor=SensorSpec(spacing_m=1.25),
                       start=start)


def test_valid_mask_off_lattice_and_budget():
    spec = _spec()
    moves = [tuple(int(v) for v in m) for m in spec.actions.moves]
    # corner (0, 0): only moves with di >= 0 and dj >= 0 stay on the lattice
    mask = spec.valid_mask((0, 0), 100.0)
    on = {(0, 1), (1, 0), (1, 1), (0, 2), (2, 0)}
    assert {m for m, ok in zip(moves, mask, strict=True) if ok} == on
    # 4 s left: 1-step moves (3 s) and diagonals (3.83 s) fit, 2-step moves (5 s) do not
    mask = spec.valid_mask((0, 0), 4.0)
    assert {m for m, ok in zip(moves, mask, strict=True) if ok} == {(0, 1), (1, 0), (1, 1)}
    # exactly the cost of a 1-step move still fits
    mask = spec.valid_mask((2, 2), 3.0)
    assert {m for m, ok in zip(moves, mask, strict=True) if ok} == {(0, 1), (1, 0), (0, -1),
                                                                    (-1, 0)}
    assert not spec.valid_mask((2, 2), 2.9).any()
    # centre of the 5×5 lattice with ample budget: all 12 moves
    assert spec.valid_mask((2, 2), 100.0).all()


def test_start_outside_lattice_refused():
    with pytest.raises(IppbenchError, match="outside"):
        _spec(start=(5, 0))


# --- point sensor -----------------------------------------------------------------------------
def test_point_sensor_samples_along_segment():
    g = Grid(20.0, 10)
    s = PointSensor(g, "continuous", spacing_m=2.0, noise_std=0.1)
    sites = s.sites(np.array([2.0, 2.0]), np.array([10.0, 2.0]))
    # 8 m at 2 m spacing: 4 samples at x = 4, 6, 8, 10 (the last at the destination)
    xy_m = sites.xy * 20.0
    np.testing.assert_allclose(xy_m, [[4, 2], [6, 2], [8, 2], [10, 2]])
    np.testing.assert_array_equal(sites.cells, g.cell_of(xy_m))
    np.testing.assert_allclose(sites.noise_var, 0.01)
    # diagonal 4√2 = 5.657 m: samples every 2 m of path, at 2 and 4 m (1.657 m carried)
    sites = s.sites(np.array([2.0, 2.0]), np.array([6.0, 6.0]))
    assert len(sites) == 2
    gaps = np.hypot(*np.diff(np.vstack([[2.0, 2.0], sites.xy * 20.0]), axis=0).T)
    np.testing.assert_allclose(gaps, 2.0)
    assert s.carry_after(4 * np.sqrt(2)) == pytest.approx(4 * np.sqrt(2) - 4, abs=1e-12)
    # the same diagonal flown 1.657 m after a sample: at 0.343, 2.343 and 4.343 m
    sites = s.sites(np.array([2.0, 2.0]), np.array([6.0, 6.0]), 4 * np.sqrt(2) - 4)
    assert len(sites) == 3
    np.testing.assert_allclose(sites.xy[-1] * 20.0, 2.0 + (10 - 4 * np.sqrt(2)) / np.sqrt(2))
    # a distance that is an exact multiple of the spacing: 4 m / 2 m -> 2 samples, not 3
    assert len(s.sites(np.array([2.0, 2.0]), np.array([2.0, 6.0]))) == 2
    # 4.4 m: samples at 2 and 4 m, 0.4 m carried to the next move
    sites = s.sites(np.array([2.0, 2.0]), np.array([6.4, 2.0]))
    np.testing.assert_allclose(sites.xy * 20.0, [[4.0, 2.0], [6.0, 2.0]])
    np.testing.assert_allclose(sites.frac, [2 / 4.4, 4 / 4.4])
    # a segment shorter than the spacing left to the next sample gets none
    assert len(s.sites(np.array([2.0, 2.0]), np.array([2.5, 2.0]))) == 0
    sites = s.sites(np.array([2.0, 2.0]), np.array([2.5, 2.0]), 1.5)
    np.testing.assert_allclose(sites.xy * 20.0, [[2.5, 2.0]])


@pytest.mark.parametrize(("d", "carry", "where", "left"), [
    (5.0, 0.0, [5.0], 0.0),  # one spacing from a capture: one capture, on arrival
    (10.0, 0.0, [5.0, 10.0], 0.0),
    (5 * np.sqrt(2), 0.0, [5.0], 5 * np.sqrt(2) - 5),  # 7.07 m diagonal: one, 2.07 m left
    (5 * np.sqrt(2), 10 - 5 * np.sqrt(2), [5 * np.sqrt(2) - 5, 5 * np.sqrt(2)], 0.0),
    (5 * np.sqrt(5), 0.0, [5.0, 10.0], 5 * np.sqrt(5) - 10),  # 11.18 m knight's move
    (15.0, 0.0, [5.0, 10.0, 15.0], 0.0),
    (1.0, 0.0, [], 1.0),  # too short to reach the next capture
    (1.0, 4.5, [0.5], 0.5),
    (0.0, 0.0, [], 0.0),
    (10.0000000005, 0.0, [5.0, 10.0000000005], 0.0),  # within the tolerance of the end
])
def test_capture_distances_hand(d, carry, where, left):
    np.testing.assert_allclose(capture_distances(d, 5.0, carry), where, rtol=0, atol=1e-12)
    assert capture_count(d, 5.0, carry) == len(where)
    if left == 0.0:  # a capture at the end leaves exactly no carry, not round-off
        assert carry_after(d, 5.0, carry) == 0.0
    else:
        assert carry_after(d, 5.0, carry) == pytest.approx(left, abs=1e-9)


def test_capture_tolerance_is_in_metres():
    # a capture due within CAPTURE_TOLERANCE_M (1e-9 m) of the end is taken there; one due
    # 3e-9 m after it is not (the tolerance is metres, not metres per spacing)
    assert capture_count(10 - 0.5e-9, 5.0) == 2
    assert capture_count(10 - 3e-9, 5.0) == 1
    assert capture_count(10 - 3e-9, 0.5) == 19


@pytest.mark.parametrize("move", [(0, 1), (1, 1), (1, 2), (2, 2)], ids=str)
def test_images_per_metre_do_not_depend_on_the_move_direction(move):
    # fly 40 equal moves from the corner of a 5 m lattice: the camera (5 m spacing) takes
    # floor(total length / 5 m) images whatever the direction, where a per-segment
    # round(d / 5 m) gave a 7.07 m diagonal 1 image (1.41 due) and a 14.1 m one 3 (2.83)
    sensor = _camera(spacing_m=5.0, grid=Grid(1000.0, 16), altitude_m=10.0)
    step = np.array(move, float) * 5.0
    carry, images = 0.0, 0
    for k in range(40):
        s = sensor.sites(k * step, (k + 1) * step, carry)
        images += len(np.unique(s.frac))
        carry = float(sensor.carry_after(np.hypot(*step), carry))
    assert images == int(40 * np.hypot(*step) / 5.0 + 1e-9)


def _point(spacing_m: float) -> PointSensor:
    return PointSensor(Grid(40.0, 16), "continuous", spacing_m=spacing_m, noise_std=0.1)


@pytest.mark.parametrize("make", [
    lambda: _point(2.5), lambda: _point(1.25),
    lambda: _camera(spacing_m=5.0, grid=Grid(40.0, 16), altitude_m=10.0),
    lambda: _camera(spacing_m=2.5, grid=Grid(40.0, 16), altitude_m=10.0),
], ids=["point-2.5", "point-1.25", "camera-5", "camera-2.5"])
def test_two_short_moves_capture_as_often_as_one_long_move(make):
    sensor = make()
    a, b, c = np.array([7.5, 12.5]), np.array([12.5, 12.5]), np.array([17.5, 12.5])
    s_ab, s_bc, s_ac = sensor.sites(a, b), sensor.sites(b, c), sensor.sites(a, c)
    n_short = len(np.unique(s_ab.frac)) + len(np.unique(s_bc.frac))
    assert n_short == len(np.unique(s_ac.frac)) == 10 / sensor.spacing_m
    # and they are the same captures: the same sites, in the same order
    both = Sites.concat([s_ab, s_bc])
    np.testing.assert_array_equal(both.cells, s_ac.cells)
    np.testing.assert_allclose(both.xy, s_ac.xy, atol=1e-12)


@pytest.mark.parametrize("make", [
    lambda: PointSensor(Grid(50.0, 32), "continuous", spacing_m=1.25, noise_std=0.05),
    lambda: _camera(altitude_m=10.0, grid=Grid(50.0, 32)),
    lambda: _camera(altitude_m=0.5, grid=Grid(50.0, 32)),  # footprint smaller than a cell
])
def test_segments_sites_equal_sites_of_each_segment(make):
    """The batched path (used by CMA-ES) gives every segment exactly what sites() gives, at
    carries given to 9 decimals (sites() takes the carry to 9 decimals, its cache key)."""
    sensor = make()
    rng = np.random.default_rng(3)
    a = rng.uniform(0, 50, (40, 2))
    b = np.where(rng.random((40, 1)) < 0.2, a, rng.uniform(0, 50, (40, 2)))  # some d = 0
    b[:5] = a[:5] + np.array([[5.0, 0.0], [10.0, 0.0], [0.0, 6.25], [3.125, 0.0], [2.5, 2.5]])
    carry = np.round(rng.uniform(0, sensor.spacing_m, 40), 9)
    carry[:3] = 0.0
    sites, seg = sensor.segments_sites(a, b, carry)
    assert np.all(np.diff(seg) >= 0)
    for i in range(40):
        one = sensor.sites(a[i], b[i], carry[i])
        got = sites.select(seg == i)
        np.testing.assert_array_equal(got.cells, one.cells)
        np.testing.assert_array_equal(got.xy, one.xy)
        np.testing.assert_array_equal(got.frac, one.frac)
        np.testing.assert_array_equal(got.noise_var, one.noise_var)
        # and the count rule of capture_count
        assert len(np.unique(got.frac)) == capture_count(np.hypot(*(b[i] - a[i])),
                                                         sensor.spacing_m, carry[i])


@pytest.mark.parametrize("make", [
    lambda: PointSensor(Grid(50.0, 32), "continuous", spacing_m=1.25, noise_std=0.05),
    lambda: _camera(altitude_m=10.0, grid=Grid(50.0, 32)),
])
def test_lattice_sites_equal_sites_of_the_move(make):
    """The shared lattice table gives every (point, move) exactly what sites() gives."""
    from ippbench.geometry import ActionSet, Lattice

    sensor, lattice, actions = make(), Lattice(50.0, 5.0), ActionSet(2.0)
    for i, j in [(0, 0), (3, 7), (9, 9), (5, 0)]:
        for a, (di, dj) in enumerate(actions.moves):
            got = sensor.lattice_sites(lattice, actions, (i, j), a)
            want = sensor.sites(lattice.position_m((i, j)),
                                lattice.position_m((i + di, j + dj)))
            np.testing.assert_array_equal(got.cells, want.cells)
            np.testing.assert_array_equal(got.xy, want.xy)
            np.testing.assert_array_equal(got.frac, want.frac)
            np.testing.assert_array_equal(got.noise_var, want.noise_var)


#: A point sensor and a camera on a 32² grid, given the no-data mask (or ``None``).
LATTICE_SENSORS = [
    lambda obs: PointSensor(Grid(50.0, 32), "continuous", spacing_m=1.25, noise_std=0.05,
                            observable=obs),
    lambda obs: CameraSensor(Grid(50.0, 32), "discrete", spacing_m=5.0, altitude_m=10.0,
                             fov_deg=60.0, noise_std=0.1, flip_prob=None, n_classes=3,
                             observable=obs),
]


@pytest.mark.parametrize("make", LATTICE_SENSORS)
@pytest.mark.parametrize("masked", [False, True])
def test_moves_from_one_point_together_equal_sites_of_each_move(make, masked):
    """lattice_moves_sites (every move from a point at one carry, batched) gives what
    lattice_sites (sites() of the move, or the carry-0 table) gives for each move, at
    carries 0 and not, with and without no-data cells,
    before and after its cache holds them."""
    from ippbench.geometry import ActionSet, Lattice

    obs = (np.arange(32 * 32) % 32 >= 10) if masked else None
    lattice, actions = Lattice(50.0, 5.0), ActionSet(2.0)
    moves = np.arange(actions.n_actions)
    for carry in (0.0, 0.3, 1.0, 4.0 / 3.0):
        sensor, reference = make(obs), make(obs)
        for i, j in [(0, 0), (3, 7), (9, 9), (5, 0)]:
            valid = moves[lattice.contains(np.array([i, j]) + actions.moves)]
            for _ in range(2):  # computed, then from the cache
                got = sensor.lattice_moves_sites(lattice, actions, (i, j), valid, carry)
                assert len(got) == len(valid)
                for a, g in zip(valid, got, strict=True):
                    want = reference.lattice_sites(lattice, actions, (i, j), int(a), carry)
                    for name in ("cells", "xy", "frac", "noise_var"):
                        np.testing.assert_array_equal(getattr(g, name), getattr(want, name))


def test_point_sensor_refuses_discrete():
    with pytest.raises(IppbenchError, match="camera"):
        PointSensor(Grid(20.0, 10), "discrete", spacing_m=2.0, noise_std=0.1)


# --- camera sensor ----------------------------------------------------------------------------
def _camera(feature="discrete", altitude_m=4.0, flip_prob=None, noise_std=0.1,
            spacing_m=5.0, grid=None):
    return CameraSensor(grid or Grid(20.0, 12), feature, spacing_m=spacing_m,
                        altitude_m=altitude_m, fov_deg=60.0, noise_std=noise_std,
                        flip_prob=flip_prob, n_classes=3)


def test_camera_footprint_cells():
    cam = _camera()
    # half side = 4 tan 30° = 2.309 m; 12 cells of 1.667 m, centres at 0.833, 2.5, 4.167, …
    # below (2, 2): centres 0.833, 2.5, 4.167 are within 2.309 -> 3×3 = 9 cells
    assert cam.footprint_side_m == pytest.approx(8 * np.tan(np.pi / 6), abs=1e-12)
    np.testing.assert_array_equal(cam.footprint(np.array([2.0, 2.0])),
                                  [0, 1, 2, 12, 13, 14, 24, 25, 26])
    # a 4 m move at 5 m spacing from a capture: no image; flown 1 m after one: one image,
    # on arrival
    assert len(cam.sites(np.array([6.0, 2.0]), np.array([2.0, 2.0]))) == 0
    sites = cam.sites(np.array([6.0, 2.0]), np.array([2.0, 2.0]), 1.0)
    np.testing.assert_array_equal(np.sort(sites.cells), [0, 1, 2, 12, 13, 14, 24, 25, 26])
    np.testing.assert_allclose(sites.xy, Grid(20.0, 12).centres[sites.cells])
    np.testing.assert_array_equal(sites.noise_var, 0.0)
    np.testing.assert_array_equal(sites.frac, 1.0)
    # below (10, 10): centres 9.167, 10.833 (0.833 away) yes, 7.5/12.5 (2.5 away) no -> 2×2
    assert len(cam.footprint(np.array([10.0, 10.0]))) == 4
    assert len(cam.sites(np.array([10.0, 6.0]), np.array([10.0, 10.0]), 1.0)) == 4
    # continuous camera: noise variance σ² at every site
    cont = _camera("continuous", noise_std=0.2)
    np.testing.assert_allclose(cont.sites(np.zeros(2), np.array([2.0, 2.0]), 3.0).noise_var,
                               0.04)


@pytest.mark.parametrize("altitude_m", [0.5, 4.0, 9.0])
def test_camera_footprints_equal_the_cell_centre_definition(altitude_m):
    # the definition, cell by cell: a cell is covered when its centre lies in the square
    # (the cell below the UAV when none does), image-major with cells ascending
    grid = Grid(20.0, 12)
    cam = _camera(altitude_m=altitude_m, grid=grid)
    rng = np.random.default_rng(0)
    centres = np.vstack([rng.uniform(0.0, 20.0, (200, 2)), [[0.0, 0.0], [20.0, 20.0],
                                                            [20.0, 0.0], [10.0, 10.0]]])
    want_image, want_cells = [], []
    for i, c in enumerate(centres):
        inside = np.all(np.abs(grid.centres_m - c) <= cam.half_side_m + 1e-9, axis=1)
        cells = np.flatnonzero(inside) if inside.any() else grid.cell_of(c[None])
        want_image += [i] * len(cells)
        want_cells += list(cells)
    image, cells = cam.footprints(centres)
    np.testing.assert_array_equal(image, want_image)
    np.testing.assert_array_equal(cells, want_cells)


def test_camera_footprint_smaller_than_cell_uses_cell_below():
    # 0.5 m altitude: half side 0.289 m; nearest centre to (2, 2) is 0.5 m away per axis
    cam = _camera(altitude_m=0.5)
    np.testing.assert_array_equal(cam.footprint(np.array([2.0, 2.0])), [13])
    sites = cam.sites(np.array([2.0, 0.0]), np.array([2.0, 2.0]), 3.0)  # the 5 m mark
    np.testing.assert_array_equal(sites.cells, [13])  # floor(2/1.667) = 1 -> 1·12 + 1


def overlap_camera() -> CameraSensor:
    # 30 m terrain, 12 cells of 2.5 m (centres 1.25, 3.75, …); 10 m altitude, 60° FoV:
    # footprint side 2·10·tan 30° = 11.55 m, half side 5.774 m; one image per 5 m flown
    return _camera(altitude_m=10.0, spacing_m=5.0, grid=Grid(30.0, 12))


def test_camera_sites_of_a_10m_move_list_the_overlap_twice():
    cam = overlap_camera()
    # (2.5, 2.5) -> (12.5, 2.5): images at x = 7.5 (frac 0.5) and x = 12.5 (frac 1)
    sites = cam.sites(np.array([2.5, 2.5]), np.array([12.5, 2.5]))
    # rows: centres y within 5.774 of 2.5 -> 1.25, 3.75, 6.25 (rows 0..2)
    # image 1 columns: x within 5.774 of 7.5  -> 3.75, 6.25, 8.75, 11.25 (cols 1..4)
    # image 2 columns: x within 5.774 of 12.5 -> 8.75, 11.25, 13.75, 16.25 (cols 3..6)
    img1 = [r * 12 + c for r in range(3) for c in (1, 2, 3, 4)]
    img2 = [r * 12 + c for r in range(3) for c in (3, 4, 5, 6)]
    np.testing.assert_array_equal(sites.cells, img1 + img2)  # flight order
    np.testing.assert_array_equal(sites.frac, [0.5] * 12 + [1.0] * 12)
    cells, mult = np.unique(sites.cells, return_counts=True)
    overlap = [r * 12 + c for r in range(3) for c in (3, 4)]  # 6 cells seen twice
    np.testing.assert_array_equal(cells[mult == 2], overlap)
    assert (mult == 1).sum() == 12
    # select() keeps one image
    first = sites.select(sites.frac == 0.5)
    np.testing.assert_array_equal(first.cells, img1)
    np.testing.assert_array_equal(first.frac, 0.5)


def test_camera_flip_probability_from_altitude():
    assert flip_probability(5.0) == pytest.approx(0.01)
    assert flip_probability(7.5) == pytest.approx(0.14)  # (0.01 + 0.27)/2
    assert flip_probability(15.0) == pytest.approx(0.38)
    np.testing.assert_allclose(_camera(altitude_m=10.0).confusion, confusion_matrix(3, 0.27))
    with pytest.raises(IppbenchError, match="flip_prob"):
        _camera(flip_prob=0.7)  # > 1 - 1/K


@pytest.mark.parametrize(("k", "p"), [(2, 0.1), (3, 0.27), (5, 0.5)])
def test_confusion_matrix_rows(k, p):
    c = confusion_matrix(k, p)
    np.testing.assert_allclose(c.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.diag(c), 1 - p)
    np.testing.assert_allclose(c[~np.eye(k, dtype=bool)], p / (k - 1))


def test_discrete_read_follows_confusion_row():
    cam = _camera(flip_prob=0.3)
    n = 30000
    truth = np.array([2, 0])
    sites = Sites(np.zeros(n, dtype=np.int64), np.zeros((n, 2)), np.zeros(n))
    meas = cam.read(sites, truth, np.random.default_rng(5))
    assert meas.values.dtype == np.int64
    freq = np.bincount(meas.values, minlength=3) / n
    # true class 2, p = 0.3: row (0.15, 0.15, 0.7); sd of each frequency ≈ 0.003
    np.testing.assert_allclose(freq, [0.15, 0.15, 0.7], atol=0.015)
    again = cam.read(sites, truth, np.random.default_rng(5))
    np.testing.assert_array_equal(meas.values, again.values)


def test_continuous_read_adds_gaussian_noise():
    g = Grid(20.0, 10)
    s = PointSensor(g, "continuous", spacing_m=2.0, noise_std=0.1)
    n = 20000
    sites = Sites(np.full(n, 3, dtype=np.int64), np.zeros((n, 2)), np.full(n, 0.01))
    truth = np.linspace(0, 1, g.n_cells)
    vals = s.read(sites, truth, np.random.default_rng(6)).values
    noise = vals - truth[3]
    assert abs(noise.mean()) < 0.005  # sd of the mean 0.1/√20000 = 0.0007
    assert noise.std() == pytest.approx(0.1, rel=0.03)


def test_point_sensor_has_no_confusion():
    s = PointSensor(Grid(20.0, 10), "continuous", spacing_m=2.0, noise_std=0.1)
    with pytest.raises(IppbenchError, match="confusion"):
        _ = s.confusion


# --- mission steps with a camera ---------------------------------------------------------------
def _camera_spec(feature: str) -> MissionSpec:
    # the overlap_camera geometry: 30 m terrain, 12×12 cells, 5 m lattice (6×6, origin 2.5 m)
    cont = feature == "continuous"
    return MissionSpec(feature=feature, grid=Grid(30.0, 12), lattice=Lattice(30.0, 5.0),
                       actions=ActionSet(2.0), kinematics=Kinematics(5.0, 3.0), budget_s=30.0,
                       map_kind="kf" if cont else "categorical",
                       sensor=SensorSpec(kind="camera", spacing_m=5.0, noise_std=0.1,
                                         altitude_m=10.0, fov_deg=60.0),
                       start=(0, 0), interesting_classes=() if cont else (0, 2),
                       signal_var=1.0 / 12, l_gp=0.35, f_th=0.4)


def _action(spec: MissionSpec, move) -> int:
    return [tuple(int(v) for v in m) for m in spec.actions.moves].index(tuple(move))


@pytest.mark.parametrize("feature", ["discrete", "continuous"])
def test_mission_step_applies_images_one_at_a_time(feature):
    spec = _camera_spec(feature)
    rng = np.random.default_rng(0)
    truth = rng.integers(0, 3, 144) if feature == "discrete" else rng.random(144)
    mission = Mission(spec, truth)
    mission.reset(seed=5)
    seen: list[tuple[float, np.ndarray]] = []

    def snapshot() -> np.ndarray:
        b = mission.belief
        return np.array(b.probs if feature == "discrete" else b.variance, copy=True)

    prior = snapshot()
    out = mission.step(_action(spec, (0, 2)), lambda t: seen.append((t, snapshot())))
    # 10 m east: images at 5 m (cruise, t = 5/3 + (5 - 25/6)/5 = 11/6 s) and on arrival
    # (T = 10/3 + (10 - 25/3)/5 = 11/3 s); v = 5 m/s, a = 3 m/s², d_acc = 25/6 m
    np.testing.assert_allclose(out.capture_times_s, [11 / 6, 11 / 3], atol=1e-12)
    assert [t for t, _ in seen] == pytest.approx([11 / 6, 11 / 3], abs=1e-12)
    assert out.cost_s == pytest.approx(11 / 3, abs=1e-12)
    # after the first image only its footprint has changed (cols 1..4 of rows 0..2)
    img1 = [r * 12 + c for r in range(3) for c in (1, 2, 3, 4)]
    only2 = [r * 12 + c for r in range(3) for c in (5, 6)]
    first = seen[0][1]
    diff = np.abs(first - prior).reshape(144, -1).max(axis=1)
    changed = np.flatnonzero(diff > 1e-15)
    assert set(img1) <= set(changed)
    if feature == "discrete":  # a categorical update is local; a KF one spreads
        np.testing.assert_array_equal(sorted(changed), img1)
    else:
        assert np.all(first[only2] > seen[1][1][only2])  # image 2 reduces them further
    # Bayes commutes: image by image equals one batch update with the same readings
    batch = spec.make_belief(mission.sensor)
    batch.update(out.measurement)
    if feature == "discrete":
        np.testing.assert_allclose(mission.belief.probs, batch.probs, atol=1e-12)
    else:
        np.testing.assert_allclose(mission.belief.mean, batch.mean, atol=1e-9)
        np.testing.assert_allclose(mission.belief.variance, batch.variance, atol=1e-9)
    # the next move's images are timed from its own departure: 5 m south, one image on
    # arrival; 5 m < 2·25/6 m: triangle profile, 2√(2.5·2/3) = 2√(5/3) s
    out2 = mission.step(_action(spec, (1, 0)), lambda t: seen.append((t, snapshot())))
    np.testing.assert_allclose(out2.capture_times_s, [11 / 3 + 2 * np.sqrt(5 / 3)],
                               atol=1e-12)
    assert seen[-1][0] == pytest.approx(mission.budget_used_s, abs=1e-12)


def test_mission_step_point_sensor_has_no_capture_times():
    spec = MissionSpec(feature="continuous", grid=Grid(20.0, 10), lattice=Lattice(20.0, 4.0),
                       actions=ActionSet(2.0), kinematics=Kinematics(2.0, 2.0), budget_s=30.0,
                       map_kind="kf", sensor=SensorSpec(kind="point", spacing_m=2.0),
                       start=(0, 0))
    mission = Mission(spec, np.linspace(0, 1, 100))
    mission.reset(seed=1)
    calls = []
    out = mission.step(_action(spec, (0, 1)), calls.append)
    assert len(out.capture_times_s) == 0 and calls == []
    assert len(out.measurement.sites) == 2  # 4 m at 2 m spacing
    assert isinstance(mission.belief, KalmanBelief)


def test_sensor_spec_is_the_config_schema_frozen():
    """One sensor concept: the mission's SensorSpec has the fields and defaults of the config
    schema, is immutable and pickles; the builder fills in the capture spacing."""
    def layout(cls):
        return [(f.name, f.type, f.default) for f in dataclasses.fields(cls)]

    assert layout(SensorSpec) == layout(SensorConfig)
    spec = build_mission(MissionConfig(sensor=SensorConfig(spacing_m=None)), ProtocolConfig(),
                         0, 0).spec
    assert spec.sensor == SensorSpec(spacing_m=5.0 / 4)  # a quarter of the lattice spacing
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.sensor.noise_std = 0.0
    assert pickle.loads(pickle.dumps(spec)) == spec


def test_a_move_fits_wherever_the_cheapest_move_fits_the_budget():
    """``MissionSpec.any_move_fits`` (MCTS's terminal value) relies on it: from every lattice
    point some one-step move (the cheapest kind) stays on the lattice, so whether any move
    fits depends only on the budget."""
    from ippbench.conformance import small_mission

    spec = small_mission("continuous").spec
    cheapest = float(spec.action_costs_s.min())
    for i in range(spec.lattice.n):
        for j in range(spec.lattice.n):
            for budget in (cheapest - 1e-6, cheapest, cheapest + 0.5, 0.0, 100.0):
                assert spec.valid_mask((i, j), budget).any() == (cheapest <= budget + 1e-9)
                assert spec.any_move_fits(budget) == spec.valid_mask((i, j), budget).any()


@pytest.mark.parametrize("make", LATTICE_SENSORS)
@pytest.mark.parametrize("masked", [False, True])
def test_fans_of_moves_equal_each_point_bit_for_bit(make, masked):
    """lattice_fans (the moves from several points, each at its own carry, in one call)
    gives, fan by fan, the bytes lattice_moves_sites gives for that point and carry, with
    each site's move position in its fan; an empty move set gives an empty fan."""
    from ippbench.geometry import ActionSet, Lattice

    obs = (np.arange(32 * 32) % 32 >= 10) if masked else None
    lattice, actions = Lattice(50.0, 5.0), ActionSet(2.0)
    rng = np.random.default_rng(3)
    points = np.array([(0, 0), (3, 7), (9, 9), (5, 0), (3, 7), (4, 4)])
    carries = [0.0, 0.3, 1.0, 4.0 / 3.0, 0.1234567891234, 2.5]
    sets = [np.flatnonzero(lattice.contains(p + actions.moves)
                           & (rng.random(actions.n_actions) < 0.8)) for p in points]
    sets[-1] = np.zeros(0, np.int64)
    fans = make(obs).lattice_fans(lattice, actions, points, sets, carries)
    reference = make(obs)
    assert len(fans) == len(points)
    for p, moves, carry, (sites, move) in zip(points, sets, carries, fans, strict=True):
        want = reference.lattice_moves_sites(lattice, actions, tuple(p), moves, carry)
        np.testing.assert_array_equal(move, np.repeat(np.arange(len(moves)),
                                                      [len(w) for w in want]))
        for name in ("cells", "xy", "frac", "noise_var"):
            joined = np.concatenate([getattr(w, name) for w in want]) if want else \
                np.zeros((0, 2) if name == "xy" else 0)
            assert getattr(sites, name).tobytes() == joined.astype(
                getattr(sites, name).dtype).tobytes(), name


@pytest.mark.parametrize("make", LATTICE_SENSORS)
def test_a_flown_moves_sites_do_not_depend_on_what_was_asked_before(make):
    """``sites`` keys its cache on the carry to 9 decimals; it must also compute with that
    carry, or the sites of a flown move (the mission asks with its exact carry) would depend
    on whether a planner had asked for the same move at the rounded carry first. They once
    did: capture times moved by 2e-10 s and a discrete mission's II in the 13th digit."""
    from ippbench.geometry import Lattice

    lattice = Lattice(50.0, 5.0)
    a, b = lattice.position_m((3, 3)), lattice.position_m((4, 5))
    carry = 0.123456789412345  # differs from its 9-decimal rounding
    fresh = make(None).sites(a, b, carry)
    planner_first = make(None)
    planner_first.sites(a, b, round(carry, 9))
    again = planner_first.sites(a, b, carry)
    assert len(fresh) > 0
    for name in ("cells", "xy", "frac", "noise_var"):
        assert getattr(fresh, name).tobytes() == getattr(again, name).tobytes(), name
