"""The formulations and belief arrays pinned (DESIGN.md §7): the arguments' checks with the
message a user sees, rewards of a batch of states with one state per path (eq. 6, prev-C's
``μ + βσ >= f_th`` by hand), and what a frozen snapshot or a batch of states reports."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import entropy as scipy_entropy
from scipy.stats import norm

from ippbench.conformance import small_mission
from ippbench.errors import IppbenchError
from ippbench.formulations import OursFormulation, PrevFormulation, make_formulation
from ippbench.maps import CategoricalBelief
from ippbench.maps.arrays import BeliefArrays
from ippbench.sensors import Measurement, PathSites, Sites, confusion_matrix

pytestmark = pytest.mark.unit


@pytest.mark.parametrize(("params", "message"), [
    (dict(beta=-0.1), "formulation.beta must be a finite number >= 0, got -0.1"),
    (dict(beta=float("inf")), "formulation.beta must be a finite number >= 0, got inf"),
    (dict(undecided_margin=-0.01), "formulation.undecided_margin must be in [0.0, 1.0], "
                                   "got -0.01"),
    # δ is a half-width in probability: above 1 the undecided band covers every p_I
    (dict(undecided_margin=1.5), "formulation.undecided_margin must be in [0.0, 1.0], got 1.5"),
    (dict(undecided_margin="wide"), "formulation.undecided_margin must be a number in "
                                    "[0.0, 1.0], got 'wide'"),
])
@pytest.mark.parametrize("feature", ["continuous", "discrete"])
def test_prev_refuses_bad_parameters_by_name(feature, params, message):
    spec = small_mission(feature).spec
    with pytest.raises(IppbenchError) as err:
        make_formulation("prev", spec, **params)
    assert str(err.value) == message


def test_prev_accepts_the_ends_of_its_ranges():
    spec = small_mission("discrete").spec
    for delta in (0.0, 1.0):
        assert PrevFormulation(spec, undecided_margin=delta).undecided_margin == delta
    assert PrevFormulation(spec, beta=0.0).beta == 0.0
    assert PrevFormulation(spec, beta=3.5).beta == 3.5


def test_ours_refuses_an_unknown_normalisation_by_name():
    spec = small_mission("continuous").spec
    with pytest.raises(IppbenchError) as err:
        OursFormulation(spec, normalise="H0")
    assert str(err.value) == "unknown formulation.normalise 'H0'; known: prior, step"


# --- rewards of a batch with one state per path ---------------------------------------------
def _centre_sites(grid, cells, noise_var: float = 0.01) -> Sites:
    cells = np.asarray(cells, np.int64)
    return Sites(cells, grid.centres[cells], np.full(len(cells), noise_var))


@pytest.mark.parametrize("name", ["ours", "prev"])
def test_pair_rewards_of_one_state_per_path_are_each_paths_first_reward(name):
    mission = small_mission("continuous")
    spec, belief = mission.spec, mission.reset(seed=4).belief
    grid = spec.grid
    belief.update(Measurement(_centre_sites(grid, [0, 13, 70]), np.array([0.1, 0.9, 0.2])))
    # three paths of two segments; segment 0 measures the cells below
    first = {0: [1, 2], 1: [14], 2: [71, 83, 84]}
    cells = [c for b in range(3) for c in first[b] + [100 + b]]
    path = np.array([b for b in range(3) for _ in first[b] + [0]])
    step = np.array([j for b in range(3) for j in [0] * len(first[b]) + [1]])
    states = belief.simulate_paths(PathSites(_centre_sites(grid, cells), path, step, 3, 2))
    form = make_formulation(name, spec, **({"beta": 0.5} if name == "prev" else {}))
    got = form.pair_rewards(states.step(0), states.step(1))  # (B, n) states: (B,) rewards
    assert got.shape == (3,)
    mu, var_b, sd_b = np.asarray(belief.mean), np.asarray(belief.variance), \
        np.sqrt(belief.variance)
    for b in range(3):
        var_a = np.asarray(belief.simulate(_centre_sites(grid, first[b])).variance)
        if name == "ours":  # eq. 6 with eq. 5's p_I
            weight = norm.sf(spec.f_th, loc=mu, scale=sd_b) / var_b
        else:  # prev-C: variance reduction over Î = {μ + 0.5 σ >= f_th}
            weight = (mu + 0.5 * sd_b >= spec.f_th).astype(float)
        assert got[b] == pytest.approx(np.sum((var_b - var_a) * weight), rel=1e-9)
    assert len(set(np.round(got, 9))) == 3  # the paths really differ


# --- what belief arrays report ----------------------------------------------------------------
def _categorical(n_cells: int = 5) -> CategoricalBelief:
    belief = CategoricalBelief(n_cells, 3, np.array([0, 2]), confusion_matrix(3, 0.2))
    cells = np.array([0, 0, 3])
    belief.update(Measurement(Sites(cells, np.zeros((3, 2)), np.zeros(3)), np.array([2, 2, 1])))
    return belief


def test_a_snapshot_reports_the_class_count_and_entropies_of_its_belief():
    belief = _categorical()
    snap = BeliefArrays.of(belief)
    assert snap.n_classes == 3
    probs = np.asarray(belief.probs)
    h = scipy_entropy(probs, axis=1)  # nats
    assert h[0] < h[1] - 0.1  # two reads of cell 0: no longer uniform
    np.testing.assert_allclose(snap.uncertainty(), h, rtol=1e-12)
    np.testing.assert_allclose(snap.uncertainty("entropy"), h, rtol=1e-12)
    np.testing.assert_allclose(snap.uncertainty("exp_entropy"), np.exp(h), rtol=1e-12)
    np.testing.assert_allclose(snap.interest_probability(), probs[:, [0, 2]].sum(axis=1),
                               rtol=1e-12)
    # a batch of class probabilities (..., n, K): K is the last axis, not the cell count
    batch = BeliefArrays("discrete", probs=np.full((2, 4, 5, 3), 1 / 3),
                         interesting=np.array([1]))
    assert batch.n_classes == 3
    assert BeliefArrays.of(small_mission("continuous").reset(seed=0).belief).n_classes is None


def test_gaussian_arrays_refuse_another_measure_by_name():
    arrays = BeliefArrays("continuous", f_th=0.5, mean=np.zeros(3), variance=np.ones(3))
    np.testing.assert_array_equal(arrays.uncertainty(), np.ones(3))
    with pytest.raises(ValueError) as err:
        arrays.uncertainty("entropy")
    assert str(err.value) == "Gaussian maps measure uncertainty as 'variance', not 'entropy'"
