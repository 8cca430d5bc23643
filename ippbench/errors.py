"""Errors that are part of the API.

A user mistake (a bad config value, an unknown planner, a broken raster) raises
:class:`IppbenchError` with one message that names the bad value and what is allowed. The
CLI prints the message without a traceback and exits with status 2; anything else is a bug
and keeps its traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class IppbenchError(ValueError):
    """A user-facing error: bad configuration, input file or name."""


def closest_match(name: str, known: Iterable[str]) -> str | None:
    """Return the known name closest to ``name``, or ``None`` if nothing is close."""
    matches = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    return matches[0] if matches else None


def unknown_name_error(kind: str, name: str, known: Iterable[str]) -> IppbenchError:
    """Build the standard "unknown X" error listing the known names and the closest one."""
    known = sorted(known)
    hint = closest_match(name, known)
    msg = f"unknown {kind} {name!r}; known: {', '.join(known) or '(none)'}"
    if hint is not None:
        msg += f". Did you mean {hint!r}?"
    return IppbenchError(msg)


def check_range(name: str, value: float, lo: float, hi: float) -> float:
    """Raise unless ``lo <= value <= hi`` (and the value is a finite number)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise IppbenchError(f"{name} must be a number in [{lo}, {hi}], got {value!r}") from None
    if not (lo <= v <= hi):
        raise IppbenchError(f"{name} must be in [{lo}, {hi}], got {value!r}")
    return v


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Raise unless ``value`` is a finite number > 0 (or >= 0 with ``allow_zero``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise IppbenchError(f"{name} must be a positive number, got {value!r}") from None
    ok = v >= 0 if allow_zero else v > 0
    if not ok or v != v or v == float("inf"):
        bound = ">= 0" if allow_zero else "> 0"
        raise IppbenchError(f"{name} must be a finite number {bound}, got {value!r}")
    return v
