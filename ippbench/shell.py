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


#: The verbosity flags every subcommand takes, and the root logger's level each sets
#: (default: INFO). The dispatcher reads them wherever they stand in the arguments.
VERBOSITY_FLAGS = {"-q": "WARNING", "--quiet": "WARNING", "-v": "DEBUG", "--verbose": "DEBUG"}


def split_verbosity(args: list[str]) -> tuple[str, list[str]]:
    """The logging level chosen by ``-v``/``-q`` in ``args`` (the last one wins; INFO if
    none), and ``args`` without them. Hydra overrides never start with ``-``, so the flags
    cannot be mistaken for one."""
    level, rest = "INFO", []
    for arg in args:
        if arg in VERBOSITY_FLAGS:
            level = VERBOSITY_FLAGS[arg]
        else:
            rest.append(arg)
    return level, rest


def verbosity_parent() -> argparse.ArgumentParser:
    """An argparse parent (``parents=[verbosity_parent()]``) that documents ``-v``/``-q``
    in a subcommand's ``--help``; the dispatcher has already applied and removed them."""
    parent = argparse.ArgumentParser(add_help=False)
    group = parent.add_mutually_exclusive_group()
    group.add_argument("-v", "--verbose", action="store_true",
                       help="also show debug messages on stderr")
    group.add_argument("-q", "--quiet", action="store_true",
                       help="show only warnings and errors on stderr")
    return parent


VERBOSITY_HELP = ("  -v, --verbose         also show debug messages on stderr\n"
                  "  -q, --quiet           show only warnings and errors on stderr")


def command_parser(prog: str, description: str) -> argparse.ArgumentParser:
    """The argument parser of a plain (non-Hydra) subcommand ``ippbench <prog>``: its
    ``-h/--help`` lists ``-v``/``-q`` too (:func:`verbosity_parent`), and a usage mistake
    raises :class:`IppbenchError` (one line, status 2) instead of printing argparse's usage
    text and exiting with 2 itself."""
    parser = argparse.ArgumentParser(prog=f"ippbench {prog}", description=description,
                                     parents=[verbosity_parent()])

    def error(message: str) -> NoReturn:
        raise IppbenchError(f"{prog}: {message} (usage: {parser.format_usage().strip()[7:]}; "
                            f"ippbench {prog} --help explains it)")

    parser.error = error  # type: ignore[method-assign]
    return parser


def non_negative_int(option: str, text: str) -> int:
    """The value of a command-line ``option`` that must be an integer >= 0 (argparse reads
    it as text, so a float or a word gets this one-line error rather than argparse's).

    Raises:
        IppbenchError: ``"<option> must be an integer >= 0, got '<text>'"``.
    """
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise IppbenchError(f"{option} must be an integer >= 0, got {text!r}")
    return value


def configure_logging(level: str = "INFO") -> None:
    """Apply :data:`LOGGING` at ``level`` (replacing the root logger's handlers:
    idempotent). The level is kept in :data:`LOGGING`, so the Hydra jobs that configure
    logging afresh from it (:func:`register_job_logging`) use it too."""
    LOGGING["root"]["level"] = level
    logging.config.dictConfig(LOGGING)


def register_job_logging() -> None:
    """Store :data:`LOGGING` as the Hydra options ``hydra/job_logging=ippbench`` and
    ``hydra/hydra_logging=ippbench`` (which ``conf/config.yaml`` and
    ``conf/train/train.yaml`` choose), so the jobs' and Hydra's own messages (the
    launcher's "Launching 4 jobs locally") are bare lines on stderr, at the level of
    ``-v``/``-q``."""
    from hydra.core.config_store import ConfigStore

    for group in ("hydra/job_logging", "hydra/hydra_logging"):
        ConfigStore.instance().store(group=group, name="ippbench", node=LOGGING,
                                     provider="ippbench")


def register_help(app: str, description: str, groups: dict[str, list[str]]) -> None:
    """Store the ``--help`` text of the Hydra app ``ippbench <app>`` as the Hydra option
    ``hydra/help=ippbench_<app>`` (which the app's config chooses): its usage, its own
    config groups and their options, its flags, and the composed config (``$CONFIG``,
    filled in by Hydra), instead of Hydra's generic page.

    Args:
        app: ``"run"`` or ``"train"``.
        description: One paragraph on what the app does.
        groups: The app's config groups and their options, in the order shown.
    """
    from hydra.core.config_store import ConfigStore

    lines = [f"usage: ippbench {app} [-m] [--cfg job] [-v | -q] [KEY=VALUE ...]", "",
             description, "", "config groups (GROUP=OPTION):"]
    lines += [f"  {group}: {', '.join(options)}" for group, options in groups.items()]
    lines += ["", "options:",
              "  -h, --help            show this help (with the composed config) and exit",
              "  -m, --multirun        run a sweep: KEY=a,b / choice(...) / range(...)",
              "  -c job, --cfg job     print the composed config and exit",
              "  --hydra-help          Hydra's own flags and groups (hydra/launcher=...)",
              VERBOSITY_HELP, "",
              f"the config ({', '.join(groups)} and every key below can be overridden):", "",
              "$CONFIG"]
    node = {"app_name": f"ippbench {app}", "header": "", "footer": "",
            "template": "\n".join(lines)}
    ConfigStore.instance().store(group="hydra/help", name=f"ippbench_{app}", node=node,
                                 provider="ippbench")


def check_launcher(overrides: list[str]) -> None:
    """Refuse a ``hydra/launcher=`` choice whose requirements are missing here, before
    anything is composed or written: the submitit launchers need the
    ``hydra-submitit-launcher`` package, ``submitit_slurm`` also SLURM's ``srun`` (a
    cluster's login node); joblib needs ``hydra-joblib-launcher``.

    Raises:
        IppbenchError: Naming the launcher, what is missing and how to get it.
    """
    import shutil

    from ippbench.errors import missing_module

    for o in overrides:
        if not o.lstrip("+").startswith("hydra/launcher="):
            continue
        launcher = o.split("=", 1)[1]
        plugin = {"submitit_slurm": ("hydra_plugins.hydra_submitit_launcher",
                                     "hydra-submitit-launcher"),
                  "submitit_local": ("hydra_plugins.hydra_submitit_launcher",
                                     "hydra-submitit-launcher"),
                  "joblib": ("hydra_plugins.hydra_joblib_launcher",
                             "hydra-joblib-launcher")}.get(launcher)
        if plugin and missing_module([plugin[0]]):
            raise IppbenchError(f"{o} needs the package {plugin[1]}, which is not installed; "
                                f"pip install {plugin[1]} (a dependency of ippbench: "
                                "reinstalling ippbench installs it)")
        if launcher == "submitit_slurm" and shutil.which("srun") is None:
            raise IppbenchError(f"{o} needs SLURM's srun, which is not on PATH here; submit "
                                "from a SLURM cluster's login node, or run the sweep here "
                                "with hydra/launcher=joblib (or submitit_local)")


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
    if ns.shell_completion:
        raise IppbenchError(f"shell completion is not offered for ippbench {app}; "
                            f"ippbench {app} --help lists the config groups and keys")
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


