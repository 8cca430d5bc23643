"""Synthetic ground-truth fields on the ``G×G`` map grid.

* :func:`gp_field` (continuous default): a sample of the map's own prior,
  ``g ~ GP(0, Matérn-3/2(l))`` on the cell centres (unit variance), mapped into ``[0, 1]``
  by the standard normal CDF, ``F = Φ(g)``. Each ``F(x)`` is then uniform on ``[0, 1]``:
  mean 1/2 and variance 1/12 exactly, and the correlation of ``F`` is
  ``(6/π) arcsin(ρ/2)`` for a Matérn correlation ``ρ`` of ``g`` — within 0.02 of ``ρ``
  everywhere. A Kalman-filter map with prior mean 0.5, ``σ_f² = 1/12`` and lengthscale
  ``l`` therefore has the field's first two moments right (its posterior variance is the
  mean squared error of its estimate), which is what "the prior describes the fields" means
  for a linear-Gaussian map of a field bounded in ``[0, 1]``.
* :func:`gaussian_random_field`: spectral synthesis with power spectrum ``P(k) = k^(−α)``
  (DC removed), min–max normalised to ``[0, 1]``. Larger ``α`` means longer spatial
  correlation; missions draw ``α`` per mission so correlation varies (paper Fig. 3).
* :func:`continuous_field`: a GRF with a random exponent.
* :func:`discrete_field`: a GRF cut at random quantiles into ``K`` classes, so the
  classes' spatial extents vary from mission to mission; class ids are shuffled so that no
  class is always the "high" one.
"""

from __future__ import annotations

import contextlib
import hashlib
from collections import OrderedDict
from collections.abc import Iterator
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.special import ndtr


@lru_cache(maxsize=8)
def _matern32_factor(size: int, lengthscale: float) -> np.ndarray:
    """Lower Cholesky factor of the unit-variance Matérn-3/2 correlation of the cell
    centres (normalised coordinates), shape ``(size², size²)``; read-only, cached."""
    from ippbench.maps.gaussian import matern32

    c = (np.arange(size) + 0.5) / size
    xx, yy = np.meshgrid(c, c)
    pts = np.stack([xx.ravel(), yy.ravel()], axis=1)
    k = matern32(pts, pts, lengthscale, 1.0)
    k[np.diag_indices_from(k)] += 1e-8  # numerical jitter; 1e-8 of the unit variance
    factor = np.linalg.cholesky(k)
    factor.flags.writeable = False
    return factor


#: Most bytes of fields :func:`gp_field` keeps for later missions (8 KiB a field at G = 32,
#: 128 KiB at G = 128), per process.
FIELDS_KEPT_BYTES = 64 * 2**20


class _KeptFields:
    """The last fields made, keyed by their inputs, at most :data:`FIELDS_KEPT_BYTES`
    bytes of them (the oldest forgotten first)."""

    def __init__(self) -> None:
        self.fields: OrderedDict[tuple[int, float, bytes], np.ndarray] = OrderedDict()
        self.nbytes = 0

    def get(self, key: tuple[int, float, bytes]) -> np.ndarray | None:
        field = self.fields.get(key)
        if field is not None:
            self.fields.move_to_end(key)
        return field

    def put(self, key: tuple[int, float, bytes], field: np.ndarray) -> None:
        self.fields[key] = field
        self.nbytes += field.nbytes
        while self.nbytes > FIELDS_KEPT_BYTES and self.fields:
            self.nbytes -= self.fields.popitem(last=False)[1].nbytes

    def clear(self) -> None:
        self.fields.clear()
        self.nbytes = 0


_KEPT = _KeptFields()

#: The folder of fields shared between processes (:func:`shared_fields`); ``None``: none.
_SHARED: Path | None = None
#: Whether fields are also written to :data:`_SHARED` (``False``: only read from it).
_WRITE = False
#: Bytes of the digest that ends a shared field's file.
_DIGEST_BYTES = 16


@lru_cache(maxsize=1)
def _making_of_fields() -> bytes:
    """What decides a field's bits beside its inputs: the source of this module and of
    ``matern32`` (``ippbench.maps.gaussian``), numpy's and scipy's versions and the BLAS
    (library, version, CPU kernel) that factors and multiplies. A shared field is used only
    where all of them are the same, so it is the field this process would make."""
    import scipy
    from threadpoolctl import threadpool_info

    from ippbench.digest import sha256_file
    from ippbench.maps import gaussian

    blas = sorted((i.get("internal_api"), i.get("version"), i.get("architecture"))
                  for i in threadpool_info() if i.get("user_api") == "blas")
    facts = [sha256_file(Path(__file__)), sha256_file(Path(gaussian.__file__)),
             np.__version__, scipy.__version__, repr(blas)]
    return "\n".join(map(str, facts)).encode()


def _shared_file(key: tuple[int, float, bytes]) -> Path:
    name = hashlib.blake2b(repr(key).encode() + _making_of_fields(), digest_size=20)
    return _SHARED / f"gp-{key[0]}-{name.hexdigest()}.f8"


def _read_shared(key: tuple[int, float, bytes]) -> np.ndarray | None:
    """The shared field of ``key``, or ``None`` (none shared, or a file that is not whole:
    its size or its digest is wrong, so it is made again)."""
    try:
        data = _shared_file(key).read_bytes()
    except OSError:
        return None
    body, digest = data[:-_DIGEST_BYTES], data[-_DIGEST_BYTES:]
    size = key[0]
    if len(body) != 8 * size * size or \
            hashlib.blake2b(body, digest_size=_DIGEST_BYTES).digest() != digest:
        return None
    return np.frombuffer(body, dtype="<f8").reshape(size, size).copy()


def _write_shared(key: tuple[int, float, bytes], field: np.ndarray) -> None:
    """Share ``field`` (its float64 bytes, then their digest), atomically: a reader finds
    the whole file or none. Sharing is a saving only, so a folder that cannot be written
    is left alone."""
    from ippbench.atomic import atomic_write_bytes

    body = np.ascontiguousarray(field, dtype="<f8").tobytes()
    try:
        _SHARED.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(_shared_file(key),
                           body + hashlib.blake2b(body, digest_size=_DIGEST_BYTES).digest())
    except OSError:
        pass


@contextlib.contextmanager
def shared_fields(folder: Path | None, write: bool = True) -> Iterator[None]:
    """Within this context, :func:`gp_field` also shares its fields through ``folder``
    (``None``: not at all), so the processes of a sweep make each field once; with
    ``write=False`` it only reads them (a run being validated, which may still be refused,
    writes nothing).

    Why: the 13 jobs of the paper's tables that fly one Varying continuous mission each
    need its terrain, a product with its own ``n×n`` Cholesky factor (about 65 ms at
    ``G = 32``); a worker keeps the fields it made (:data:`_KEPT`), but the jobs of one
    mission run in several processes. A shared field is the same values bit for bit: its
    file name holds the field's inputs and everything else that decides its bits
    (:func:`_making_of_fields`), and its contents end with their digest.
    """
    global _SHARED, _WRITE
    before = _SHARED, _WRITE
    _SHARED = None if folder is None else Path(folder)
    _WRITE = bool(write) and _SHARED is not None
    try:
        yield
    finally:
        _SHARED, _WRITE = before


def gp_field(size: int, lengthscale: float, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """``F = Φ(g)`` with ``g`` a unit-variance Matérn-3/2 GP sample of lengthscale
    ``lengthscale`` (normalised units) on the ``size×size`` cell centres.

    The last fields made are kept (at most :data:`FIELDS_KEPT_BYTES`), keyed by the size, the
    lengthscale and a digest of the standard normal draw, and a repeat is handed a copy of
    the kept field: the same values bit for bit, without the factor. Every planner of a
    comparison flies the same missions, and a mission of a Varying protocol draws its own
    ``l_GP``, so each of its terrains needs its own ``n×n`` Cholesky factor (60-90 ms at
    G = 32); a sweep's worker process runs several jobs and so meets the same terrains
    again. The draw is taken either way, so the generator's stream is the same. Within
    :func:`shared_fields`, fields are also shared between processes through a folder.

    Returns:
        The field, shape ``(size, size)``, values in ``(0, 1)``, and its description.
    """
    size, ell = int(size), round(float(lengthscale), 12)
    z = rng.standard_normal(size * size)
    key = (size, ell, hashlib.blake2b(z.tobytes(), digest_size=16).digest())
    field, read = _KEPT.get(key), False
    if field is None and _SHARED is not None:
        field = _read_shared(key)
        read = field is not None
        if read:
            _KEPT.put(key, field)
    if field is None:
        field = ndtr(_matern32_factor(size, ell) @ z).reshape(size, size)
        _KEPT.put(key, field)
    # also a kept field made before writing was allowed (a run's validation builds its
    # first mission) is shared once its run is under way; one just read is there already
    if _WRITE and not read and not _shared_file(key).exists():
        _write_shared(key, field)
    return field.copy(), f"gp(matern32, l={lengthscale:.3f})"


def gaussian_random_field(size: int, alpha: float, rng: np.random.Generator) -> np.ndarray:
    """A ``(size, size)`` GRF with spectrum ``k^(−α)``, min–max normalised to ``[0, 1]``."""
    kx = np.fft.fftfreq(size) * size
    k = np.hypot(kx[:, None], kx[None, :])
    amp = np.zeros_like(k)
    amp[k > 0] = k[k > 0] ** (-alpha / 2.0)
    noise = np.fft.fft2(rng.standard_normal((size, size)))
    field = np.real(np.fft.ifft2(noise * amp))
    lo, hi = field.min(), field.max()
    return (field - lo) / (hi - lo)


def continuous_field(size: int, rng: np.random.Generator, alpha_range: tuple[float, float]
                     ) -> tuple[np.ndarray, str]:
    """A continuous field in ``[0, 1]`` and a description of how it was made."""
    alpha = float(rng.uniform(*alpha_range))
    return gaussian_random_field(size, alpha, rng), f"grf(alpha={alpha:.3f})"


def discrete_field(size: int, n_classes: int, rng: np.random.Generator,
                   alpha_range: tuple[float, float], min_fraction: float = 0.1
                   ) -> tuple[np.ndarray, str]:
    """A ``(size, size)`` int field of class ids ``0..K-1`` and its description.

    Class fractions are drawn from a Dirichlet(2, …, 2) and floored at ``min_fraction``
    (then renormalised), so every class is present with a varying extent.
    """
    alpha = float(rng.uniform(*alpha_range))
    base = gaussian_random_field(size, alpha, rng)
    frac = rng.dirichlet(np.full(n_classes, 2.0))
    frac = np.maximum(frac, min_fraction)
    frac /= frac.sum()
    cuts = np.quantile(base, np.cumsum(frac)[:-1])
    bands = np.searchsorted(cuts, base, side="right")  # 0..K-1 from low to high values
    perm = rng.permutation(n_classes)
    desc = f"grf_classes(alpha={alpha:.3f}, fractions={np.round(frac[np.argsort(perm)], 3)})"
    return perm[bands], desc
