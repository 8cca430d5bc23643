"""What a result is a result *of*: the identity every row of a run carries.

A run directory is named by :func:`config_hash`, a digest of every config value that
changes results and of the code and data the config names: the planner's distribution,
version and code digest (:class:`PlannerIdentity`), a learned planner's policy file and a
raster terrain's file (their SHA-256). A different config, an edited planner, a swapped
checkpoint or a raster replaced at the same path therefore never lands in an existing run.
Every row of ``episodes.parquet`` and ``steps.parquet`` carries the columns of
:func:`identity_columns`, so results copied, pooled or tabulated far from their run
directory still say which variant made them; :mod:`ippbench.aggregate` keys on them and
refuses to pool two variants under one label.

This module is pure: it computes from plain values. The caller looks the planner up
(:func:`ippbench.registry.PlannerRegistry.identity`) and hashes the files; nothing here
imports a planner or the registry, or names one.
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

#: Top-level config keys that do not change what a run computes (not hashed, not compared).
NON_IDENTITY_KEYS = ("hydra", "n_missions", "progress", "results_dir")
#: The identity columns of every row (see :func:`identity_columns`).
IDENTITY_COLUMNS = ("label", "config_hash", "planner_params", "planner_code",
                    "checkpoint_sha256", "formulation_params", "terrain_sha256",
                    "mission_hash")


@dataclass(frozen=True)
class PlannerIdentity:
    """The code a planner's results follow, as plain values.

    Attributes:
        id: Versioned planner id, ``NAME-vVERSION`` (``Planner.id``).
        distribution: The installed distribution that provides the planner's module
            (``ippbench`` for the built-in planners); ``""`` for code on ``sys.path``
            that no distribution installed.
        distribution_version: That distribution's version (``""`` without one).
        code_sha256: Hex SHA-256 of the source that defines the planner
            (:func:`ippbench.codedigest.planner_code_sha256`).
    """

    id: str
    distribution: str
    distribution_version: str
    code_sha256: str

    def as_json(self) -> str:
        """The ``planner_code`` column: canonical JSON of :attr:`distribution`,
        :attr:`distribution_version` and :attr:`code_sha256` (the id has its own column)."""
        data = asdict(self)
        del data["id"]
        return canonical_json(data)


def canonical_json(obj: Any) -> str:
    """``obj`` as compact JSON with sorted keys: equal values give equal strings."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def digest(data: Any) -> str:
    """8-hex digest of ``data`` (its :func:`canonical_json`): names of run directories and
    missions."""
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()[:8]


def identity_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """``config`` without the keys that do not change results: :data:`NON_IDENTITY_KEYS` and
    ``planner.label`` (a name for the variant, not part of it)."""
    data = {k: copy.deepcopy(v) for k, v in config.items() if k not in NON_IDENTITY_KEYS}
    if isinstance(data.get("planner"), dict):
        data["planner"].pop("label", None)
    return data


def config_hash(config: Mapping[str, Any], planner: PlannerIdentity,
                checkpoint_sha256: str = "", terrain_sha256: str = "") -> str:
    """8-hex digest naming a run directory.

    Args:
        config: The run config as plain data (``planner``, ``formulation``, ``mission``,
            ``protocol``, ``seed``, ...; :data:`NON_IDENTITY_KEYS` and the label ignored).
        planner: The planner's code identity.
        checkpoint_sha256: The policy file's SHA-256 (``""``: not a learned planner).
        terrain_sha256: The raster terrain file's SHA-256 (``""``: synthetic terrain).
    """
    return digest({"config": identity_config(config), "planner": asdict(planner),
                   "checkpoint_sha256": checkpoint_sha256, "terrain_sha256": terrain_sha256})


def mission_hash(config: Mapping[str, Any], terrain_sha256: str = "") -> str:
    """8-hex digest of the missions themselves: the mission and protocol config and the
    raster file's bytes (``terrain_sha256``; ``""``: synthetic). Two runs with equal
    ``(mission_hash, seed, mission_index)`` flew the same terrain, start and noise, so their
    results may be paired."""
    return digest({"mission": config.get("mission"), "protocol": config.get("protocol"),
                   "terrain_sha256": terrain_sha256})


def formulation_params(formulation: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters that apply to the formulation ``formulation["name"]`` (``ours``:
    ``normalise``; ``prev``: ``beta`` and ``undecided_margin``): what
    :func:`ippbench.formulations.make_formulation` takes besides the name and the spec."""
    if formulation["name"] == "ours":
        return {"normalise": formulation["normalise"]}
    return {"beta": formulation["beta"], "undecided_margin": formulation["undecided_margin"]}


def planner_label(config: Mapping[str, Any]) -> str:
    """The row label of a run: ``planner.label``, or the planner's name when unset."""
    planner = config["planner"]
    return str(planner.get("label") or planner["name"])


def identity_columns(config: Mapping[str, Any], planner_params: Mapping[str, Any],
                     planner: PlannerIdentity, checkpoint_sha256: str = "",
                     terrain_sha256: str = "") -> dict[str, str]:
    """The identity columns of every row of a run (:data:`IDENTITY_COLUMNS`).

    Args:
        config: The resolved run config as plain data (``planner``, ``formulation``,
            ``mission``, ``protocol``, ``seed``, ...).
        planner_params: The planner's resolved hyperparameters (``Planner.get_params()``).
        planner: The planner's code identity.
        checkpoint_sha256: The policy file's SHA-256 (``""``: not a learned planner).
        terrain_sha256: The raster file's SHA-256 (``""``: synthetic terrain).

    Returns:
        ``label`` (row label), ``config_hash`` (:func:`config_hash`, the run directory's
        suffix), ``planner_params`` and ``formulation_params`` (canonical JSON),
        ``planner_code`` (:meth:`PlannerIdentity.as_json`), ``checkpoint_sha256``,
        ``terrain_sha256`` and ``mission_hash`` (:func:`mission_hash`).
    """
    return {"label": planner_label(config),
            "config_hash": config_hash(config, planner, checkpoint_sha256, terrain_sha256),
            "planner_params": canonical_json(dict(planner_params)),
            "planner_code": planner.as_json(),
            "checkpoint_sha256": checkpoint_sha256,
            "formulation_params": canonical_json(formulation_params(config["formulation"])),
            "terrain_sha256": terrain_sha256,
            "mission_hash": mission_hash(config, terrain_sha256)}
