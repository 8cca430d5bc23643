"""Seeds derived from keys (common random numbers).

Every random stream of a mission is derived from ``(root_seed, protocol, feature type,
mission_index, stream)`` with :class:`numpy.random.SeedSequence`. Because the planner is not
part of the key, every planner sees the same terrains, starts and sensor noise, and adding a
planner never shifts anyone else's random numbers. Nothing here touches global RNG state.
"""

from __future__ import annotations

import zlib

import numpy as np

#: Names of the independent streams of one mission. Append only; never reorder.
STREAMS = ("hyper", "terrain", "start", "sensor", "planner")


def stable_id(name: str) -> int:
    """A process-independent 32-bit integer for a string (Python's ``hash`` is salted)."""
    return zlib.crc32(name.encode("utf-8"))


def mission_seed(
    root_seed: int, protocol: str, feature: str, mission_index: int, stream: str
) -> np.random.SeedSequence:
    """The seed sequence of one stream of one mission.

    Args:
        root_seed: The run's root seed (``seed=`` on the command line), >= 0.
        protocol: Protocol name, e.g. ``"static"``.
        feature: Feature type, ``"continuous"`` or ``"discrete"``.
        mission_index: Index of the mission within the run, >= 0.
        stream: One of :data:`STREAMS`.
    """
    if stream not in STREAMS:
        raise ValueError(f"unknown stream {stream!r}; known: {STREAMS}")
    key = [int(root_seed), stable_id(protocol), stable_id(feature), int(mission_index),
           STREAMS.index(stream)]
    return np.random.SeedSequence(key)


def mission_rng(
    root_seed: int, protocol: str, feature: str, mission_index: int, stream: str
) -> np.random.Generator:
    """A fresh :class:`numpy.random.Generator` for one stream of one mission."""
    return np.random.default_rng(mission_seed(root_seed, protocol, feature, mission_index, stream))
