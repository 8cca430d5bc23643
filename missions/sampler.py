"""Mission configs by name, and mission samplers: the missions of the env and of training.

:func:`load_mission_config` and :func:`load_protocol_config` read ``conf/<group>/<name>.yaml``
by the route ``ippbench run mission=<name> protocol=<name>`` takes: Hydra composes the option
(so a defaults list, as in ``dem_jacksboro.yaml``, extends another option) and the schema
(:class:`~ippbench.config.MissionConfig`, :class:`~ippbench.config.ProtocolConfig`) validates
it. The YAML files are thus the one authority on a named mission type's values, for the run
command, the Gymnasium env and the trainer alike.

:class:`MissionSampler` draws missions of such configs for the env
(:class:`~ippbench.gym_env.IPPEnv`) and the trainer.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from ippbench.config import MissionConfig, ProtocolConfig
from ippbench.errors import IppbenchError, unknown_name_error
from ippbench.mission import Mission
from ippbench.missions.builders import build_mission
from ippbench.resources import conf_dir

__all__ = ["MissionSampler", "load_mission_config", "load_protocol_config"]


def load_mission_config(name: str) -> MissionConfig:
    """The :class:`MissionConfig` of ``conf/mission/<name>.yaml``, composed as the run does.

    Raises:
        IppbenchError: For an unknown name (listing the known ones).
    """
    return _load_config("mission", name, MissionConfig)


def load_protocol_config(name: str) -> ProtocolConfig:
    """The :class:`ProtocolConfig` of ``conf/protocol/<name>.yaml``, composed as the run does.

    Raises:
        IppbenchError: For an unknown name (listing the known ones).
    """
    return _load_config("protocol", name, ProtocolConfig)


def _load_config(group: str, name: str, schema: type):
    from omegaconf import OmegaConf

    # a fresh object per call: callers may change it without changing the cached option
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema),
                                               _composed_option(group, name)))


@cache
def _composed_option(group: str, name: str) -> dict[str, Any]:
    """Option ``name`` of config group ``group`` as Hydra composes it, as plain data (cached:
    the files are package data; Hydra's loader takes about 0.1 s per option)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.utils import create_config_search_path
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    conf = conf_dir()
    if not (conf / group / f"{name}.yaml").is_file():
        known = sorted(p.stem for p in (conf / group).glob("*.yaml"))
        raise unknown_name_error(group, name, known)
    # Hydra's loader, not the compose API: that needs global state, which a running Hydra
    # app (ippbench train) already holds
    loader = ConfigLoaderImpl(config_search_path=create_config_search_path(str(conf)))
    cfg = loader.load_configuration(config_name=f"{group}/{name}", overrides=[],
                                    run_mode=RunMode.RUN, from_shell=False)
    return OmegaConf.to_container(cfg[group], resolve=True)


@dataclass(frozen=True)
class MissionSampler:
    """Draws missions from a mixture of ``(MissionConfig, ProtocolConfig)`` sources.

    Called with a :class:`numpy.random.Generator` it picks a source (by ``weights``) and a
    random mission index in ``[0, 2³¹)`` and builds that mission with root seed
    ``root_seed`` (training). Called with an int ``i`` it builds mission ``i // n_sources``
    of source ``i % n_sources`` (a fixed, enumerable set, e.g. held-out evaluation missions
    under a root seed distinct from training). Picklable.

    Attributes:
        sources: The mission types and protocols to draw from.
        root_seed: Root seed of :func:`ippbench.missions.builders.build_mission`.
        weights: Relative source probabilities (default: uniform).
    """

    sources: tuple[tuple[MissionConfig, ProtocolConfig], ...]
    root_seed: int = 0
    weights: tuple[float, ...] | None = None
    _p: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.sources:
            raise IppbenchError("a mission sampler needs at least one (mission, protocol) source")
        object.__setattr__(self, "sources", tuple(tuple(s) for s in self.sources))
        if self.weights is not None:
            w = np.asarray(self.weights, float)
            if w.shape != (len(self.sources),) or np.any(w < 0) or w.sum() <= 0:
                raise IppbenchError(f"sampler weights must be {len(self.sources)} non-negative "
                                    f"numbers with a positive sum, got {self.weights!r}")
            object.__setattr__(self, "_p", w / w.sum())

    @classmethod
    def from_names(cls, pairs: Sequence[tuple[str, str]], root_seed: int = 0,
                   weights: Sequence[float] | None = None) -> MissionSampler:
        """Sampler over ``conf/mission/<m>.yaml`` × ``conf/protocol/<p>.yaml`` pairs."""
        return cls(tuple((load_mission_config(m), load_protocol_config(p)) for m, p in pairs),
                   int(root_seed), None if weights is None else tuple(weights))

    @property
    def features(self) -> frozenset[str]:
        return frozenset(m.feature for m, _ in self.sources)

    def __call__(self, key: np.random.Generator | int) -> Mission:
        if isinstance(key, np.random.Generator):
            s = int(key.choice(len(self.sources), p=self._p))
            index = int(key.integers(0, 2**31 - 1))
        else:
            s, index = int(key) % len(self.sources), int(key) // len(self.sources)
        mission_cfg, protocol = self.sources[s]
        return build_mission(mission_cfg, protocol, self.root_seed, index)
