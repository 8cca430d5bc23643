"""Geometry, action set, budget masking and sensor models (DESIGN.md §3, §6)."""

from __future__ import annotations

import numpy as np
import pytest

from ippbench.errors import IppbenchError
from ippbench.geometry import ActionSet, Grid, Kinematics, Lattice, move_costs
from ippbench.mission import MissionSpec, SensorSpec
from ippbench.sensors import (
    CameraSensor,
    PointSensor,
    Sites,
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
                       budget_s=budget_s, map_kind="kf", sensor=SensorSpec(), start=start)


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
    # diagonal 4√2 = 5.657 m: ceil(2.83) = 3 samples, 1.886 m apart (<= spacing)
    sites = s.sites(np.array([2.0, 2.0]), np.array([6.0, 6.0]))
    assert len(sites) == 3
    gaps = np.hypot(*np.diff(np.vstack([[2.0, 2.0], sites.xy * 20.0]), axis=0).T)
    np.testing.assert_allclose(gaps, 4 * np.sqrt(2) / 3)
    np.testing.assert_allclose(sites.xy[-1] * 20.0, [6.0, 6.0])
    # a distance that is an exact multiple of the spacing: 4 m / 2 m -> 2 samples, not 3
    assert len(s.sites(np.array([2.0, 2.0]), np.array([2.0, 6.0]))) == 2


def test_point_sensor_refuses_discrete():
    with pytest.raises(IppbenchError, match="camera"):
        PointSensor(Grid(20.0, 10), "discrete", spacing_m=2.0, noise_std=0.1)


# --- camera sensor ----------------------------------------------------------------------------
def _camera(feature="discrete", altitude_m=4.0, flip_prob=None, noise_std=0.1):
    return CameraSensor(Grid(20.0, 12), feature, altitude_m=altitude_m, fov_deg=60.0,
                        noise_std=noise_std, flip_prob=flip_prob, n_classes=3)


def test_camera_footprint_cells():
    cam = _camera()
    # half side = 4 tan 30° = 2.309 m; 12 cells of 1.667 m, centres at 0.833, 2.5, 4.167, …
    # below (2, 2): centres 0.833, 2.5, 4.167 are within 2.309 -> 3×3 = 9 cells
    sites = cam.sites(np.array([6.0, 2.0]), np.array([2.0, 2.0]))
    np.testing.assert_array_equal(np.sort(sites.cells), [0, 1, 2, 12, 13, 14, 24, 25, 26])
    np.testing.assert_allclose(sites.xy, Grid(20.0, 12).centres[sites.cells])
    np.testing.assert_array_equal(sites.noise_var, 0.0)
    # below (10, 10): centres 9.167, 10.833 (0.833 away) yes, 7.5/12.5 (2.5 away) no -> 2×2
    assert len(cam.sites(np.array([2.0, 2.0]), np.array([10.0, 10.0]))) == 4
    # continuous camera: noise variance σ² at every site
    cont = _camera("continuous", noise_std=0.2)
    np.testing.assert_allclose(cont.sites(np.zeros(2), np.array([2.0, 2.0])).noise_var, 0.04)


def test_camera_footprint_smaller_than_cell_uses_cell_below():
    # 0.5 m altitude: half side 0.289 m; nearest centre to (2, 2) is 0.5 m away per axis
    cam = _camera(altitude_m=0.5)
    sites = cam.sites(np.zeros(2), np.array([2.0, 2.0]))
    np.testing.assert_array_equal(sites.cells, [13])  # floor(2/1.667) = 1 -> 1·12 + 1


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
