"""The journal of a run directory: the finished missions its tables do not hold yet.

Rewriting both Parquet tables after every mission (the whole run so far, pandas to Arrow to
Parquet, twice) cost about 40 ms a mission at 100 missions a run: a fifth of a coverage job
and about 13 of the paper's 134 CPU-minutes. So :class:`~ippbench.results.RunStore` appends
each finished mission here as one line, fsynced (about 1 ms), and rewrites the tables from
time to time (:data:`~ippbench.results.TABLES_EVERY_S`), at the end of every run and when a
run is resumed; a resumed run reads the journal back first, so a run killed at any moment
still loses at most the mission in flight.

Format: one line per mission, ``<SHA-256 of the JSON, 64 hex digits> <JSON>\\n``, the JSON an
object ``{"episode": {column: value}, "steps": [{column: value}, ...]}`` holding the rows as
the store received them (numpy scalars as plain numbers; JSON keeps a float's every bit).
Lines are appended one at a time and each is on disk before the next mission starts, so only
the last line can be cut off by a kill: a line without its newline, or whose checksum does
not match, ends the journal, and it and anything after it are dropped (that mission is run
again).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ippbench.atomic import fsync_dir

#: The journal's file name inside a run directory.
JOURNAL_NAME = "missions.journal"

Record = tuple[dict[str, Any], list[dict[str, Any]]]


def _plain(value: Any) -> Any:
    """JSON for the numpy scalars a row may hold (``json`` calls it for nothing else)."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"a result row holds {value!r} ({type(value).__name__}), which the "
                    "journal cannot record")


def encode(episode: dict[str, Any], steps: list[dict[str, Any]]) -> bytes:
    """One journal line for a finished mission's episode row and step rows."""
    payload = json.dumps({"episode": episode, "steps": steps}, default=_plain,
                         separators=(",", ":")).encode()
    return hashlib.sha256(payload).hexdigest().encode() + b" " + payload + b"\n"


def append(path: Path, line: bytes) -> None:
    """Append ``line`` to the journal at ``path`` and flush it to disk (the file, and the
    folder when the file is new, so the entry survives a power cut)."""
    new = not path.exists()
    with open(path, "ab") as f:
        f.write(line)
        f.flush()
        os.fsync(f.fileno())
    if new:
        fsync_dir(path.parent)


def read(path: Path) -> tuple[list[Record], int]:
    """The records of the journal at ``path`` (none if there is no file), and how many
    lines were dropped from its end (a cut-off or damaged line and those after it)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return [], 0
    lines = data.split(b"\n")  # the part after the last newline is a cut-off line, or b""
    records: list[Record] = []
    for line in lines[:-1]:
        record = _record(line)
        if record is None:
            break
        records.append(record)
    return records, len(lines) - 1 - len(records) + bool(lines[-1])


def _record(line: bytes) -> Record | None:
    """The record of one complete line, ``None`` if its checksum or JSON is damaged."""
    digest, _, payload = line.partition(b" ")
    if hashlib.sha256(payload).hexdigest().encode() != digest:
        return None
    try:
        obj = json.loads(payload)
        return dict(obj["episode"]), [dict(s) for s in obj["steps"]]
    except (ValueError, KeyError, TypeError):
        return None


def remove(path: Path) -> None:
    """Delete the journal (its missions are in the tables now), durably."""
    try:
        path.unlink()
    except FileNotFoundError:
        return
    fsync_dir(path.parent)
