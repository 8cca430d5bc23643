"""Shared fixtures."""

from __future__ import annotations

import os

import pytest

# Small-matrix numpy work is faster single-threaded, and tests should not fight for cores.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture(autouse=True)
def _no_leaked_config_groups():
    """Drop the config entries a test added to Hydra's process-wide ConfigStore.

    ``ippbench.cli.register_configs`` (the run CLI, or a test composing the run config)
    stores a ``planner`` config group; left behind, it makes the train CLI's plain
    ``planner=…`` key parse as a group override, so tests would depend on their order.
    Hydra's own entries (``hydra/…``, registered once per process) are kept.
    """
    from hydra.core.config_store import ConfigStore

    repo = ConfigStore.instance().repo
    before = set(repo)
    yield
    for key in set(repo) - before - {"hydra"}:
        del repo[key]
