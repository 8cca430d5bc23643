"""SHA-256 of files: the one implementation behind policy checksums, dataset checksums and
run identities that name a file's bytes."""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path


def sha256_file(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@lru_cache(maxsize=64)
def _sha256_of_version(path: str, mtime_ns: int, size: int) -> str:
    del mtime_ns, size  # part of the cache key only
    return sha256_file(path)


def cached_sha256_file(path: str | Path) -> str:
    """:func:`sha256_file`, computed once per file version (resolved path, modification time
    and size), for files that are checked again and again (a policy per planner instance,
    a raster per mission).

    Raises:
        OSError: If the file does not exist or cannot be read.
    """
    p = Path(path).resolve()
    st = p.stat()
    return _sha256_of_version(str(p), st.st_mtime_ns, st.st_size)
