"""Multirun sweeps (``ippbench run -m …``) that survive a bad job.

Before Hydra launches anything, :func:`prevalidate` expands the sweep exactly as Hydra's
basic sweeper does (its own syntax included: ``a,b``, ``choice(…)``, ``range(…)``,
``glob(…)``), composes every job and validates it like a single run
(:func:`ippbench.runner.validate_run`):

* a job whose overrides cannot be composed (``n_missions=3,abc``) refuses the whole sweep:
  it is a typo on the command line, and nothing has started;
* a job with a bad value (``planner=rl_base_c`` on a discrete mission) is reported at once
  and skipped when its turn comes; the other jobs run.

While the sweep runs, every job writes a record (finished, invalid or failed, with its
overrides, run directory and error) into the sweep's records folder. The folder lies on the
results directory (``<results_dir>/sweeps/.<time>-<pid>-<random>.records/``), not in
``/tmp``, because a launcher may run the jobs on other machines
(``hydra/launcher=submitit_slurm``): there the results directory is the one place the
submitting process and the jobs share. Its path travels in every job's own config as
``hydra.job.env_set`` (:func:`records_override`), which Hydra puts into :data:`RECORDS_ENV`
while the job runs, whatever the launcher: in this process (basic), in worker processes
(joblib, submitit_local), or on a cluster node, where the submitting shell's environment may
not be exported. A job that fails at run time, with a user error or a bug, is recorded and
the sweep goes on. :func:`finish` then prints one status line and one combined results
table over every finished job (:func:`combined_summary`; the jobs print none of their own),
keeps the records as
``<results_dir>/sweeps/<time>-<pid>.json`` and raises if any job did not finish, so the
sweep's exit status is non-zero; a job the launcher lost (killed by the cluster's time
limit, a node failure) has no record and is listed as not run, with the launcher's error.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import shutil
import sys
import tempfile
import traceback
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ippbench.errors import IppbenchError

log = logging.getLogger(__name__)

#: Environment variable naming the folder of the running sweep's job records.
RECORDS_ENV = "IPPBENCH_SWEEP_RECORDS"


def sweep_jobs(overrides: list[str], conf_dir: Path) -> list[list[str]]:
    """The jobs of a sweep, in Hydra's job order (``hydra.job.num``), as override lists.

    Raises:
        Hydra's ``OverrideParseException`` or ``HydraException`` for an unparsable sweep.
    """
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra._internal.utils import create_config_search_path
    from hydra.core.override_parser.overrides_parser import OverridesParser

    # the loader lets glob(...) list a group's options, as in Hydra's own sweeper
    loader = ConfigLoaderImpl(config_search_path=create_config_search_path(str(conf_dir)))
    parsed = OverridesParser.create(config_loader=loader).parse_overrides(overrides)
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


def _is_hydra_override(override: str) -> bool:
    return override.lstrip("+~").startswith(("hydra.", "hydra/"))


def compose_job(job: list[str], conf_dir: Path) -> tuple[Any, dict[str, Any]]:
    """Compose one job's run config: the typed object and its plain data (no ``hydra``).

    Raises:
        Hydra's and OmegaConf's composition errors; IppbenchError for unknown keys.
    """
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from ippbench.shell import check_known_keys

    with initialize_config_dir(str(conf_dir), version_base="1.3"):
        cfg = compose("config", overrides=[o for o in job if not _is_hydra_override(o)])
    from ippbench.errors import check_path_name

    for group in ("mission", "protocol", "planner", "formulation"):  # they name folders
        check_path_name(f"{group}.name", cfg[group]["name"])
    obj = OmegaConf.to_object(cfg)
    data = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    check_known_keys(data, dataclasses.asdict(obj))
    return obj, data


def _key(override: str) -> str:
    return override.split("=", 1)[0]


def varying_keys(jobs: list[list[str]]) -> list[str]:
    """The override keys whose values differ between ``jobs`` (what the sweep sweeps)."""
    values: dict[str, set[str]] = {}
    for job in jobs:
        for o in job:
            values.setdefault(_key(o), set()).add(o)
    return [k for k, v in values.items() if len(v) > 1]


def describe(job: list[str]) -> str:
    """A job as the overrides that tell it apart from the sweep's other jobs
    (``seed=1 planner=greedy``); all its overrides outside a sweep."""
    folder = active()
    varying = json.loads((folder / "meta.json").read_text())["varying"] if folder else None
    shown = [o for o in job if not _is_hydra_override(o)
             and (varying is None or _key(o) in varying)]
    return " ".join(shown) or "(defaults)"


def prevalidate(overrides: list[str], conf_dir: Path) -> tuple[int, dict[str, Any], Path]:
    """Compose and validate every job of a sweep before any starts.

    Returns:
        The number of jobs; the sweep's ``meta`` for :func:`records`: ``invalid``, ``{job
        number: error}`` of the jobs with a bad value (printed here, skipped when
        launched), ``varying``, the swept keys, and ``names``, each job's swept overrides
        (to name a job that left no record); the folder the sweep's record goes to.

    Raises:
        IppbenchError: If a job cannot be composed (naming it); nothing is launched then.
    """
    from ippbench.errors import hydra_error_message
    from ippbench.runner import validate_run
    from ippbench.shell import is_config_error

    jobs = sweep_jobs(overrides, conf_dir)
    varying = varying_keys(jobs)

    def name(job: list[str]) -> str:
        return " ".join(o for o in job if _key(o) in varying) or describe(job)

    invalid: dict[int, str] = {}
    results_dir = Path("results")
    for num, job in enumerate(jobs):
        try:
            obj, data = compose_job(job, conf_dir)
        except Exception as exc:
            if not is_config_error(exc) and not isinstance(exc, IppbenchError):
                raise
            msg = str(exc) if isinstance(exc, IppbenchError) else hydra_error_message(exc)
            raise IppbenchError(f"sweep job {num} ({name(job)}) cannot be composed, so "
                                f"no job was started: {msg}") from None
        results_dir = Path(str(data.get("results_dir", results_dir)))
        try:
            from ippbench.errors import require_extras
            from ippbench.registry import registry

            require_extras(registry.get(obj.planner.name).extras,
                           f"planner {obj.planner.name!r}")
            validate_run(obj)
        except IppbenchError as exc:
            invalid[num] = str(exc)
            log.warning("ippbench: sweep job %d (%s) is invalid and will be skipped: %s",
                        num, name(job), exc)
    return len(jobs), {"invalid": {str(k): v for k, v in invalid.items()},
                       "varying": varying, "names": [name(job) for job in jobs]}, results_dir


@contextlib.contextmanager
def hydra_checks_once() -> Iterator[None]:
    """Within this context, Hydra's sweeper checks one job per distinct set of ``hydra.*``
    overrides before launching a batch, instead of every job.

    Hydra composes every job of a batch in the main process before the launcher starts any
    (``Sweeper.validate_batch_is_legal``), and :func:`prevalidate` has just composed each
    job's own config from the same overrides: a 36-job sweep spent about 8 s of its 23 s
    start composing them a second time. What :func:`prevalidate` leaves out are the
    ``hydra.*`` overrides (a job's config has no ``hydra`` node), so Hydra still composes
    one job for each distinct set of them and reports their errors as before.
    """
    from unittest import mock

    from hydra.plugins.sweeper import Sweeper

    check_all = Sweeper.validate_batch_is_legal

    def check_once(self, batch) -> None:
        chosen: dict[tuple[str, ...], list[str]] = {}
        for job in batch:
            chosen.setdefault(tuple(o for o in job if _is_hydra_override(o)), list(job))
        check_all(self, list(chosen.values()))

    with mock.patch.object(Sweeper, "validate_batch_is_legal", check_once):
        yield


@contextlib.contextmanager
def records(meta: dict[str, Any], results_dir: Path) -> Iterator[Path]:
    """A fresh folder for the job records under ``<results_dir>/sweeps/`` (absolute, with
    :func:`prevalidate`'s ``meta`` in ``meta.json``); removed afterwards. Pass
    :func:`records_override` of it to the launcher so the jobs find it.

    Raises:
        IppbenchError: If the folder cannot be created (nothing has been launched then).
    """
    from filelock import FileLock

    from ippbench.errors import io_error

    parent = Path(results_dir).resolve() / "sweeps"
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        remove_stale_records(parent)
        folder = Path(tempfile.mkdtemp(prefix=f".{stamp}-{os.getpid()}-", suffix=".records",
                                       dir=parent))
        owner = FileLock(folder / OWNER_LOCK)
        owner.acquire()
        (folder / "meta.json").write_text(json.dumps(meta))
    except OSError as exc:
        raise io_error("cannot create the sweep's records folder in", parent, exc) from None
    try:
        yield folder
    finally:
        owner.release()
        shutil.rmtree(folder, ignore_errors=True)


#: The lock a sweep holds on its records folder while it runs (an OS lock: the kernel
#: releases it when the process dies, however it dies).
OWNER_LOCK = "owner.lock"


def remove_stale_records(parent: Path) -> list[Path]:
    """Remove the records folders under ``parent`` that no running sweep holds: those of a
    sweep killed before it could remove its own (SIGKILL, a lost login node).

    Returns:
        The folders removed.
    """
    from filelock import FileLock, Timeout

    removed = []
    for folder in sorted(parent.glob(".*.records")):
        lock = FileLock(folder / OWNER_LOCK)
        try:
            lock.acquire(timeout=0)
        except Timeout:
            continue  # a sweep still running (here or on another machine of the cluster)
        except OSError:
            continue  # not ours to judge (unreadable); leave it
        lock.release()
        shutil.rmtree(folder, ignore_errors=True)
        removed.append(folder)
    if removed:
        log.info("removed %d records folder(s) of sweeps that had been killed", len(removed))
    return removed


def records_override(folder: Path) -> str:
    """The Hydra override that hands ``folder`` to every job of the sweep: Hydra sets
    :data:`RECORDS_ENV` from ``hydra.job.env_set`` while it runs the job, in whichever
    process or machine the launcher runs it (the value quoted, so any path parses)."""
    from hydra.core.override_parser.types import Quote, QuotedString

    quoted = QuotedString(text=str(folder), quote=Quote.single).with_quotes()
    return f"++hydra.job.env_set.{RECORDS_ENV}={quoted}"


def is_launcher_failure(exc: BaseException) -> bool:
    """Whether ``exc`` is a launcher's report that a job's process ended without returning
    (submitit: killed at the time limit, its node lost, cancelled; joblib: a worker killed,
    e.g. out of memory), rather than a config error or a bug of ippbench."""
    return type(exc).__module__.split(".")[0] in ("submitit", "joblib")


def active() -> Path | None:
    """The records folder of the sweep this process runs a job of, or ``None``."""
    folder = os.environ.get(RECORDS_ENV)
    return Path(folder) if folder and Path(folder).is_dir() else None


def invalid_reason(num: int) -> str | None:
    """Why job ``num`` of the running sweep was found invalid before the sweep, if it was."""
    folder = active()
    if folder is None:
        return None
    return json.loads((folder / "meta.json").read_text())["invalid"].get(str(num))


def record(num: int, job: list[str], status: str, run_dir: Path | None = None,
           error: str | None = None, exc: BaseException | None = None) -> None:
    """Write job ``num``'s record (``status``: finished, invalid or failed)."""
    folder = active()
    if folder is None:
        return
    rec = {"job": num, "overrides": describe(job), "status": status,
           "run_dir": None if run_dir is None else str(run_dir), "error": error}
    if exc is not None:  # a bug, not a user error: keep where it happened
        rec["traceback"] = "".join(traceback.format_exception(exc))
    tmp = folder / f".job{num}.json"
    tmp.write_text(json.dumps(rec, indent=2))
    tmp.replace(folder / f"job{num}.json")


def combined_summary(run_dirs: list[Path]) -> str:
    """One table over the finished jobs' runs (one row per mission, protocol, label and
    formulation: mean over missions per seed, then mean (std) over seeds), and their
    folders: what a sweep prints once at its end instead of one table per job."""
    from ippbench.aggregate import aggregate, format_summary
    from ippbench.results import load_episodes

    dirs = sorted({d for d in run_dirs if (Path(d) / "episodes.parquet").is_file()})
    if not dirs:
        return ""
    try:
        table = format_summary(aggregate(load_episodes(dirs)))
    except IppbenchError as exc:  # e.g. two variants under one label: say so, keep going
        return f"sweep summary: not made ({exc}); results: " + " ".join(map(str, dirs))
    return ("sweep summary: mean over missions per seed, then mean (std) over seeds; "
            "accuracy metrics x100, replanning time in s\n" + table + "\nresults: "
            + " ".join(map(str, dirs)))


def finish(folder: Path, n_jobs: int, results_dir: Path,
           launcher_error: str | None = None) -> None:
    """Print the sweep's summary, keep its record under ``results_dir/sweeps/``.

    ``launcher_error``: what the launcher raised when it stopped waiting for a job (a job
    killed on the cluster); the jobs without a record are listed with it.

    Raises:
        IppbenchError: If any job did not finish (the CLI then exits with status 2).
    """
    from ippbench.atomic import atomic_write_bytes

    recs = sorted((json.loads(p.read_text()) for p in folder.glob("job*.json")),
                  key=lambda r: r["job"])
    done = {r["job"] for r in recs}
    lost = (f"no record: the launcher reported {launcher_error}" if launcher_error
            else "the launcher never started it")
    names = json.loads((folder / "meta.json").read_text())["names"]
    recs += [{"job": n, "overrides": names[n], "status": "not run", "run_dir": None,
              "error": lost} for n in range(n_jobs) if n not in done]
    bad = [r for r in recs if r["status"] != "finished"]
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    path = results_dir / "sweeps" / f"{stamp}-{os.getpid()}.json"
    try:
        atomic_write_bytes(path, json.dumps({"jobs": recs}, indent=2).encode())
    except OSError as exc:
        path = Path(f"(not written: {exc.strerror})")
    counts = {s: sum(r["status"] == s for r in recs)
              for s in ("finished", "invalid", "failed", "not run")}
    print(f"sweep: {n_jobs} jobs: " + ", ".join(f"{v} {k}" for k, v in counts.items() if v)
          + f"; record: {path}", file=sys.stderr)
    for r in bad:
        print(f"  job {r['job']} {r['status']} ({r['overrides']}): {r['error']}",
              file=sys.stderr)
    summary = combined_summary([Path(r["run_dir"]) for r in recs
                                if r["status"] == "finished" and r["run_dir"]])
    if summary:
        print(summary)
    if bad:
        raise IppbenchError(f"{len(bad)} of {n_jobs} sweep jobs did not finish (listed "
                            f"above; record: {path})")
