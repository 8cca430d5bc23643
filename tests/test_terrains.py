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
