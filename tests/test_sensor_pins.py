"""The sensor models pinned from first principles (DESIGN.md §6): the constructors' checks
and derived geometry, footprints counted cell by cell, the capture rule's sites, the noise
of a read, and the no-data mask.

Every expected number is worked out here by hand (in a comment) or by code written
independently of :mod:`ippbench.sensors`.
"""

from __future__ import annotations

import numpy as np
import pytest

from ippbench import sensors as sensors_module
from ippbench.errors import IppbenchError
from ippbench.geometry import ActionSet, Grid, Lattice
from ippbench.sensors import CameraSensor, PointSensor, Sites, capture_distances, carry_after

pytestmark = pytest.mark.unit


def _camera(feature: str = "discrete", grid: Grid | None = None, **kw) -> CameraSensor:
    args = dict(spacing_m=5.0, altitude_m=4.0, fov_deg=60.0, noise_std=0.1, flip_prob=None,
                n_classes=3)
    return CameraSensor(grid or Grid(20.0, 12), feature, **(args | kw))


# --- constructors: every argument checked, by name ---------------------------------------------
@pytest.mark.parametrize(("make", "message"), [
    (lambda: PointSensor(Grid(20.0, 10), "continuous", spacing_m=0.0, noise_std=0.1),
     "sensor.spacing_m must be a finite number > 0, got 0.0"),
    (lambda: PointSensor(Grid(20.0, 10), "continuous", spacing_m=2.0, noise_std=-0.1),
     "sensor.noise_std must be a finite number > 0, got -0.1"),
    (lambda: PointSensor(Grid(20.0, 10), "discrete", spacing_m=2.0, noise_std=0.1),
     "sensor.kind='point' measures continuous features only; use sensor.kind='camera' for "
     "mission.feature='discrete'"),
    (lambda: _camera(spacing_m=-1.0), "sensor.spacing_m must be a finite number > 0, got -1.0"),
    (lambda: _camera(altitude_m=0.0), "sensor.altitude_m must be a finite number > 0, got 0.0"),
    (lambda: _camera(fov_deg=0.5), "sensor.fov_deg must be in [1.0, 170.0], got 0.5"),
    (lambda: _camera(fov_deg=170.5), "sensor.fov_deg must be in [1.0, 170.0], got 170.5"),
    (lambda: _camera(noise_std=0.0), "sensor.noise_std must be a finite number > 0, got 0.0"),
    (lambda: _camera(flip_prob=-0.01), "sensor.flip_prob must be in [0.0, 0.6666666666666667], "
                                       "got -0.01"),
    # K = 4: flips up to 1 − 1/4 = 0.75 (beyond, a wrong label is likelier than the right one)
    (lambda: _camera(flip_prob=0.76, n_classes=4), "sensor.flip_prob must be in [0.0, 0.75], "
                                                   "got 0.76"),
])
def test_sensor_constructors_refuse_bad_arguments_by_name(make, message):
    with pytest.raises(IppbenchError) as err:
        make()
    assert str(err.value) == message


def test_camera_accepts_its_bounds_and_derives_its_footprint():
    # the closed ranges' ends are accepted
    for fov in (1.0, 170.0):
        assert _camera(fov_deg=fov).fov_deg == fov
    assert _camera(flip_prob=0.0).flip_prob == 0.0
    assert _camera(flip_prob=2 / 3).flip_prob == 2 / 3
    cam = _camera(altitude_m=6.0, fov_deg=90.0, flip_prob=0.2, n_classes=4)
    assert (cam.altitude_m, cam.fov_deg, cam.flip_prob, cam.n_classes) == (6.0, 90.0, 0.2, 4)
    assert (cam.spacing_m, cam.noise_std, cam.feature, cam.kind) == (5.0, 0.1, "discrete",
                                                                     "camera")
    # half side h·tan(FoV/2) = 6·tan 45° = 6 m; side 12 m
    assert cam.half_side_m == pytest.approx(6.0, abs=1e-12)
    assert cam.footprint_side_m == pytest.approx(12.0, abs=1e-12)
    # C = 0.8 I + 0.2/3 (1 − I), K = 4
    c = cam.confusion
    assert c.shape == (4, 4)
    np.testing.assert_allclose(np.diag(c), 0.8, rtol=0, atol=1e-15)
    np.testing.assert_allclose(c[0, 1:], 0.2 / 3, rtol=0, atol=1e-15)
    # no flip probability given: the altitude's (10 m: 0.27)
    assert _camera(altitude_m=10.0).flip_prob == pytest.approx(0.27, abs=1e-15)
    # a point sensor's own fields
    p = PointSensor(Grid(20.0, 10), "continuous", spacing_m=2.5, noise_std=0.3)
    assert (p.spacing_m, p.noise_std, p.feature, p.kind) == (2.5, 0.3, "continuous", "point")
    assert p.grid == Grid(20.0, 10) and p.observable is None


# --- lattice moves: the shared table against the capture rule, by hand ------------------------
LATTICE = Lattice(20.0, 4.0)  # 5 points per axis at 2, 6, 10, 14, 18 m


def _point(noise_std: float = 0.1) -> PointSensor:
    return PointSensor(Grid(20.0, 10), "continuous", spacing_m=2.0, noise_std=noise_std)


def test_lattice_sites_at_a_carry_by_hand():
    # from point (1, 1) at (6, 6) m, move 0 is +x: 4 m to (10, 6). Cells of 2 m: cell (row
    # floor(y/2), col floor(x/2)), flat row·10 + col.
    sensor, actions = _point(), ActionSet(2.0)
    assert tuple(actions.moves[0]) == (0, 1)
    # carry 0: samples 2 and 4 m along, at (8, 6) and (10, 6): cells 34 and 35
    s0 = sensor.lattice_sites(LATTICE, actions, (1, 1), 0)
    np.testing.assert_allclose(s0.xy * 20.0, [[8.0, 6.0], [10.0, 6.0]], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(s0.cells, [34, 35])
    np.testing.assert_allclose(s0.frac, [0.5, 1.0], rtol=0, atol=1e-15)
    # carry 1 m: samples 1 and 3 m along, at (7, 6) and (9, 6): cells 33 and 34
    s1 = sensor.lattice_sites(LATTICE, actions, (1, 1), 0, carry_m=1.0)
    np.testing.assert_allclose(s1.xy * 20.0, [[7.0, 6.0], [9.0, 6.0]], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(s1.cells, [33, 34])
    np.testing.assert_allclose(s1.frac, [0.25, 0.75], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s1.noise_var, 0.01, rtol=0, atol=1e-15)
    # asked again (from the sensor's memo), the same sites
    again = sensor.lattice_sites(LATTICE, actions, (1, 1), 0, carry_m=1.0)
    np.testing.assert_array_equal(again.cells, s1.cells)


def test_lattice_sites_of_a_camera_that_no_move_triggers():
    # 10 m between images, moves of 4 and 5.66 m: from a capture (carry 0) no lattice move
    # takes an image, so every (point, move) of the table has no site
    cam, actions = _camera(spacing_m=10.0), ActionSet(1.5)
    for i, j in [(0, 0), (2, 3), (4, 4)]:
        for a in range(actions.n_actions):
            assert len(cam.lattice_sites(LATTICE, actions, (i, j), a)) == 0
    # 6 m flown since the last image: the 4 m move +x from (0, 0) at (2, 2) m takes one at
    # its arrival, (6, 2) m
    s = cam.lattice_sites(LATTICE, actions, (0, 0), 0, carry_m=6.0)
    np.testing.assert_array_equal(s.frac, 1.0)
    np.testing.assert_array_equal(s.cells, [2, 3, 4, 14, 15, 16, 26, 27, 28])  # below


def test_lattice_tables_are_per_sensor_geometry():
    # sensors that differ in one parameter never share a table: each reads its own
    actions = ActionSet(2.0)
    for sigma in (0.1, 0.3, 0.1):
        s = _point(sigma).lattice_sites(LATTICE, actions, (1, 1), 0)
        np.testing.assert_allclose(s.noise_var, sigma ** 2, rtol=1e-15)
    for sigma in (0.1, 0.3):
        cam = _camera("continuous", noise_std=sigma, spacing_m=4.0)
        np.testing.assert_allclose(cam.lattice_sites(LATTICE, actions, (0, 0), 0).noise_var,
                                   sigma ** 2, rtol=1e-15)
    # one image at (6, 2) m (4 m spacing, the 4 m move +x from (0, 0)); 12 cells of 1.667 m,
    # centres 0.833, 2.5, 4.167, 5.833, 7.5, 9.167, 10.833 m:
    # 4 m, 60°: half side 2.309 m: x 4.167..7.5 (cols 2–4), y 0.833..4.167 (rows 0–2)
    # 8 m, 60°: half side 4.619 m: x 2.5..9.167 (cols 1–5), y 0.833..5.833 (rows 0–3)
    # 4 m, 30°: half side 1.072 m: x 5.833 (col 3), y 2.5 (row 1)
    for altitude, fov, rows, cols in [(4.0, 60.0, range(3), range(2, 5)),
                                      (8.0, 60.0, range(4), range(1, 6)),
                                      (4.0, 30.0, [1], [3]), (4.0, 60.0, range(3), range(2, 5))]:
        cam = _camera(altitude_m=altitude, fov_deg=fov, spacing_m=4.0)
        got = cam.lattice_sites(LATTICE, actions, (0, 0), 0)
        np.testing.assert_array_equal(got.cells, [12 * r + c for r in rows for c in cols])


# --- footprints and reads -----------------------------------------------------------------------
def test_a_cell_centre_on_the_footprint_edge_is_covered():
    # 2 m cells (centres 1, 3, …, 23 m); 6 m altitude, 90°: half side 6·tan 45° = 6 m (to the
    # last bit). Below (11, 11) m the centres 5 and 17 m lie on the edge, inside the closed
    # square: columns and rows 2..8, 7 × 7 = 49 cells.
    cam = _camera(grid=Grid(24.0, 12), altitude_m=6.0, fov_deg=90.0)
    assert cam.half_side_m == pytest.approx(6.0, abs=1e-14)
    want = [12 * r + c for r in range(2, 9) for c in range(2, 9)]
    np.testing.assert_array_equal(cam.footprint(np.array([11.0, 11.0])), want)


def test_discrete_read_without_flips_reads_every_true_class():
    # flip probability 0: C = I, so every site reads its own cell's true class exactly
    cam = _camera(flip_prob=0.0)
    truth = np.arange(144) % 3
    cells = np.random.default_rng(1).integers(0, 144, 500)
    sites = Sites(cells, np.zeros((500, 2)), np.zeros(500))
    got = cam.read(sites, truth, np.random.default_rng(2)).values
    np.testing.assert_array_equal(got, truth[cells])


def test_continuous_read_noise_is_each_sites_own_variance():
    # z = F(x) + ε with ε ~ N(0, noise_var of the site): a noiseless site reads the truth,
    # the others scatter with their own σ (4000 sites each: sd of a sample sd ≈ σ/√8000)
    sensor = _point(0.1)
    truth = np.linspace(0.0, 1.0, 100)
    var = np.repeat([0.0, 0.01, 0.09], 4000)
    cells = np.tile([7, 42, 99, 3], 3000)
    z = sensor.read(Sites(cells, np.zeros((12000, 2)), var), truth,
                    np.random.default_rng(4)).values
    noise = z - truth[cells]
    np.testing.assert_array_equal(noise[:4000], 0.0)
    assert noise[4000:8000].std() == pytest.approx(0.1, rel=0.04)
    assert noise[8000:].std() == pytest.approx(0.3, rel=0.04)
    assert abs(noise[4000:].mean()) < 0.02


def test_a_process_holds_at_most_sixteen_lattice_tables():
    # 17 sensor geometries (17 noise levels) in one process: each still gets its own sites,
    # and the process-wide store keeps the 16 newest tables, the first one evicted
    actions = ActionSet(1.0)
    sensors = [_point(0.01 * (k + 1)) for k in range(17)]
    for k, s in enumerate(sensors):
        sites = s.lattice_sites(LATTICE, actions, (2, 2), 0)
        np.testing.assert_allclose(sites.noise_var, (0.01 * (k + 1)) ** 2, rtol=1e-12)
    keys = [(s.geometry(), LATTICE, actions) for s in sensors]
    assert list(sensors_module._LATTICE_TABLES) == keys[1:]


# --- the capture rule, batched and by default -------------------------------------------------
def test_carry_after_defaults_to_a_capture_just_taken():
    # 4.4 m at 2 m spacing from a capture: captures at 2 and 4 m, 0.4 m carried
    assert carry_after(4.4, 2.0) == pytest.approx(0.4, abs=1e-12)
    assert carry_after(4.0, 2.0) == 0.0
    assert _point().carry_after(1.5) == pytest.approx(1.5, abs=1e-12)


@pytest.mark.parametrize("d", [10.0 + 0.5e-9, 10.0 - 0.5e-9])
def test_segments_sites_take_a_capture_due_within_the_tolerance_at_the_end(d):
    # 5 m spacing, a segment 10 m ± 0.5 nm long: captures at 5 m and at its end (the one due
    # at 10 m is within CAPTURE_TOLERANCE_M = 1 nm of it), fractions 5/d and exactly 1
    sensor = PointSensor(Grid(40.0, 8), "continuous", spacing_m=5.0, noise_std=0.1)
    a, b = np.array([[2.5, 2.5]]), np.array([[2.5 + d, 2.5]])
    sites, seg = sensor.segments_sites(a, b)
    np.testing.assert_array_equal(seg, [0, 0])
    np.testing.assert_array_equal(sites.frac, [5.0 / d, 1.0])
    np.testing.assert_array_equal(sites.xy[-1] * 40.0, b[0])
    one = sensor.sites(a[0], b[0])
    np.testing.assert_array_equal(one.frac, sites.frac)


def test_sites_concat_keeps_every_field_in_order():
    first = Sites(np.array([3, 4]), np.array([[0.1, 0.2], [0.3, 0.4]]), np.array([0.01, 0.02]),
                  np.array([0.5, 1.0]))
    second = Sites(np.array([9]), np.array([[0.9, 0.8]]), np.array([0.03]), np.array([0.25]))
    both = Sites.concat([first, second])
    np.testing.assert_array_equal(both.cells, [3, 4, 9])
    np.testing.assert_array_equal(both.xy, [[0.1, 0.2], [0.3, 0.4], [0.9, 0.8]])
    np.testing.assert_array_equal(both.noise_var, [0.01, 0.02, 0.03])
    np.testing.assert_array_equal(both.frac, [0.5, 1.0, 0.25])


# --- sites are frozen copies; no-data cells are measured nowhere -------------------------------
def test_sites_are_read_only_copies_with_arrival_fractions_by_default():
    cells, xy, var = np.array([1, 2, 5]), np.zeros((3, 2)), np.full(3, 0.01)
    s = Sites(cells, xy, var)
    np.testing.assert_array_equal(s.frac, [1.0, 1.0, 1.0])  # no fractions: all at arrival
    cells[0], var[0] = 99, 7.0  # the caller's arrays stay the caller's
    np.testing.assert_array_equal(s.cells, [1, 2, 5])
    np.testing.assert_array_equal(s.noise_var, 0.01)
    for a in (s.cells, s.xy, s.noise_var, s.frac):
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[0] = 0
    # read-only arrays (a table's slices) are shared, not copied
    t = Sites(s.cells, s.xy, s.noise_var, s.frac)
    assert t.cells is s.cells and t.frac is s.frac
    assert len(t) == 3


def test_no_data_cells_yield_no_sites_and_their_own_lattice_tables():
    # a 10 × 10 grid of 2 m cells whose left half (columns 0–4, x < 10 m) has no data
    grid = Grid(20.0, 10)
    observable = np.tile(np.arange(10) >= 5, 10)
    masked = PointSensor(grid, "continuous", spacing_m=2.0, noise_std=0.1,
                         observable=observable)
    full = PointSensor(grid, "continuous", spacing_m=2.0, noise_std=0.1,
                       observable=np.ones(100, bool))
    assert full.observable is None  # every cell observable: nothing to drop
    np.testing.assert_array_equal(masked.observable, observable)
    # (6, 6) -> (14, 6) m: samples at x = 8, 10, 12, 14 m, cells 34, 35, 36, 37; the one at
    # 8 m (column 4) lies over no data
    s = masked.sites(np.array([6.0, 6.0]), np.array([14.0, 6.0]))
    np.testing.assert_array_equal(s.cells, [35, 36, 37])
    np.testing.assert_allclose(s.frac, [0.5, 0.75, 1.0], rtol=0, atol=1e-15)
    assert len(full.sites(np.array([6.0, 6.0]), np.array([14.0, 6.0]))) == 4
    # lattice moves: the masked sensor's table is its own (point (1, 1) at (6, 6) m, move
    # +x to (10, 6) m: samples at 8 m (no data) and 10 m (cell 35))
    actions = ActionSet(1.0)
    for sensor, want in [(full, [34, 35]), (masked, [35]), (full, [34, 35])]:
        np.testing.assert_array_equal(sensor.lattice_sites(LATTICE, actions, (1, 1), 0).cells,
                                      want)
    # a 0/1 integer mask is the same mask
    as_int = PointSensor(grid, "continuous", spacing_m=2.0, noise_std=0.1,
                         observable=observable.astype(int))
    np.testing.assert_array_equal(as_int.sites(np.array([6.0, 6.0]), np.array([14.0, 6.0])).cells,
                                  [35, 36, 37])
    # another mask, another table: the right half without data
    other = PointSensor(grid, "continuous", spacing_m=2.0, noise_std=0.1,
                        observable=~observable)
    np.testing.assert_array_equal(other.lattice_sites(LATTICE, actions, (1, 1), 0).cells, [34])


def test_short_segments_and_nearby_starts_by_hand():
    # a 0.5 m segment flown 1.5 m after a sample (2 m spacing): one sample, at its end
    sensor = _point()
    a, b = np.array([[6.0, 6.0], [6.0, 6.0]]), np.array([[6.5, 6.0], [6.0, 6.8]])
    sites, seg = sensor.segments_sites(a, b, np.array([1.5, 1.6]))
    np.testing.assert_array_equal(seg, [0, 1])
    # the second: 0.8 m flown 1.6 m after a sample, the sample due 0.4 m along (frac 0.5)
    np.testing.assert_allclose(sites.frac, [1.0, 0.5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(sites.xy * 20.0, [[6.5, 6.0], [6.0, 6.4]], rtol=0, atol=1e-12)
    # segments whose starts differ by less than a metre are different segments: to x = 10 m,
    # 7.8 m from x = 2.2 samples at 4.2, 6.2, 8.2 m, 7.6 m from x = 2.4 at 4.4, 6.4, 8.4 m
    for x0 in (2.2, 2.4):
        s = sensor.sites(np.array([x0, 2.0]), np.array([10.0, 2.0]))
        np.testing.assert_allclose(s.xy[:, 0] * 20.0, x0 + np.array([2.0, 4.0, 6.0]),
                                   rtol=0, atol=1e-12)
        np.testing.assert_array_equal(s.cells, [12, 13, 14])


def test_sites_of_nearby_ends_and_of_other_carries_are_their_own():
    # from (2, 2) m at 2 m spacing: to x = 10 m samples at 4, 6, 8, 10 m; to x = 10.3 m at
    # 4, 6, 8, 10 m with 0.3 m carried; the same 8 m flown 0.3 m after a sample at 3.7, 5.7,
    # 7.7, 9.7 m (0.3 m carried again), and at 4, 6, 8, 10 m again from a capture
    sensor = _point()
    start = np.array([2.0, 2.0])
    for end_x, carry, want in [(10.0, 0.0, [4.0, 6.0, 8.0, 10.0]),
                               (10.3, 0.0, [4.0, 6.0, 8.0, 10.0]),
                               (10.0, 0.3, [3.7, 5.7, 7.7, 9.7]),
                               (10.0, 0.0, [4.0, 6.0, 8.0, 10.0])]:
        s = sensor.sites(start, np.array([end_x, 2.0]), carry)
        np.testing.assert_allclose(s.xy[:, 0] * 20.0, want, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.frac, (np.array(want) - 2.0) / (end_x - 2.0), rtol=1e-12)
    # the module rule's default carry is 0 (a capture just taken)
    np.testing.assert_allclose(capture_distances(4.4, 2.0), [2.0, 4.0], rtol=0, atol=1e-15)


# --- several lattice moves from one point, together: each move's own sites -------------------
def _each_by_sites(sensor, ij, moves, carry_m):
    """The reference: :meth:`Sensor.sites` of every move, from a sensor of its own."""
    start = np.array(ij)
    return [sensor.sites(LATTICE.position_m(start),
                         LATTICE.position_m(start + ActionSet(2.0).moves[a]), carry_m)
            for a in moves]


def _assert_same_sites(got, want):
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        for name in ("cells", "xy", "frac", "noise_var"):
            np.testing.assert_array_equal(getattr(g, name), getattr(w, name))


def test_lattice_moves_sites_default_carry_and_a_single_new_move_by_hand():
    # from point (1, 1) at (6, 6) m, the 10 moves that stay on the 5 × 5 lattice (the two
    # of 2 steps towards row or column -1 leave it)
    actions, ij = ActionSet(2.0), (1, 1)
    valid = np.flatnonzero(LATTICE.contains(np.array(ij) + actions.moves))
    assert len(valid) == 10 and 0 in valid
    # no carry given: flown from a capture (carry 0), as Sensor.sites' default; move 0 (+x,
    # 4 m) samples 2 and 4 m along, cells 34 and 35 (test_lattice_sites_at_a_carry_by_hand)
    sensor = _point()
    got = sensor.lattice_moves_sites(LATTICE, actions, ij, valid)
    _assert_same_sites(got, _each_by_sites(_point(), ij, valid, 0.0))
    np.testing.assert_array_equal(got[list(valid).index(0)].cells, [34, 35])
    # one move alone at a carry of 1 m (the only one not known yet): samples 1 and 3 m
    # along, at (7, 6) and (9, 6) m, cells 33 and 34, fractions 1/4 and 3/4
    sensor = _point()
    (one,) = sensor.lattice_moves_sites(LATTICE, actions, ij, [0], 1.0)
    np.testing.assert_array_equal(one.cells, [33, 34])
    np.testing.assert_allclose(one.frac, [0.25, 0.75], rtol=0, atol=1e-15)
    # then every move at that carry: move 0 from the memo, the other nine computed together
    got = sensor.lattice_moves_sites(LATTICE, actions, ij, valid, 1.0)
    _assert_same_sites(got, _each_by_sites(_point(), ij, valid, 1.0))
    # and a move asked alone after the others were computed together: the same sites
    _assert_same_sites(sensor.lattice_moves_sites(LATTICE, actions, ij, valid[-1:], 1.0),
                       _each_by_sites(_point(), ij, valid[-1:], 1.0))
