"""What a result or a policy file records about the code that made it.

:func:`provenance` goes into every run directory (``provenance.json``), :func:`code_version`
into every policy checkpoint. The git commit is that of the source tree ippbench runs from
(:func:`ippbench.resources.source_root`); an installed copy records ``None``, never the
commit of some other checkout that happens to hold its ``site-packages``.
"""

from __future__ import annotations

import os
import platform
import socket
import subprocess
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from ippbench.resources import source_root

#: Distributions whose versions :func:`provenance` records.
LIBRARIES = ("numpy", "scipy", "pandas", "pyarrow", "hydra-core", "omegaconf", "cma",
             "gymnasium", "torch", "stable-baselines3", "sb3-contrib")


@lru_cache(maxsize=1)
def git_state() -> dict[str, Any]:
    """``{"commit", "dirty"}`` of the source tree (once per process); both ``None`` for an
    installed copy or where git is missing.

    Runs git with ``GIT_OPTIONAL_LOCKS=0`` so that it never takes the index lock (a run
    must not make a concurrent ``git commit`` in the same checkout fail).
    """
    root = source_root()
    if root is None:
        return {"commit": None, "dirty": None}
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                                 text=True, timeout=10, env=env)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    dirty = None if commit is None else bool(git("status", "--porcelain", "--untracked-files=no"))
    return {"commit": commit, "dirty": dirty}


def code_version() -> dict[str, Any]:
    """``{"ippbench": version, "git": git_state()}``, as recorded in policy checkpoints."""
    from ippbench import __version__

    return {"ippbench": __version__, "git": dict(git_state())}


def provenance(root_seed: int) -> dict[str, Any]:
    """Facts needed to reproduce a run: versions, source commit, host, seed."""
    libs = {}
    for lib in LIBRARIES:
        try:
            libs[lib] = version(lib)
        except PackageNotFoundError:
            libs[lib] = None
    return {**code_version(), "python": platform.python_version(),
            "platform": platform.platform(), "host": socket.gethostname(), "libraries": libs,
            "root_seed": int(root_seed)}
