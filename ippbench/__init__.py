"""ippbench: a benchmark harness for adaptive informative path planning (IPP).

The core knows nothing of particular planners: they live in ``ippbench.planners`` (the
repository's ``planners/`` folder) and in third-party packages, and are found through the
``ippbench.planners`` entry-point group, never imported by the core (an import contract in
``pyproject.toml`` checks it); mission builders live in ``ippbench.missions``
(``missions/``).

Importing ``ippbench`` registers the Gymnasium env id :data:`ENV_ID` (``ippbench/IPP-v0``,
:class:`ippbench.gym_env.IPPEnv`) under a lazy ``"module:Class"`` entry point, so
``import ippbench; gymnasium.make("ippbench/IPP-v0")`` works. It imports ``gymnasium``
(and so numpy: about 0.1 s per process) but not :mod:`ippbench.gym_env`, and never torch;
its ``max_episode_steps`` is the default mission's bound on the steps of an episode.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from ippbench.errors import IppbenchError

try:
    __version__ = version("ippbench")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

#: Gymnasium id of :class:`ippbench.gym_env.IPPEnv`.
ENV_ID = "ippbench/IPP-v0"
#: ``max_episode_steps`` of :data:`ENV_ID`: the default mission's
#: :func:`ippbench.geometry.episode_step_bound`, ``ceil(100 s / 2.58 s) = 39`` (a constant
#: here, because importing the geometry would put this package above its own modules; a
#: test checks it against the env's computed bound, ``IPPEnv.max_episode_steps``).
MAX_EPISODE_STEPS = 39

__all__ = ["ENV_ID", "IppbenchError", "__version__"]


def _register_gym_env() -> None:
    """Register :data:`ENV_ID` with Gymnasium unless it is registered already.

    The entry point is a string, so the env module (and what it imports) loads only at
    ``gymnasium.make``. The membership check keeps a second call (e.g. after
    ``importlib.reload``) from re-registering, which Gymnasium would warn about.
    """
    try:
        import gymnasium
    except ImportError:  # a core dependency; without it only the env is unavailable
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="ippbench.gym_env:IPPEnv",
                           disable_env_checker=True,
                           max_episode_steps=MAX_EPISODE_STEPS)


_register_gym_env()
