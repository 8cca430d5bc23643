"""Execute a run: build missions, run the planner on each, write the results store.

:func:`execute_run` is what ``ippbench run`` calls inside its Hydra shell. It validates the
whole config (mission, protocol, planner, formulation) *before* touching the run
directory, so a bad value never corrupts results already written.
"""

from __future__ import annotations

import dataclasses
import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ippbench import identity, rasters
from ippbench.aggregate import aggregate, format_summary
from ippbench.config import RunConfig
from ippbench.episode import run_episode
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.mission import Mission, MissionSpec
from ippbench.missions.builders import build_mission, check_mission_size, check_raster_run
from ippbench.missions.protocols import check_protocol
from ippbench.missions.terrains import shared_fields
from ippbench.planner import Planner
from ippbench.registry import registry
from ippbench.results import RunStore
from ippbench.seeding import mission_seed
from ippbench.threads import one_blas_thread

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunInputs:
    """The code and data a run's config names, as the digests its identity holds.

    Attributes:
        planner: The planner's distribution, version and code digest.
        checkpoint_sha256: A learned planner's policy file's SHA-256 (``""``: none).
        terrain_sha256: The raster terrain file's SHA-256 (``""``: synthetic terrain).
    """

    planner: identity.PlannerIdentity
    checkpoint_sha256: str
    terrain_sha256: str

    def provenance(self) -> dict[str, Any]:
        """What ``provenance.json`` records of them (plain data), with the version of every
        installed distribution that provides planners."""
        return {"planner": dataclasses.asdict(self.planner),
                "checkpoint_sha256": self.checkpoint_sha256,
                "terrain_sha256": self.terrain_sha256,
                "planner_distributions": registry.distributions()}


def run_inputs(config: dict[str, Any], planner: Planner | None = None) -> RunInputs:
    """The :class:`RunInputs` of the plain run config ``config`` (``planner``, ``mission``).

    ``planner`` is the run's built planner (its checkpoint is hashed); ``None`` builds one
    only if the planner loads a checkpoint.

    Raises:
        IppbenchError: Unknown planner, bad parameters, or a missing checkpoint file.
    """
    name = config["planner"]["name"]
    code = registry.identity(name)
    if planner is None and registry.get(name).needs_checkpoint:
        planner = registry.make(name, **dict(config["planner"].get("params") or {}))
    checkpoint = planner.checkpoint_sha256() if planner is not None else ""
    terrain = rasters.terrain_sha256((config.get("mission") or {}).get("terrain"))
    return RunInputs(code, checkpoint, terrain)


def run_hash(config: dict[str, Any]) -> str:
    """The 8-hex :func:`ippbench.identity.config_hash` naming the run directory of the plain
    run config ``config``, with the digests of the code and data it names
    (:func:`run_inputs`). A planner that cannot be looked up or built hashes without them:
    the run's validation reports it before the directory is used."""
    try:
        inputs = run_inputs(config)
    except IppbenchError:
        inputs = RunInputs(identity.PlannerIdentity("", "", "", ""), "", "")
    return identity.config_hash(config, inputs.planner, inputs.checkpoint_sha256,
                                inputs.terrain_sha256)


def make_run_planner(cfg: RunConfig) -> Planner:
    """The planner of ``cfg`` with its hyperparameters."""
    params = cfg.planner.params
    if dataclasses.is_dataclass(params):
        params = dataclasses.asdict(params)
    return registry.make(cfg.planner.name, **dict(params or {}))


def make_run_formulation(cfg: RunConfig, spec: MissionSpec):
    """The formulation of ``cfg`` bound to the mission ``spec``."""
    return make_formulation(cfg.formulation.name, spec, **identity.formulation_params(
        dataclasses.asdict(cfg.formulation)))


@dataclass
class PreparedRun:
    """A validated run (:func:`validate_run`): the objects running it uses, each built once.

    Attributes:
        cfg: The run config.
        planner: The run's planner (reset once on mission 0: a checkpoint is loaded).
        mission: Mission 0, built as an example.
        inputs: The digests of the code and data the run follows.
        keys: The columns identifying the run (:func:`run_keys`), on every row.
    """

    cfg: RunConfig
    planner: Planner
    mission: Mission
    inputs: RunInputs
    keys: dict[str, Any]

    def check_inputs_unchanged(self) -> None:
        """Refuse to start a mission when the policy file or the raster changed since the
        run recorded them (a mission must not be flown with other code or data than the
        rows say).

        Raises:
            IppbenchError: Naming the file and both SHA-256 digests.
        """
        if self.inputs.checkpoint_sha256:
            now = self.planner.checkpoint_sha256()
            if now != self.inputs.checkpoint_sha256:
                path = getattr(self.planner, "checkpoint_path", "the policy file")
                raise changed_during_run("policy checkpoint", path,
                                         self.inputs.checkpoint_sha256, now)
        if self.inputs.terrain_sha256:
            terrain = dataclasses.asdict(self.cfg.mission.terrain)
            now = rasters.terrain_sha256(terrain)
            if now != self.inputs.terrain_sha256:
                raise changed_during_run("raster", terrain["path"],
                                         self.inputs.terrain_sha256, now or "(unreadable)")


def changed_during_run(what: str, path: Any, recorded: str, now: str) -> IppbenchError:
    """The error for a file the run follows that changed while it ran."""
    return IppbenchError(
        f"{what} {str(path)!r} changed during the run: SHA-256 {now}, but the run "
        f"recorded {recorded}; nothing was written for this mission. Restore the file to "
        "resume this run, or re-run (without a pinned hydra.run.dir) to start a new one "
        "with the new file")


def validate_run(cfg: RunConfig) -> PreparedRun:
    """Check every user-facing value of ``cfg``; return the run's objects, built once.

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
    formulation = make_run_formulation(cfg, mission.spec)
    planner.reset(mission.spec, formulation, np.random.default_rng(0))  # loads a checkpoint
    inputs = run_inputs(config_data(cfg), planner)
    keys = run_keys(cfg, planner, formulation, mission.spec, inputs)
    return PreparedRun(cfg, planner, mission, inputs, keys)


def config_data(cfg: RunConfig) -> dict[str, Any]:
    """``cfg`` as plain data (what ``config.yaml`` holds and the run's hash digests)."""
    return dataclasses.asdict(cfg)


def run_keys(cfg: RunConfig, planner: Planner, formulation, spec: MissionSpec,
             inputs: RunInputs) -> dict[str, Any]:
    """The columns identifying the run (:data:`~ippbench.results.RUN_KEYS`), the same on
    every row of both tables: names, versions and the identity of
    :func:`ippbench.identity.identity_columns`."""
    return {**identity.identity_columns(config_data(cfg), planner.get_params(), inputs.planner,
                                        inputs.checkpoint_sha256, inputs.terrain_sha256),
            "planner": cfg.planner.name, "planner_id": planner.id,
            "formulation": formulation.label,
            "formulation_id": getattr(formulation, "variant", formulation.name)
            + f"-v{formulation.version}",
            "mission": cfg.mission.name, "feature": spec.feature,
            "protocol": cfg.protocol.name, "seed": int(cfg.seed)}


def run_missions(cfg: RunConfig, store: RunStore | None, indices: list[int],
                 progress: bool = False, run: PreparedRun | None = None
                 ) -> list[dict[str, Any]]:
    """Run the missions ``indices`` and (if ``store``) append each to the store.

    Args:
        cfg: The run config.
        store: The open store to append to (``None``: rows are only returned).
        indices: Mission indices to run.
        progress: Show a progress bar on stderr.
        run: ``cfg`` validated (:func:`validate_run`; ``None``: validated here); its planner
            flies every mission and its keys go on every row.

    Raises:
        IppbenchError: Also when the policy file or raster changes during the run
            (:meth:`PreparedRun.check_inputs_unchanged`); the missions before it stay written.
    """
    from tqdm import tqdm

    run = validate_run(cfg) if run is None else run
    rows: list[dict[str, Any]] = []
    it = tqdm(indices, desc=f"{cfg.planner.name}/{cfg.formulation.name} {cfg.mission.name}",
              unit="mission", disable=not progress, file=sys.stderr)
    planner, keys = run.planner, run.keys
    with one_blas_thread():  # why one: ippbench.threads
        for i in it:
            run.check_inputs_unchanged()
            mission = build_mission(cfg.mission, cfg.protocol, cfg.seed, i)
            spec = mission.spec
            formulation = make_run_formulation(cfg, spec)
            key = (cfg.seed, cfg.protocol.name, spec.feature, i)
            res = run_episode(mission, planner, formulation, mission_seed(*key, "sensor"),
                              mission_seed(*key, "planner"))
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


#: The folder of a results folder where its runs share the terrains they made
#: (:func:`ippbench.missions.terrains.shared_fields`); hidden, since it holds no results.
SHARED_TERRAINS = ".terrains"


def execute_run(cfg: RunConfig, run_dir: Path, config_dict: dict[str, Any],
                argv: list[str]) -> str:
    """Validate, open (or resume) the store in ``run_dir``, run missing missions.

    Returns:
        The printed summary table.
    """
    # the runs of a results folder (a sweep's jobs) that fly the same missions make each
    # terrain once; validation (it builds mission 0) only reads them, so a refused run
    # writes nothing
    terrains = Path(str(cfg.results_dir)) / SHARED_TERRAINS
    with shared_fields(terrains, write=False):
        run = validate_run(cfg)
    keys = run.keys
    with RunStore(run_dir) as store:  # the lock is held until the last mission is written
        done = store.open(config_dict, cfg.seed, argv, keys, run.inputs.provenance())
        todo = [i for i in range(int(cfg.n_missions)) if i not in done]
        if store.relabelled_from:
            log.info("relabelled %s: %r -> %r", run_dir, store.relabelled_from, keys["label"])
        if done:
            log.info("resuming %s: %d missions done, %d to run", run_dir, len(done), len(todo))
        with shared_fields(terrains):
            run_missions(cfg, store, todo, progress=cfg.progress, run=run)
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


__all__ = ["PreparedRun", "execute_run", "run_hash", "run_missions", "summarize", "validate_run"]
