"""What a result is a result *of*: the identity every row of a run carries.

A run directory is named by :func:`config_hash`, a digest of every config value that
changes results (and, for learned planners, of the policy file's bytes), so a different
config or a swapped checkpoint never lands in an existing run. Every row of
``episodes.parquet`` and ``steps.parquet`` carries the columns of :func:`identity_columns`,
so results copied, pooled or tabulated far from their run directory still say which
variant made them; :mod:`ippbench.aggregate` keys on them and refuses to pool two variants
under one label.
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping
from typing import Any

#: Top-level config keys that do not change what a run computes (not hashed, not compared).
NON_IDENTITY_KEYS = ("hydra", "n_missions", "progress", "results_dir")
#: The identity columns of every row (see :func:`identity_columns`).
IDENTITY_COLUMNS = ("label", "config_hash", "planner_params", "checkpoint_sha256",
                    "formulation_params", "mission_hash")


def canonical_json(obj: Any) -> str:
    """``obj`` as compact JSON with sorted keys: equal values give equal strings."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def _digest(data: Any) -> str:
    # The serialisation of the hash that named run directories before identity columns
    # existed; kept so those directories keep their names.
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()
                          ).hexdigest()[:8]


#: Mission keys added after run directories were named, left out of the identity while
#: they hold the default that reproduces the behaviour from before they existed, so those
#: directories keep their names and their missions their hashes.
LATER_MISSION_KEYS = {"interesting_classes": None}


def identity_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """``config`` without the keys that do not change results: :data:`NON_IDENTITY_KEYS`,
    ``planner.label`` (a name for the variant, not part of it) and
    :data:`LATER_MISSION_KEYS` at their defaults."""
    data = {k: copy.deepcopy(v) for k, v in config.items() if k not in NON_IDENTITY_KEYS}
    if isinstance(data.get("planner"), dict):
        data["planner"].pop("label", None)
    drop_later_keys(data)
    return data


def drop_later_keys(data: dict[str, Any]) -> None:
    """Remove :data:`LATER_MISSION_KEYS` at their defaults from ``data["mission"]`` (in place)."""
    mission = data.get("mission")
    if isinstance(mission, dict):
        for key, default in LATER_MISSION_KEYS.items():
            if key in mission and mission[key] == default:
                del mission[key]


#: Each planner's version when run directories were first named (others: 1). A planner's
#: version joins the hash once it moves on from this, so a planner whose semantics changed
#: runs into a new directory instead of meeting its old results there (whose rows'
#: ``planner_id`` the run would refuse), while unchanged planners keep their directories.
VERSIONS_BEFORE_HASHING = {"coverage": 2, "mcts": 2}


def hashed_planner_version(planner: Any) -> int | None:
    """The installed version of the planner config ``planner`` (``name``, ...) if it joins
    the hash (:data:`VERSIONS_BEFORE_HASHING`), else ``None`` (also for an unknown planner,
    which the run's validation reports)."""
    from ippbench.errors import IppbenchError
    from ippbench.registry import registry

    name = planner.get("name") if isinstance(planner, Mapping) else None
    try:
        version = int(registry.get(name).version)
    except (IppbenchError, TypeError, ValueError):
        return None
    return None if version == VERSIONS_BEFORE_HASHING.get(name, 1) else version


def config_hash(config: Mapping[str, Any], checkpoint_sha256: str = "") -> str:
    """8-hex digest naming a run: everything in ``config`` that changes results, the
    planner's version once it has changed (:func:`hashed_planner_version`), and the policy
    file's SHA-256 for a learned planner (``checkpoint_sha256``; ``""``: none)."""
    data = identity_config(config)
    if checkpoint_sha256:
        data["checkpoint_sha256"] = checkpoint_sha256
    version = hashed_planner_version(data.get("planner"))
    if version is not None:
        data["planner_version"] = version
    return _digest(data)


def mission_hash(config: Mapping[str, Any]) -> str:
    """8-hex digest of the mission and protocol config: the missions themselves. Two runs
    with equal ``(mission_hash, seed, mission_index)`` flew the same terrain, start and
    noise, so their results may be paired."""
    data = {"mission": copy.deepcopy(config.get("mission")), "protocol": config.get("protocol")}
    drop_later_keys(data)
    return _digest(data)


def formulation_params(formulation: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters that apply to the formulation ``formulation["name"]`` (``ours``:
    ``normalise``; ``prev``: ``beta`` and ``undecided_margin``)."""
    if formulation["name"] == "ours":
        return {"normalise": formulation["normalise"]}
    return {"beta": formulation["beta"], "undecided_margin": formulation["undecided_margin"]}


def planner_label(config: Mapping[str, Any]) -> str:
    """The row label of a run: ``planner.label``, or the planner's name when unset."""
    planner = config["planner"]
    return str(planner.get("label") or planner["name"])


def planner_checkpoint_sha256(planner: Mapping[str, Any]) -> str:
    """SHA-256 of the policy file the planner config ``planner`` (``name``, ``params``)
    would load; ``""`` for planners without one.

    Raises:
        IppbenchError: Unknown planner, bad parameters, or a missing checkpoint file.
    """
    from ippbench.registry import registry

    cls = registry.get(planner["name"])
    if not cls.needs_checkpoint:
        return ""
    return cls(**dict(planner.get("params") or {})).checkpoint_sha256()


def identity_columns(config: Mapping[str, Any], planner_params: Mapping[str, Any],
                     checkpoint_sha256: str) -> dict[str, str]:
    """The identity columns of every row of a run (:data:`IDENTITY_COLUMNS`).

    Args:
        config: The resolved run config as plain data (``planner``, ``formulation``,
            ``mission``, ``protocol``, ``seed``, ...).
        planner_params: The planner's resolved hyperparameters (``Planner.get_params()``).
        checkpoint_sha256: The policy file's SHA-256 (``""``: not a learned planner).

    Returns:
        ``label`` (row label), ``config_hash`` (:func:`config_hash`, the run directory's
        suffix), ``planner_params`` and ``formulation_params`` (canonical JSON),
        ``checkpoint_sha256`` and ``mission_hash`` (:func:`mission_hash`).
    """
    return {"label": planner_label(config),
            "config_hash": config_hash(config, checkpoint_sha256),
            "planner_params": canonical_json(dict(planner_params)),
            "checkpoint_sha256": checkpoint_sha256,
            "formulation_params": canonical_json(formulation_params(config["formulation"])),
            "mission_hash": mission_hash(config)}
