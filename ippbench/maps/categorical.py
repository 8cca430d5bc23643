"""Categorical (occupancy) grid map for discrete features, with Bayes updates in log space.

Each of the ``n`` cells holds a categorical distribution over ``K`` classes. An observed
label ``o`` of a cell multiplies its distribution by the likelihood column ``C[:, o]`` of the
sensor confusion matrix (row = true class, column = observed class); the update is done on
log-probabilities and renormalised with log-sum-exp.

Look-ahead (:meth:`CategoricalBase.simulate`) touches only the footprint cells and comes in
two modes:

* **expected** (``rng=None``): the view keeps, per cell, how many simulated observations
  it has received; ``uncertainty(measure)`` is then the *exact expectation* of the measure
  over all label outcomes of those observations (the count vectors are enumerated; the
  expectation of the posterior itself equals the current belief, so ``probs`` and
  ``interest_probability()`` stay those of the belief). One-step planners (greedy) use this.
* **sampled** (``rng`` given): one label per observation (a cell seen by two overlapping
  images is observed twice, in turn) is drawn from the predictive distribution
  ``q(o) = Σ_k p(k) C[k, o]`` and applied by Bayes' rule, as in a particle rollout.
  Multi-step planners (MCTS) use this so later steps see the sampled beliefs.
"""

from __future__ import annotations

from functools import lru_cache
from math import factorial

import numpy as np
from scipy.special import logsumexp

from ippbench.errors import IppbenchError
from ippbench.maps.arrays import BeliefArrays
from ippbench.maps.base import ViewOfBelief
from ippbench.maps.entropy import P_FLOOR, shannon_entropy, uncertainty_of
from ippbench.sensors import Measurement, PathSites, Sites

__all__ = ["P_FLOOR", "CategoricalBelief", "CategoricalView", "ExpectedCategoricalArrays",
           "expected_uncertainty", "shannon_entropy", "uncertainty_of"]

@lru_cache(maxsize=64)
def _count_vectors(n_obs: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """All count vectors of ``n_obs`` labels over ``k`` classes and their multinomial
    coefficients: shapes ``(J, k)`` and ``(J,)``."""
    vecs: list[tuple[int, ...]] = []

    def rec(prefix: tuple[int, ...], left: int, slots: int) -> None:
        if slots == 1:
            vecs.append((*prefix, left))
            return
        for c in range(left + 1):
            rec((*prefix, c), left - c, slots - 1)

    rec((), n_obs, k)
    counts = np.array(vecs, dtype=float)
    coef = np.array([factorial(n_obs) / np.prod([factorial(int(c)) for c in v]) for v in vecs])
    return counts, coef


@lru_cache(maxsize=256)
def _count_likelihoods(n_obs: int, confusion_bytes: bytes, k: int) -> np.ndarray:
    """``coef(c) · Π_o C[k, o]^{c_o}`` for every count vector ``c`` and true class ``k``:
    the probability of observing counts ``c`` in ``n_obs`` looks at a cell of class ``k``,
    shape ``(J, K)``."""
    confusion = np.frombuffer(confusion_bytes).reshape(k, k)
    counts, coef = _count_vectors(n_obs, k)
    lik = np.exp(counts @ np.log(np.maximum(confusion, P_FLOOR)).T) * coef[:, None]
    lik.flags.writeable = False
    return lik


def expected_uncertainty(probs: np.ndarray, n_obs: int, confusion: np.ndarray,
                         measure: str) -> np.ndarray:
    """Exact ``E[H(posterior)]`` after ``n_obs`` independent observations of each cell.

    Args:
        probs: Current distributions, shape ``(m, K)``.
        n_obs: Number of observations per cell (>= 1).
        confusion: ``C``, shape ``(K, K)``.
        measure: ``"entropy"`` or ``"exp_entropy"``.

    Returns:
        Expected uncertainty per cell, shape ``(m,)``.
    """
    lik = _count_likelihoods(int(n_obs), confusion.tobytes(), confusion.shape[0])
    joint = probs[:, None, :] * lik[None, :, :]  # (m, J, K)
    p_counts = joint.sum(axis=-1)  # (m, J)
    post = joint / np.maximum(p_counts[..., None], P_FLOOR)
    return (p_counts * uncertainty_of(post, measure)).sum(axis=-1)


class CategoricalBase:
    """Read-only interface shared by categorical beliefs and their look-ahead views."""

    feature = "discrete"
    n_classes: int
    interesting: np.ndarray
    confusion: np.ndarray

    @property
    def probs(self) -> np.ndarray:
        """Class probabilities per cell, shape ``(n, K)``."""
        raise NotImplementedError

    def uncertainty(self, measure: str = "entropy") -> np.ndarray:
        """Per-cell ``entropy`` (nats, default) or ``exp_entropy``, shape ``(n,)``."""
        return uncertainty_of(self.probs, measure)

    def interest_probability(self) -> np.ndarray:
        """Unified belief ``Σ_{k ∈ F_I} p(F(x) = k)`` (eq. 4), shape ``(n,)``."""
        return self.probs[:, self.interesting].sum(axis=1)

    def _base_and_counts(self) -> tuple[CategoricalBelief, np.ndarray | None]:
        raise NotImplementedError

    def simulate(self, sites: Sites, rng: np.random.Generator | None = None) -> CategoricalView:
        """Look ahead: the view after observing every site of ``sites`` (a cell listed twice
        is observed twice, as the sensor does when two images overlap).

        ``rng=None`` gives the exact-expectation view, a generator gives a sampled view
        (see the module docstring). The belief this is called on is never modified.
        """
        cells, mult = np.unique(sites.cells, return_counts=True)  # overlapping images
        if rng is None:
            base, counts = self._base_and_counts()
            if counts is None:
                raise ValueError("cannot take an expected look-ahead from a sampled view")
            counts = counts.copy()
            counts[cells] += mult  # a cell seen by two images is observed twice
            return CategoricalView(base, self, cells, probs=None, counts=counts)
        probs = self.probs.copy()
        for layer in range(int(mult.max(initial=0))):  # one observation per cell and layer
            c = cells[mult > layer]
            p = probs[c]
            q = p @ self.confusion  # predictive label distribution per cell, (m, K)
            u = rng.random(len(c))[:, None]
            labels = np.minimum((u > np.cumsum(q, axis=1)).sum(axis=1), self.n_classes - 1)
            post = p * self.confusion[:, labels].T
            probs[c] = post / post.sum(axis=1, keepdims=True)
        probs.flags.writeable = False
        return CategoricalView(self._root(), self, cells, probs=probs, counts=None)

    def simulate_paths(self, paths: PathSites) -> ExpectedCategoricalArrays:
        """Expected look-ahead along a batch of alternative paths at once.

        Returns the states of shape ``(B, H + 1, n)`` (``[:, 0]`` now, ``[:, j]`` after a
        path's first ``j`` segments), equal to chaining expected :meth:`simulate` calls
        over each path's segments; only the observation counts per cell are built here,
        the expected uncertainty is computed once per distinct (cell, count).
        """
        base, counts = self._base_and_counts()
        if counts is None:
            raise ValueError("cannot take an expected look-ahead from a sampled view")
        B, H = paths.n_paths, paths.n_steps
        added = np.zeros((B, H, base.n), np.int64)
        np.add.at(added, (paths.path, paths.step, paths.sites.cells), 1)
        out = np.empty((B, H + 1, base.n), np.int64)
        out[:, 0] = counts
        out[:, 1:] = counts + np.cumsum(added, axis=1)
        return ExpectedCategoricalArrays(base, out)

    def simulate_many(self, sites_list: list[Sites], rng: np.random.Generator | None = None
                      ) -> list[CategoricalView]:
        """Look-ahead views for several alternative measurements (one per action)."""
        return [self.simulate(s, rng) for s in sites_list]

    def _root(self) -> CategoricalBelief:
        raise NotImplementedError


#: How far a probability vector's sum may be from 1 (round-off of computed matrices).
SUM_TOLERANCE = 1e-9


def check_model(n_classes: int, interesting: np.ndarray, confusion: np.ndarray,
                prior: np.ndarray) -> None:
    """Refuse a categorical map model that is not one, naming the value: ``K >= 2``
    classes, interesting class indices in ``0..K-1``, a ``(K, K)`` confusion matrix whose rows
    are distributions (row ``i``: the labels a cell of true class ``i`` reads) and a ``(K,)``
    prior that is one. A wrong one would otherwise give posteriors that are not
    distributions, silently."""
    if n_classes < 2:
        raise IppbenchError(f"a categorical map needs n_classes >= 2, got {n_classes}")
    if interesting.ndim != 1 or np.any(interesting < 0) or np.any(interesting >= n_classes):
        raise IppbenchError(f"interesting classes must be indices in 0..{n_classes - 1}, "
                            f"got {interesting.tolist()}")
    for name, value, shape, rows in (("confusion matrix", confusion, (n_classes, n_classes),
                                      "every row"), ("prior", prior, (n_classes,), "it")):
        if value.shape != shape:
            raise IppbenchError(f"the {name} must have shape {shape} for {n_classes} "
                                f"classes, got {value.shape}")
        sums = value.sum(axis=-1)
        if (not np.all(np.isfinite(value)) or np.any(value < 0)
                or np.any(np.abs(sums - 1.0) > SUM_TOLERANCE)):
            raise IppbenchError(f"the {name} must be probabilities ({rows} non-negative, "
                                f"summing to 1), got {np.round(value, 6).tolist()}")


class CategoricalBelief(CategoricalBase):
    """The live categorical map.

    Args:
        n_cells: Number of map cells ``n``.
        n_classes: ``K``.
        interesting: Indices of the interesting classes ``F_I``.
        confusion: Sensor confusion matrix ``C`` the map assumes, shape ``(K, K)``.
        prior: Prior class distribution, shape ``(K,)``; uniform if ``None``.
    """

    def __init__(self, n_cells: int, n_classes: int, interesting: np.ndarray,
                 confusion: np.ndarray, prior: np.ndarray | None = None) -> None:
        self.n = int(n_cells)
        self.n_classes = int(n_classes)
        self.interesting = np.asarray(interesting, dtype=np.int64)
        self.confusion = np.asarray(confusion, float)
        prior = np.full(n_classes, 1.0 / n_classes) if prior is None else np.asarray(prior)
        check_model(self.n_classes, self.interesting, self.confusion, prior)
        self._logp = np.tile(np.log(prior), (self.n, 1))
        self._probs: np.ndarray | None = None
        self._cache: dict[str | tuple[str, str], np.ndarray] = {}
        #: Incremented by every update; views made before an update refuse to be used.
        self.version = 0

    def _root(self) -> CategoricalBelief:
        return self

    def _base_and_counts(self) -> tuple[CategoricalBelief, np.ndarray | None]:
        return self, np.zeros(self.n, dtype=np.int64)

    @property
    def probs(self) -> np.ndarray:
        if self._probs is None:
            self._probs = np.exp(self._logp)
            self._probs.flags.writeable = False
        return self._probs

    def uncertainty(self, measure: str = "entropy") -> np.ndarray:
        if measure not in self._cache:  # cleared by update()
            h = uncertainty_of(self.probs, measure)
            h.flags.writeable = False
            self._cache[measure] = h
        return self._cache[measure]

    def expected_uncertainty_at(self, measure: str, counts: np.ndarray,
                                cells: np.ndarray) -> np.ndarray:
        """Expected uncertainty of cell ``cells[i]`` after ``counts[i]`` more observations
        (count 0: the current :meth:`uncertainty`), for broadcastable int arrays; the
        result has their broadcast shape.

        Look-ahead states read their uncertainty here, so a planner that scores thousands
        of overlapping paths against one belief computes each (count, cell) expectation
        once per belief version, not once per path: the values are memoised in a
        ``(max count + 1, n)`` table (NaN where not yet needed), cleared by :meth:`update`.
        """
        key = ("expected", measure)
        table = self._cache.get(key)
        rows = int(np.max(counts, initial=0)) + 1
        if table is None or len(table) < rows:
            grown = np.full((max(rows, 4), self.n), np.nan)
            if table is None:
                grown[0] = self.uncertainty(measure)
            else:
                grown[:len(table)] = table
            self._cache[key] = table = grown
        values = table[counts, cells]
        missing = np.isnan(values)
        if missing.any():
            counts_b, cells_b = np.broadcast_arrays(counts, cells)
            want_counts, want_cells = counts_b[missing], cells_b[missing]
            for c in np.unique(want_counts):
                sel = np.unique(want_cells[want_counts == c])
                table[c, sel] = expected_uncertainty(self.probs[sel], int(c), self.confusion,
                                                     measure)
            values = table[counts, cells]
        return values

    def interest_probability(self) -> np.ndarray:
        if "p_interest" not in self._cache:
            p = super().interest_probability()
            p.flags.writeable = False
            self._cache["p_interest"] = p
        return self._cache["p_interest"]

    @property
    def log_probs(self) -> np.ndarray:
        v = self._logp.view()
        v.flags.writeable = False
        return v

    def update(self, measurement: Measurement) -> None:
        """Bayes update with observed labels ``measurement.values`` at ``sites.cells``."""
        cells = measurement.sites.cells
        labels = np.asarray(measurement.values, dtype=np.int64)
        loglik = np.log(np.clip(self.confusion[:, labels].T, P_FLOOR, 1.0))  # (m, K)
        logp = self._logp.copy()
        np.add.at(logp, cells, loglik)  # a cell seen twice in one batch gets both updates
        touched = np.unique(cells)
        logp[touched] -= logsumexp(logp[touched], axis=1, keepdims=True)
        self._logp = logp
        self._probs = None
        self._cache = {}
        self.version += 1


class CategoricalView(ViewOfBelief, CategoricalBase):
    """A look-ahead over a :class:`CategoricalBelief` (expected or sampled, see module).

    A view links to its parent (belief or view) and the cells its step touched, so its
    uncertainty is the parent's with only those cells recomputed.
    """

    def __init__(self, base: CategoricalBelief, parent: CategoricalBase, cells: np.ndarray,
                 probs: np.ndarray | None, counts: np.ndarray | None) -> None:
        self.base = base
        self.parent = parent
        self.cells = cells
        self.n_classes = base.n_classes
        self.interesting = base.interesting
        self.confusion = base.confusion
        self._probs = probs
        self.counts = counts
        self.base_version = base.version
        self._cache: dict[str, np.ndarray] = {}

    def _base_and_counts(self) -> tuple[CategoricalBelief, np.ndarray | None]:
        self._check()
        return self.base, self.counts

    @property
    def probs(self) -> np.ndarray:
        self._check()
        return self.base.probs if self._probs is None else self._probs

    def interest_probability(self) -> np.ndarray:
        self._check()
        if self._probs is None:  # expected view: E[posterior] is the current belief
            return self.base.interest_probability()
        return super().interest_probability()

    def uncertainty(self, measure: str = "entropy") -> np.ndarray:
        self._check()
        if measure not in self._cache:
            h = np.array(self.parent.uncertainty(measure), copy=True)
            c = self.cells
            if self._probs is not None:
                h[c] = uncertainty_of(self._probs[c], measure)
            else:
                h[c] = self.base.expected_uncertainty_at(measure, self.counts[c], c)
            h.flags.writeable = False
            self._cache[measure] = h
        return self._cache[measure]


class ExpectedCategoricalArrays(BeliefArrays):
    """Expected-observation look-ahead states of a categorical map along paths.

    The class probabilities and ``p_I`` stay the belief's (the expectation of the
    posterior is the prior); the uncertainty of a cell observed ``c`` times is the exact
    expectation :func:`~ippbench.maps.categorical.expected_uncertainty`, as in an expected
    :class:`~ippbench.maps.categorical.CategoricalView`.

    Args:
        base: The live :class:`~ippbench.maps.categorical.CategoricalBelief`.
        counts: Simulated observations per cell, shape ``(..., n)``, int.
    """

    def __init__(self, base, counts: np.ndarray) -> None:
        super().__init__("discrete", probs=base.probs, interesting=base.interesting)
        self.base = base
        self.counts = counts
        self._p_i = base.interest_probability()
        self._unc: dict[str, np.ndarray] = {}
        self._parent: ExpectedCategoricalArrays | None = None
        self._j: slice | int = slice(None)

    def uncertainty(self, measure: str | None = None) -> np.ndarray:
        measure = measure or "entropy"
        parent = self._parent
        if parent is not None and measure in parent._unc:  # a slice of a computed batch
            return parent._unc[measure][:, self._j]
        if measure not in self._unc:
            # each (count, cell) expectation is computed once per belief version
            # (CategoricalBelief.expected_uncertainty_at), as the paths of a batch overlap
            # heavily; a slice whose batch is not computed looks up its own states only (a
            # search scoring one step asks for the states after it, not before it), the
            # same table entries as the batch's
            self._unc[measure] = self.base.expected_uncertainty_at(
                measure, self.counts, np.arange(self.base.n))
        return self._unc[measure]

    def step(self, j: slice | int) -> ExpectedCategoricalArrays:
        out = ExpectedCategoricalArrays(self.base, self.counts[:, j])
        out._parent, out._j = self, j
        return out
