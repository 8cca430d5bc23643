"""Shared fixtures."""

from __future__ import annotations

import os
import sys

import pytest

# Small-matrix numpy work is faster single-threaded, and tests should not fight for cores. The
# library pins BLAS itself where it runs missions (ippbench.threads.one_blas_thread); this also
# covers the tests' own numpy work, and must be set before numpy loads OpenBLAS.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture(autouse=True)
def _fresh_lattice_tables():
    """Start every test with an empty process-wide table of lattice-move sites
    (``ippbench.sensors._LATTICE_TABLES``): a table built by an earlier test would hide from
    a later one (and from mutmut's per-function test selection) the code that builds it."""
    from ippbench import sensors

    sensors._LATTICE_TABLES.clear()
    yield


@pytest.fixture(autouse=True)
def _no_leaked_config_groups():
    """Drop the config entries a test added to Hydra's process-wide ConfigStore.

    ``ippbench.commands.register_configs`` (the run CLI, or a test composing the run config)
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


@pytest.fixture
def isolate_cli(monkeypatch):
    """For tests that drive ``ippbench`` in-process (``pytest.mark.usefixtures``): the CLI
    rewrites ``sys.argv`` for Hydra, so keep the test process's argv intact, and start and end
    with no global Hydra state."""
    from hydra.core.global_hydra import GlobalHydra

    monkeypatch.setattr(sys, "argv", ["ippbench"])
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()
