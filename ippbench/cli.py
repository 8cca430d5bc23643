"""The ``ippbench`` command line.

::

    ippbench run [HYDRA OVERRIDES...]     run a benchmark (Hydra app; -m for multirun)
    ippbench train [HYDRA OVERRIDES...]   train a PPO policy (rl_ours / rl_base_c / rl_base_d)
    ippbench planners                     list the registered planners and capabilities
    ippbench summarize PATH...            aggregate the episodes.parquet files under PATH
    ippbench tables PATH... [--out DIR]   paper-style LaTeX tables + comparison with the paper
    ippbench --version

``run`` is a thin Hydra shell around :func:`ippbench.runner.execute_run`. User mistakes
(:class:`~ippbench.errors.IppbenchError`) print one line ``ippbench: error: …`` and exit
with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import NoReturn

from ippbench.errors import (
    IppbenchError,
    closest_match,
    hydra_error_message,
    os_error_message,
    unknown_name_error,
)

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"

USAGE = """usage: ippbench {run,train,planners,summarize,tables} ...

  run [OVERRIDES]      run a benchmark; e.g. ippbench run planner=greedy mission=discrete
                       (Hydra overrides; -m/--multirun for sweeps, --cfg job to print config)
  train [OVERRIDES]    train a PPO policy: planner=rl_ours|rl_base_c|rl_base_d
                       total_timesteps=... (Hydra, like run; resumable)
  planners             list registered planners
  summarize PATH...    aggregate episodes.parquet files (mean over missions per seed,
                       mean (std) over seeds)
  tables PATH... [--out DIR]
                       LaTeX fragments shaped like the paper's Tables I and III, and a
                       markdown comparison with the paper's reference numbers
  --version            print the version
"""


def config_hash(root) -> str:
    """8-hex digest naming the run directory (:func:`ippbench.identity.config_hash`):
    everything in the config that changes results, and a learned planner's policy file."""
    from omegaconf import OmegaConf

    from ippbench import identity

    data = {k: OmegaConf.to_container(root[k], resolve=True) if OmegaConf.is_config(root[k])
            else root[k] for k in root if k not in identity.NON_IDENTITY_KEYS}
    try:
        sha = identity.planner_checkpoint_sha256(data["planner"])
    except IppbenchError:
        sha = ""  # the run's validation reports it before the directory is used
    return identity.config_hash(data, sha)


def register_configs() -> None:
    """Store the run schema and one ``planner`` option per registered planner."""
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    from ippbench.config import PlannerConfig, RunConfig
    from ippbench.registry import registry

    if not OmegaConf.has_resolver("ippbench_hash"):
        OmegaConf.register_new_resolver("ippbench_hash", lambda *, _root_: config_hash(_root_))
    cs = ConfigStore.instance()
    cs.store(name="run_schema", node=RunConfig)
    for name in registry.names():
        try:
            cls = registry.get(name)
        except IppbenchError:
            continue  # a broken plugin must not break the others; precheck reports it if used
        node = dataclasses.make_dataclass(
            f"{name}_planner_config",
            [("name", str, dataclasses.field(default=name)),
             ("params", cls.Params, dataclasses.field(default_factory=cls.Params))],
            bases=(PlannerConfig,))
        cs.store(group="planner", name=name, node=node)


def _group_options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def planner_options() -> list[str]:
    """Options of the ``planner`` group: every registered planner, and each variant config
    ``conf/planner/<name>.yaml`` (a registered planner with its own parameters and label)."""
    from ippbench.registry import registry

    return sorted({*registry.names(), *_group_options("planner")})


def precheck_overrides(args: list[str]) -> None:
    """Catch unknown group options with a "did you mean" hint before Hydra composes."""
    from ippbench.registry import registry

    for arg in args:
        m = re.fullmatch(r"(planner|mission|protocol|formulation|experiment)=(.+)", arg)
        if not m:
            continue
        group, value = m.groups()
        if re.fullmatch(r"[a-z_]+\(.*\)", value):
            continue  # Hydra's sweep syntax (choice(...), glob(...), range(...)): Hydra checks
        known = planner_options() if group == "planner" else _group_options(group)
        for choice in value.split(","):
            if choice and choice not in known:
                raise unknown_name_error(group, choice, known)
            if group == "planner" and choice in registry.names():
                registry.get(choice)  # surfaces "cannot be loaded" errors of plugins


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


def _run_task(cfg) -> None:
    """One job: validate and execute the run in Hydra's run directory.

    A single run exits with status 2 on a user error. A job of a sweep records its outcome
    (:mod:`ippbench.sweep`) and returns, whatever went wrong, so the other jobs still run.
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from ippbench import sweep
    from ippbench.runner import execute_run

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    created = is_empty_dir(run_dir)
    in_sweep = hc.mode == RunMode.MULTIRUN and sweep.active() is not None
    num, job = (int(hc.job.num), list(hc.overrides.task)) if in_sweep else (0, [])

    def clean() -> None:
        if created:  # leave no empty directories behind for a rejected config
            remove_empty_dirs(run_dir, Path(str(cfg.results_dir)))

    if in_sweep and (why := sweep.invalid_reason(num)) is not None:
        clean()
        sweep.record(num, job, "invalid", error=why)
        return
    try:
        obj = OmegaConf.to_object(cfg)
        data = {k: v for k, v in OmegaConf.to_container(cfg, resolve=True).items()
                if k != "hydra"}
        check_known_keys(data, dataclasses.asdict(obj))
        execute_run(obj, run_dir, data, sys.argv[1:])
    except IppbenchError as exc:
        clean()
        if not in_sweep:
            print(f"ippbench: error: {exc}", file=sys.stderr)
            sys.exit(2)
        sweep.record(num, job, "failed", run_dir, str(exc))
        print(f"ippbench: error: sweep job {num} ({sweep.describe(job)}) failed: {exc}",
              file=sys.stderr)
    except Exception as exc:
        if not in_sweep:
            raise
        clean()
        sweep.record(num, job, "failed", run_dir, f"{type(exc).__name__}: {exc}", exc)
        print(f"ippbench: error: sweep job {num} ({sweep.describe(job)}) failed with "
              f"{type(exc).__name__}: {exc} (traceback in the sweep record)", file=sys.stderr)
    else:
        if in_sweep:
            sweep.record(num, job, "finished", run_dir)


def run_app(args: list[str]) -> None:
    """``ippbench run``: compose the config with Hydra and execute the run (or, with
    ``-m``, every job of the sweep: :mod:`ippbench.sweep`)."""
    import hydra

    from ippbench import sweep

    if not (CONF_DIR / "config.yaml").is_file():
        raise IppbenchError(f"config directory {CONF_DIR} is missing; install ippbench from "
                            "its source tree with `pip install -e .`")
    ns = check_hydra_args(args, "run")
    precheck_overrides(args)
    register_configs()
    sys.argv = ["ippbench run", *args]
    main_fn = hydra.main(config_path=str(CONF_DIR), config_name="config",
                         version_base="1.3")(_run_task)
    if not ns.multirun or ns.cfg or ns.help or ns.hydra_help or ns.info:
        with hydra_errors_raised():
            main_fn()
        return
    with hydra_errors_raised():
        n_jobs, invalid, results_dir = sweep.prevalidate(list(ns.overrides), CONF_DIR)
    with sweep.records(invalid) as folder, hydra_errors_raised():
        main_fn()
        sweep.finish(folder, n_jobs, results_dir)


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


def list_planners() -> str:
    from ippbench.registry import registry

    lines = [f"{'name':<12} {'id':<14} {'features':<22} {'stochastic':<10} {'checkpoint':<10} "
             "source"]
    for name in registry.names():
        entry = registry.entry(name)
        try:
            cls = registry.get(name)
        except IppbenchError as exc:
            lines.append(f"{name:<12} (cannot load: {exc})")
            continue
        lines.append(f"{name:<12} {name + '-v' + str(cls.version):<14} "
                     f"{'/'.join(sorted(cls.feature_types)):<22} {cls.stochastic!s:<10} "
                     f"{cls.needs_checkpoint!s:<10} {entry.source}")
    return "\n".join(lines)


def write_tables_cli(args: list[str]) -> None:
    """``ippbench tables PATH... [--out DIR]``: Table I / III fragments and a comparison."""
    from ippbench.results import load_episodes
    from ippbench.tables import write_tables

    ap = argparse.ArgumentParser(prog="ippbench tables",
                                 description="render paper-style tables from results")
    ap.add_argument("paths", nargs="+", type=Path, help="results directories or files")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default: <first path>/tables)")

    def error(message: str) -> NoReturn:
        raise IppbenchError(f"tables: {message} (usage: ippbench tables PATH... [--out DIR])")

    ap.error = error  # type: ignore[method-assign]
    ns = ap.parse_args(args)
    episodes = load_episodes(ns.paths)
    out = ns.out or (ns.paths[0] if ns.paths[0].is_dir() else ns.paths[0].parent) / "tables"
    for path in write_tables(episodes, out):
        print(path)


def _dispatch(argv: list[str]) -> None:
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return
    cmd, rest = argv[0], argv[1:]
    if cmd == "--version":
        from ippbench import __version__

        print(f"ippbench {__version__}")
    elif cmd == "run":
        run_app(rest)
    elif cmd == "planners":
        print(list_planners())
    elif cmd == "train":
        from planners.ppo.cli import train_app

        train_app(rest)
    elif cmd == "tables":
        write_tables_cli(rest)
    elif cmd == "summarize":
        from ippbench.runner import summarize

        if not rest:
            raise IppbenchError("summarize needs at least one results directory or file")
        print(summarize([Path(p) for p in rest]))
    else:
        raise unknown_name_error("command", cmd,
                                 ["run", "train", "planners", "summarize", "tables"])


def is_config_error(exc: BaseException) -> bool:
    """Whether ``exc`` is Hydra's or OmegaConf's complaint about the command line or a config
    (a typo, an unparsable override, a value of the wrong type, an unknown option)."""
    return type(exc).__module__.split(".")[0] in ("hydra", "omegaconf")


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
    except Exception as exc:
        if is_config_error(exc):  # before OSError: Hydra's MissingConfigException is one
            fail(f"error: {hydra_error_message(exc)}")
        if isinstance(exc, OSError):
            fail(f"error: {os_error_message(exc)}")
        raise


if __name__ == "__main__":
    main()
