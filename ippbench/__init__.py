"""ippbench: a benchmark harness for adaptive informative path planning (IPP).

The core knows nothing of particular planners: they live in ``ippbench.planners`` (the
repository's ``planners/`` folder) and in third-party packages, and are found through the
``ippbench.planners`` entry-point group, never imported by the core (an import contract in
``pyproject.toml`` checks it); mission builders live in ``ippbench.missions``
(``missions/``). Importing ``ippbench`` never imports torch.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from ippbench.errors import IppbenchError

try:
    __version__ = version("ippbench")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["IppbenchError", "__version__"]
