"""The default continuous fields have the moments the map prior assumes (docs/calibration.md)."""

from __future__ import annotations

import numpy as np
import pytest

from ippbench.maps.gaussian import matern32
from ippbench.missions.terrains import gp_field

pytestmark = pytest.mark.unit


def _samples(size: int, ell: float, n: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    return np.stack([gp_field(size, ell, rng)[0].ravel() for _ in range(n)])


def test_gp_field_marginals_are_uniform_with_mean_half_and_variance_twelfth():
    # Φ of a standard normal is U[0, 1]: mean 1/2, variance 1/12, and a flat histogram
    f = _samples(8, 0.35, 4000)
    assert f.min() > 0.0 and f.max() < 1.0
    assert f.mean() == pytest.approx(0.5, abs=0.01)
    assert f.var() == pytest.approx(1 / 12, rel=0.03)
    hist = np.histogram(f, bins=5, range=(0, 1))[0] / f.size
    np.testing.assert_allclose(hist, 0.2, atol=0.01)


def test_gp_field_correlation_is_the_arcsine_map_of_the_matern_correlation():
    # Cov(Φ(g1), Φ(g2)) = arcsin(ρ/2) / (2π) for standard normals of correlation ρ,
    # so corr = (6/π) arcsin(ρ/2); ρ from the Matérn-3/2 kernel of the cell centres
    size, ell = 8, 0.35
    f = _samples(size, ell, 6000)
    c = (np.arange(size) + 0.5) / size
    pts = np.array([[c[0], c[0]], [c[1], c[0]], [c[4], c[0]]])  # neighbours and 4 cells apart
    rho = matern32(pts[:1], pts[1:], ell, 1.0)[0]
    expected = 6 / np.pi * np.arcsin(rho / 2)
    measured = [np.corrcoef(f[:, 0], f[:, j])[0, 1] for j in (1, 4)]
    np.testing.assert_allclose(measured, expected, atol=0.03)
    assert np.all(np.abs(expected - rho) < 0.02)  # so the map's Matérn kernel fits the field


def test_gp_field_lengthscale_changes_smoothness():
    rough, smooth = _samples(16, 0.15, 200), _samples(16, 0.55, 200)
    step = lambda f: np.mean(np.abs(np.diff(f.reshape(-1, 16, 16), axis=2)))  # noqa: E731
    assert step(rough) > 1.5 * step(smooth)


def test_a_repeated_terrain_is_the_kept_field_bit_for_bit_without_its_factor(monkeypatch):
    """A sweep's worker meets the same Varying terrains in every job: the repeat is handed
    the field made the first time, equal bit for bit to one made from scratch, as a copy,
    and the draw is still taken from the generator."""
    from ippbench.missions import terrains

    monkeypatch.setattr(terrains, "_KEPT", terrains._KeptFields())
    first = gp_field(12, 0.27, np.random.default_rng(5))[0]
    calls = []
    real = terrains._matern32_factor
    monkeypatch.setattr(terrains, "_matern32_factor",
                        lambda *a: calls.append(a) or real(*a))
    rng = np.random.default_rng(5)
    again, desc = gp_field(12, 0.27, rng)
    assert calls == [] and np.array_equal(again, first) and desc == "gp(matern32, l=0.270)"
    after = rng.standard_normal()  # the stream moved on by one draw of 144 normals
    reference = np.random.default_rng(5)
    reference.standard_normal(144)
    assert after == reference.standard_normal()
    again[0, 0] = -1.0  # a copy: the kept field is not the caller's
    assert np.array_equal(gp_field(12, 0.27, np.random.default_rng(5))[0], first)
    # from scratch (nothing kept, no cached factor): the same floats
    terrains._KEPT.clear()
    real.cache_clear()
    assert np.array_equal(gp_field(12, 0.27, np.random.default_rng(5))[0], first)
    assert len(calls) == 1
    # another lengthscale or another draw is another field
    assert not np.array_equal(gp_field(12, 0.28, np.random.default_rng(5))[0], first)
    assert not np.array_equal(gp_field(12, 0.27, np.random.default_rng(6))[0], first)


def test_the_kept_fields_stay_under_their_byte_limit(monkeypatch):
    from ippbench.missions import terrains

    monkeypatch.setattr(terrains, "_KEPT", terrains._KeptFields())
    monkeypatch.setattr(terrains, "FIELDS_KEPT_BYTES", 3 * 10 * 10 * 8)  # three 10×10 fields
    fields = [gp_field(10, 0.3, np.random.default_rng(s))[0] for s in range(5)]
    kept = terrains._KEPT
    assert len(kept.fields) == 3 and kept.nbytes == 3 * 800
    assert [np.array_equal(f, g) for f, g in zip(fields[2:], kept.fields.values(),
                                                 strict=True)] == [True] * 3
    # the oldest were forgotten; made again they are the same fields
    assert np.array_equal(gp_field(10, 0.3, np.random.default_rng(0))[0], fields[0])
    assert len(kept.fields) == 3 and kept.nbytes == 3 * 800


def _fresh_process(monkeypatch, terrains) -> list:
    """Forget what this process made (as another process would start), and count the
    factors made from now on."""
    monkeypatch.setattr(terrains, "_KEPT", terrains._KeptFields())
    monkeypatch.undo()  # the module's own factor again, then patch it afresh
    monkeypatch.setattr(terrains, "_KEPT", terrains._KeptFields())
    real = terrains._matern32_factor
    real.cache_clear()
    made = []
    monkeypatch.setattr(terrains, "_matern32_factor", lambda *a: made.append(a) or real(*a))
    return made


def test_a_shared_field_is_made_once_per_folder_and_read_back_bit_for_bit(monkeypatch,
                                                                          tmp_path):
    from ippbench.missions import terrains

    made = _fresh_process(monkeypatch, terrains)
    scratch = gp_field(12, 0.27, np.random.default_rng(5))[0]  # not shared: no folder
    assert not tmp_path.exists() or not any(tmp_path.iterdir())
    made = _fresh_process(monkeypatch, terrains)
    with terrains.shared_fields(tmp_path / "shared"):
        first = gp_field(12, 0.27, np.random.default_rng(5))[0]
    (file,) = (tmp_path / "shared").iterdir()
    assert len(made) == 1 and np.array_equal(first, scratch)
    assert file.stat().st_size == 12 * 12 * 8 + 16  # the float64 values, then their digest
    made = _fresh_process(monkeypatch, terrains)  # a second process, same folder
    rng = np.random.default_rng(5)
    with terrains.shared_fields(tmp_path / "shared"):
        again = gp_field(12, 0.27, rng)[0]
    assert made == [] and np.array_equal(again, scratch)
    reference = np.random.default_rng(5)
    reference.standard_normal(144)
    assert rng.standard_normal() == reference.standard_normal()  # the draw is still taken
    assert terrains._SHARED is None  # the context is left as it was found


@pytest.mark.parametrize("damage", ["flip", "truncate", "other_making"])
def test_a_shared_field_that_is_not_this_one_is_made_again(monkeypatch, tmp_path, damage):
    from ippbench.missions import terrains

    _fresh_process(monkeypatch, terrains)
    scratch = gp_field(12, 0.27, np.random.default_rng(5))[0]
    _fresh_process(monkeypatch, terrains)
    with terrains.shared_fields(tmp_path):
        gp_field(12, 0.27, np.random.default_rng(5))
    (file,) = tmp_path.iterdir()
    data = bytearray(file.read_bytes())
    if damage == "flip":
        data[3] ^= 1  # one bit of the first value: the digest no longer matches
        file.write_bytes(bytes(data))
    elif damage == "truncate":
        file.write_bytes(bytes(data[:100]))
    made = _fresh_process(monkeypatch, terrains)
    if damage == "other_making":  # another numpy, scipy, BLAS or source: no file matches
        monkeypatch.setattr(terrains, "_making_of_fields", lambda: b"another numpy")
    with terrains.shared_fields(tmp_path):
        got = gp_field(12, 0.27, np.random.default_rng(5))[0]
    assert len(made) == 1 and np.array_equal(got, scratch)


def test_a_folder_that_cannot_be_written_costs_only_the_saving(monkeypatch, tmp_path):
    from ippbench.missions import terrains

    _fresh_process(monkeypatch, terrains)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with terrains.shared_fields(blocker / "shared"):
        field = gp_field(12, 0.27, np.random.default_rng(5))[0]
    assert field.shape == (12, 12) and blocker.read_text() == "not a folder"


def test_runs_sharing_a_results_folder_give_the_rows_of_runs_alone(monkeypatch, tmp_path):
    """Two planners flying the same Varying missions into one results folder (the second,
    as in another process, reads the terrains the first shared) score exactly what each
    scores alone."""
    import pandas as pd
    from test_report_site import _main

    from ippbench.missions import terrains

    from cli_helpers import SMALL

    common = ["mission=continuous", "protocol=varying", "n_missions=2", "seed=1", *SMALL]
    _fresh_process(monkeypatch, terrains)
    _main("run", f"results_dir={tmp_path / 'both'}", "planner=greedy", *common)
    made = _fresh_process(monkeypatch, terrains)
    _main("run", f"results_dir={tmp_path / 'both'}", "planner=coverage", *common)
    assert made == []  # every terrain read back from the folder
    made = _fresh_process(monkeypatch, terrains)
    _main("run", f"results_dir={tmp_path / 'alone'}", "planner=coverage", *common)
    assert len(made) == 2
    assert len(list((tmp_path / "both" / ".terrains").iterdir())) == 2
    rows = {}
    for where in ("both", "alone"):
        (f,) = (tmp_path / where).rglob("coverage-*/*/episodes.parquet")
        rows[where] = pd.read_parquet(f).drop(columns=["replan_time_median_s"],
                                              errors="ignore")
    metrics = ["ii", "unc", "rmse", "mll", "n_steps", "l_gp", "terrain"]
    pd.testing.assert_frame_equal(rows["both"][metrics], rows["alone"][metrics])


@pytest.mark.usefixtures("isolate_cli")
def test_a_refused_run_shares_nothing(monkeypatch, tmp_path, capsys):
    """Validation builds mission 0 (its terrain) before it refuses a bad value: the shared
    folder is only read then, so the results folder stays empty."""
    from ippbench.missions import terrains

    from cli_helpers import SMALL, cli

    _fresh_process(monkeypatch, terrains)
    code, _, err = cli(capsys, "run", f"results_dir={tmp_path / 'results'}", "planner=mcts",
                       "planner.params.depth=1000000", *SMALL)
    assert code != 0 and "planner.params.depth must be an integer in 1..1000" in err
    assert not (tmp_path / "results").exists() or not any((tmp_path / "results").rglob("*"))
