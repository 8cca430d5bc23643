"""The ``ippbench`` command line: a dispatcher over registered subcommands.

::

    ippbench run [HYDRA OVERRIDES...]     run a benchmark (Hydra app; -m for multirun)
    ippbench train [HYDRA OVERRIDES...]   train a PPO policy (rl_ours / rl_base_c / rl_base_d)
    ippbench planners                     list the registered planners and capabilities
    ippbench summarize PATH...            aggregate the episodes.parquet files under PATH
    ippbench tables PATH... [--out DIR]   paper-style LaTeX tables + comparison with the paper
    ippbench data list | fetch NAME...    the real-raster catalogue and its download cache
    ippbench plot PATH... [--out DIR] [--mission-index N]   figures (PNG + PDF)
    ippbench report RESULTS_DIR [--out DIR] [--panels N] [--open]   offline HTML browser
    ippbench --version

Every subcommand answers ``-h``/``--help`` with its own usage, and takes ``-v``/``-q``
anywhere in its arguments: the dispatcher applies them once, as the root logger's level
(:func:`ippbench.shell.split_verbosity`), and passes the command the rest.

Subcommands are *registered* in :data:`COMMANDS` as lazy ``"module:function"`` targets and
imported only when chosen, so this module imports no command and no command imports it
(``import-linter`` enforces it: ``pyproject.toml``). User mistakes
(:class:`~ippbench.errors.IppbenchError`) print one line ``ippbench: error: …`` and exit
with status 2, without a traceback.
"""

from __future__ import annotations

import importlib
import os
import sys
from dataclasses import dataclass
from typing import NoReturn

from ippbench.errors import (
    IppbenchError,
    hydra_error_message,
    os_error_message,
    unknown_name_error,
)
from ippbench.shell import configure_logging, is_config_error, split_verbosity


@dataclass(frozen=True)
class Command:
    """A subcommand: the function that runs it (``"module:function"``, called with the
    arguments after the command's name) and its lines of the usage text."""

    target: str
    synopsis: str
    help: str

    def load(self):
        module, _, attr = self.target.partition(":")
        return getattr(importlib.import_module(module), attr)


#: The subcommands, in the order of the usage text.
COMMANDS: dict[str, Command] = {
    "run": Command("ippbench.commands:run", "run [OVERRIDES]",
                   "run a benchmark; e.g. ippbench run planner=greedy mission=discrete\n"
                   "(Hydra overrides; -m/--multirun for sweeps, --cfg job to print config)"),
    "train": Command("ippbench.planners.ppo.cli:train_app", "train [OVERRIDES]",
                     "train a PPO policy: planner=rl_ours|rl_base_c|rl_base_d\n"
                     "total_timesteps=... (Hydra, like run; resumable)"),
    "planners": Command("ippbench.commands:planners", "planners",
                        "list registered planners"),
    "summarize": Command("ippbench.commands:summarize", "summarize PATH...",
                         "aggregate episodes.parquet files (mean over missions per seed,\n"
                         "mean (std) over seeds)"),
    "tables": Command("ippbench.commands:tables", "tables PATH... [--out DIR]",
                      "LaTeX fragments shaped like the paper's Tables I and III, and a\n"
                      "markdown comparison with the paper's reference numbers"),
    "reproduce": Command("ippbench.bench:reproduce",
                         "reproduce table1|table2|table3 [--quick] [--out DIR] [OVERRIDES]",
                         "run one table of the paper (resumable) and write its .tex,\n"
                         "comparison, paired differences and figures; with planner=NAME\n"
                         "run only NAME against the table's reference rows"),
    "data": Command("ippbench.commands:data", "data list|fetch NAME|prior NAME|PATH",
                    "the catalogue of real rasters; fetch downloads one into the\n"
                    "cache ($IPPBENCH_DATA, default ~/.cache/ippbench/data); prior\n"
                    "derives a raster's map prior from random mission windows"),
    "new-planner": Command("ippbench.scaffold:new_planner", "new-planner NAME DIR",
                           "write a planner plugin package to start from (guide:\n"
                           "docs/planners.md)"),
    "plot": Command("ippbench.commands:plot", "plot PATH... [--out DIR] [--mission-index N]",
                    "figures as PNG and PDF: Unc. over budget per planner with bootstrap\n"
                    "bands, a replayed mission's maps and path, a forest plot of the\n"
                    "paired comparisons"),
    "report": Command("ippbench.webreport:report",
                      "report RESULTS_DIR [--out DIR] [--panels N] [--open]",
                      "an offline HTML results browser (Overview, Compare, Curves,\n"
                      "Missions, Provenance); works from file://"),
}


def usage() -> str:
    """The usage text, made from :data:`COMMANDS`."""
    lines = [f"usage: ippbench {{{','.join(COMMANDS)}}} ...", ""]
    for cmd in COMMANDS.values():
        help_lines = cmd.help.splitlines()
        if len(cmd.synopsis) <= 20:
            lines.append(f"  {cmd.synopsis:<20} {help_lines[0]}")
            help_lines = help_lines[1:]
        else:
            lines.append(f"  {cmd.synopsis}")
        lines += [f"{'':<23}{line}" for line in help_lines]
    lines.append(f"  {'--version':<20} print the version")
    lines += ["", "Every command takes -h/--help (its own usage) and -v/--verbose or "
              "-q/--quiet", "(more or fewer messages on stderr; results go to stdout)."]
    return "\n".join(lines) + "\n"


def _dispatch(argv: list[str]) -> None:
    level, argv = split_verbosity(argv)
    configure_logging(level)  # library messages (resuming …, training progress) on stderr
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return
    cmd, rest = argv[0], argv[1:]
    if cmd == "--version":
        from ippbench import __version__

        print(f"ippbench {__version__}")
        return
    if cmd not in COMMANDS:
        raise unknown_name_error("command", cmd, COMMANDS)
    COMMANDS[cmd].load()(rest)


def _raised_ippbench_error(exc: BaseException) -> IppbenchError | None:
    """The :class:`IppbenchError` that a Hydra or OmegaConf error wraps (raised by one of
    ippbench's resolvers, e.g. the run directory's name check), or ``None``."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, IppbenchError):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def fail(message: str, status: int = 2) -> NoReturn:
    """Print ``ippbench: <message>`` as one line on stderr and exit with ``status``."""
    print(f"ippbench: {' '.join(message.split())}", file=sys.stderr)
    sys.exit(status)


def main(argv: list[str] | None = None) -> None:
    """The ``ippbench`` command (see the module docstring).

    Every user mistake ends in one line ``ippbench: error: …`` on stderr and exit status 2:
    :class:`IppbenchError`, Hydra's and OmegaConf's errors about the command line or a
    config, and failed file operations (a read-only or full disk, a path under a file).
    Ctrl-C ends in one line and status 130; a finished mission is never lost, so the same
    command resumes. Anything else is a bug and keeps its traceback.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    resumable = bool(argv) and argv[0] in ("run", "train")
    try:
        _dispatch(argv)
    except IppbenchError as exc:
        fail(f"error: {exc}")
    except KeyboardInterrupt:
        fail("interrupted; re-run to resume" if resumable else "interrupted", 130)
    except BrokenPipeError:
        # the reader of stdout left (`ippbench planners | head`): nothing went wrong here.
        # Point stdout at devnull so the interpreter's final flush stays quiet, and exit
        # with the status a shell shows for a writer stopped by SIGPIPE (128 + 13).
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(141)
    except Exception as exc:
        if is_config_error(exc):  # before OSError: Hydra's MissingConfigException is one
            mistake = _raised_ippbench_error(exc)  # our resolver's, wrapped by OmegaConf
            fail(f"error: {mistake or hydra_error_message(exc)}")
        if isinstance(exc, OSError):
            fail(f"error: {os_error_message(exc)}")
        raise


if __name__ == "__main__":
    main()
