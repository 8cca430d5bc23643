"""Execute a run: build missions, run the planner on each, write the results store.

:func:`execute_run` is what ``ippbench run`` calls inside its Hydra shell. It validates the
whole config (mission, protocol, planner, formulation) *before* touching the run
directory, so a bad value never corrupts results already written.
"""

from __future__ import annotations

import dataclasses
import logging
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ippbench import identity
from ippbench.aggregate import aggregate, format_summary
from ippbench.config import RunConfig
from ippbench.episode import run_episode
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.mission import Mission
from ippbench.missions.builders import build_mission, check_mission_size, check_raster_run
from ippbench.missions.protocols import check_protocol
from ippbench.registry import registry
from ippbench.results import RunStore
from ippbench.seeding import mission_seed
from ippbench.threads import one_blas_thread

log = logging.getLogger(__name__)


def formulation_params(cfg: RunConfig) -> dict[str, Any]:
    """The parameters of ``cfg.formulation`` that apply to its formulation."""
    return identity.formulation_params(dataclasses.asdict(cfg.formulation))


def make_run_planner(cfg: RunConfig):
    params = cfg.planner.params
    if dataclasses.is_dataclass(params):
        params = dataclasses.asdict(params)
    return registry.make(cfg.planner.name, **dict(params or {}))


def validate_run(cfg: RunConfig) -> Mission:
    """Check every user-facing value of ``cfg``; return mission 0 as a built example.

    Everything a run could fail on is tried here, before the run directory is touched:
    the config's values, the mission's size (steps within the budget, memory of the map:
    :func:`ippbench.missions.builders.check_mission_size`), a raster's data, the planner's
    parameters and capabilities, and a learned planner's checkpoint (loaded and checked
    against mission 0 by ``Planner.reset``).

    Raises:
        IppbenchError: For the first bad value found.
    """
    if int(cfg.n_missions) < 1:
        raise IppbenchError(f"n_missions must be an integer >= 1, got {cfg.n_missions!r}")
    if int(cfg.seed) < 0:
        raise IppbenchError(f"seed must be a non-negative integer, got {cfg.seed!r}")
    check_protocol(cfg.protocol)
    check_mission_size(cfg.mission)
    mission = build_mission(cfg.mission, cfg.protocol, cfg.seed, 0)
    check_raster_run(cfg.mission, cfg.protocol)  # raster: own name, reachable ROI
    planner_cls = registry.get(cfg.planner.name)
    planner_cls.check_supports(mission.spec, cfg.formulation.name)
    planner = make_run_planner(cfg)
    formulation = make_formulation(cfg.formulation.name, mission.spec, **formulation_params(cfg))
    planner.reset(mission.spec, formulation, np.random.default_rng(0))  # loads a checkpoint
    return mission


def config_data(cfg: RunConfig) -> dict[str, Any]:
    """``cfg`` as plain data (what ``config.yaml`` holds and the run's hash digests)."""
    return dataclasses.asdict(cfg)


def run_keys(cfg: RunConfig, planner, formulation, spec) -> dict[str, Any]:
    """The columns identifying the run (:data:`~ippbench.results.RUN_KEYS`), the same on
    every row of both tables: names, versions and the identity of
    :func:`ippbench.identity.identity_columns`."""
    return {**identity.identity_columns(config_data(cfg), planner.get_params(),
                                        planner.checkpoint_sha256()),
            "planner": cfg.planner.name, "planner_id": planner.id,
            "formulation": formulation.label,
            "formulation_id": getattr(formulation, "variant", formulation.name)
            + f"-v{formulation.version}",
            "mission": cfg.mission.name, "feature": spec.feature,
            "protocol": cfg.protocol.name, "seed": int(cfg.seed)}


def run_missions(cfg: RunConfig, store: RunStore | None, indices: list[int],
                 progress: bool = False, keys: dict[str, Any] | None = None
                 ) -> list[dict[str, Any]]:
    """Run the missions ``indices`` and (if ``store``) append each to the store.

    ``keys`` are the run's identifying columns (:func:`run_keys`), the ones the store was
    opened with; ``None`` derives them from the first mission.
    """
    from tqdm import tqdm

    rows: list[dict[str, Any]] = []
    it = tqdm(indices, desc=f"{cfg.planner.name}/{cfg.formulation.name} {cfg.mission.name}",
              unit="mission", disable=not progress, file=sys.stderr)
    planner = make_run_planner(cfg)
    keys = dict(keys or {})
    with one_blas_thread():  # why one: ippbench.threads
        for i in it:
            mission = build_mission(cfg.mission, cfg.protocol, cfg.seed, i)
            spec = mission.spec
            formulation = make_formulation(cfg.formulation.name, spec, **formulation_params(cfg))
            key = (cfg.seed, cfg.protocol.name, spec.feature, i)
            res = run_episode(mission, planner, formulation, mission_seed(*key, "sensor"),
                              mission_seed(*key, "planner"))
            keys = keys or run_keys(cfg, planner, formulation, spec)  # the same every mission
            episode = {**keys, "mission_index": i, "f_th": spec.f_th,
                       "l_gp": spec.l_gp_encoded,
                       "interesting_classes": ",".join(map(str, spec.interesting_classes)),
                       "terrain": spec.terrain, "start_row": spec.start[0],
                       "start_col": spec.start[1], **res.summary, "budget_s": spec.budget_s}
            steps = [{**keys, "mission_index": i, **s} for s in res.steps]
            if store is not None:
                store.append(episode, steps)
            rows.append(episode)
    return rows


def execute_run(cfg: RunConfig, run_dir: Path, config_dict: dict[str, Any],
                argv: list[str]) -> str:
    """Validate, open (or resume) the store in ``run_dir``, run missing missions.

    Returns:
        The printed summary table.
    """
    mission = validate_run(cfg)
    spec = mission.spec
    keys = run_keys(cfg, make_run_planner(cfg), make_formulation(
        cfg.formulation.name, spec, **formulation_params(cfg)), spec)
    with RunStore(run_dir) as store:  # the lock is held until the last mission is written
        done = store.open(config_dict, cfg.seed, argv, keys)
        todo = [i for i in range(int(cfg.n_missions)) if i not in done]
        if store.relabelled_from:
            log.info("relabelled %s: %r -> %r", run_dir, store.relabelled_from, keys["label"])
        if done:
            log.info("resuming %s: %d missions done, %d to run", run_dir, len(done), len(todo))
        run_missions(cfg, store, todo, progress=cfg.progress, keys=keys)
        episodes = store.episodes[store.episodes["mission_index"] < int(cfg.n_missions)]
    table = format_summary(aggregate(episodes, std_over="missions"))
    print("mean (std over missions); accuracy metrics x100, replanning time in s")
    print(table)
    print(f"results: {run_dir}")
    warn_no_signal(episodes)
    return table


def warn_no_signal(episodes) -> None:
    """Warn (stderr) when the formulation gave the planner no signal on some steps: every
    valid move's reward was ~0 (``zero_reward_steps``), so those moves came from the
    planner's tie-break, not from the map."""
    if "zero_reward_steps" not in episodes or not len(episodes):
        return
    zero = episodes["zero_reward_steps"].fillna(0).astype(int)
    if zero.sum() == 0:
        return
    log.warning("the formulation gave no signal (every move's reward <= 1e-12) on %d of %d "
                "steps, in %d of %d missions: those moves came from the planner's tie-break "
                "(e.g. prev-C's approximate ROI mu + beta*sigma >= f_th is empty under this "
                "prior); see the zero_reward_steps column", int(zero.sum()),
                int(episodes["n_steps"].sum()), int((zero > 0).sum()), len(episodes))


def summarize(paths: list[Path]) -> str:
    """Aggregate every ``episodes.parquet`` under ``paths`` (mean over missions per seed,
    then mean (std) over seeds), one row per mission, protocol, label and formulation.

    Raises:
        IppbenchError: Unreadable or missing files, or two variants under one label
            (:func:`ippbench.aggregate.check_variants`).
    """
    from ippbench.results import load_episodes

    episodes = load_episodes(list(paths))
    return ("mean over missions per seed, then mean (std) over seeds; accuracy metrics x100, "
            "replanning time in s\n" + format_summary(aggregate(episodes)))


__all__ = ["execute_run", "run_missions", "summarize", "validate_run"]
