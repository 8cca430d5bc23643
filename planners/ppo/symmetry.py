"""The eight symmetries of the square terrain, acting on policy observations and actions.

The missions have no preferred direction: terrains are drawn from isotropic fields, the
waypoint lattice is centred, and the action set is closed under rotations by 90° and
mirror images. Rotating or mirroring a mission therefore gives an equally likely mission
whose best action is the rotated or mirrored one. A trained policy need not respect this
(PPO learns whatever direction habits pay in its training missions), so the RL planners
can average the policy over the group (test-time symmetrisation):

    log π̄(a | o) = mean over g of log π(g·a | g·o),

which is exactly equivariant, ``π̄(g·a | g·o) = π̄(a | o)``, whatever the network.

A symmetry ``g = (swap, flip_x, flip_y)`` first swaps the ``x`` and ``y`` axes (if
``swap``), then mirrors ``x → L − x`` and/or ``y → L − y``. On the observation (see
:func:`ippbench.observations.build_observation`) it acts on

* the grid ``(C, S, S)``, indexed ``[channel, row = y, col = x]`` (the pose channel moves
  with it);
* the vector's normalised position ``(x/L, y/L)`` (entries 0 and 1); budget and
  hyperparameters are invariant;
* the moves ``(di, dj) = (dy, dx)`` of the action set, as a permutation of action indices.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np


@dataclass(frozen=True)
class Symmetry:
    """One element of the dihedral group of the square (see the module docstring)."""

    swap: bool
    flip_x: bool
    flip_y: bool

    def grid(self, grid: np.ndarray) -> np.ndarray:
        """The transformed grid; ``grid`` shape ``(..., S, S)`` indexed ``[..., y, x]``."""
        g = np.swapaxes(grid, -1, -2) if self.swap else grid
        if self.flip_x:
            g = g[..., :, ::-1]
        if self.flip_y:
            g = g[..., ::-1, :]
        return np.ascontiguousarray(g)

    def point(self, xy: np.ndarray) -> np.ndarray:
        """Transformed normalised positions ``(x, y)`` in ``[0, 1]``, shape ``(..., 2)``."""
        xy = np.asarray(xy, float)
        x, y = (xy[..., 1], xy[..., 0]) if self.swap else (xy[..., 0], xy[..., 1])
        if self.flip_x:
            x = 1.0 - x
        if self.flip_y:
            y = 1.0 - y
        return np.stack([x, y], axis=-1)

    def move(self, moves: np.ndarray) -> np.ndarray:
        """Transformed lattice moves ``(di, dj) = (dy, dx)``, shape ``(..., 2)``, int."""
        moves = np.asarray(moves)
        dy, dx = (moves[..., 1], moves[..., 0]) if self.swap else (moves[..., 0], moves[..., 1])
        if self.flip_x:
            dx = -dx
        if self.flip_y:
            dy = -dy
        return np.stack([dy, dx], axis=-1)

    def action_permutation(self, moves: np.ndarray) -> np.ndarray:
        """``perm[a]`` = index of the transformed move of action ``a``, shape ``(A,)``.

        Raises:
            ValueError: If the action set is not closed under this symmetry.
        """
        index = {tuple(int(v) for v in m): i for i, m in enumerate(moves)}
        perm = []
        for m in self.move(moves):
            key = tuple(int(v) for v in m)
            if key not in index:
                raise ValueError(f"action set is not closed under {self}: move {key} missing")
            perm.append(index[key])
        return np.array(perm, dtype=np.int64)


#: All eight symmetries of the square; the identity first.
SQUARE_SYMMETRIES: tuple[Symmetry, ...] = tuple(
    Symmetry(s, fx, fy) for s, fx, fy in product((False, True), repeat=3))


def symmetric_batch(grid: np.ndarray, vector: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """One observation transformed by every symmetry.

    Args:
        grid: ``(C, S, S)`` observation grid.
        vector: ``(d,)`` observation vector whose entries 0 and 1 are ``(x/L, y/L)``.

    Returns:
        ``(8, C, S, S)`` grids and ``(8, d)`` vectors, in :data:`SQUARE_SYMMETRIES` order.
    """
    grids = np.stack([g.grid(grid) for g in SQUARE_SYMMETRIES])
    vectors = np.repeat(np.asarray(vector)[None], len(SQUARE_SYMMETRIES), axis=0)
    vectors[:, :2] = np.stack([g.point(vector[:2]) for g in SQUARE_SYMMETRIES])
    return grids, vectors


def average_log_probs(logits: np.ndarray, perms: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Group-averaged masked log-probabilities ``mean_g log π(g·a | g·o)``.

    Each row is normalised over the valid actions only, as the masked policy was trained
    (a symmetry maps valid actions to valid ones: the lattice is centred and a move's cost
    depends only on its length).

    Args:
        logits: Policy logits of the transformed observations, shape ``(8, A)``.
        perms: ``perms[g, a]`` = index of ``g·a``, shape ``(8, A)``.
        mask: Valid actions of the original observation, shape ``(A,)``, bool.

    Returns:
        Averaged log-probabilities over the original actions, shape ``(A,)``; ``-inf``
        where ``mask`` is False.
    """
    return masked_log_softmax(np.take_along_axis(logits, perms, axis=1), mask).mean(axis=0)


def masked_log_softmax(logits: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Log-softmax of ``logits`` (shape ``(..., A)``) over the actions where ``mask``
    (``(A,)``, bool) is True; ``-inf`` elsewhere."""
    z = np.where(np.asarray(mask, bool), logits, -np.inf)
    z = z - z.max(axis=-1, keepdims=True)
    return z - np.log(np.exp(z).sum(axis=-1, keepdims=True))
