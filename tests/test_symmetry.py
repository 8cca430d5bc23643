"""Symmetries of the square on observations and actions (ippbench.planners.ppo.symmetry).

The physical checks build the observation of a mirrored/rotated world directly (cells of
the belief permuted, the UAV moved to the transformed lattice point) and compare it with
the transformed observation, so the grid, position and move conventions are tested
against :func:`ippbench.observations.build_observation` itself, not against each other.
"""

from __future__ import annotations

import numpy as np
import pytest

from ippbench.conformance import small_mission
from ippbench.formulations import make_formulation
from ippbench.geometry import ActionSet
from ippbench.maps.categorical import CategoricalBase
from ippbench.observations import build_observation
from ippbench.planners.ppo.symmetry import (
    SQUARE_SYMMETRIES,
    Symmetry,
    average_log_probs,
    symmetric_batch,
)

pytestmark = pytest.mark.unit


class _FixedCategorical(CategoricalBase):
    """A categorical belief with given class probabilities (``(n, K)``)."""

    def __init__(self, probs: np.ndarray, like) -> None:
        self._p = probs
        self.n_classes, self.interesting, self.confusion = \
            like.n_classes, like.interesting, like.confusion

    @property
    def probs(self) -> np.ndarray:
        return self._p


def _flown_discrete_mission():
    mission = small_mission("discrete", 1)
    mission.reset(7)
    for _ in range(3):  # a few measurements, so the map is not uniform
        mission.step(int(np.flatnonzero(mission.valid_mask())[0]))
    return mission


def _transformed_lattice_index(g: Symmetry, spec, ij) -> tuple[int, int]:
    xy = g.point(spec.lattice.position_m(ij) / spec.grid.side_m) * spec.grid.side_m
    col, row = np.rint((xy - spec.lattice.origin_m) / spec.lattice.spacing_m).astype(int)
    return int(row), int(col)


def test_group_has_eight_distinct_elements_acting_as_permutations():
    moves = ActionSet(2.0).moves
    perms = {tuple(g.action_permutation(moves)) for g in SQUARE_SYMMETRIES}
    assert len(SQUARE_SYMMETRIES) == 8 and len(perms) == 8
    assert SQUARE_SYMMETRIES[0] == Symmetry(False, False, False)
    for p in perms:
        assert sorted(p) == list(range(len(moves)))


def test_mirror_x_by_hand():
    g = Symmetry(swap=False, flip_x=True, flip_y=False)
    grid = np.arange(6.0).reshape(1, 2, 3)  # rows y, columns x
    np.testing.assert_array_equal(g.grid(grid), [[[2, 1, 0], [5, 4, 3]]])
    np.testing.assert_allclose(g.point([0.2, 0.7]), [0.8, 0.7])
    np.testing.assert_array_equal(g.move([[1, 2]]), [[1, -2]])  # (dy, dx) -> (dy, -dx)
    swap = Symmetry(swap=True, flip_x=False, flip_y=False)
    np.testing.assert_array_equal(swap.grid(grid), [[[0, 3], [1, 4], [2, 5]]])
    np.testing.assert_allclose(swap.point([0.2, 0.7]), [0.7, 0.2])


def test_action_set_must_be_closed():
    with pytest.raises(ValueError, match="not closed"):
        Symmetry(True, False, False).action_permutation(np.array([[0, 1], [0, -1]]))


@pytest.mark.parametrize("egocentric", [False, True], ids=["map", "egocentric"])
@pytest.mark.parametrize("g", SQUARE_SYMMETRIES, ids=str)
def test_transformed_observation_is_the_observation_of_the_transformed_world(g, egocentric):
    mission = _flown_discrete_mission()
    spec = mission.spec
    form = make_formulation("ours", spec)
    size = spec.grid.size
    obs = build_observation(form, mission.belief, mission.position, mission.budget_left_s,
                            8, pose_channel=True, egocentric=egocentric)

    cells = np.arange(size * size).reshape(size, size)
    moved = g.grid(cells[None])[0].ravel()  # moved[new cell] = old cell
    world = _FixedCategorical(np.asarray(mission.belief.probs)[moved], mission.belief)
    ij = _transformed_lattice_index(g, spec, mission.position)
    obs_g = build_observation(form, world, ij, mission.budget_left_s, 8, pose_channel=True,
                              egocentric=egocentric)

    grids, vectors = symmetric_batch(obs["grid"], obs["vector"])
    k = SQUARE_SYMMETRIES.index(g)
    np.testing.assert_allclose(grids[k], obs_g["grid"], atol=1e-6)
    np.testing.assert_allclose(vectors[k], obs_g["vector"], atol=1e-6)


@pytest.mark.parametrize("g", SQUARE_SYMMETRIES, ids=str)
def test_transformed_move_lands_on_the_transformed_destination(g):
    spec = small_mission("discrete").spec
    perm = g.action_permutation(spec.actions.moves)
    start = (1, 2)
    for a, move in enumerate(spec.actions.moves):
        dest = tuple(np.asarray(start) + move)
        via_perm = np.asarray(_transformed_lattice_index(g, spec, start)) + \
            spec.actions.moves[perm[a]]
        assert tuple(via_perm) == _transformed_lattice_index(g, spec, dest)


def _linear_policy(seed: int, d_in: int, n_actions: int):
    w = np.random.default_rng(seed).normal(size=(d_in, n_actions))
    return lambda grids, vecs: np.concatenate([grids.reshape(len(grids), -1), vecs], 1) @ w


def test_averaged_policy_is_exactly_equivariant():
    rng = np.random.default_rng(1)
    moves = ActionSet(2.0).moves
    perms = np.stack([g.action_permutation(moves) for g in SQUARE_SYMMETRIES])
    grid, vec = rng.random((3, 6, 6)), rng.random(5)
    mask = np.array([True] * 9 + [False] * 3)
    policy = _linear_policy(2, 3 * 36 + 5, len(moves))  # not equivariant by itself
    base = average_log_probs(policy(*symmetric_batch(grid, vec)), perms, mask)
    assert np.all(np.isneginf(base[~mask]))
    np.testing.assert_allclose(np.exp(base[mask]).sum() <= 1.0 + 1e-12, True)
    for k, g in enumerate(SQUARE_SYMMETRIES):
        v = vec.copy()
        v[:2] = g.point(vec[:2])
        mask_g = np.zeros_like(mask)
        mask_g[perms[k][mask]] = True
        out = average_log_probs(policy(*symmetric_batch(g.grid(grid), v)), perms, mask_g)
        np.testing.assert_allclose(out[perms[k]], base, atol=1e-12)


def test_average_of_identical_rows_is_the_masked_log_softmax():
    logits = np.tile(np.array([1.0, 2.0, 0.5, -1.0]), (8, 1))
    perms = np.tile(np.arange(4), (8, 1))
    mask = np.array([True, True, False, True])
    z = np.array([1.0, 2.0, -1.0])
    expect = z - np.log(np.exp(z).sum())
    np.testing.assert_allclose(average_log_probs(logits, perms, mask)[mask], expect)
