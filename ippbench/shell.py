"""Helpers shared by the Hydra apps of the command line (``run``, ``train``) and sweeps.

These sit below every command (:mod:`ippbench.commands`, :mod:`ippbench.planners.ppo.cli`,
:mod:`ippbench.sweep`) and above nothing but :mod:`ippbench.errors`, so that the commands
share them without importing each other or the dispatcher :mod:`ippbench.cli`.

Logging: library modules log to their module loggers (``logging.getLogger(__name__)``) and
configure nothing; the command line shows those messages as bare lines on stderr
(:data:`LOGGING`). The dispatcher applies it for every command (:func:`configure_logging`),
and the Hydra apps name it as their job logging (``hydra/job_logging: ippbench``,
:func:`register_job_logging`), because Hydra configures logging afresh for every job, in the
launcher's worker processes too. Each configuration replaces the root logger's handlers, so a
message is printed once.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import logging.config
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import NoReturn

from ippbench.errors import IppbenchError, closest_match


class StderrHandler(logging.StreamHandler):
    """A stream handler that writes to ``sys.stderr`` as it is when a record is emitted, not
    when the handler was made (as ``print(..., file=sys.stderr)`` does): a stream captured
    or redirected later (pytest, ``contextlib.redirect_stderr``) gets the message."""

    def __init__(self, level: int = logging.NOTSET) -> None:
        logging.Handler.__init__(self, level)

    @property
    def stream(self):
        return sys.stderr


#: The command line's logging (:func:`logging.config.dictConfig` schema): records of level
#: INFO and above, from any logger, as bare message lines on stderr; stdout is left to the
#: commands' results (summary tables, ``results: DIR``). No log file: a run directory holds
#: results only.
LOGGING: dict = {
    "version": 1,
    "formatters": {"message": {"format": "%(message)s"}},
    "handlers": {"stderr": {"class": "ippbench.shell.StderrHandler", "formatter": "message"}},
    "root": {"level": "INFO", "handlers": ["stderr"]},
    "disable_existing_loggers": False,
}


def configure_logging() -> None:
    """Apply :data:`LOGGING` (replacing the root logger's handlers: idempotent)."""
    logging.config.dictConfig(LOGGING)


def register_job_logging() -> None:
    """Store :data:`LOGGING` as the Hydra option ``hydra/job_logging=ippbench`` (which
    ``conf/config.yaml`` and ``conf/train/train.yaml`` choose)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(group="hydra/job_logging", name="ippbench", node=LOGGING,
                                 provider="ippbench")


def is_empty_dir(path: Path) -> bool:
    """True if ``path`` is an existing directory with nothing in it (a run dir Hydra has just
    created), so that a rejected config may remove it again with :func:`remove_empty_dirs`."""
    return path.is_dir() and not any(path.iterdir())


def remove_empty_dirs(leaf: Path, stop: Path) -> None:
    """Remove ``leaf`` and its ancestors while they are empty, never ``stop`` or above it."""
    leaf, stop = leaf.resolve(), stop.resolve()
    for d in [leaf, *leaf.parents]:
        if d == stop or (stop not in d.parents and d != leaf):
            break
        if not d.is_dir() or any(d.iterdir()):
            break
        d.rmdir()


def check_known_keys(data: dict, schema: dict, prefix: str = "") -> None:
    """Refuse keys of ``data`` that the schema ``schema`` (the config as its dataclasses
    hold it) lacks: a ``+key=value`` override adds them past the schema check, and they
    would enter the run's hash without meaning anything.

    Raises:
        IppbenchError: Naming the first unknown key and the closest known one.
    """
    for key, value in data.items():
        if key not in schema:
            known = [str(k) for k in schema]
            hint = closest_match(str(key), known)
            raise IppbenchError(f"unknown config key {prefix + str(key)!r} (added with +?); "
                                f"known here: {', '.join(known)}"
                                + (f". Did you mean {hint!r}?" if hint else ""))
        if isinstance(value, dict) and isinstance(schema[key], dict):
            check_known_keys(value, schema[key], f"{prefix}{key}.")



def check_hydra_args(args: list[str], app: str) -> argparse.Namespace:
    """Parse ``args`` with Hydra's own argument parser first, so that a bad flag is one
    ``IppbenchError`` line instead of argparse's usage text.

    Returns:
        The parsed flags and ``overrides``.

    Raises:
        IppbenchError: For an unknown flag or a flag between the overrides.
    """
    from hydra._internal.utils import get_args_parser

    parser = get_args_parser()

    def error(message: str) -> NoReturn:
        raise IppbenchError(f"{message}; flags such as -m/--multirun come before the "
                            f"overrides (ippbench {app} -m seed=0,1 ...); "
                            f"ippbench {app} --help lists them")

    parser.error = error  # type: ignore[method-assign]
    ns = parser.parse_args(args)
    modes = [f for f, on in (("--run", ns.run), ("--multirun", ns.multirun),
                             ("--cfg", ns.cfg), ("--info", ns.info),
                             ("--shell-completion", ns.shell_completion)) if on]
    if len(modes) > 1:  # Hydra raises a bare ValueError for this one
        raise IppbenchError(f"only one of --run, --multirun, --cfg, --info and "
                            f"--shell-completion can be given, got {' and '.join(modes)}")
    return ns


@contextlib.contextmanager
def hydra_errors_raised() -> Iterator[None]:
    """Make Hydra raise its errors instead of printing them and exiting with status 1, so
    :func:`main` reports them like every other user mistake (one line, status 2)."""
    old = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = old


def is_config_error(exc: BaseException) -> bool:
    """Whether ``exc`` is Hydra's or OmegaConf's complaint about the command line or a config
    (a typo, an unparsable override, a value of the wrong type, an unknown option)."""
    return type(exc).__module__.split(".")[0] in ("hydra", "omegaconf")


