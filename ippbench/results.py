"""The results store of one run directory.

Layout (the column schema is in the README's "Results schema")::

    <run_dir>/
        config.yaml        the resolved run config (minus n_missions / progress)
        provenance.json    the results format (:data:`RESULTS_FORMAT`), package version, git
                           commit + dirty flag, library versions, host, root seed, the
                           planner's distribution, version and code digest, and one entry
                           per invocation (start/resume)
        episodes.parquet   one row per finished mission
        steps.parquet      one row per executed step (step 0 = the prior, at budget 0)
        missions.journal   while a run is writing: its finished missions not yet in the
                           tables (:mod:`ippbench.journal`)
        .ippbench.lock     the lock held by the process writing the run

Every file is written atomically and durably (temporary file in the same folder, fsync,
``os.replace``, fsync of the folder). A finished mission is appended to the journal and
fsynced at once; both tables are rewritten from it when :data:`TABLES_EVERY_S` have passed
since they were last written, when the run ends (also by an error or Ctrl-C) and when it is
resumed, and the journal is then deleted. So an interrupted run, even one killed with
SIGKILL, loses at most the mission in flight, and a reader of the tables during a run sees
them at most :data:`TABLES_EVERY_S` late. Re-running the same config in the same directory
resumes: it reads the journal back into the tables and skips the missions they hold. A
directory written in another results format (an older ippbench) is refused with the fix,
never read through shims. A directory is adopted only if its files agree with each other
and with the config; one that holds a *different* config, or whose files are missing,
damaged or inconsistent, is refused with a message saying what is wrong, rather than mixed.

Over 400 lines on purpose: everything here is the on-disk contract of a run directory (the
schema, the store that writes it, the checks that refuse what it cannot vouch for, and the
reader that loads it back), and those change together. The pieces with other reasons to
change live elsewhere: atomic writes in :mod:`ippbench.atomic`, provenance in
:mod:`ippbench.provenance`, run identity in :mod:`ippbench.identity`.
"""

from __future__ import annotations

import io
import json
import logging
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from ippbench import journal
from ippbench.atomic import atomic_write_bytes
from ippbench.errors import IppbenchError, io_error
from ippbench.identity import IDENTITY_COLUMNS
from ippbench.provenance import provenance

log = logging.getLogger(__name__)

#: The version of the on-disk contract (files, columns, what the identity digests), recorded
#: in ``provenance.json``. A directory or table of another format is refused with the fix
#: (:data:`OLD_FORMAT_FIX`); directories written before the format was recorded are
#: format 1 (their rows do not record the planner's code or the raster's bytes).
RESULTS_FORMAT = 2
#: What to do with results of another format.
OLD_FORMAT_FIX = ("re-run the config with this ippbench (without hydra.run.dir it runs into "
                  "a new directory), or read the old results with the ippbench version that "
                  "wrote them")

#: Columns identifying a run, repeated on every row of both tables: names and versions,
#: and the identity of :func:`ippbench.identity.identity_columns` (row label, config hash,
#: resolved planner and formulation parameters, the planner's code, checkpoint and raster
#: checksums, mission hash).
RUN_KEYS = ("label", "planner", "planner_id", "planner_params", "planner_code",
            "checkpoint_sha256", "formulation", "formulation_id", "formulation_params",
            "mission", "terrain_sha256", "mission_hash", "feature", "protocol", "seed",
            "config_hash")
EPISODE_COLUMNS = (*RUN_KEYS, "mission_index", "f_th", "l_gp", "interesting_classes",
                   "terrain", "start_row", "start_col", "ii", "unc", "rmse", "mll", "miou",
                   "f1", "z_rms", "prior_rmse", "prior_mll", "prior_miou", "prior_f1",
                   "replan_time_median_s", "replan_time_mean_s", "n_steps",
                   "n_measurements", "flown_m", "zero_reward_steps", "roi_cells",
                   "budget_used_s", "budget_s")
STEP_COLUMNS = (*RUN_KEYS, "mission_index", "step", "budget_used_s", "unc", "rmse", "mll",
                "miou", "f1", "replan_time_s", "action", "row", "col", "zero_reward",
                "capture_budget_s", "capture_unc")
#: Seconds of finished missions the journal may hold before both tables are rewritten
#: (module docstring). Rewriting them costs about 40 ms at 100 missions, so this bounds that
#: cost to a fraction of a percent of a run, and how late a reader of the tables is.
TABLES_EVERY_S = 10.0
#: Config keys that may change between invocations of one run directory.
RESUMABLE_KEYS = ("n_missions", "progress", "results_dir")


def parquet_bytes(df: pd.DataFrame) -> bytes:
    """``df`` serialised as a Parquet file (no index)."""
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    return buf.getvalue()


def atomic_write_parquet(path: Path, df: pd.DataFrame) -> None:
    """Write ``df`` to ``path`` as Parquet, atomically and durably (see
    :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, parquet_bytes(df))


def _comparable(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` without what may change between invocations of one run: the
    :data:`RESUMABLE_KEYS` and ``planner.label`` (a relabel rewrites the rows' label)."""
    out = {k: v for k, v in config.items() if k not in RESUMABLE_KEYS}
    if isinstance(out.get("planner"), dict):
        out["planner"] = {k: v for k, v in out["planner"].items() if k != "label"}
    return out


def _planner_label(config: dict[str, Any]) -> Any:
    planner = config.get("planner")
    return planner.get("label") if isinstance(planner, dict) else None


def _diff(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for k in sorted(set(a) | set(b)):
            out += _diff(a.get(k, "<missing>"), b.get(k, "<missing>"), f"{prefix}{k}.")
        return out
    return [] if a == b else [f"{prefix[:-1]}: {a!r} -> {b!r}"]


#: Why rows with other values of these keys must not join this run (what changed).
CHANGED = {
    "checkpoint_sha256": "the policy file has changed since they were written, and the two "
                         "policies must not be mixed",
    "planner_code": "the planner's code (its distribution, version or source) has changed "
                    "since they were written, and results of two codes must not be mixed",
    "terrain_sha256": "the raster file's bytes have changed since they were written, and "
                      "missions of two terrains must not be mixed",
}
#: Name of the lock file inside a run directory (held by the one process writing it).
LOCK_NAME = ".ippbench.lock"
#: The files a run directory is made of.
RUN_FILES = ("config.yaml", "provenance.json", "episodes.parquet", "steps.parquet")
#: The recovery every refusal of a damaged directory ends with.
RECOVER = ("move or remove the directory to start the run afresh, or choose another "
           "hydra.run.dir")


class RunStore:
    """Reads and writes the tables of one run directory (see the module docstring).

    Usage::

        with RunStore(run_dir) as store:      # takes the directory's lock
            done = store.open(config, seed, argv, run_keys)
            store.append(episode, steps)      # for every finished mission

    While a store is open its process holds an exclusive lock on ``<run_dir>/.ippbench.lock``
    (:mod:`filelock`, an OS lock the kernel drops when the process dies, so a killed run
    never leaves a stale lock). A second writer is refused at once rather than waiting:
    two processes appending to one directory would overwrite each other's missions.

    :meth:`open` adopts an existing directory only if its files agree with each other and
    with the config (:meth:`check_directory`); every disagreement is an
    :class:`~ippbench.errors.IppbenchError` that says what is wrong and how to recover.
    """

    def __init__(self, run_dir: str | Path) -> None:
        self.dir = Path(run_dir)
        self.episodes_path = self.dir / "episodes.parquet"
        self.steps_path = self.dir / "steps.parquet"
        self.config_path = self.dir / "config.yaml"
        self.provenance_path = self.dir / "provenance.json"
        self.lock_path = self.dir / LOCK_NAME
        self.journal_path = self.dir / journal.JOURNAL_NAME
        self._episodes = pd.DataFrame(columns=list(EPISODE_COLUMNS))
        self._steps = pd.DataFrame(columns=list(STEP_COLUMNS))
        #: Finished missions appended since the frames were last merged (episode, steps).
        self._pending: list[tuple[pd.DataFrame, pd.DataFrame]] = []
        self._unwritten = False  # the frames hold missions the tables on disk do not
        self._written_at = time.monotonic()
        self._opened = False
        self._lock: Any = None
        self._old_config: dict[str, Any] = {}
        #: The label the rows had before :meth:`open` relabelled them, else ``None``.
        self.relabelled_from: str | None = None

    # --- lock ---------------------------------------------------------------------------
    def lock(self) -> None:
        """Create the directory if needed and take its exclusive lock (without waiting).

        Raises:
            IppbenchError: If another process holds the lock, or the directory cannot be
                created or written.
        """
        from filelock import FileLock, Timeout

        if self._lock is not None:
            return
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            lock = FileLock(self.lock_path)
            lock.acquire(timeout=0)
        except Timeout:
            raise IppbenchError(
                f"run directory {str(self.dir)!r} is in use by another ippbench process (it "
                f"holds {LOCK_NAME}); wait for that run to finish, or choose another "
                "hydra.run.dir") from None
        except OSError as exc:
            raise io_error("cannot create the run directory", self.dir, exc) from None
        self._lock = lock

    def close(self) -> None:
        """Write the tables if an opened run left missions in the journal only
        (:meth:`write_tables`), then release the lock (the lock file stays: deleting it would
        race a new writer)."""
        try:
            if self._opened:
                self.write_tables()
        finally:
            self._opened = False
            if self._lock is not None:
                self._lock.release()
                self._lock = None

    @property
    def episodes(self) -> pd.DataFrame:
        """Every finished mission of the run so far, by mission index (written to the
        tables or still in the journal only)."""
        self._merge_pending()
        return self._episodes

    @property
    def steps(self) -> pd.DataFrame:
        """The step rows of :attr:`episodes`' missions, by mission index and step."""
        self._merge_pending()
        return self._steps

    def __enter__(self) -> RunStore:
        self.lock()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- integrity ----------------------------------------------------------------------
    def _refuse(self, what: str) -> IppbenchError:
        return IppbenchError(f"run directory {str(self.dir)!r} {what}; {RECOVER}")

    def check_config(self, config: dict[str, Any]) -> bool:
        """Whether the directory already holds this config's run; refuse anything else.

        Returns:
            ``True`` if the run is being resumed (``config.yaml`` exists and matches).

        Raises:
            IppbenchError: If ``config.yaml`` is missing while results exist, is not valid
                YAML, or holds a different config.
        """
        present = [n for n in (*RUN_FILES[1:], journal.JOURNAL_NAME)
                   if (self.dir / n).exists()]
        if not self.config_path.exists():
            if present:
                raise self._refuse(
                    f"holds {', '.join(present)} but no config.yaml, so nothing shows which "
                    "config those results belong to (restore config.yaml if you have it)")
            return False
        try:
            old = yaml.safe_load(self.config_path.read_text())
        except yaml.YAMLError as exc:
            where = getattr(exc, "problem_mark", None)
            line = f" (line {where.line + 1})" if where is not None else ""
            raise self._refuse(f"has a config.yaml that is not valid YAML{line}: "
                               f"{getattr(exc, 'problem', None) or exc}") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise self._refuse(f"has an unreadable config.yaml ({exc})") from None
        if not isinstance(old, dict):
            raise self._refuse("has a config.yaml that does not hold a config mapping "
                               f"(found {type(old).__name__})")
        self._old_config = old
        diff = _diff(_comparable(old), _comparable(config))
        if diff:
            raise IppbenchError(f"run directory {str(self.dir)!r} holds results of a different "
                                f"config ({'; '.join(diff[:5])}); choose another "
                                "hydra.run.dir or remove the directory")
        return True

    def _read_provenance(self, has_results: bool) -> dict[str, Any] | None:
        """The recorded provenance (``None`` if there is none yet); refuse a damaged one."""
        if not self.provenance_path.exists():
            if has_results:
                raise self._refuse("holds results but no provenance.json, the record of the "
                                   "code and libraries that made them (restore it if you "
                                   "have it)")
            return None
        try:
            prov = json.loads(self.provenance_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise self._refuse(f"has a provenance.json that is not valid JSON ({exc})") \
                from None
        if not isinstance(prov, dict) or not isinstance(prov.get("invocations"), list):
            raise self._refuse("has a provenance.json without the list of 'invocations' an "
                               "ippbench run writes")
        found = prov.get("results_format", 1)
        if found != RESULTS_FORMAT:
            raise IppbenchError(
                f"run directory {str(self.dir)!r} holds results format {found!r} (an older "
                f"ippbench, whose rows do not record the planner's code and the raster's "
                f"bytes); this version writes format {RESULTS_FORMAT}: {OLD_FORMAT_FIX}")
        return prov

    def _read_table(self, path: Path, columns: tuple[str, ...]) -> pd.DataFrame | None:
        """The table at ``path`` (``None`` if absent) with exactly ``columns``."""
        if not path.exists():
            return None
        try:
            df = pd.read_parquet(path)
        except Exception as exc:  # pyarrow raises several types for a damaged file
            raise self._refuse(f"has an unreadable {path.name} ({exc})") from None
        missing = [c for c in columns if c not in df]
        extra = [c for c in df if c not in columns]
        if missing or extra:
            raise self._refuse(
                f"has {path.name} with other columns than this ippbench version writes "
                f"(missing: {', '.join(missing) or 'none'}; unexpected: "
                f"{', '.join(extra) or 'none'})")
        return df[list(columns)]

    def _check_keys(self, df: pd.DataFrame, name: str, run_keys: dict[str, Any]) -> None:
        """Every row carries this run's keys (a table copied in from another run does not,
        nor do rows of a policy file since replaced at the same path)."""
        for key in (k for k in RUN_KEYS if k in run_keys):
            value = run_keys[key]
            bad = df[key] != value
            if bad.any():
                found = df.loc[bad, key].iloc[0]
                why = CHANGED.get(key, "so they belong to another run")
                raise self._refuse(f"has {int(bad.sum())} rows in {name} with {key}={found!r} "
                                   f"where this run has {key}={value!r}: {why}")

    def check_tables(self, episodes: pd.DataFrame | None, steps: pd.DataFrame | None,
                     run_keys: dict[str, Any]) -> tuple[pd.DataFrame, pd.DataFrame]:
        """Check that both tables describe the same finished missions of this run.

        Every finished mission (a row of ``episodes``) has its steps ``0..n_steps`` in
        ``steps``, and ``steps`` holds no other mission, except at most one: the one whose
        steps were written when the run was stopped before its episode row (the tables are
        written steps first). Its steps are dropped here, and it is run again.

        Returns:
            The two tables, ``steps`` without the interrupted mission's rows.

        Raises:
            IppbenchError: On any other disagreement, naming the missions.
        """
        if episodes is None and steps is not None and steps["mission_index"].nunique() > 1:
            raise self._refuse("holds steps.parquet but no episodes.parquet, the table of "
                               "finished missions (restore it if you have it)")
        episodes = self.episodes if episodes is None else episodes
        if len(episodes) and steps is None:
            raise self._refuse(f"holds {len(episodes)} finished missions in episodes.parquet "
                               "but no steps.parquet (restore it if you have it)")
        steps = self.steps if steps is None else steps
        self._check_keys(episodes, "episodes.parquet", run_keys)
        self._check_keys(steps, "steps.parquet", run_keys)
        dup = episodes["mission_index"][episodes["mission_index"].duplicated()]
        if len(dup):
            raise self._refuse(f"has missions {_ids(dup)} twice in episodes.parquet")
        done = set(episodes["mission_index"].astype(int))
        in_steps = set(steps["mission_index"].astype(int))
        lost = sorted(done - in_steps)
        if lost:
            raise self._refuse(f"has no steps in steps.parquet for finished missions "
                               f"{_ids(lost)} (restore steps.parquet if you have it)")
        orphans = sorted(in_steps - done)
        if len(orphans) > 1:
            raise self._refuse(f"has steps for missions {_ids(orphans)} that are not in "
                               "episodes.parquet (restore episodes.parquet if you have it)")
        steps = steps[steps["mission_index"].isin(done)]
        per = steps.groupby("mission_index")["step"].agg(["count", "nunique", "min", "max"])
        want = episodes.set_index("mission_index")["n_steps"].astype(int).reindex(per.index)
        bad = per[(per["count"] != want + 1) | (per["nunique"] != want + 1)
                  | (per["min"] != 0) | (per["max"] != want)]
        if len(bad):
            i = int(bad.index[0])
            raise self._refuse(
                f"has {int(bad.loc[i, 'count'])} step rows for mission {i} in steps.parquet, "
                f"whose episode has n_steps={int(want[i])} (steps 0..{int(want[i])} "
                f"expected; {len(bad)} mission(s) disagree)")
        return episodes.reset_index(drop=True), steps.reset_index(drop=True)

    def _remove_stale_temporaries(self) -> None:
        """Delete temporary files of writes killed before their rename (we hold the lock,
        so no other writer's temporaries can be among them)."""
        for name in RUN_FILES:
            for tmp in self.dir.glob(f".{name}.*.tmp"):
                tmp.unlink(missing_ok=True)

    # --- open / append ------------------------------------------------------------------
    def open(self, config: dict[str, Any], root_seed: int, argv: list[str],
             run_keys: dict[str, Any] | None = None,
             record: dict[str, Any] | None = None) -> set[int]:
        """Lock the directory, create or resume the run, return the finished missions.

        Args:
            config: The resolved config (``RESUMABLE_KEYS`` are not compared or stored).
            root_seed: Recorded in a new ``provenance.json``.
            argv: This invocation's arguments, appended to ``provenance.json``.
            run_keys: Column values every row of this run carries (:data:`RUN_KEYS`); rows
                that differ are refused, except in ``label``: rows under another label
                are relabelled (``relabelled_from`` then names the old label). ``None``:
                not checked.
            record: Plain data a new ``provenance.json`` records besides
                :func:`~ippbench.provenance.provenance` (the planner's distribution,
                version and code digest, the checkpoint and raster checksums).

        Returns:
            Indices of the missions already in ``episodes.parquet``.

        Raises:
            IppbenchError: If the directory is locked by another process, does not agree
                with itself or with ``config`` (nothing is written then), or cannot be
                written.
        """
        self.lock()
        # the format first: an older directory is refused for what it is, not for its config
        prov = self._read_provenance(self.episodes_path.exists() or self.steps_path.exists()
                                     or self.journal_path.exists())
        resumed = self.check_config(config)
        run_keys = dict(run_keys or {})
        label = run_keys.pop("label", None)  # may change: a relabel, checked below
        episodes, steps, replayed = self._with_journal(
            self._read_table(self.episodes_path, EPISODE_COLUMNS),
            self._read_table(self.steps_path, STEP_COLUMNS))
        episodes, steps = self.check_tables(episodes, steps, run_keys)
        self._remove_stale_temporaries()
        old_labels = sorted(set(episodes["label"].dropna()) - {label}) if label else []
        self.relabelled_from = old_labels[0] if old_labels else None
        if not resumed or _planner_label(self._old_config) != _planner_label(config):
            self._write(self.config_path, yaml.safe_dump(
                {k: v for k, v in config.items() if k not in RESUMABLE_KEYS},
                sort_keys=False).encode())
        prov = prov or {"results_format": RESULTS_FORMAT, **provenance(root_seed),
                        **(record or {}), "invocations": []}
        if record and not (len(episodes) or len(steps)):
            prov.update(record)  # no rows yet: what this invocation runs is the record
        prov["invocations"].append({"time_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                                    "argv": argv, "resumed": resumed,
                                    "n_missions": config.get("n_missions"),
                                    **({"relabelled_from": self.relabelled_from}
                                       if self.relabelled_from else {})})
        self._write(self.provenance_path, json.dumps(prov, indent=2).encode())
        relabel = False
        if label is not None and (len(episodes) or len(steps)):
            relabel = bool(self.relabelled_from) or bool((steps["label"] != label).any())
            episodes, steps = episodes.assign(label=label), steps.assign(label=label)
        self._episodes, self._steps = episodes, steps
        self._unwritten, self._opened = replayed or relabel, True
        self.write_tables()  # the journal's missions (and a relabel) into the tables
        return set(self._episodes["mission_index"].astype(int))

    def _with_journal(self, episodes: pd.DataFrame | None, steps: pd.DataFrame | None
                      ) -> tuple[pd.DataFrame | None, pd.DataFrame | None, bool]:
        """The tables read from disk with the journal's missions that they lack added.

        The journal holds the missions finished since the tables were last written; the
        tables may hold some of them already (a stop between writing the tables and deleting
        the journal), and ``steps`` may hold the steps of some without their episode rows (a
        stop between the two tables' writes): the journal's rows replace those.

        Returns:
            The two tables (``None`` where neither the file nor the journal has rows) and
            whether the journal added any mission.
        """
        records, dropped = journal.read(self.journal_path)
        if dropped:
            log.warning("%s: %d cut-off line(s) at the end of %s dropped (a write stopped "
                        "half-way); that mission is run again", self.dir, dropped,
                        journal.JOURNAL_NAME)
        done = set() if episodes is None else set(episodes["mission_index"].astype(int))
        new = {int(ep["mission_index"]): (ep, st) for ep, st in records
               if int(ep["mission_index"]) not in done}
        if not new:
            return episodes, steps, False
        if steps is not None:
            steps = steps[~steps["mission_index"].isin(list(new))]
        frames = [_frames(ep, st) for ep, st in new.values()]
        episodes, steps = _concat_sorted(
            episodes if episodes is not None else self._episodes,
            steps if steps is not None else self._steps, frames)
        return episodes, steps, True

    def _merge_pending(self) -> None:
        """Move the appended missions into the in-memory frames."""
        if self._pending:
            self._episodes, self._steps = _concat_sorted(self._episodes, self._steps,
                                                         self._pending)
            self._pending = []
            self._unwritten = True

    def write_tables(self) -> None:
        """Rewrite both tables if they lack a finished mission (steps first, so a stop
        between the two writes leaves steps without episode rows, which the journal and
        :meth:`check_tables` resolve), then delete the journal.

        Raises:
            IppbenchError: If a table cannot be written or the journal deleted (the
                journal then still holds the missions).
        """
        self._merge_pending()
        if self._unwritten:
            self._write(self.steps_path, parquet_bytes(self._steps))
            self._write(self.episodes_path, parquet_bytes(self._episodes))
            self._unwritten = False
        try:
            journal.remove(self.journal_path)
        except OSError as exc:
            raise io_error("cannot delete", self.journal_path, exc) from None
        self._written_at = time.monotonic()

    def _write(self, path: Path, data: bytes) -> None:
        try:
            atomic_write_bytes(path, data)
        except OSError as exc:
            raise io_error("cannot write", path, exc) from None

    def append(self, episode: dict[str, Any], steps: list[dict[str, Any]]) -> None:
        """Add one finished mission: append it to the journal, on disk before this returns,
        and rewrite the tables if they were last written :data:`TABLES_EVERY_S` ago.

        Raises:
            IppbenchError: If the store is not open, or the journal or a table cannot be
                written.
        """
        if self._lock is None or not self._opened:
            raise RuntimeError("RunStore.append() before open()")
        line = journal.encode(episode, steps)
        frames = _frames(episode, steps)
        try:
            journal.append(self.journal_path, line)
        except OSError as exc:
            raise io_error("cannot write", self.journal_path, exc) from None
        self._pending.append(frames)
        if time.monotonic() - self._written_at >= TABLES_EVERY_S:
            self.write_tables()


def _frames(episode: dict[str, Any], steps: list[dict[str, Any]]
            ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One mission's episode row and step rows as frames with the tables' columns."""
    return (pd.DataFrame([episode], columns=list(EPISODE_COLUMNS)),
            pd.DataFrame(steps, columns=list(STEP_COLUMNS)))


def _concat_sorted(episodes: pd.DataFrame, steps: pd.DataFrame,
                   missions: list[tuple[pd.DataFrame, pd.DataFrame]]
                   ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``episodes`` and ``steps`` with the ``missions``' frames added, sorted by mission
    index (and step). Empty frames are left out of the concatenation, whose column types
    they would otherwise decide."""
    frames_e = [f for f in (episodes, *(e for e, _ in missions)) if len(f)]
    frames_s = [f for f in (steps, *(s for _, s in missions)) if len(f)]
    if frames_e:
        episodes = pd.concat(frames_e, ignore_index=True).sort_values(
            "mission_index", kind="stable", ignore_index=True)
    if frames_s:
        steps = pd.concat(frames_s, ignore_index=True).sort_values(
            ["mission_index", "step"], kind="stable", ignore_index=True)
    return episodes, steps


def _ids(indices: Any) -> str:
    """``[0, 3, 5]``, or the first few and a count."""
    ids = [int(i) for i in indices]
    return str(ids) if len(ids) <= 8 else f"[{', '.join(map(str, ids[:8]))}, ...] ({len(ids)})"


def load_episodes(paths: list[Path]) -> pd.DataFrame:
    """Every ``episodes.parquet`` under ``paths`` (directories are searched recursively,
    files taken as they are), pooled by run identity
    (:func:`ippbench.aggregate.merge_by_identity`): a mission found in two places (one
    sweep split over machines, the same run copied or re-run elsewhere) counts once.

    Raises:
        IppbenchError: A path that does not exist, no file found, an unreadable file, a
            file of an older results format (rows without the identity columns), or one
            mission with different values in two places.
    """
    from ippbench.aggregate import merge_by_identity

    for p in paths:
        if not Path(p).exists():
            raise IppbenchError(f"{str(p)!r} does not exist")
    found = [f for p in paths for f in (sorted(Path(p).rglob("episodes.parquet"))
                                        if Path(p).is_dir() else [Path(p)])]
    files, seen = [], set()
    for f in found:  # one file reached through two paths (DIR and DIR/sub) is read once
        if f.resolve() not in seen:
            seen.add(f.resolve())
            files.append(f)
    if not files:
        raise IppbenchError(f"no episodes.parquet under {', '.join(map(str, paths))}")
    tables = []
    for f in files:
        try:
            df = pd.read_parquet(f)
        except Exception as exc:  # pyarrow raises several types for a damaged file
            raise IppbenchError(f"cannot read {str(f)!r}: {exc}") from None
        missing = [c for c in IDENTITY_COLUMNS if c not in df]
        if missing:
            raise IppbenchError(
                f"{str(f)!r} was written by an older ippbench (results format before "
                f"{RESULTS_FORMAT}: its rows lack {', '.join(missing)}, which say which "
                f"code and data made them); {OLD_FORMAT_FIX}")
        tables.append((str(f), df))
    return merge_by_identity(tables)
