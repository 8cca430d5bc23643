"""ippbench: a benchmark harness for adaptive informative path planning (IPP).

The core package knows nothing of particular planners or missions: planners live in the
``planners`` package (and in third-party packages) and are found through the
``ippbench.planners`` entry-point group; mission builders live in ``missions``.
Importing ``ippbench`` never imports torch.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from ippbench.errors import IppbenchError

try:
    __version__ = version("ippbench")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["IppbenchError", "__version__"]
