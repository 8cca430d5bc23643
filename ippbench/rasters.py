"""Load, validate, normalise and resample real rasters as ground-truth fields.

Supported files: ``.npy``, ``.npz`` (``npz_key`` names the array when there are several),
``.png`` (via Pillow), ``.tif``/``.tiff`` (via tifffile). Every problem is an
:class:`~ippbench.errors.IppbenchError` naming the file and what is wrong:
unsupported suffix, missing file, wrong shape, multi-band data without ``band``, only
no-data/NaN values, a constant continuous raster, non-integer or unmapped class values.

Continuous rasters are min–max normalised to ``[0, 1]``; discrete rasters are mapped to
class ids ``0..K-1`` with ``class_map`` (raw value -> class). No-data cells (NaN or
``nodata``) are filled with the nearest valid cell's value. Resampling to the ``G×G`` map
grid uses bilinear interpolation (continuous) or nearest neighbour (discrete).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

from ippbench.errors import IppbenchError

SUFFIXES = (".npy", ".npz", ".png", ".tif", ".tiff")


#: Path prefix for rasters shipped inside matplotlib's ``mpl-data`` folder.
MPL_DATA = "mpl-data:"


def resolve_path(path: str | Path) -> Path:
    """Resolve ``mpl-data:<relative path>`` inside matplotlib's data folder; expand ``~``."""
    text = str(path)
    if text.startswith(MPL_DATA):
        import matplotlib

        return Path(matplotlib.get_data_path()) / text[len(MPL_DATA):]
    return Path(text).expanduser()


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


def _fill_nodata(a: np.ndarray, name: str) -> np.ndarray:
    bad = ~np.isfinite(a)
    if bad.all():
        raise IppbenchError(f"raster {name!r} has no valid cells (all NaN or no-data)")
    if bad.any():
        idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
        a = a[tuple(idx)]
    return a


def prepare_raster(raw: np.ndarray, *, feature: str, grid_size: int, name: str = "raster",
                   band: int | None = None, nodata: float | None = None,
                   class_map: dict | None = None, n_classes: int = 3,
                   crop_square: bool = True) -> np.ndarray:
    """Validate and convert a raw raster into a ground-truth field of shape ``(G, G)``.

    Args:
        raw: The raw array as read from disk.
        feature: ``"continuous"`` (values -> ``[0, 1]``) or ``"discrete"`` (class ids).
        grid_size: ``G``.
        name: Name used in error messages (the file path).
        band: Band to use from a multi-band raster.
        nodata: Raw value meaning "no data" (besides NaN).
        class_map: Discrete only: raw value -> class id in ``0..K-1``.
        n_classes: ``K``.
        crop_square: Crop a non-square raster to its central square before resampling
            (the terrain is square; resampling a rectangle would distort it).
    """
    a = _select_band(np.asarray(raw), band, name)
    if min(a.shape) < 2:
        raise IppbenchError(f"raster {name!r} must be at least 2x2 cells, got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.number) and a.dtype != bool:
        raise IppbenchError(f"raster {name!r} must hold numbers, got dtype {a.dtype}")
    a = a.astype(float)
    if nodata is not None:
        a[a == nodata] = np.nan
    a = _fill_nodata(a, name)
    if crop_square and a.shape[0] != a.shape[1]:
        s = min(a.shape)
        r0, c0 = (a.shape[0] - s) // 2, (a.shape[1] - s) // 2
        a = a[r0:r0 + s, c0:c0 + s]
    zoom = (grid_size / a.shape[0], grid_size / a.shape[1])
    if feature == "continuous":
        lo, hi = a.min(), a.max()
        if hi - lo <= 0:
            raise IppbenchError(f"raster {name!r} is constant ({lo}); a continuous field "
                                "needs varying values to normalise to [0, 1]")
        a = ndimage.zoom((a - lo) / (hi - lo), zoom, order=1, mode="nearest", grid_mode=True)
        return np.clip(a[:grid_size, :grid_size], 0.0, 1.0)
    if not np.allclose(a, np.round(a), rtol=0.0, atol=1e-6):
        raise IppbenchError(f"raster {name!r} holds non-integer values; a discrete raster "
                            "needs integer class values")
    a = np.round(a).astype(np.int64)
    if class_map:
        mapping = {int(float(k)): int(v) for k, v in class_map.items()}
        bad_ids = sorted(v for v in set(mapping.values()) if not 0 <= v < n_classes)
        if bad_ids:
            raise IppbenchError(f"class_map maps to class ids {bad_ids}; allowed: "
                                f"0..{n_classes - 1}")
        unmapped = sorted(set(np.unique(a).tolist()) - set(mapping))
        if unmapped:
            raise IppbenchError(f"raster {name!r} has values {unmapped[:10]} missing from "
                                f"mission.terrain.class_map (maps {sorted(mapping)})")
        lut_keys = np.array(sorted(mapping))
        a = np.array([mapping[k] for k in lut_keys])[np.searchsorted(lut_keys, a)]
    else:
        vals = np.unique(a)
        if vals.min() < 0 or vals.max() >= n_classes:
            raise IppbenchError(f"raster {name!r} has class values {vals[:10].tolist()}; without "
                                f"a class_map they must lie in 0..{n_classes - 1}")
    a = ndimage.zoom(a, zoom, order=0, mode="nearest", grid_mode=True)
    return a[:grid_size, :grid_size].astype(np.int64)
