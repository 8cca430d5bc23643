"""Each shipped policy's recipe (``conf/train/recipe/<name>.yaml``) composes to exactly the
training config recorded beside the shipped checkpoint."""

from __future__ import annotations

import dataclasses

import pytest
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from ippbench.planners.ppo.cli import register_configs
from ippbench.planners.ppo.train import TrainConfig, config_from_record
from ippbench.resources import conf_dir, package_path

#: Where and how a training ran, not what it trains.
RUN_KEYS = {"out_dir", "export_dir", "resume", "progress", "torch_threads",
            "resume_every_steps", "imitation_workers"}


def composed(recipe: str) -> dict:
    register_configs()
    with initialize_config_dir(str(conf_dir() / "train"), version_base="1.3"):
        cfg = compose("train", overrides=[f"recipe={recipe}"])
    return dataclasses.asdict(OmegaConf.to_object(cfg))


@pytest.mark.parametrize("name", ["rl_ours", "rl_base_c", "rl_base_d", "rl_ours_residual"])
def test_recipe_reproduces_the_shipped_training_config(name):
    shipped = yaml.safe_load((package_path("ippbench.planners") / "checkpoints" / f"{name}.yaml")
                             .read_text())["train_config"]
    got = composed(name)
    shipped = dataclasses.asdict(config_from_record(shipped))  # retired options: today's value
    differ = {k: (got[k], v) for k, v in shipped.items()
              if k not in RUN_KEYS and k in got and got[k] != v}
    assert not differ, f"recipe={name} differs from the shipped config: {differ}"
    # a key added after the policy was trained must default to the behaviour it had then
    defaults = dataclasses.asdict(TrainConfig())
    later = {k: got[k] for k in set(got) - set(shipped) - RUN_KEYS if got[k] != defaults[k]}
    assert not later, f"recipe={name} sets keys the shipped policy was not trained with: {later}"
