"""The reference rows of a paper table: its planners' per-mission results, shipped as data.

A table's reference rows are the episode rows (and the steps the Unc. curves need) of a
finished ``ippbench reproduce TABLE`` run, written by ``ippbench reproduce TABLE
--export-reference`` into ``<root>/<table>/`` (default root: the package data folder
``ippbench/data/reference/``)::

    <root>/<table>/
        episodes.parquet   one row per mission of every reference planner:
                           :data:`EPISODE_COLUMNS` (what tables, paired differences and
                           figures read)
        steps.parquet      one row per executed step: :data:`STEP_COLUMNS` (the curves)
        manifest.json      the format, the SHA-256 and row count of each file, the code
                           that exported them and the code that ran them, the profile
                           (root seeds, missions per seed and cell), and every mission
                           cell with its mission hash (:func:`ippbench.identity.mission_hash`)

:func:`load_reference` verifies every file's SHA-256 against the manifest before reading
it and refuses, in one line, a missing manifest, a damaged file or another format;
:func:`check_missions` refuses a run whose missions are not those of the rows. Nothing here
runs a mission: this module only writes, verifies and reads the rows.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ippbench.atomic import atomic_write_bytes
from ippbench.digest import sha256_file
from ippbench.errors import IppbenchError, io_error
from ippbench.resources import package_path

#: The version of the folder's contract (files, columns, manifest keys).
REFERENCE_FORMAT = 1
MANIFEST = "manifest.json"
#: Episode columns kept: the identity columns that keep variants apart and pair missions
#: (:data:`ippbench.aggregate.VARIANT_KEYS`, :data:`ippbench.aggregate.PAIR_KEYS`), the
#: metrics, and what the tables' notes and the curves read (empty ROIs, calibration, steps
#: without signal, the budget).
EPISODE_COLUMNS = ("label", "planner", "planner_id", "planner_params", "planner_code",
                   "checkpoint_sha256", "formulation", "formulation_id",
                   "formulation_params", "mission", "terrain_sha256", "mission_hash",
                   "feature", "protocol", "seed", "config_hash", "mission_index", "ii",
                   "unc", "rmse", "mll", "miou", "f1", "z_rms", "prior_rmse",
                   "replan_time_median_s", "n_steps", "zero_reward_steps", "roi_cells",
                   "budget_s")
#: Step columns kept: a step's variant and mission, and the Unc. after it against the
#: budget used (:mod:`ippbench.figures.curves`; ``planner`` and ``budget_s`` come from the
#: episode rows).
STEP_COLUMNS = ("mission", "protocol", "label", "formulation", "seed", "mission_index",
                "config_hash", "step", "budget_used_s", "unc")
#: Columns naming one mission cell of a table.
CELL_KEYS = ("mission", "feature", "protocol", "mission_hash", "terrain_sha256")


def default_root() -> Path:
    """The shipped reference rows: ``ippbench/data/reference/`` (package data)."""
    return package_path("ippbench", "data", "reference")


def regenerate_hint(table: str) -> str:
    """How to make a table's reference rows (the fix every refusal here names)."""
    return (f"make them with `ippbench reproduce {table} --out DIR` (every reference "
            f"planner, the full profile) and then `ippbench reproduce {table} --out DIR "
            "--export-reference`")


@dataclass(frozen=True)
class ReferenceRows:
    """A table's verified reference rows.

    Attributes:
        table: ``table1`` | ``table2`` | ``table3``.
        folder: Where they were read from.
        manifest: ``manifest.json`` as a dict.
        episodes: :data:`EPISODE_COLUMNS`, one row per mission and reference variant.
        steps: :data:`STEP_COLUMNS`, one row per step of those missions.
    """

    table: str
    folder: Path
    manifest: dict[str, Any]
    episodes: pd.DataFrame
    steps: pd.DataFrame

    @property
    def seeds(self) -> list[int]:
        return [int(s) for s in self.manifest["profile"]["seeds"]]

    @property
    def n_missions(self) -> int:
        return int(self.manifest["profile"]["n_missions"])

    def cells(self) -> list[dict[str, str]]:
        """The mission cells (:data:`CELL_KEYS`), in the manifest's order."""
        return [dict(c) for c in self.manifest["cells"]]

    def covering(self, seeds: list[int], n_missions: int) -> tuple[pd.DataFrame, pd.DataFrame]:
        """The episode and step rows of root seeds ``seeds`` and mission indices below
        ``n_missions``.

        Raises:
            IppbenchError: If the rows do not cover that profile.
        """
        if not set(seeds) <= set(self.seeds) or n_missions > self.n_missions:
            raise IppbenchError(
                f"the reference rows of {self.table} cover root seeds {self.seeds} x "
                f"{self.n_missions} missions per cell, not seeds {seeds} x {n_missions} "
                f"(use the profile they cover, e.g. --quick, or {regenerate_hint(self.table)})")

        def keep(df: pd.DataFrame) -> pd.DataFrame:
            return df[df["seed"].isin(seeds) & (df["mission_index"] < n_missions)] \
                .reset_index(drop=True)

        return keep(self.episodes), keep(self.steps)


def cells_of(episodes: pd.DataFrame) -> list[dict[str, str]]:
    """The distinct mission cells of ``episodes`` (:data:`CELL_KEYS`), sorted.

    Raises:
        IppbenchError: If one ``(mission, protocol)`` holds missions of two mission configs
            (two hashes: they cannot all be paired with one run).
    """
    cells = episodes[list(CELL_KEYS)].drop_duplicates().astype(str)
    cells = cells.sort_values(["mission", "protocol"], kind="stable")
    dup = cells[cells.duplicated(["mission", "protocol"], keep=False)]
    if len(dup):
        r = dup.iloc[0]
        raise IppbenchError(f"the rows of {r['mission']}/{r['protocol']} come from "
                            f"{len(dup)} mission configs (mission hashes "
                            f"{', '.join(sorted(dup['mission_hash']))}); reference rows "
                            "need one per cell")
    return cells.to_dict("records")


def write_reference(table: str, episodes: pd.DataFrame, steps: pd.DataFrame,
                    profile: dict[str, Any], root: Path, made_by: dict[str, Any]
                    ) -> list[Path]:
    """Write ``episodes`` and ``steps`` as the reference rows of ``table`` under ``root``.

    The files are written atomically, the manifest last: an export stopped part-way leaves
    files whose digests the old manifest does not vouch for, which :func:`load_reference`
    refuses.

    Args:
        table: The table's name (the folder's).
        episodes: The table's episode rows (at least :data:`EPISODE_COLUMNS`).
        steps: Their steps (at least :data:`STEP_COLUMNS`): steps ``0..n_steps`` of every
            episode row.
        profile: ``{"seeds": [...], "n_missions": N}``.
        root: The folder of all tables' reference rows.
        made_by: What made them, recorded as it is (the command, the code that exported
            them, the code that ran the results).

    Returns:
        The files written, the manifest last.

    Raises:
        IppbenchError: Steps that do not match the episodes, two mission configs in one
            cell, or a folder that cannot be written.
    """
    from ippbench.results import parquet_bytes

    eps = episodes[list(EPISODE_COLUMNS)].sort_values(
        ["mission", "protocol", "label", "formulation", "seed", "mission_index"],
        kind="stable", ignore_index=True)
    keys = ["config_hash", "mission_index"]
    st = steps[list(STEP_COLUMNS)].drop_duplicates([*keys, "step"]).merge(
        eps[keys], on=keys, how="inner")
    count = st.groupby(keys).size().rename("rows").reset_index().merge(
        eps[[*keys, "n_steps"]], on=keys, how="right")
    bad = count[count["rows"].fillna(0) != count["n_steps"] + 1]
    if len(bad):
        r = bad.iloc[0]
        raise IppbenchError(f"{len(bad)} episode(s) lack their steps (e.g. run "
                            f"{r['config_hash']} mission {int(r['mission_index'])}: "
                            f"{int(r['rows'] if pd.notna(r['rows']) else 0)} step rows for "
                            f"n_steps={int(r['n_steps'])}); export from the results folder "
                            "the table was run into")
    st = st.sort_values([*keys, "step"], kind="stable", ignore_index=True)
    folder = Path(root) / table
    data = {"episodes.parquet": parquet_bytes(eps), "steps.parquet": parquet_bytes(st)}
    manifest = {"reference_format": REFERENCE_FORMAT, "table": table,
                "profile": {"seeds": [int(s) for s in profile["seeds"]],
                            "n_missions": int(profile["n_missions"])},
                "made_by": made_by,
                "files": {name: {"sha256": hashlib.sha256(b).hexdigest(), "bytes": len(b),
                                 "rows": len(eps) if name.startswith("episodes") else len(st)}
                          for name, b in data.items()},
                "cells": cells_of(eps),
                "variants": eps.groupby(["label", "planner", "planner_id", "formulation"])
                .size().rename("episodes").reset_index().to_dict("records")}
    written = []
    try:
        for name, b in data.items():
            atomic_write_bytes(folder / name, b)
            written.append(folder / name)
        atomic_write_bytes(folder / MANIFEST,
                           (json.dumps(manifest, indent=2, default=int) + "\n").encode())
    except OSError as exc:
        raise io_error("cannot write the reference rows", folder, exc) from None
    return [*written, folder / MANIFEST]


def load_reference(table: str, root: Path | None = None) -> ReferenceRows:
    """The reference rows of ``table`` under ``root`` (default :func:`default_root`), every
    file checked against the manifest's SHA-256 before it is read.

    Raises:
        IppbenchError: No manifest (none shipped for the table), an unreadable manifest or
            one of another format, a file missing or whose SHA-256 differs (damaged).
    """
    folder = Path(root if root is not None else default_root()) / table
    path = folder / MANIFEST
    if not path.is_file():
        raise IppbenchError(f"no reference rows of {table} are shipped (no {str(path)!r}); "
                            f"{regenerate_hint(table)}")
    try:
        manifest = json.loads(path.read_text())
        files = manifest["files"]
        found = manifest.get("reference_format")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise IppbenchError(f"the reference manifest {str(path)!r} is unreadable "
                            f"({type(exc).__name__}: {exc}); {regenerate_hint(table)}") \
            from None
    if found != REFERENCE_FORMAT:
        raise IppbenchError(f"the reference rows in {str(folder)!r} are format {found!r}; "
                            f"this ippbench reads format {REFERENCE_FORMAT}: "
                            f"{regenerate_hint(table)}")
    tables = {}
    for name, columns in (("episodes.parquet", EPISODE_COLUMNS),
                          ("steps.parquet", STEP_COLUMNS)):
        f = folder / name
        want = files.get(name, {}).get("sha256")
        got = sha256_file(f) if f.is_file() else None
        if got != want:
            state = "missing" if got is None else \
                f"damaged (SHA-256 {got[:12]}…, the manifest says {str(want)[:12]}…)"
            raise IppbenchError(f"reference file {str(f)!r} is {state}; refusing to compare "
                                "with it: reinstall ippbench, or "
                                f"{regenerate_hint(table)}")
        tables[name] = pd.read_parquet(f, columns=list(columns))
    return ReferenceRows(table, folder, manifest, tables["episodes.parquet"],
                         tables["steps.parquet"])


def check_missions(ref: ReferenceRows, hashes: dict[tuple[str, str], str]) -> None:
    """Refuse a run whose missions are not the reference rows'.

    Args:
        ref: The reference rows.
        hashes: ``(mission, protocol) -> mission_hash`` of the run's cells.

    Raises:
        IppbenchError: A cell the rows do not hold, or one whose mission hash differs (the
            mission or protocol config, or a raster's bytes, are not those the rows flew).
    """
    have = {(c["mission"], c["protocol"]): c["mission_hash"] for c in ref.cells()}
    for (mission, protocol), h in hashes.items():
        want = have.get((mission, protocol))
        if want is None:
            raise IppbenchError(f"the reference rows of {ref.table} hold no {mission}/"
                                f"{protocol} cell (they hold "
                                f"{', '.join('/'.join(k) for k in have)})")
        if h != want:
            raise IppbenchError(
                f"the reference rows of {ref.table} were made with other missions: "
                f"{mission}/{protocol} has mission hash {want} there and {h} here (a "
                "mission.*/protocol.* override, another mission config or another raster "
                f"file); drop the override, or {regenerate_hint(ref.table)} with it")
