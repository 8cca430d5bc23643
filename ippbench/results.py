"""The results store of one run directory.

Layout (see ``results/README.md`` for the column schema)::

    <run_dir>/
        config.yaml        the resolved run config (minus n_missions / progress)
        provenance.json    package version, git commit + dirty flag, library versions, host,
                           root seed, and one entry per invocation (start/resume)
        episodes.parquet   one row per finished mission
        steps.parquet      one row per executed step (step 0 = the prior, at budget 0)

Every file is written atomically (temporary file in the same folder + ``os.replace``), and
``episodes.parquet`` is rewritten after every finished mission, so an interrupted run loses
at most the mission in flight. Re-running the same config in the same directory resumes: it
skips the missions already in ``episodes.parquet``. A directory that holds results of a
*different* config is refused rather than mixed.
"""

from __future__ import annotations

import json
import os
import platform
import socket
import subprocess
import tempfile
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from ippbench.errors import IppbenchError

#: Columns identifying a run, repeated on every row of both tables.
RUN_KEYS = ("planner", "planner_id", "formulation", "formulation_id", "mission", "feature",
            "protocol", "seed")
EPISODE_COLUMNS = (*RUN_KEYS, "mission_index", "f_th", "l_gp", "interesting_classes",
                   "terrain", "start_row", "start_col", "ii", "unc", "rmse", "mll", "miou",
                   "f1", "prior_rmse", "prior_mll", "prior_miou", "prior_f1",
                   "replan_time_median_s", "replan_time_mean_s", "n_steps",
                   "n_measurements", "roi_cells",
                   "budget_used_s", "budget_s")
STEP_COLUMNS = (*RUN_KEYS, "mission_index", "step", "budget_used_s", "unc", "rmse", "mll",
                "miou", "f1", "replan_time_s", "action", "row", "col")
#: Config keys that may change between invocations of one run directory.
RESUMABLE_KEYS = ("n_missions", "progress", "results_dir")
LIBRARIES = ("numpy", "scipy", "pandas", "pyarrow", "hydra-core", "omegaconf", "cma",
             "gymnasium", "torch", "stable-baselines3", "sb3-contrib")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (never leaves a half-written file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_parquet(path: Path, df: pd.DataFrame) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        df.to_parquet(tmp, index=False)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def git_state(repo: Path) -> dict[str, Any]:
    """Commit hash and dirty flag of the source tree, or ``None`` outside a git checkout."""
    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(repo), *args], capture_output=True,
                                 text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    dirty = None if commit is None else bool(git("status", "--porcelain", "--untracked-files=no"))
    return {"commit": commit, "dirty": dirty}


def provenance(root_seed: int) -> dict[str, Any]:
    """Facts needed to reproduce a run: versions, source commit, host, seed."""
    libs = {}
    for lib in LIBRARIES:
        try:
            libs[lib] = version(lib)
        except PackageNotFoundError:
            libs[lib] = None
    from ippbench import __version__

    return {"ippbench": __version__, "git": git_state(Path(__file__).resolve().parents[1]),
            "python": platform.python_version(), "platform": platform.platform(),
            "host": socket.gethostname(), "libraries": libs, "root_seed": int(root_seed)}


def _diff(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for k in sorted(set(a) | set(b)):
            out += _diff(a.get(k, "<missing>"), b.get(k, "<missing>"), f"{prefix}{k}.")
        return out
    return [] if a == b else [f"{prefix[:-1]}: {a!r} -> {b!r}"]


class RunStore:
    """Reads and writes the tables of one run directory (see the module docstring)."""

    def __init__(self, run_dir: str | Path) -> None:
        self.dir = Path(run_dir)
        self.episodes_path = self.dir / "episodes.parquet"
        self.steps_path = self.dir / "steps.parquet"
        self.config_path = self.dir / "config.yaml"
        self.provenance_path = self.dir / "provenance.json"
        self.episodes = pd.DataFrame(columns=list(EPISODE_COLUMNS))
        self.steps = pd.DataFrame(columns=list(STEP_COLUMNS))

    def check_config(self, config: dict[str, Any]) -> bool:
        """Whether the directory already holds this config's run; refuse a different one.

        Returns:
            ``True`` if the run is being resumed.

        Raises:
            IppbenchError: If the directory holds results of a different config.
        """
        if not self.config_path.exists():
            return False
        old = yaml.safe_load(self.config_path.read_text()) or {}
        strip = {k: v for k, v in config.items() if k not in RESUMABLE_KEYS}
        old = {k: v for k, v in old.items() if k not in RESUMABLE_KEYS}
        diff = _diff(old, strip)
        if diff:
            raise IppbenchError(f"run directory {str(self.dir)!r} holds results of a different "
                                f"config ({'; '.join(diff[:5])}); choose another "
                                "hydra.run.dir or remove the directory")
        return True

    def open(self, config: dict[str, Any], root_seed: int, argv: list[str]) -> set[int]:
        """Create or resume the run; return the mission indices already finished."""
        resumed = self.check_config(config)
        self.dir.mkdir(parents=True, exist_ok=True)
        if not resumed:
            atomic_write_bytes(self.config_path, yaml.safe_dump(
                {k: v for k, v in config.items() if k not in RESUMABLE_KEYS},
                sort_keys=False).encode())
        prov = json.loads(self.provenance_path.read_text()) if self.provenance_path.exists() \
            else {**provenance(root_seed), "invocations": []}
        prov["invocations"].append({"time_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                                    "argv": argv, "resumed": resumed,
                                    "n_missions": config.get("n_missions")})
        atomic_write_bytes(self.provenance_path, json.dumps(prov, indent=2).encode())
        if self.episodes_path.exists():
            try:
                self.episodes = pd.read_parquet(self.episodes_path)
                self.steps = pd.read_parquet(self.steps_path) if self.steps_path.exists() \
                    else self.steps
            except Exception as exc:
                raise IppbenchError(f"cannot read results in {str(self.dir)!r}: {exc}") from None
            done = set(self.episodes["mission_index"].astype(int))
            # steps of a mission whose episode row never landed are from an interrupted write
            self.steps = self.steps[self.steps["mission_index"].isin(done)]
        return set(self.episodes["mission_index"].astype(int)) if len(self.episodes) else set()

    def append(self, episode: dict[str, Any], steps: list[dict[str, Any]]) -> None:
        """Add one finished mission and rewrite both tables atomically (steps first)."""
        ep = pd.DataFrame([episode], columns=list(EPISODE_COLUMNS))
        st = pd.DataFrame(steps, columns=list(STEP_COLUMNS))
        frames_e = [f for f in (self.episodes, ep) if len(f)]
        frames_s = [f for f in (self.steps, st) if len(f)]
        self.episodes = pd.concat(frames_e, ignore_index=True).sort_values(
            "mission_index", kind="stable", ignore_index=True)
        self.steps = pd.concat(frames_s, ignore_index=True).sort_values(
            ["mission_index", "step"], kind="stable", ignore_index=True)
        atomic_write_parquet(self.steps_path, self.steps)
        atomic_write_parquet(self.episodes_path, self.episodes)
