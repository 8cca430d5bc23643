"""Gaussian grid maps with a Matérn-3/2 GP prior, and their low-rank look-ahead.

Two representations of the same posterior over the ``n = G*G`` cell centres:

* :class:`KalmanBelief` (``kf``): a grid Kalman filter whose state is the dense mean ``μ``
  (n,) and covariance ``P`` (n, n), initialised with the GP prior and updated in place (one
  BLAS rank-``m`` update per batch of ``m`` sites). It is the one Kalman filter: evaluation,
  look-ahead and RL training all use it.
* :class:`GPBelief` (``gp``): exact GP regression on the raw measurement locations (which
  need not be cell centres), with an incremental (rank-append) Cholesky factor.

Look-ahead (:class:`GaussianView`) uses ``P = P_t − U Uᵀ`` with one column of ``U`` per
simulated measurement, so a simulated measurement costs ``O(n·k)`` and no dense ``n×n``
matrix is ever formed. The covariance update does not depend on measured values, so the
simulated variance is exact; the simulated mean is the current mean (its expectation).

Over 400 lines on purpose: the beliefs and their look-ahead views are one model. The view
builds on the beliefs' covariance accessors (``cov_grid_sites``, ``path_covariances``) and
the beliefs hand out views (``simulate*``), so splitting them apart would make two modules
import each other, and the tests that hold the look-ahead equal to the update to 1e-10
check exactly this file.
"""

from __future__ import annotations

from collections import OrderedDict
from functools import lru_cache

import numpy as np
from scipy.linalg import cholesky as _cholesky
from scipy.linalg import solve_triangular as _solve_triangular
from scipy.linalg.blas import dgemm
from scipy.spatial.distance import cdist
from scipy.special import ndtr

from ippbench.maps.arrays import BeliefArrays
from ippbench.maps.base import ViewOfBelief
from ippbench.sensors import Measurement, PathSites, Sites

#: Smallest variance a view or belief reports, so that σ and ratios stay finite.
MIN_VAR = 1e-12
#: Diagonal jitter added to innovation covariances before a Cholesky factorisation.
JITTER = 1e-10


def cholesky(a: np.ndarray, lower: bool = True) -> np.ndarray:
    """Lower Cholesky factor (inputs are finite by construction, so skip the check)."""
    return _cholesky(a, lower=lower, check_finite=False)


def solve_triangular(a: np.ndarray, b: np.ndarray, lower: bool = True) -> np.ndarray:
    return _solve_triangular(a, b, lower=lower, check_finite=False)


def matern32(xa: np.ndarray, xb: np.ndarray, lengthscale: float, signal_var: float) -> np.ndarray:
    """Matérn-3/2 kernel ``σ_f² (1 + √3 r/l) exp(−√3 r/l)``.

    Args:
        xa: Points, shape ``(a, 2)``, normalised coordinates.
        xb: Points, shape ``(b, 2)``.
        lengthscale: ``l_GP`` in normalised units, > 0.
        signal_var: ``σ_f²``.

    Returns:
        Covariance matrix, shape ``(a, b)``.
    """
    s = np.sqrt(3.0) * cdist(xa, xb) / lengthscale
    return signal_var * (1.0 + s) * np.exp(-s)


class GaussianBase:
    """Read-only interface shared by Gaussian beliefs and their look-ahead views."""

    feature = "continuous"
    #: Interest threshold of ``p_I``: the mission's ``f_th`` (``MissionSpec.make_belief`` is
    #: its one source); a view has its belief's.
    f_th: float

    @property
    def mean(self) -> np.ndarray:
        """Posterior mean per cell, shape ``(n,)``."""
        raise NotImplementedError

    @property
    def variance(self) -> np.ndarray:
        """Posterior variance per cell, shape ``(n,)``."""
        raise NotImplementedError

    def uncertainty(self, measure: str = "variance") -> np.ndarray:
        """Per-cell uncertainty ``H(x)``: the posterior variance, shape ``(n,)``."""
        if measure != "variance":
            raise ValueError(f"Gaussian maps measure uncertainty as 'variance', not {measure!r}")
        return self.variance

    def interest_probability(self) -> np.ndarray:
        """Unified belief ``p(F(x) >= f_th) = 1 − Φ((f_th − μ)/σ)`` (eq. 5), shape ``(n,)``."""
        key = self._root().version  # a belief update (or a stale view) invalidates the cache
        cached = getattr(self, "_p_interest", None)
        if cached is None or cached[0] != key:
            p = ndtr((self.mean - self.f_th) / np.sqrt(self.variance))
            p.flags.writeable = False  # a cached array must not be corrupted by a caller
            cached = (key, p)
            self._p_interest = cached
        return cached[1]

    def simulate_many(self, sites_list: list[Sites]) -> list[GaussianView]:
        """Look-ahead views for several alternative measurements (e.g. one per action).

        Equivalent to ``[self.simulate(s) for s in sites_list]`` up to round-off but shares
        the work: one cross-covariance product for all candidates and one batched Cholesky
        factorisation (candidates padded to the largest one's site count).
        """
        return GaussianView.root(self._root()).simulate_many(sites_list)

    def simulate_paths(self, paths: PathSites) -> BeliefArrays:
        """Look ahead along a batch of alternative paths at once.

        Returns the states of shape ``(B, H + 1, n)`` (``[:, 0]`` now, ``[:, j]`` after a
        path's first ``j`` segments), equal to chaining :meth:`simulate` over each path's
        segments up to round-off. One Cholesky factor per path of all its sites gives every
        prefix (a prefix's factor is the leading block), so the batch costs ``O(B K² n)``
        for ``K`` sites per path, in a few batched array operations.
        """
        return GaussianView.root(self._root()).simulate_paths(paths)

    def simulate(self, sites: Sites, rng: np.random.Generator | None = None) -> GaussianView:
        """Look ahead: the posterior after measuring ``sites`` (values not needed).

        ``rng`` is accepted for interface symmetry with discrete maps and ignored: the
        Gaussian variance update is deterministic.
        """
        return GaussianView.root(self._root()).simulate(sites)

    def _root(self) -> GaussianBelief:
        raise NotImplementedError


class GaussianBelief(GaussianBase):
    """A live Gaussian belief: the base of look-ahead views and the target of updates."""

    #: Whether a site is fully described by its cell (grid filter) rather than its position.
    sites_are_cells = False

    def __init__(self, centres: np.ndarray, lengthscale: float, signal_var: float,
                 prior_mean: float, f_th: float) -> None:
        self.centres = np.asarray(centres, float)
        self.n = len(self.centres)
        self.lengthscale = float(lengthscale)
        self.signal_var = float(signal_var)
        self.prior_mean = float(prior_mean)
        self.f_th = float(f_th)
        #: Incremented by every update; views made before an update refuse to be used.
        self.version = 0

    def _root(self) -> GaussianBelief:
        return self

    # --- covariance oracle used by the look-ahead ---------------------------------------
    def cov_grid_sites(self, sites: Sites) -> np.ndarray:
        """Posterior covariance between every cell and every site, shape ``(n, m)``."""
        raise NotImplementedError

    def cov_sites(self, sa: Sites, sb: Sites) -> np.ndarray:
        """Posterior covariance between two site sets, shape ``(ma, mb)``."""
        raise NotImplementedError

    def path_covariances(self, sites: Sites, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior covariances of path site sets ``sites[idx[b]]`` (``idx`` shape ``(B, K)``).

        Returns:
            Site-to-cell rows, shape ``(B, K, n)``, and site-to-site blocks ``(B, K, K)``.
        """
        rows = self.cov_grid_sites(sites).T[idx]
        full = self.cov_sites(sites, sites)
        return rows, full[idx[:, :, None], idx[:, None, :]]

    def update(self, measurement: Measurement) -> None:
        """Condition the belief on a real measurement (values and noise)."""
        raise NotImplementedError


@lru_cache(maxsize=4)
def _cell_distances(centres_bytes: bytes, n: int) -> np.ndarray:
    """Pairwise distances between ``n`` cell centres, shape ``(n, n)``, cached per grid."""
    c = np.frombuffer(centres_bytes).reshape(n, 2)
    d = cdist(c, c)
    d.flags.writeable = False
    return d


def prior_covariance(centres: np.ndarray, lengthscale: float, signal_var: float) -> np.ndarray:
    """The Matérn-3/2 prior covariance of the cell centres, a fresh ``(n, n)`` array.

    Equal to ``matern32(centres, centres, …)``; the distance matrix is cached per grid, so a
    mission with a new ``l_GP`` (Varying protocol) pays only for the exponential.
    """
    c = np.ascontiguousarray(centres, dtype=float)
    s = _cell_distances(c.tobytes(), len(c)) * (np.sqrt(3.0) / lengthscale)
    p = np.exp(-s)
    s += 1.0
    p *= s
    p *= signal_var
    return p


@lru_cache(maxsize=2)
def _shared_prior(centres_bytes: bytes, n: int, lengthscale: float, signal_var: float
                  ) -> np.ndarray:
    """:func:`prior_covariance` of ``n`` centres, read-only, kept for the next mission.

    Every mission of a Static protocol starts from the same prior: computing it (an
    exponential over ``n²`` distances, 13 ms at ``G = 32``) once and copying it (1-2 ms)
    gives the same array. Two are kept: a Varying protocol's missions each have their own
    ``l_GP`` and miss."""
    p = prior_covariance(np.frombuffer(centres_bytes).reshape(n, 2), lengthscale, signal_var)
    p.flags.writeable = False
    return p


class KalmanBelief(GaussianBelief):
    """Grid Kalman filter with the Matérn-3/2 GP prior as initial covariance (``kf``).

    A site measures the cell that contains it (H has one-hot rows). The state is the dense
    mean ``μ`` (n,) and covariance ``P`` (n, n). A batch of ``m`` sites at cells ``idx``
    with noise ``R`` applies ``S = P[idx, idx] + R = L Lᵀ``, ``Wᵀ = L⁻¹ P[idx, :]``,
    ``μ ← μ + W L⁻¹ (z − μ[idx])`` and ``P ← P − W Wᵀ``.

    Cost per update: ``O(m² n)`` for ``Wᵀ`` plus one in-place BLAS rank-``m`` update of
    ``P`` (``n² m`` multiply-adds, no ``n×n`` temporary); memory ``n²`` floats (8 MiB at
    ``G = 32``). Look-ahead reads rows of ``P`` (``O(m n)``, no arithmetic). The rank-``m``
    update runs ``dgemm`` on ``P`` itself; ``P`` stays symmetric to round-off (tested to 1e-12
    over a full mission) and the Cholesky factorisation reads one triangle of ``S`` only.
    """

    sites_are_cells = True

    def __init__(self, centres: np.ndarray, lengthscale: float, signal_var: float = 1.0,
                 prior_mean: float = 0.5, f_th: float = 0.5) -> None:
        super().__init__(centres, lengthscale, signal_var, prior_mean, f_th)
        self._mu = np.full(self.n, self.prior_mean)
        c = np.ascontiguousarray(self.centres, dtype=float)
        self._P = np.array(_shared_prior(c.tobytes(), len(c), float(self.lengthscale),
                                         float(self.signal_var)))  # a fresh, writable copy

    @property
    def mean(self) -> np.ndarray:
        v = self._mu.view()
        v.flags.writeable = False
        return v

    @property
    def variance(self) -> np.ndarray:
        return np.maximum(np.diag(self._P), MIN_VAR)

    @property
    def covariance(self) -> np.ndarray:
        """The dense posterior covariance (read-only view), shape ``(n, n)``."""
        v = self._P.view()
        v.flags.writeable = False
        return v

    def cov_grid_sites(self, sites: Sites) -> np.ndarray:
        return self._P[sites.cells].T  # P is symmetric; gathering rows is contiguous

    def cov_sites(self, sa: Sites, sb: Sites) -> np.ndarray:
        return self._P[np.ix_(sa.cells, sb.cells)]

    def path_covariances(self, sites: Sites, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cells = sites.cells[idx]  # one gather of rows; the blocks are columns of them
        rows = self._P[cells]
        return rows, np.take_along_axis(rows, cells[:, None, :], axis=2)

    def update(self, measurement: Measurement) -> None:
        idx = measurement.sites.cells
        rows = self._P[idx]  # P[idx, :], (m, n)
        S = rows[:, idx] + np.diag(measurement.sites.noise_var + JITTER)
        L = cholesky(S, lower=True)
        Wt = solve_triangular(L, rows, lower=True)  # (P[:, idx] L⁻ᵀ)ᵀ, (m, n)
        innov = solve_triangular(L, measurement.values - self._mu[idx], lower=True)
        self._mu = self._mu + Wt.T @ innov
        # P ← P − Wᵀᵀ Wᵀ in place: P is C-contiguous and symmetric, so its transpose is the
        # Fortran-ordered array BLAS overwrites
        out = dgemm(alpha=-1.0, a=Wt, b=Wt, trans_a=True, beta=1.0, c=self._P.T,
                    overwrite_c=True)
        if not np.shares_memory(out, self._P):  # a BLAS build that copied: keep its result
            self._P = np.ascontiguousarray(out.T)
        self.version += 1


def _merge_repeated_cells(paths: PathSites) -> PathSites:
    """``paths`` with the sites of one segment that fall in the same cell merged into one.

    For a grid filter a site *is* its cell, so ``c`` measurements of one cell with noise
    variances ``r_i`` inform the covariance exactly as one with ``1 / Σ 1/r_i``; the state at
    the end of each segment (all a path look-ahead reports) is unchanged, and the per-path
    factorisation shrinks (samples 1.25 m apart on 1.56 m cells repeat a cell ~17 % of the
    time).
    """
    s = paths.sites
    key = (paths.path * paths.n_steps + paths.step) * (int(s.cells.max(initial=0)) + 1) + s.cells
    uniq, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    if len(uniq) == len(key):
        return paths
    # each site enters the factorisation with noise r_i + JITTER, so the merged site gets
    # r + JITTER = 1 / Σ 1/(r_i + JITTER): the same regularised model, not just the same model
    precision = np.bincount(inverse, weights=1.0 / (s.noise_var + JITTER), minlength=len(uniq))
    merged = Sites(s.cells[first], s.xy[first], 1.0 / precision - JITTER, s.frac[first])
    return PathSites(merged, paths.path[first], paths.step[first], paths.n_paths,
                     paths.n_steps)


#: Layouts of the last few path batches, keyed by the batch's identity (a planner that
#: looks ahead along the same batch of sites from many views builds it once).
_LAYOUTS: OrderedDict[int, tuple[PathSites, tuple]] = OrderedDict()
_LAYOUTS_KEPT = 256


def _path_layout(paths: PathSites, merge: bool) -> tuple[PathSites, np.ndarray, np.ndarray]:
    """The padded layout :meth:`GaussianView.simulate_paths` factorises.

    Every path is padded to the ``K`` sites of the longest; a padded slot gets unit
    innovation variance, no covariance with anything and a zero row of ``L⁻¹``, so it adds
    nothing.

    Args:
        paths: The batch (sites path-major, each path's in flight order).
        merge: Whether to merge a segment's repeated cells first (grid filters).

    Returns:
        The (merged) batch, the site index of every slot ``(B, K)`` (0 where padded) and
        which slots are real ``(B, K)``. Memoised per batch object for the last few
        batches (the arrays are read-only).
    """
    hit = _LAYOUTS.get(id(paths))
    if hit is not None and hit[0] is paths:
        _LAYOUTS.move_to_end(id(paths))
        return hit[1]
    merged = _merge_repeated_cells(paths) if merge else paths
    B, sites = merged.n_paths, merged.sites
    per_path = np.bincount(merged.path, minlength=B)
    K = int(per_path.max(initial=0))
    slot = np.arange(len(sites)) - np.repeat(np.cumsum(per_path) - per_path, per_path)
    idx = np.zeros((B, K), np.int64)
    real = np.zeros((B, K), bool)
    idx[merged.path, slot] = np.arange(len(sites))
    real[merged.path, slot] = True
    idx.flags.writeable = real.flags.writeable = False
    layout = (merged, idx, real)
    _LAYOUTS[id(paths)] = (paths, layout)  # holding ``paths`` keeps its id from reuse
    if len(_LAYOUTS) > _LAYOUTS_KEPT:
        _LAYOUTS.popitem(last=False)
    return layout


class GPBelief(GaussianBelief):
    """Exact GP regression on the raw measurement locations (``gp``).

    Keeps the lower Cholesky factor ``L`` of ``K_XX + R`` over all N measurements so far,
    ``V = L⁻¹ K_Xg`` (N, n) and ``β = L⁻¹ (y − m0)`` (N,), each extended by a rank-append
    when a batch arrives, so an update costs ``O(N² m + N m n)`` rather than ``O(N³)``.
    """

    def __init__(self, centres: np.ndarray, lengthscale: float, signal_var: float = 1.0,
                 prior_mean: float = 0.5, f_th: float = 0.5) -> None:
        super().__init__(centres, lengthscale, signal_var, prior_mean, f_th)
        self._X = np.zeros((0, 2))
        self._L = np.zeros((0, 0))
        self._V = np.zeros((0, self.n))
        self._beta = np.zeros(0)

    def _k(self, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
        return matern32(xa, xb, self.lengthscale, self.signal_var)

    @property
    def n_measurements(self) -> int:
        return len(self._X)

    @property
    def mean(self) -> np.ndarray:
        return self.prior_mean + self._V.T @ self._beta

    @property
    def variance(self) -> np.ndarray:
        return np.maximum(self.signal_var - np.einsum("ij,ij->j", self._V, self._V), MIN_VAR)

    def _solve_L(self, B: np.ndarray) -> np.ndarray:
        if len(self._X) == 0:
            return np.zeros((0, B.shape[1]))
        return solve_triangular(self._L, B, lower=True)

    def cov_grid_sites(self, sites: Sites) -> np.ndarray:
        A = self._solve_L(self._k(self._X, sites.xy))  # (N, m)
        return self._k(self.centres, sites.xy) - self._V.T @ A

    def cov_sites(self, sa: Sites, sb: Sites) -> np.ndarray:
        Aa = self._solve_L(self._k(self._X, sa.xy))
        Ab = self._solve_L(self._k(self._X, sb.xy))
        return self._k(sa.xy, sb.xy) - Aa.T @ Ab

    def update(self, measurement: Measurement) -> None:
        xs = measurement.sites.xy
        B = self._solve_L(self._k(self._X, xs)).T  # (m, N): new off-diagonal block of L
        Kss = self._k(xs, xs) + np.diag(measurement.sites.noise_var + JITTER)
        Lss = cholesky(Kss - B @ B.T, lower=True)
        n_old = len(self._X)
        L = np.zeros((n_old + len(xs),) * 2)
        L[:n_old, :n_old] = self._L
        L[n_old:, :n_old] = B
        L[n_old:, n_old:] = Lss
        V_new = solve_triangular(Lss, self._k(xs, self.centres) - B @ self._V, lower=True)
        beta_new = solve_triangular(Lss, measurement.values - self.prior_mean - B @ self._beta,
                                    lower=True)
        self._X = np.vstack([self._X, xs])
        self._L = L
        self._V = np.vstack([self._V, V_new])
        self._beta = np.concatenate([self._beta, beta_new])
        self.version += 1


class GaussianView(ViewOfBelief, GaussianBase):
    """A look-ahead posterior ``P = P_t − U Uᵀ`` over a live Gaussian belief.

    ``U`` has one column per simulated site. A view stores only what its own batch added
    (``U_new`` (n, m), the Cholesky blocks ``Ux`` (m, k) and ``Lx`` (m, m)) plus a link to
    its parent view; the full factor ``U``, the sites ``Z`` and the Cholesky factor ``L``
    of ``P_t(Z, Z) + R_Z`` are assembled on demand. A batch of ``m`` sites after ``k``
    earlier ones costs ``O(n·m·(k + m))``, and the view's variance is its parent's minus the
    row sums of squares of ``U_new``. Nothing is ever written back to the belief.
    """

    def __init__(self, base: GaussianBelief, parent: GaussianView | None, sites: Sites | None,
                 Ux: np.ndarray | None, Lx: np.ndarray | None, U_new: np.ndarray | None,
                 variance: np.ndarray) -> None:
        self.base = base
        self.parent = parent
        self.sites = sites
        self.Ux, self.Lx, self.U_new = Ux, Lx, U_new
        self.f_th = base.f_th
        self.base_version = base.version
        self.n_simulated = (0 if parent is None else parent.n_simulated) + \
            (0 if sites is None else len(sites))
        self._var = variance
        self._U: np.ndarray | None = None
        self._L: np.ndarray | None = None
        self._Z: Sites | None = None

    @classmethod
    def root(cls, base: GaussianBelief) -> GaussianView:
        """The empty view (no simulated measurement) of ``base``."""
        return cls(base, None, None, None, None, None, base.variance)

    @property
    def U(self) -> np.ndarray:
        """The low-rank factor, shape ``(n, k)``."""
        if self._U is None:
            if self.parent is None:
                self._U = np.zeros((self.base.n, 0))
            else:
                self._U = np.hstack([self.parent.U, self.U_new])
        return self._U

    @property
    def L(self) -> np.ndarray:
        """Cholesky factor of ``P_t(Z, Z) + R_Z``, shape ``(k, k)``."""
        if self._L is None:
            if self.parent is None:
                self._L = np.zeros((0, 0))
            else:
                Lp, k, m = self.parent.L, self.parent.n_simulated, len(self.sites)
                L = np.zeros((k + m, k + m))
                L[:k, :k] = Lp
                L[k:, :k] = self.Ux
                L[k:, k:] = self.Lx
                self._L = L
        return self._L

    @property
    def Z(self) -> Sites | None:
        """All simulated sites so far (``None`` for the root view)."""
        if self._Z is None and self.parent is not None:
            pz = self.parent.Z
            self._Z = self.sites if pz is None else Sites.concat([pz, self.sites])
        return self._Z

    @property
    def mean(self) -> np.ndarray:
        self._check()
        return self.base.mean

    @property
    def variance(self) -> np.ndarray:
        self._check()
        self._var.flags.writeable = False
        return self._var

    def simulate(self, sites: Sites, rng: np.random.Generator | None = None) -> GaussianView:
        # single-candidate path: the same algebra as _simulate_many without the batching
        self._check()
        base, k = self.base, self.n_simulated
        C_g = base.cov_grid_sites(sites)  # (n, m)
        C_x = base.cov_sites(sites, sites)  # (m, m)
        if k:
            Ux = solve_triangular(self.L, base.cov_sites(self.Z, sites)).T  # (m, k)
            C_g = C_g - self.U @ Ux.T
            C_x = C_x - Ux @ Ux.T
        else:
            Ux = np.zeros((len(sites), 0))
        Lx = cholesky(C_x + np.diag(sites.noise_var + JITTER))
        U_new = C_g @ np.linalg.inv(Lx).T  # (n, m); inverting the tiny Lx beats a solve
        var = np.maximum(self._var - np.einsum("ij,ij->i", U_new, U_new), MIN_VAR)
        return GaussianView(base, self, sites, Ux, Lx, U_new, var)

    def simulate_many(self, sites_list: list[Sites]) -> list[GaussianView]:
        return self._simulate_many(sites_list)

    def simulate_paths(self, paths: PathSites) -> BeliefArrays:
        self._check()
        base = self.base
        paths, idx, real = _path_layout(paths, base.sites_are_cells)
        k, sites = self.n_simulated, paths.sites
        B, H = paths.n_paths, paths.n_steps
        K = idx.shape[1]
        rows, S = base.path_covariances(sites, idx)  # (B, K, n), (B, K, K)
        if k:  # condition on what this view has simulated already
            Ux = solve_triangular(self.L, base.cov_sites(self.Z, sites)).T[idx]  # (B, K, k)
            rows -= Ux @ self.U.T
            S -= Ux @ Ux.transpose(0, 2, 1)
        S = np.where(real[:, :, None] & real[:, None, :], S, 0.0)
        diag = np.arange(K)
        S[:, diag, diag] += np.where(real, sites.noise_var[idx] + JITTER, 1.0)
        Linv = np.linalg.inv(np.linalg.cholesky(S))  # (B, K, K); K×K inverses are tiny
        Linv *= real[:, :, None]
        U = Linv @ rows  # (B, K, n)
        U *= U
        if H == 1:
            reduction = U.sum(axis=1, keepdims=True)
        else:
            # a path's sites come in segment order (padding last), so the state after
            # segment j removes the sum of U² over the path's sites of segments 0..j: one
            # batched product with the (B, H, K) 0/1 matrix selecting them. BLAS adds the
            # selected rows in slot order, as a running sum over the slots did (the same
            # values; the product took a third of that loop's time)
            ends = np.zeros((B, H), np.int64)  # sites of each path in segments 0..j
            np.add.at(ends, (paths.path, paths.step), 1)
            np.cumsum(ends, axis=1, out=ends)
            select = (np.arange(K)[None, None, :] < ends[:, :, None]).astype(float)
            reduction = select @ U  # (B, H, n)
        var = np.empty((B, H + 1, base.n))
        var[:, 0] = self._var
        var[:, 1:] = np.maximum(self._var - reduction, MIN_VAR)
        return BeliefArrays("continuous", f_th=self.f_th, mean=np.asarray(self.base.mean),
                            variance=var)

    def _simulate_many(self, sites_list: list[Sites]) -> list[GaussianView]:
        # all g candidates in one batch: each padded to the largest candidate's m_max sites
        # (a padded slot has unit variance, no covariance and a zero row of L⁻¹, so it adds
        # nothing, as in simulate_paths); the views keep their unpadded blocks
        self._check()
        base, k, g = self.base, self.n_simulated, len(sites_list)
        allsites = sites_list[0] if g == 1 else Sites.concat(sites_list)
        sizes = np.array([len(s) for s in sites_list])
        m_max, M = int(sizes.max(initial=0)), len(allsites)
        C_g = base.cov_grid_sites(allsites)  # P_t(grid, X'), (n, M)
        C_x = base.cov_sites(allsites, allsites)  # (M, M)
        Ux_all = np.zeros((M, 0))
        if k:
            Ux_all = solve_triangular(self.L, base.cov_sites(self.Z, allsites)).T  # (M, k)
            C_g = C_g - self.U @ Ux_all.T
            C_x = C_x - Ux_all @ Ux_all.T
        offsets = np.concatenate([[0], np.cumsum(sizes)])
        slot = np.arange(m_max)
        real = slot[None, :] < sizes[:, None]  # (g, m_max)
        idx = np.where(real, offsets[:-1, None] + slot[None, :], 0)
        S = np.where(real[:, :, None] & real[:, None, :], C_x[idx[:, :, None], idx[:, None, :]],
                     0.0)
        S[:, slot, slot] += np.where(real, allsites.noise_var[idx] + JITTER, 1.0)
        Lx = np.linalg.cholesky(S)  # (g, m_max, m_max), batched
        # Lx⁻¹ C_g: invert the tiny factors, then one batched matrix product
        Linv = np.linalg.inv(Lx) * real[:, :, None]
        Unew = Linv @ C_g.T[idx]  # (g, m_max, n)
        red = np.einsum("gmn,gmn->gn", Unew, Unew)
        var = np.maximum(self._var[None, :] - red, MIN_VAR)
        return [GaussianView(base, self, s, Ux_all[offsets[i]:offsets[i + 1]],
                             Lx[i, :sizes[i], :sizes[i]], Unew[i, :sizes[i]].T, var[i])
                for i, s in enumerate(sites_list)]
