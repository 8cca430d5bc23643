"""``ippbench train``: a Hydra app around :func:`ippbench.planners.ppo.train.train`.

::

    ippbench train planner=rl_ours total_timesteps=1000000 seed=0
    ippbench train planner=rl_base_d export_dir=planners/checkpoints
    ippbench train planner=rl_ours out_dir=runs/ours resume=true   # continue a run
    ippbench train --cfg job                                       # print the config

The config is ``conf/train/train.yaml`` over the schema
:class:`~ippbench.planners.ppo.train.TrainConfig` (stored in Hydra's ConfigStore as
``train_schema``), so a misspelled key fails when the config is composed. It has a folder
of its own because Hydra reads every folder beside an app's config as a config group: in
``conf/``, the run app's ``conf/planner/`` variants would turn this app's plain
``planner=rl_ours`` key into a group choice. Bad values print ``ippbench: error: …`` and
exit with status 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ippbench.errors import IppbenchError, require_extras
from ippbench.resources import conf_dir
from ippbench.shell import (
    check_hydra_args,
    hydra_errors_raised,
    is_empty_dir,
    register_help,
    register_job_logging,
    remove_empty_dirs,
)


def _task(cfg) -> None:
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from ippbench.planners.ppo.train import train

    # Hydra has already created its run dir (``out_dir``); note whether it was new, so a
    # rejected config leaves no empty folder behind.
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    created = is_empty_dir(run_dir)
    try:
        obj = OmegaConf.to_object(cfg)
        # hydra.run.dir (default: ${out_dir}) decides where the training lives, so two
        # trainings given different run directories never share a resume.zip
        if Path(obj.out_dir).expanduser().resolve() != run_dir.resolve():
            obj.out_dir = str(run_dir)
        path = train(obj)
    except IppbenchError as exc:
        if created:
            remove_empty_dirs(run_dir, Path.cwd())
        print(f"ippbench: error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(f"policy written to {path} (config and seed in {path.with_suffix('.yaml')})")


def register_configs() -> None:
    """Store the train schema (``train_schema``) and the CLI's job logging in Hydra's
    ConfigStore, which ``conf/train/train.yaml`` needs to compose."""
    from hydra.core.config_store import ConfigStore

    from ippbench.planners.ppo.train import TrainConfig

    ConfigStore.instance().store(name="train_schema", node=TrainConfig)
    register_job_logging()
    register_help("train", "Train a PPO policy of a learned planner (rl_ours, rl_base_c, "
                  "rl_base_d) and export it;\nresumable (resume=true). "
                  "recipe=NAME reproduces a shipped policy.",
                  {"recipe": sorted(p.stem for p in (conf_dir() / "train" / "recipe")
                                    .glob("*.yaml"))})


def train_app(args: list[str]) -> None:
    """Compose ``conf/train/train.yaml`` with Hydra overrides ``args`` and train."""
    import hydra

    conf = conf_dir() / "train"
    if not (conf / "train.yaml").is_file():
        raise IppbenchError(f"config file {conf / 'train.yaml'} is missing; reinstall "
                            "ippbench (pip install ippbench, or pip install -e . in its "
                            "source tree)")
    check_hydra_args(args, "train")
    require_extras(["rl"], "ippbench train")
    register_configs()
    argv = sys.argv
    sys.argv = ["ippbench train", *args]
    try:
        with hydra_errors_raised():
            hydra.main(config_path=str(conf), config_name="train",
                       version_base="1.3")(_task)()
    finally:
        sys.argv = argv
