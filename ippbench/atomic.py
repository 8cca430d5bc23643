"""Atomic, durable file writes: a reader sees the old file or the new one, never a mix.

Used by every writer of results and training state (:mod:`ippbench.results`,
:mod:`ippbench.sweep`, :mod:`ippbench.tables`, the PPO trainer), so that an interrupted
process never leaves a half-written file behind.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def current_umask() -> int:
    """The process's file-mode creation mask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def fsync_dir(path: Path) -> None:
    """Flush a directory entry (a rename into it) to disk; a no-op where the OS refuses."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a directory; the rename is still atomic
    finally:
        os.close(fd)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically and durably.

    The bytes go to a temporary file in the same folder, which is fsynced and renamed over
    ``path``; the folder is then fsynced so the rename survives a power cut. A reader sees
    the old file or the new one, never a mix; on any error the temporary file is removed and
    the old ``path`` is left as it was. The file gets the mode a plain ``open(path, "w")``
    would give it (``0666`` less the umask).

    Raises:
        OSError: Whatever the file system raises (permission denied, disk full, ...).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        # mkstemp makes the file 0600; give it the mode open() would (0666 less the umask),
        # so colleagues sharing a results folder can read what a normal write lets them
        os.fchmod(fd, 0o666 & ~current_umask())
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)
