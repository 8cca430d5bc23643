"""Load, validate and normalise real rasters; cut each mission's terrain out of them.

Supported files: ``.npy``, ``.npz`` (``npz_key`` names the array when there are several),
``.png`` (via Pillow), ``.tif``/``.tiff`` (via tifffile; compressed GeoTIFFs through
imagecodecs); a path ``data:NAME`` names a catalogued raster (:mod:`ippbench.datasets`),
``mpl-data:PATH`` a file of matplotlib's sample data. Every problem is an
:class:`~ippbench.errors.IppbenchError` naming the file and what is wrong:
unsupported suffix, missing file, wrong shape, multi-band data without ``band``, only
no-data/NaN values, a constant continuous raster, a class map run as a continuous field,
non-integer or unmapped class values, a raster smaller than the mission window.

A raster is a population of missions (DESIGN.md §10), in two steps:

1. :func:`load_raster` (once per file): no-data pixels (NaN, ±inf or ``nodata``) become a
   validity mask; they are never filled-and-scored. Continuous rasters are min–max
   normalised to ``[0, 1]`` over the valid pixels of the *whole* raster, so a threshold
   ``f_th`` means the same value in every window; discrete rasters are mapped to class ids
   ``0..K-1`` (``class_map``: raw value -> class). Invalid pixels then hold the nearest
   valid pixel's value: a sensor flying over them reads a plausible continuation of the
   terrain (a constant such as 0 would drag the map of the valid cells around them), but no
   metric ever scores them.
2. :func:`cut_terrain` (once per mission): with ``cell_size_m`` (ground metres per pixel)
   a window of ``side_m`` metres — ``round(side_m / cell_size_m)`` pixels, at least 2 — is
   cut at a uniformly random position; without it the whole (square) raster is the terrain.
   The window is resampled to the ``G×G`` map grid and, with ``augment``, rotated by a
   random multiple of 90° and/or mirrored.

Resampling (pixel edges aligned: map cell ``k`` of an axis of ``n`` pixels has its centre
at pixel coordinate ``c_k = (k + ½)·n/G − ½``, the convention of ``scipy.ndimage.zoom``
with ``grid_mode=True``, clamped to the window):

- continuous: bilinear interpolation between the pixels around ``c_k``. A map cell is
  **valid iff every pixel it is interpolated from (with a non-zero weight) is valid**, so
  no scored value ever mixes in a no-data pixel.
- discrete: nearest neighbour, the pixel containing the cell centre,
  ``floor((k + ½)·n/G)``. A map cell is valid iff that source pixel is valid.

Somewhat over 400 lines on purpose: loading, resampling, windows and the run-level checks
share one definition of which pixels are valid and how a window maps onto the grid, and a
change to it has to change all four together.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy import ndimage

from ippbench import datasets
from ippbench.digest import cached_sha256_file
from ippbench.errors import IppbenchError, check_positive

SUFFIXES = (".npy", ".npz", ".png", ".tif", ".tiff")

#: Path prefix for rasters shipped inside matplotlib's ``mpl-data`` folder.
MPL_DATA = "mpl-data:"
#: Path prefix for a catalogued raster, ``data:NAME`` (:mod:`ippbench.datasets`).
DATA = datasets.DATA_SCHEME

#: A continuous raster whose valid values are all integers with at most this many distinct
#: values looks like a class map (land cover ids, a label image) and is refused.
CLASS_LIKE_MAX_VALUES = 32

#: Window draws per mission before giving up, and the share of valid map cells a drawn
#: window needs (windows mostly outside the surveyed area would be near-empty missions).
MAX_WINDOW_DRAWS = 100
MIN_VALID_FRACTION = 0.5


def resolve_path(path: str | Path) -> Path:
    """Resolve ``mpl-data:<relative path>`` inside matplotlib's data folder and
    ``data:NAME`` to the verified cached file of a catalogued raster
    (:func:`ippbench.datasets.dataset_path`: an error naming ``ippbench data fetch NAME``
    when it is not cached); expand ``~``."""
    text = str(path)
    if text.startswith(DATA):
        return datasets.dataset_path(text[len(DATA):])
    if text.startswith(MPL_DATA):
        import matplotlib

        return Path(matplotlib.get_data_path()) / text[len(MPL_DATA):]
    return Path(text).expanduser()


def terrain_sha256(terrain: dict | None) -> str:
    """SHA-256 of the raster file the terrain config ``terrain`` (``source``, ``path``, as
    plain data) reads: part of the run's and the missions' identity, so a raster replaced
    at the same path is other missions. ``""`` for a synthetic terrain, and for a raster
    that cannot be found or read (the run's validation then reports it).

    A ``data:NAME`` raster is verified against the catalogue's checksum on the way
    (:func:`ippbench.datasets.dataset_path`). Cached per file version (path, modification
    time, size), as missions resolve the raster again and again.
    """
    if not terrain or terrain.get("source") != "raster" or not terrain.get("path"):
        return ""
    try:
        return cached_sha256_file(resolve_path(terrain["path"]))
    except (IppbenchError, OSError):
        return ""


def read_array(path: str | Path, npz_key: str | None = None) -> np.ndarray:
    """Read the raw array of a raster file (no validation of values)."""
    p = resolve_path(path)
    if p.suffix.lower() not in SUFFIXES:
        raise IppbenchError(f"raster {str(p)!r}: unsupported file type {p.suffix!r}; "
                            f"allowed: {', '.join(SUFFIXES)}")
    if not p.is_file():
        raise IppbenchError(f"raster {str(p)!r} does not exist or is not a file")
    suffix = p.suffix.lower()
    try:
        if suffix == ".npy":
            return np.load(p, allow_pickle=False)
        if suffix == ".npz":
            with np.load(p, allow_pickle=False) as z:
                keys = list(z.keys())
                if npz_key is None:
                    if len(keys) != 1:
                        raise IppbenchError(f"raster {str(p)!r} holds arrays {keys}; set "
                                            "mission.terrain.npz_key to one of them")
                    npz_key = keys[0]
                if npz_key not in keys:
                    raise IppbenchError(f"raster {str(p)!r} has no array {npz_key!r}; "
                                        f"it holds {keys}")
                return z[npz_key]
        if suffix == ".png":
            from PIL import Image

            with Image.open(p) as im:
                return np.asarray(im)
        import tifffile

        return tifffile.imread(p)
    except IppbenchError:
        raise
    except Exception as exc:  # corrupt or truncated files
        raise IppbenchError(f"raster {str(p)!r} cannot be read: {exc}") from None


def _select_band(a: np.ndarray, band: int | None, name: str) -> np.ndarray:
    if a.ndim == 2:
        if band not in (None, 0):
            raise IppbenchError(f"raster {name!r} has a single band; band={band} is invalid")
        return a
    if a.ndim == 3:
        # bands last (H, W, C) as images, or first (C, H, W) as multi-band GeoTIFFs
        axis = 2 if a.shape[2] <= 16 and a.shape[2] < a.shape[0] else 0
        n = a.shape[axis]
        if band is None:
            raise IppbenchError(f"raster {name!r} has shape {a.shape} ({n} bands); set "
                                f"mission.terrain.band to one of 0..{n - 1}")
        if not 0 <= band < n:
            raise IppbenchError(f"raster {name!r}: band {band} out of range 0..{n - 1}")
        return np.take(a, band, axis=axis)
    raise IppbenchError(f"raster {name!r} must be a 2-D array (or 3-D with bands), got shape "
                        f"{a.shape}")


def _fill_invalid(a: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """``a`` with every invalid pixel replaced by the nearest valid pixel's value."""
    if valid.all():
        return a
    idx = ndimage.distance_transform_edt(~valid, return_distances=False, return_indices=True)
    return a[tuple(idx)]


@dataclass(frozen=True)
class Raster:
    """A validated raster at its own resolution.

    Attributes:
        values: ``(H, W)``: continuous values in ``[0, 1]`` (min–max over the valid pixels)
            or class ids ``0..K-1`` (int64); invalid pixels hold the nearest valid value.
        valid: ``(H, W)`` bool, False at no-data pixels.
        feature: ``"continuous"`` or ``"discrete"``.
        name: The file (for messages).
    """

    values: np.ndarray
    valid: np.ndarray
    feature: str
    name: str

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape


def load_raster(raw: np.ndarray, *, feature: str, name: str = "raster",
                band: int | None = None, nodata: float | None = None,
                class_map: dict | None = None, n_classes: int = 3,
                quantised: bool = False) -> Raster:
    """Validate and convert a raw raster (see the module docstring).

    Args:
        raw: The raw array as read from disk.
        feature: ``"continuous"`` (values -> ``[0, 1]``) or ``"discrete"`` (class ids).
        name: Name used in error messages (the file path).
        band: Band to use from a multi-band raster.
        nodata: Raw value meaning "no data" (besides NaN).
        class_map: Discrete only: raw value -> class id in ``0..K-1``.
        n_classes: ``K``.
        quantised: Continuous only: accept integer values with at most
            :data:`CLASS_LIKE_MAX_VALUES` distinct levels (otherwise refused as a class map).
    """
    if feature not in ("continuous", "discrete"):
        raise IppbenchError(f"mission.feature must be 'continuous' or 'discrete', "
                            f"got {feature!r}")
    a = _select_band(np.asarray(raw), band, name)
    if min(a.shape) < 2:
        raise IppbenchError(f"raster {name!r} must be at least 2x2 cells, got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.number) and a.dtype != bool:
        raise IppbenchError(f"raster {name!r} must hold numbers, got dtype {a.dtype}")
    if np.issubdtype(a.dtype, np.complexfloating):  # float() would drop the imaginary part
        raise IppbenchError(f"raster {name!r} holds complex numbers (dtype {a.dtype}); a "
                            "terrain needs real values: save its real part or magnitude")
    a = a.astype(float)
    valid = np.isfinite(a)
    if nodata is not None:
        valid &= a != float(nodata)
    if not valid.any():
        raise IppbenchError(f"raster {name!r} has no valid cells (all NaN or no-data)")
    v = a[valid]
    integer = bool(np.allclose(v, np.round(v), rtol=0.0, atol=1e-6))
    if feature == "continuous":
        lo, hi = float(v.min()), float(v.max())
        if hi - lo <= 0:
            raise IppbenchError(f"raster {name!r} is constant ({lo}); a continuous field "
                                "needs varying values to normalise to [0, 1]")
        levels = np.unique(v)
        if integer and len(levels) <= CLASS_LIKE_MAX_VALUES and not quantised:
            raise IppbenchError(
                f"raster {name!r} looks like a class map ({len(levels)} distinct integer "
                f"values {levels[:10].astype(int).tolist()}{'…' if len(levels) > 10 else ''})"
                "; run it as mission=discrete with mission.terrain.class_map (raw value -> "
                "class id), or set mission.terrain.quantised=true if it really is a "
                "continuous quantity stored in few integer levels")
        out = np.where(valid, (a - lo) / (hi - lo), 0.0)
    else:
        if not integer:
            raise IppbenchError(f"raster {name!r} holds non-integer values; a discrete raster "
                                "needs integer class values")
        ids = np.round(v).astype(np.int64)
        if class_map:
            mapping = {int(float(k)): int(c) for k, c in class_map.items()}
            bad_ids = sorted(c for c in set(mapping.values()) if not 0 <= c < n_classes)
            if bad_ids:
                raise IppbenchError(f"class_map maps to class ids {bad_ids}; allowed: "
                                    f"0..{n_classes - 1}")
            unmapped = sorted(set(np.unique(ids).tolist()) - set(mapping))
            if unmapped:
                raise IppbenchError(f"raster {name!r} has values {unmapped[:10]} missing from "
                                    f"mission.terrain.class_map (maps {sorted(mapping)})")
            keys = np.array(sorted(mapping))
            ids = np.array([mapping[k] for k in keys])[np.searchsorted(keys, ids)]
        else:
            vals = np.unique(ids)
            if vals.min() < 0 or vals.max() >= n_classes:
                raise IppbenchError(f"raster {name!r} has class values {vals[:10].tolist()}; "
                                    f"without a class_map they must lie in 0..{n_classes - 1}")
        out = np.zeros(a.shape, np.int64)
        out[valid] = ids
    out = _fill_invalid(out, valid)
    out.flags.writeable = False
    valid.flags.writeable = False
    return Raster(out, valid, feature, name)


@lru_cache(maxsize=16)
def load_raster_file(path: str, mtime: float, feature: str, npz_key: str | None,
                     band: int | None, nodata: float | None, class_map: tuple | None,
                     n_classes: int, quantised: bool) -> Raster:
    """:func:`read_array` + :func:`load_raster`, cached per file version (``mtime``)."""
    del mtime  # part of the cache key only
    return load_raster(read_array(path, npz_key), feature=feature, name=path, band=band,
                       nodata=nodata, class_map=dict(class_map) if class_map else None,
                       n_classes=n_classes, quantised=quantised)


# --- resampling ---------------------------------------------------------------------------
def _bilinear_axis(n: int, g: int) -> tuple[np.ndarray, np.ndarray]:
    """Lower source pixel ``i0`` and weight ``f`` of pixel ``i0 + 1`` for each of ``g``
    cells on an axis of ``n >= 2`` pixels, exactly (``f`` is a multiple of ``1/(2g)``)."""
    num = (2 * np.arange(g) + 1) * n - g  # 2g · c_k, an integer
    i0 = np.clip(num // (2 * g), 0, n - 1)
    f = np.where(num < 0, 0.0, (num - 2 * g * i0) / (2 * g))
    top = i0 >= n - 1  # at (or clamped to) the last pixel: all weight on it
    return np.where(top, n - 2, i0), np.where(top, 1.0, f)


def _bilinear_matrix(n: int, g: int) -> np.ndarray:
    i0, f = _bilinear_axis(n, g)
    w = np.zeros((g, n))
    rows = np.arange(g)
    np.add.at(w, (rows, i0), 1.0 - f)
    np.add.at(w, (rows, i0 + 1), f)
    return w


def _nearest_axis(n: int, g: int) -> np.ndarray:
    """Source pixel ``floor((k + ½)·n/g)`` of each of ``g`` cells on an axis of ``n``."""
    return (2 * np.arange(g) + 1) * n // (2 * g)


def resample(values: np.ndarray, valid: np.ndarray, grid_size: int,
             feature: str) -> tuple[np.ndarray, np.ndarray]:
    """Resample a window ``(n0, n1)`` to the ``(G, G)`` map grid with its validity mask.

    Bilinear (continuous) or nearest neighbour (discrete); the validity rule is in the
    module docstring. Returns ``(field, valid)``, float or int64 and bool, shape ``(G, G)``.
    """
    g = int(grid_size)
    n0, n1 = values.shape
    if feature == "continuous":
        r, c = _bilinear_matrix(n0, g), _bilinear_matrix(n1, g)
        field = np.clip(r @ np.asarray(values, float) @ c.T, 0.0, 1.0)
        bad = (r > 0).astype(float) @ (~valid).astype(float) @ (c > 0).astype(float).T
        return field, bad == 0
    ix = np.ix_(_nearest_axis(n0, g), _nearest_axis(n1, g))
    return np.asarray(values)[ix].astype(np.int64), np.asarray(valid)[ix]


# --- mission windows ----------------------------------------------------------------------
def window_pixels(raster: Raster, side_m: float, cell_size_m: float | None) -> int:
    """Side of a mission's window in pixels; checks that it fits the raster.

    Without ``cell_size_m`` the whole raster is the terrain, which must then be square.
    """
    h, w = raster.shape
    if cell_size_m is None:
        if h != w:
            raise IppbenchError(
                f"raster {raster.name!r} is {h}x{w} pixels (not square) and "
                "mission.terrain.cell_size_m is not set: set mission.terrain.cell_size_m "
                "(ground metres per pixel) so each mission cuts a mission.side_m window at a "
                "random position (a whole raster is a terrain only when square)")
        return h
    cs = check_positive("mission.terrain.cell_size_m", cell_size_m)
    side = check_positive("mission.side_m", side_m)
    n = max(2, int(np.floor(side / cs + 0.5)))
    if h < n or w < n:
        raise IppbenchError(
            f"raster {raster.name!r} is {h}x{w} pixels = {h * cs:g} m x {w * cs:g} m at "
            f"mission.terrain.cell_size_m={cs:g}, smaller than the mission window of "
            f"mission.side_m={side:g} m ({n}x{n} pixels): lower mission.side_m to at most "
            f"{min(h, w) * cs:g} m, or raise mission.terrain.cell_size_m to at least "
            f"{side / min(h, w):g} (each pixel then stands for more ground), or use a larger "
            "raster")
    return n


def check_no_upsampling(raster: Raster, n: int, grid_size: int, cell_size_m: float | None,
                        upsample: bool) -> None:
    """Refuse a window of ``n`` pixels a side mapped onto ``grid_size > n`` cells a side
    unless the user asked for it (``mission.terrain.upsample=true``).

    Each map cell should average at least one real pixel: below that the ground truth's
    detail at the map's resolution is interpolation, not data, and a planner is scored on
    how well it maps that invention.
    """
    if n >= grid_size or upsample:
        return
    where = (f"a {n}x{n}-pixel window (mission.side_m at mission.terrain.cell_size_m="
             f"{cell_size_m:g})" if cell_size_m is not None else f"the whole {n}x{n} raster")
    raise IppbenchError(
        f"raster {raster.name!r}: {where} has fewer pixels than the "
        f"{grid_size}x{grid_size} map grid has cells ({n / grid_size:.2f} pixels per cell a "
        f"side): it would be upsampled by interpolation. Lower mission.grid_size to at most "
        f"{n}, raise mission.side_m, or set mission.terrain.upsample=true to interpolate "
        "on purpose")


def cut_terrain(raster: Raster, grid_size: int, rng: np.random.Generator | None = None, *,
                side_m: float | None = None, cell_size_m: float | None = None,
                augment: bool = False, upsample: bool = False
                ) -> tuple[np.ndarray, np.ndarray, str]:
    """One mission's terrain: ``(field (G, G), valid (G, G), description)``.

    A window of fewer raster pixels a side than ``grid_size`` map cells would be
    interpolated up (detail the raster does not have, invented by bilinear interpolation):
    refused unless ``upsample`` (:func:`check_no_upsampling`).

    Each draw takes, in this order, a window row and column (uniform over every position
    where the window fits), a rotation ``k ~ U{0..3}`` and a mirror flag from ``rng``; the
    rotation and mirror are drawn even when ``augment`` is off, so switching augmentation
    on changes only the orientation, never the positions. With ``cell_size_m``, a window
    with fewer than :data:`MIN_VALID_FRACTION` valid map cells is redrawn, at most
    :data:`MAX_WINDOW_DRAWS` times (deterministic from ``rng``); without it (the whole
    raster) the terrain needs one valid map cell. With ``augment`` the resampled terrain is
    rotated by ``k·90°`` (``np.rot90``) and then mirrored left-right if the flag is set:
    the 8 orientations multiply the distinct terrains a small raster yields.
    """
    n = window_pixels(raster, side_m, cell_size_m)
    check_no_upsampling(raster, n, grid_size, cell_size_m, upsample)
    h, w = raster.shape
    whole = cell_size_m is None
    if rng is None:
        if not whole or augment:
            raise ValueError("cut_terrain needs rng for random windows or augmentation")
        rng = np.random.default_rng(0)  # draws nothing that matters: one position, no aug
    label = Path(raster.name).name
    need = MIN_VALID_FRACTION if not whole else 0.0
    for _ in range(1 if whole else MAX_WINDOW_DRAWS):
        r0, c0 = int(rng.integers(0, h - n + 1)), int(rng.integers(0, w - n + 1))
        k, mirror = int(rng.integers(4)), bool(rng.integers(2))
        sl = np.s_[r0:r0 + n, c0:c0 + n]
        field, ok = resample(raster.values[sl], raster.valid[sl], grid_size, raster.feature)
        if ok.any() and ok.mean() >= need:
            break
    else:
        if whole:
            raise IppbenchError(f"raster {raster.name!r}: no cell of the {grid_size}x"
                                f"{grid_size} map grid is valid (each one is interpolated "
                                "from a no-data pixel)")
        raise IppbenchError(
            f"raster {raster.name!r}: none of {MAX_WINDOW_DRAWS} random {n}x{n}-pixel windows "
            f"has {MIN_VALID_FRACTION:.0%} valid map cells (the raster has "
            f"{raster.valid.mean():.0%} valid pixels); crop the raster to its surveyed area "
            "or lower mission.side_m")
    desc = label if whole else f"{label}@r{r0}:{r0 + n},c{c0}:{c0 + n}"
    if augment:
        field, ok = np.rot90(field, k), np.rot90(ok, k)
        if mirror:
            field, ok = np.fliplr(field), np.fliplr(ok)
        desc += (f",rot{90 * k}" if k else "") + (",mirror" if mirror else "")
    return np.ascontiguousarray(field), np.ascontiguousarray(ok), f"raster({desc})"


def prepare_raster(raw: np.ndarray, *, feature: str, grid_size: int, name: str = "raster",
                   band: int | None = None, nodata: float | None = None,
                   class_map: dict | None = None, n_classes: int = 3,
                   quantised: bool = False, rng: np.random.Generator | None = None,
                   side_m: float | None = None, cell_size_m: float | None = None,
                   augment: bool = False, upsample: bool = False
                   ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`load_raster` then :func:`cut_terrain`: ``(field (G, G), valid (G, G))``."""
    raster = load_raster(raw, feature=feature, name=name, band=band, nodata=nodata,
                         class_map=class_map, n_classes=n_classes, quantised=quantised)
    field, valid, _ = cut_terrain(raster, grid_size, rng, side_m=side_m,
                                  cell_size_m=cell_size_m, augment=augment,
                                  upsample=upsample)
    return field, valid


# --- what a raster can show a mission (run-level checks) -----------------------------------
def _positions(raster: Raster, n: int) -> tuple[np.ndarray, np.ndarray]:
    h, w = raster.shape
    return np.arange(h - n + 1), np.arange(w - n + 1)


def reaches_threshold(raster: Raster, grid_size: int, window_px: int, f_th: float) -> bool:
    """Whether a valid map cell of some mission window has a value ``>= f_th``.

    Exact over every window position and orientation (a rotation or mirror permutes the
    cells of a window, it adds no values): each reachable map cell is a bilinear sample at
    raster coordinates ``(r0 + c_k, c0 + c_l)``, and only samples next to a valid pixel
    ``>= f_th`` can reach ``f_th``, so only those are evaluated.
    """
    vals, valid = raster.values, raster.valid
    cand = valid & (vals >= f_th - 1e-12)
    if not cand.any():
        return False
    axes = []
    for ax, offsets in enumerate(_positions(raster, window_px)):
        i0, f = _bilinear_axis(window_px, grid_size)
        num = np.rint(f * 2 * grid_size).astype(np.int64)
        idx = (offsets[:, None] + i0[None, :]).ravel()
        key = np.unique(idx * (2 * grid_size + 1) + np.tile(num, len(offsets)))
        idx, f = key // (2 * grid_size + 1), (key % (2 * grid_size + 1)) / (2 * grid_size)
        near = cand.any(axis=1 - ax)
        keep = ((f < 1) & near[idx]) | ((f > 0) & near[idx + 1])
        axes.append((idx[keep], f[keep]))
    (ri, rf), (ci, cf) = axes
    step = max(1, 1_000_000 // max(1, len(ci)))
    for s in range(0, len(ri), step):
        i, f = ri[s:s + step, None], rf[s:s + step, None]
        rows = (1 - f) * vals[i[:, 0]] + f * vals[i[:, 0] + 1]
        rbad = ((f < 1) & ~valid[i[:, 0]]) | ((f > 0) & ~valid[i[:, 0] + 1])
        v = (1 - cf) * rows[:, ci] + cf * rows[:, ci + 1]
        bad = ((cf < 1) & rbad[:, ci]) | ((cf > 0) & rbad[:, ci + 1])
        if (v[~bad] >= f_th - 1e-12).any():
            return True
    return False


def reachable_classes(raster: Raster, grid_size: int, window_px: int) -> list[int]:
    """Class ids of the valid map cells some mission window can show (sorted)."""
    rows, cols = (np.unique((o[:, None] + _nearest_axis(window_px, grid_size)[None, :]).ravel())
                  for o in _positions(raster, window_px))
    ix = np.ix_(rows, cols)
    return sorted(int(c) for c in np.unique(raster.values[ix][raster.valid[ix]]))
