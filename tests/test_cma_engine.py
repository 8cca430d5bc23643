"""The vectorised CMA-ES (planners/cma_engine.py) against the tutorial's numbers and the cma
package: its constants, its first generation, its convergence on known problems, and the
termination criteria it shares with cma."""

from __future__ import annotations

import cma
import numpy as np
import pytest

from ippbench.errors import IppbenchError
from ippbench.planners.cma_engine import StrategyParameters, VectorisedCMAES
from ippbench.registry import registry


def stream(seed: int):
    rng = np.random.default_rng(seed)
    return lambda lam, n: rng.standard_normal((lam, n))


def cma_strategy(x0, sigma0, popsize, seed, **opts):
    return cma.CMAEvolutionStrategy(x0, sigma0, {
        "popsize": popsize, "verbose": -9, "verb_log": 0, "seed": np.nan,
        "signals_filename": "", "randn": stream(seed), **opts})


def test_weights_of_a_population_of_four_by_hand():
    # λ = 4, μ = 2: w'_i = ln(2.5) - ln(i) = 0.916291, 0.223144, -0.182322, -0.470004;
    # positives / their sum 1.139434 -> 0.804163, 0.195837; μ_eff = 1.139434² /
    # (0.916291² + 0.223144²) = 1.298310 / 0.889382 = 1.459789
    sp = StrategyParameters.of(2, 4)
    np.testing.assert_allclose(sp.weights[:2], [0.804163, 0.195837], atol=1e-6)
    assert sp.mueff == pytest.approx(1.459789, abs=2e-6)
    assert sp.weights[:2].sum() == pytest.approx(1.0, abs=1e-15)
    assert np.all(sp.weights[2:] < 0)
    # E‖N(0, I₂)‖ = √(π/2) = 1.25331; the tutorial's approximation is within 0.3 % of it
    assert sp.chi_n == pytest.approx(np.sqrt(np.pi / 2), rel=3e-3)


@pytest.mark.parametrize(("n", "lam"), [(8, 12), (4, 8), (10, 7), (2, 6)])
def test_constants_equal_the_cma_packages(n, lam):
    es = cma_strategy(np.zeros(n), 1.0, lam, 0)
    sp = StrategyParameters.of(n, lam)
    np.testing.assert_allclose(sp.weights, np.asarray(es.sp.weights), rtol=0, atol=1e-14)
    for ours, theirs in ((sp.mueff, es.sp.weights.mueff), (sp.c1, es.sp.c1),
                         (sp.cmu, es.sp.cmu), (sp.cc, es.sp.cc)):
        assert ours == pytest.approx(theirs, rel=1e-13)
    assert sp.mu == es.sp.weights.mu


def test_the_first_generation_is_cmas_from_the_same_stream():
    # cma starts from C = I stretched by a deliberate 1 + 5e-5·i/N along axis i (its sm.D;
    # 1.25e-5·i at N = 4), ours from C = I exactly: the same samples once that stretch is
    # divided out
    x0 = np.array([3.0, -1.0, 0.5, 2.0])
    ours = VectorisedCMAES(x0, 0.7, 8, 10, stream(5)).ask()
    es = cma_strategy(x0, 0.7, 8, 5)
    theirs = np.array(es.ask())
    np.testing.assert_allclose(es.sm.D, 1 + 1.25e-5 * np.arange(4), rtol=1e-9)
    np.testing.assert_allclose(ours - x0, (theirs - x0) / es.sm.D, rtol=1e-13, atol=0)


def rotated_ellipsoid(n: int):
    rot = np.linalg.qr(np.random.default_rng(1).standard_normal((n, n)))[0]
    scale = 10 ** (6 * np.arange(n) / (n - 1))  # condition number 1e6
    return lambda X: np.sum(scale * (X @ rot.T) ** 2, axis=1)


def iterations_to(f, x0, sigma0, lam, target, seed, engine):
    """Generations until the best value of a generation is below ``target``."""
    if engine == "ours":
        es = VectorisedCMAES(x0, sigma0, lam, 3000, stream(seed), tolflatfitness=10**9)
        while not es.stop():
            X = es.ask()
            v = f(X)
            es.tell(X, v)
            if v.min() < target:
                return es.countiter
    else:
        es = cma_strategy(x0, sigma0, lam, seed, maxiter=3000, ftarget=target)
        while not es.stop():
            X = es.ask()
            es.tell(X, f(np.array(X)).tolist())
        if es.best.f < target:
            return es.countiter
    return None


@pytest.mark.parametrize("problem", ["sphere", "rotated_ellipsoid"])
def test_it_converges_as_fast_as_cma(problem):
    # the ellipsoid (condition 1e6, rotated) needs the covariance update: without it an
    # isotropic step size takes orders of magnitude more generations than 3000
    n = 8
    f = (lambda X: np.sum(X**2, axis=1)) if problem == "sphere" else rotated_ellipsoid(n)
    ours = [iterations_to(f, np.full(n, 3.0), 1.0, 12, 1e-10, s, "ours") for s in range(3)]
    theirs = [iterations_to(f, np.full(n, 3.0), 1.0, 12, 1e-10, s, "cma") for s in range(3)]
    assert None not in ours and None not in theirs
    assert np.median(ours) == pytest.approx(np.median(theirs), rel=0.25)


def run(es, values_of):
    while not es.stop():
        X = es.ask()
        es.tell(X, values_of(np.asarray(X)))
    return es.countiter, set(es.stop())


def flat_values(X):
    """Ten of twelve values equal (the best and the one at three quarters of the sorted
    population), two larger: flat, yet spanning 2 (not ``tolfun``)."""
    v = np.zeros(len(X))
    v[[3, 7]] = [1.0, 2.0]
    return v


@pytest.mark.parametrize(("values_of", "gens", "reason"), [
    (flat_values, 2, "tolflatfitness"),  # flat twice in a row (more than tolflatfitness=1)
    (lambda X: np.zeros(len(X)), 1, "tolfun"),  # no spread at all: stop after one
    (lambda X: np.sum(X**2, axis=1), 6, "maxiter"),
])
def test_it_stops_when_and_why_cma_stops(values_of, gens, reason):
    x0 = np.full(8, 2.0)
    ours = run(VectorisedCMAES(x0, 1.0, 12, 6, stream(0)), values_of)
    theirs = run(cma_strategy(x0, 1.0, 12, 0, maxiter=6, tolfun=1e-12, tolx=1e-6),
                 lambda X: values_of(X).tolist())
    assert ours[0] == theirs[0] == gens
    assert reason in ours[1] and reason in theirs[1]


def test_a_step_size_below_tolx_stops_it():
    es = VectorisedCMAES(np.zeros(3), 1e-3, 6, 500, stream(0), tolx=1e-6, tolfun=0.0,
                         tolfunhist=0.0)
    gens, why = run(es, lambda X: np.sum(X**2, axis=1))
    assert why == {"tolx"} and gens < 500
    assert np.all(es.sigma * np.sqrt(np.diag(es.C)) < 1e-6)


def test_the_same_stream_gives_the_same_search():
    f = rotated_ellipsoid(4)
    a = VectorisedCMAES(np.ones(4), 0.5, 8, 30, stream(3))
    b = VectorisedCMAES(np.ones(4), 0.5, 8, 30, stream(3))
    run(a, f)
    run(b, f)
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.C, b.C)
    assert a.sigma == b.sigma


def test_tell_takes_only_the_population_just_asked():
    es = VectorisedCMAES(np.zeros(2), 1.0, 4, 10, stream(0))
    X = es.ask()
    with pytest.raises(ValueError, match="last ask"):
        es.tell(X.copy(), np.zeros(4))


def test_the_planner_refuses_an_unknown_engine():
    with pytest.raises(IppbenchError, match=r"planner.params.engine must be one of "
                                            r"\['vectorised', 'pycma'\], got 'cma'"):
        registry.make("cmaes", engine="cma")


def test_one_generation_updates_by_the_tutorials_formulas():
    # from C = I, σ = 0.5 and zero paths, one generation on the sphere, the update written
    # out term by term (C^(-1/2) = I in the first generation, so p_σ and p_c share y_w)
    n, lam = 3, 6
    es = VectorisedCMAES(np.array([1.0, 2.0, -1.0]), 0.5, lam, 10, stream(2))
    sp = es.sp
    X = es.ask()
    f = np.sum(X**2, axis=1)
    es.tell(X, f)
    y = (X[np.argsort(f)] - np.array([1.0, 2.0, -1.0])) / 0.5
    y_w = sum(sp.weights[i] * y[i] for i in range(sp.mu))
    np.testing.assert_allclose(es.mean, [1.0, 2.0, -1.0] + 0.5 * y_w, rtol=1e-12)
    ps = np.sqrt(sp.cs * (2 - sp.cs) * sp.mueff) * y_w
    np.testing.assert_allclose(es.ps, ps, rtol=1e-12)
    # h_σ: ‖p_σ‖ / √(1 - (1 - c_σ)²) against (1.4 + 2/(n+1)) E‖N‖
    h = np.linalg.norm(ps) / np.sqrt(1 - (1 - sp.cs) ** 2) < (1.4 + 2 / (n + 1)) * sp.chi_n
    assert h  # a first step on the sphere is no stall
    pc = np.sqrt(sp.cc * (2 - sp.cc) * sp.mueff) * y_w
    np.testing.assert_allclose(es.pc, pc, rtol=1e-12)
    w = [sp.weights[i] if sp.weights[i] >= 0 else sp.weights[i] * n / (y[i] @ y[i])
         for i in range(lam)]
    C = ((1 - sp.c1 - sp.cmu * sp.weights.sum()) * np.eye(n) + sp.c1 * np.outer(pc, pc)
         + sp.cmu * sum(w[i] * np.outer(y[i], y[i]) for i in range(lam)))
    np.testing.assert_allclose(es.C, C, rtol=1e-12, atol=1e-15)
    sigma = 0.5 * np.exp(sp.cs / sp.damps * (np.linalg.norm(ps) / sp.chi_n - 1))
    assert es.sigma == pytest.approx(sigma, rel=1e-12)
    # the tutorial's step-size constants: c_σ = (μ_eff + 2) / (n + μ_eff + 5) and
    # d_σ = 1 + 2 max(0, √((μ_eff - 1)/(n + 1)) - 1) + c_σ
    assert sp.cs == pytest.approx((sp.mueff + 2) / (n + sp.mueff + 5), rel=1e-15)
    assert sp.damps == pytest.approx(
        1 + 2 * max(0.0, np.sqrt((sp.mueff - 1) / (n + 1)) - 1) + sp.cs, rel=1e-15)
