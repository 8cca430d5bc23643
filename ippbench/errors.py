"""Errors that are part of the API.

A user mistake (a bad config value, an unknown planner, a broken raster) raises
:class:`IppbenchError` with one message that names the bad value and what is allowed. The
CLI prints the message as one line ``ippbench: error: …`` without a traceback and exits
with status 2, as it does for Hydra's own parse and composition errors (reworded by
:func:`hydra_error_message`) and for failed file operations (:func:`io_error`); Ctrl-C
prints one line and exits with 130. Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
from collections.abc import Iterable
from pathlib import Path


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


def check_integer(name: str, value: object, lo: int, hi: int | None = None) -> int:
    """Raise unless ``value`` is a whole number (``3`` or ``3.0``, never ``True``) in
    ``lo..hi`` (no upper bound when ``hi`` is ``None``); return it as an ``int``."""
    allowed = f">= {lo}" if hi is None else f"in {lo}..{hi}"
    ok = (isinstance(value, numbers.Real) and not isinstance(value, bool)
          and math.isfinite(value) and value == int(value))
    if not ok or value < lo or (hi is not None and value > hi):
        raise IppbenchError(f"{name} must be an integer {allowed}, got {value!r}")
    return int(value)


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


#: A name that becomes a path component (a run directory's ``<mission>-<protocol>`` and
#: ``<planner>-<formulation>``): letters, digits, ``_``, ``-`` and ``.``, starting with a letter
#: or digit, so it can neither climb out of the results folder (``..``) nor nest folders.
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")


def check_path_name(key: str, value: object) -> str:
    """Refuse ``value`` unless it is a :data:`SAFE_NAME` (no separator, no ``..``).

    Raises:
        IppbenchError: Naming the key, the value and the allowed characters.
    """
    text = str(value)
    if not SAFE_NAME.fullmatch(text) or ".." in text:
        raise IppbenchError(f"{key}={text!r} is not a safe name: it names a folder of the run "
                            "directory, so it may hold only letters, digits, '_', '-' and '.' "
                            "(starting with a letter or digit, no '..', at most 100 characters)")
    return text


#: The optional dependencies of ippbench: extra name -> the modules it installs.
EXTRAS: dict[str, tuple[str, ...]] = {"rl": ("torch", "stable_baselines3", "sb3_contrib")}


def missing_module(modules: Iterable[str]) -> str | None:
    """The first of ``modules`` that cannot be imported here (without importing it), or
    ``None``. A module set to ``None`` in ``sys.modules`` counts as missing, as import does."""
    import importlib.util
    import sys

    for name in modules:
        if name in sys.modules:
            if sys.modules[name] is None:
                return name
            continue
        try:
            if importlib.util.find_spec(name) is None:
                return name
        except (ImportError, ValueError):
            return name
    return None


def require_extras(extras: Iterable[str], what: str) -> None:
    """Refuse ``what`` unless the modules of every extra in ``extras`` are installed.

    Raises:
        IppbenchError: ``<what> needs <module>, which is not installed; pip install
            'ippbench[<extra>]'``.
    """
    for extra in extras:
        if (name := missing_module(EXTRAS.get(extra, ()))) is not None:
            raise IppbenchError(f"{what} needs {name}, which is not installed; "
                                f"pip install 'ippbench[{extra}]'")


def io_error(what: str, path: str | Path | None, exc: OSError) -> IppbenchError:
    """One-line user error for a failed file operation: ``what 'path': reason``.

    ``reason`` is the OS's (``Permission denied``, ``No space left on device``, ...); the
    file the OS names is added when it is not ``path`` itself.
    """
    reason = exc.strerror or str(exc)
    named = None if exc.filename is None else str(exc.filename)
    where = f" {str(path)!r}" if path is not None else ""
    extra = f" ({named})" if named and named != str(path) else ""
    return IppbenchError(f"{what}{where}: {reason}{extra}")


#: Lines of Hydra's and OmegaConf's error text that locate the node or suggest a workaround
#: rather than describe the mistake.
_NOISE_LINES = re.compile(r"^\s*((full_key|object_type|reference_type|value|key)\b\s*[:=]"
                          r"|To append to your config use)")


def hydra_error_message(exc: BaseException) -> str:
    """Hydra's or OmegaConf's multi-line error text for a bad command line, as one line.

    An unknown key becomes ``unknown config key 'mision.budget_s' ('mision' is not one of
    …). Did you mean 'mission'?`` (Hydra's own text suggests ``+key=…``, which would add the
    typo to the config). Otherwise keeps the lines that describe the mistake (``Value 'abc'
    of type 'str' could not be converted to Integer``, the available options of a group)
    and drops the node-location lines and the config search path.
    """
    cause = exc.__cause__
    key, parent = getattr(cause, "key", None), getattr(cause, "parent_node", None)
    if type(cause).__name__ in ("ConfigKeyError", "ConfigAttributeError") \
            and key is not None and parent is not None:
        try:
            known = [str(k) for k in parent.keys() if k != "hydra"]
        except Exception:
            known = []
        full = getattr(cause, "full_key", None) or key
        override = re.search(r"override '([^']+)'", str(exc))
        msg = (f"unknown config key {override.group(1) if override else full!r} ({str(key)!r} "
               f"is not one of: {', '.join(known)})")
        hint = closest_match(str(key), known)
        return msg + (f". Did you mean {hint!r}?" if hint else "")
    parts: list[str] = []
    for e in (exc, cause):
        if e is None:
            continue
        text = str(getattr(e, "msg", None) or e).split("Config search path:")[0]
        for line in text.splitlines():
            line = " ".join(line.split())
            if line and not _NOISE_LINES.match(line) and line not in parts \
                    and "HYDRA_FULL_ERROR" not in line:
                parts.append(line)
    return "; ".join(p.rstrip(".;:") if i < len(parts) - 1 else p
                     for i, p in enumerate(parts)) or type(exc).__name__


def os_error_message(exc: OSError) -> str:
    """A failed file operation of unknown origin (e.g. Hydra creating the run directory),
    as one line naming the path and what is in the way."""
    import errno

    path = exc.filename
    where = f" {str(path)!r}" if path is not None else ""
    if exc.errno in (errno.EEXIST, errno.ENOTDIR):
        return f"cannot create the directory{where}: a file is in the way ({exc.strerror})"
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"cannot write{where}: {exc.strerror}"
    return f"file operation on{where} failed: {exc.strerror or exc}"
