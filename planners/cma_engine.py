"""A vectorised CMA-ES: the (μ/μ_W, λ)-CMA-ES with active covariance update, written for small
problems asked a whole population at a time.

The algorithm and every default are those of Hansen, *The CMA Evolution Strategy: A
Tutorial* (arXiv:1604.00772), its algorithm summary (appendix A) and default parameters
(its Table 1), with negative ("active") recombination weights. Nothing else: no restarts, no
bound handling (the caller maps genotypes to its domain), no mirrored sampling, no
elitism.

Why not the ``cma`` package, which :class:`~ippbench.planners.cmaes.CMAESPlanner` used
before and still offers (``planner.params.engine=pycma``): at the planner's dimension
(``N = 8``) and population (``λ = 12``) cma's Python machinery costs 0.64 ms a generation,
61 % of the discrete planner's whole target, while the arithmetic of a generation is a few
8×8 products. This class does that arithmetic on whole arrays: 0.17 ms a generation, about
4x less (both from ``benchmarks/cma_floor.py``). Its constants equal cma's where the tutorial
and cma agree (weights, ``μ_eff``, ``c_1``, ``c_μ``, ``c_c``; tested against cma); cma departs
from the tutorial in its step-size control (``c_σ``, ``d_σ`` and a clipped update), starts
from a slightly stretched ``C`` (scales ``1 + 5e-5·i/N`` along axis ``i``, so the first
samples differ by less than 5e-5 relative) and has many extras, so the searches part from
the second generation on. What that changes in the benchmark is measured by a paired check
on 50 missions per cell (``docs/scaling.md``, section 1).

The termination criteria are the subset of cma's that the planner's searches reach (measured:
``maxiter``, ``tolflatfitness``, ``tolfunhist``, ``tolfun``), with cma's definitions, plus
``tolx`` and ``tolconditioncov``, so a search stops for the same reasons as before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StrategyParameters:
    """The tutorial's default strategy parameters for dimension ``n`` and population ``lam``.

    ``weights`` has shape ``(lam,)``: the first ``mu = lam // 2`` are positive and sum to 1,
    the rest are negative (active update) and sum to ``-min(α_μ⁻, α_μeff⁻, α_posdef⁻)``.
    """

    n: int
    lam: int
    mu: int
    weights: np.ndarray
    mueff: float
    cc: float
    cs: float
    c1: float
    cmu: float
    damps: float
    chi_n: float  # E‖N(0, I)‖

    @classmethod
    def of(cls, n: int, lam: int) -> StrategyParameters:
        mu = lam // 2
        raw = np.log((lam + 1) / 2) - np.log(np.arange(1, lam + 1))  # w'_i
        pos, neg = raw[:mu], raw[mu:]
        mueff = pos.sum() ** 2 / (pos**2).sum()
        mueff_neg = neg.sum() ** 2 / (neg**2).sum()
        alpha_cov = 2.0
        c1 = alpha_cov / ((n + 1.3) ** 2 + mueff)
        cmu = min(1 - c1, alpha_cov * (0.25 + mueff + 1 / mueff - 2)
                  / ((n + 2) ** 2 + alpha_cov * mueff / 2))
        cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)
        cs = (mueff + 2) / (n + mueff + 5)
        damps = 1 + 2 * max(0.0, np.sqrt((mueff - 1) / (n + 1)) - 1) + cs
        alpha_mu_neg = 1 + c1 / cmu
        alpha_mueff_neg = 1 + 2 * mueff_neg / (mueff + 2)
        alpha_posdef_neg = (1 - c1 - cmu) / (n * cmu)
        weights = np.where(raw >= 0, raw / pos.sum(),
                           raw * min(alpha_mu_neg, alpha_mueff_neg, alpha_posdef_neg)
                           / np.abs(neg).sum())
        weights.flags.writeable = False
        chi_n = np.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n**2))
        return cls(n, lam, mu, weights, float(mueff), float(cc), float(cs), float(c1),
                   float(cmu), float(damps), float(chi_n))


class VectorisedCMAES:
    """One CMA-ES run, minimising: ``ask()`` a population, ``tell()`` its values, until
    ``stop()``.

    Args:
        x0: The initial mean, shape ``(n,)``.
        sigma0: The initial step size (``> 0``), in the units of ``x0``.
        popsize: ``λ``, the samples per generation (``>= 2``).
        maxiter: Generations at most.
        randn: ``randn(λ, n)`` returns standard normal samples of that shape (the caller's
            stream; nothing else is random).
        tolfun, tolfunhist, tolx, tolflatfitness, tolconditioncov: termination criteria,
            cma's meaning and defaults where the planner does not set them (see
            :meth:`stop`).
    """

    def __init__(self, x0: np.ndarray, sigma0: float, popsize: int, maxiter: int,
                 randn: Callable[[int, int], np.ndarray], *, tolfun: float = 1e-12,
                 tolfunhist: float = 1e-12, tolx: float = 1e-6, tolflatfitness: int = 1,
                 tolconditioncov: float = 1e14) -> None:
        self.mean = np.array(x0, dtype=float)
        self.sigma = float(sigma0)
        self.sp = StrategyParameters.of(len(self.mean), int(popsize))
        self.maxiter = int(maxiter)
        self._randn = randn
        self._tol = (tolfun, tolfunhist, tolx, tolflatfitness, tolconditioncov)
        n = self.sp.n
        self.C = np.eye(n)
        self.B = np.eye(n)  # C = B diag(D²) Bᵀ
        self.D = np.ones(n)
        self.pc = np.zeros(n)
        self.ps = np.zeros(n)
        self.countiter = 0
        self._y: np.ndarray | None = None  # the asked steps (x - m) / σ, shape (λ, n)
        self._asked: np.ndarray | None = None
        self._fit: np.ndarray | None = None  # the last generation's values, sorted
        self._hist: list[float] = []  # best value per generation, newest first
        self._hist_len = 10 + 30 * n / self.sp.lam  # cma's length of that history
        self._flat = 0  # consecutive generations with flat values

    def ask(self) -> np.ndarray:
        """A new population ``m + σ B D z``, shape ``(λ, n)`` (rows are samples)."""
        z = np.asarray(self._randn(self.sp.lam, self.sp.n), dtype=float)
        self._y = (z * self.D) @ self.B.T
        self._asked = self.mean + self.sigma * self._y
        return self._asked

    def tell(self, solutions: np.ndarray, values) -> None:
        """Update the distribution with the values (to minimise) of the asked population.

        Args:
            solutions: The array :meth:`ask` returned (the steps kept from ``ask`` are used,
                so the update carries no round-off of ``(x - m) / σ``).
            values: One value per sample, shape ``(λ,)``.
        """
        if solutions is not self._asked:
            raise ValueError("tell() takes the population the last ask() returned")
        f = np.asarray(values, dtype=float)
        sp = self.sp
        order = np.argsort(f, kind="stable")
        y = self._y[order]
        self._fit = f[order]
        self.countiter += 1

        y_w = sp.weights[: sp.mu] @ y[: sp.mu]
        self.mean = self.mean + self.sigma * y_w  # c_m = 1
        inv_sqrt_c = (self.B / self.D) @ self.B.T  # C^(-1/2)
        self.ps = ((1 - sp.cs) * self.ps
                   + np.sqrt(sp.cs * (2 - sp.cs) * sp.mueff) * (inv_sqrt_c @ y_w))
        ps_norm = float(np.linalg.norm(self.ps))
        h_sigma = (ps_norm / np.sqrt(1 - (1 - sp.cs) ** (2 * self.countiter))
                   < (1.4 + 2 / (sp.n + 1)) * sp.chi_n)
        self.pc = ((1 - sp.cc) * self.pc
                   + h_sigma * np.sqrt(sp.cc * (2 - sp.cc) * sp.mueff) * y_w)
        # negative weights are rescaled by n / ‖C^(-1/2) y‖²
        w = sp.weights.copy()
        neg = w < 0
        w[neg] *= sp.n / np.sum((y[neg] @ inv_sqrt_c) ** 2, axis=1)
        delta_h = (1 - h_sigma) * sp.cc * (2 - sp.cc)
        self.C = ((1 + sp.c1 * delta_h - sp.c1 - sp.cmu * sp.weights.sum()) * self.C
                  + sp.c1 * np.outer(self.pc, self.pc)
                  + sp.cmu * (y.T * w) @ y)
        self.sigma *= float(np.exp(sp.cs / sp.damps * (ps_norm / sp.chi_n - 1)))
        self.C = (self.C + self.C.T) / 2  # symmetric to the last bit before eigh
        d2, self.B = np.linalg.eigh(self.C)
        # a collapsed axis keeps a tiny positive scale, so C^(-1/2) stays finite and
        # tolconditioncov (not a division by zero) ends the search
        self.D = np.sqrt(np.maximum(d2, np.finfo(float).tiny))

        self._hist.insert(0, float(self._fit[0]))
        if len(self._hist) > self._hist_len:
            self._hist.pop()
        if self._fit[0] < self._fit[int(0.75 * sp.lam)]:
            self._flat = 0
        else:
            self._flat += 1

    def stop(self) -> dict[str, float]:
        """The termination criteria met after the last :meth:`tell` (empty: go on).

        cma's definitions: ``maxiter`` generations; ``tolfun``: the last generation's values
        and the history of best values each span less than ``tolfun``; ``tolfunhist``: that
        history, once longer than 9, spans less than ``tolfunhist``; ``tolx``: ``σ·√C_ii``
        and ``σ·|p_c,i|`` below ``tolx`` in every coordinate; ``tolflatfitness``: more than
        that many generations in a row whose best value equals the value at three quarters
        of the sorted population; ``tolconditioncov``: the condition number of ``C`` above
        it.
        """
        if self.countiter == 0:
            return {}
        tolfun, tolfunhist, tolx, tolflat, tolcond = self._tol
        hist_range = max(self._hist) - min(self._hist)
        fit_range = float(self._fit[-1] - self._fit[0])
        met = {}
        if self.countiter >= self.maxiter:
            met["maxiter"] = self.maxiter
        if fit_range < tolfun and hist_range < tolfun:
            met["tolfun"] = tolfun
        if len(self._hist) > 9 and hist_range < tolfunhist:
            met["tolfunhist"] = tolfunhist
        if (np.all(self.sigma * np.sqrt(np.diag(self.C)) < tolx)
                and np.all(self.sigma * np.abs(self.pc) < tolx)):
            met["tolx"] = tolx
        if self._flat > tolflat:
            met["tolflatfitness"] = tolflat
        if self.D.max() > np.sqrt(tolcond) * self.D.min():
            met["tolconditioncov"] = tolcond
        return met
