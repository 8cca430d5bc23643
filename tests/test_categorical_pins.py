"""The categorical map pinned from first principles (DESIGN.md §5, discrete): a configured
prior, a perfect sensor given as an integer matrix, the probability floor, the sampled
look-ahead's labels drawn from each cell's own predictive, chained and batched look-aheads,
the path batch's states, read-only caches, views refused after every update, and the
refusal messages.

Every expected number is worked out here by hand (in a comment) or by code written
independently of :mod:`ippbench.maps.categorical` (``scipy.stats.entropy``, an explicit sum
over label sequences).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.stats import entropy as scipy_entropy

from ippbench.errors import IppbenchError
from ippbench.maps.categorical import CategoricalBelief
from ippbench.sensors import Measurement, PathSites, Sites, confusion_matrix

pytestmark = pytest.mark.unit

#: rows: true class, columns: observed label; rows sum to 1; C ≠ Cᵀ
#: (column sums 0.9, 1.2, 0.9)
C = np.array([[0.6, 0.3, 0.1],
              [0.2, 0.7, 0.1],
              [0.1, 0.2, 0.7]])


def _sites(cells) -> Sites:
    cells = np.asarray(cells, dtype=np.int64)
    return Sites(cells, np.zeros((len(cells), 2)), np.zeros(len(cells)))


def _observe(belief: CategoricalBelief, cells, labels) -> None:
    belief.update(Measurement(_sites(cells), np.asarray(labels, dtype=np.int64)))


def _h(p, measure: str = "entropy") -> float:
    h = float(scipy_entropy(p))
    return np.exp(h) if measure == "exp_entropy" else h


def _expected_after(p, conf, n_obs: int, measure: str = "entropy") -> float:
    """``E[H(posterior)]`` after ``n_obs`` independent looks at a cell with belief ``p``:
    the sum over every ordered label sequence of its probability times the entropy of the
    posterior it gives."""
    if n_obs == 0:
        return _h(p, measure)
    total = 0.0
    for labels in itertools.product(range(len(p)), repeat=n_obs):
        joint = np.array(p, float)
        for o in labels:
            joint = joint * conf[:, o]
        total += joint.sum() * _h(joint / joint.sum(), measure)
    return total


def _posteriors(p, conf) -> list[np.ndarray]:
    """The posterior after one look with each possible label, by Bayes' rule."""
    return [p * conf[:, o] / (p * conf[:, o]).sum() for o in range(len(p))]


def _which(q, candidates) -> int:
    """Index of the candidate distribution ``q`` equals (to 1e-12); -1 if none."""
    hits = [i for i, c in enumerate(candidates) if np.allclose(q, c, rtol=0, atol=1e-12)]
    return hits[0] if len(hits) == 1 else -1


# --- construction ------------------------------------------------------------------------------
def test_a_configured_prior_is_every_cells_start():
    belief = CategoricalBelief(2, 3, np.array([2]), C, prior=np.array([0.5, 0.3, 0.2]))
    np.testing.assert_allclose(belief.probs, [[0.5, 0.3, 0.2]] * 2, atol=1e-12)
    np.testing.assert_allclose(belief.interest_probability(), [0.2, 0.2], atol=1e-12)
    # label 1 at cell 0: ∝ (0.5·0.3, 0.3·0.7, 0.2·0.2) = (0.15, 0.21, 0.04) / 0.40
    _observe(belief, [0], [1])
    np.testing.assert_allclose(belief.probs[0], [0.375, 0.525, 0.1], atol=1e-12)
    np.testing.assert_allclose(belief.probs[1], [0.5, 0.3, 0.2], atol=1e-12)
    assert belief.uncertainty("entropy")[1] == pytest.approx(_h([0.5, 0.3, 0.2]), abs=1e-12)


def test_a_perfect_sensor_given_as_an_integer_matrix():
    """A permutation matrix of ints (class k is always read as label k + 1 mod 3): every
    label reveals the class, so one look leaves no expected entropy; its float copy agrees."""
    perm = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]])
    ints = CategoricalBelief(2, 3, np.array([2]), perm)
    floats = CategoricalBelief(2, 3, np.array([2]), perm.astype(float))
    for belief in (ints, floats):
        once = belief.simulate(_sites([0]))
        twice = belief.simulate(_sites([1, 1]))
        assert once.uncertainty("entropy")[0] == pytest.approx(0.0, abs=1e-9)
        assert once.uncertainty("exp_entropy")[0] == pytest.approx(1.0, abs=1e-9)
        assert once.uncertainty("entropy")[1] == pytest.approx(np.log(3), abs=1e-12)
        assert twice.uncertainty("entropy")[1] == pytest.approx(0.0, abs=1e-9)
        # label 1 comes only from class 0 (column 1 of the matrix)
        _observe(belief, [1], [1])
        np.testing.assert_allclose(belief.probs[1], [1.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(ints.probs, floats.probs, atol=1e-15)


def test_the_floor_keeps_contradicting_looks_of_a_perfect_sensor_a_distribution():
    """A likelihood of 0 is floored at 1e-12 (P_FLOOR), so a perfect sensor that reads
    label 0 and then label 1 at one cell leaves it split between classes 0 and 1, finite."""
    belief = CategoricalBelief(1, 3, np.array([2]), np.eye(3))
    _observe(belief, [0], [0])
    # ∝ (1, 1e-12, 1e-12)
    assert belief.probs[0, 1] == pytest.approx(1e-12 / (1 + 2e-12), rel=1e-9)
    _observe(belief, [0], [1])
    # ∝ (1e-12, 1e-12, 1e-24): about (0.5, 0.5, 5e-13)
    p = belief.probs[0]
    assert np.isfinite(p).all()
    np.testing.assert_allclose(p, [0.5, 0.5, 0.0], atol=1e-9)
    assert belief.uncertainty("entropy")[0] == pytest.approx(np.log(2), abs=1e-9)


# --- versions and read-only caches -------------------------------------------------------------
def test_every_update_outdates_the_views_made_before_it():
    belief = CategoricalBelief(3, 3, np.array([2]), C)
    _observe(belief, [0], [0])
    expected = belief.simulate(_sites([1]))
    sampled = belief.simulate(_sites([1]), rng=np.random.default_rng(0))
    expected.uncertainty()  # valid until the next update
    _observe(belief, [2], [2])
    assert belief.version == 2
    with pytest.raises(RuntimeError, match="updated"):
        expected.uncertainty()
    with pytest.raises(RuntimeError, match="updated"):
        _ = sampled.probs


def test_the_beliefs_cached_arrays_are_read_only():
    belief = CategoricalBelief(3, 3, np.array([0, 2]), C)
    _observe(belief, [0, 1], [1, 2])
    want_h = [_h(p) for p in belief.probs]
    want_p = belief.probs[:, 0] + belief.probs[:, 2]
    for measure in ("entropy", "exp_entropy"):
        with pytest.raises(ValueError, match="read-only"):
            belief.uncertainty(measure)[0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        belief.interest_probability()[0] = 0.0
    np.testing.assert_allclose(belief.uncertainty("entropy"), want_h, atol=1e-12)
    np.testing.assert_allclose(belief.interest_probability(), want_p, atol=1e-12)
    sampled = belief.simulate(_sites([2]), rng=np.random.default_rng(1))
    with pytest.raises(ValueError, match="read-only"):
        sampled.probs[2, 0] = 1.0


# --- sampled look-ahead ------------------------------------------------------------------------
def test_sampled_labels_follow_each_cells_own_predictive():
    """Every cell draws its label from its own q(o) = Σ_k p(k) C[k, o]: cells at the uniform
    prior (q = column sums / 3 = (0.3, 0.4, 0.3)) interleaved with cells that saw label 2
    twice (p ∝ (0.01, 0.01, 0.49), q = (0.057, 0.108, 0.345) / 0.51)."""
    n = 20000
    belief = CategoricalBelief(n, 3, np.array([2]), C)
    seen = np.arange(1, n, 2)
    _observe(belief, np.repeat(seen, 2), np.full(2 * len(seen), 2))
    p_seen = np.array([0.01, 0.01, 0.49]) / 0.51
    np.testing.assert_allclose(belief.probs[seen[0]], p_seen, atol=1e-12)
    view = belief.simulate(_sites(np.arange(n)), rng=np.random.default_rng(2))
    for cells, p, q in ((np.arange(0, n, 2), np.full(3, 1 / 3), np.array([0.3, 0.4, 0.3])),
                        (seen, p_seen, np.array([0.057, 0.108, 0.345]) / 0.51)):
        cands = np.array(_posteriors(p, C))  # (label, class)
        match = np.all(np.abs(view.probs[cells][:, None, :] - cands) < 1e-12, axis=2)
        assert (match.sum(axis=1) == 1).all()  # each cell: one Bayes update with one label
        labels = np.argmax(match, axis=1)
        freq = np.bincount(labels, minlength=3) / len(cells)
        # binomial standard error sqrt(q(1 − q)/10000) <= 0.005; 4 of them
        np.testing.assert_allclose(freq, q, atol=0.02)


def test_a_sampled_view_of_a_sampled_view():
    """Two sampled looks at cell 0 in turn: its posterior is the uniform prior times
    C[:, o1]·C[:, o2] for some labels, and the view's p_I (class 2) is that posterior's."""
    belief = CategoricalBelief(2, 3, np.array([2]), C)
    one = belief.simulate(_sites([0]), rng=np.random.default_rng(3))
    two = one.simulate(_sites([0]), rng=np.random.default_rng(4))
    o1 = _which(one.probs[0], _posteriors(np.full(3, 1 / 3), C))
    assert o1 >= 0
    o2 = _which(two.probs[0], _posteriors(one.probs[0], C))
    assert o2 >= 0
    joint = C[:, o1] * C[:, o2]
    np.testing.assert_allclose(two.probs[0], joint / joint.sum(), atol=1e-12)
    np.testing.assert_allclose(two.probs[1], 1 / 3, atol=1e-12)
    # p(class 2 | label o) ≠ 1/3 for every o (0.1/0.9, 0.2/1.2, 0.7/0.9): a sampled p_I moves
    np.testing.assert_allclose(one.interest_probability(), [one.probs[0, 2], 1 / 3], atol=1e-12)
    np.testing.assert_allclose(two.interest_probability(), [joint[2] / joint.sum(), 1 / 3],
                               atol=1e-12)
    assert one.interest_probability()[0] != pytest.approx(1 / 3, abs=1e-3)
    np.testing.assert_allclose(two.uncertainty("entropy"), [_h(two.probs[0]), np.log(3)],
                               atol=1e-12)
    np.testing.assert_array_equal(two.cells, [0])


def test_a_sampled_view_keeps_the_distinct_cells_its_step_touched():
    belief = CategoricalBelief(5, 3, np.array([2]), C)
    view = belief.simulate(_sites([3, 1, 3]), rng=np.random.default_rng(5))
    np.testing.assert_array_equal(view.cells, [1, 3])
    np.testing.assert_array_equal(belief.simulate(_sites([3, 1, 3])).cells, [1, 3])


def test_a_look_ahead_of_no_sites_is_the_belief():
    """A move too short for a capture yields no sites: both look-aheads leave every cell."""
    belief = CategoricalBelief(3, 3, np.array([2]), C)
    _observe(belief, [0], [2])
    for rng in (None, np.random.default_rng(6)):
        view = belief.simulate(_sites([]), rng=rng)
        np.testing.assert_allclose(view.probs, belief.probs, atol=0)
        np.testing.assert_allclose(view.uncertainty("entropy"), belief.uncertainty("entropy"),
                                   atol=0)


def test_simulate_many_with_a_generator_samples_each_action():
    belief = CategoricalBelief(4, 3, np.array([2]), C)
    _observe(belief, [0, 1], [0, 2])
    probs0 = np.array(belief.probs, copy=True)
    cands = [_sites([0]), _sites([1, 2])]
    views = belief.simulate_many(cands, rng=np.random.default_rng(7))
    for view, s in zip(views, cands, strict=True):
        for c in s.cells:  # one Bayes update with some label, not the belief's own p
            assert _which(view.probs[c], _posteriors(probs0[c], C)) >= 0
            assert not np.allclose(view.probs[c], probs0[c], atol=1e-6)
    # one generator, drawn action after action
    rng = np.random.default_rng(7)
    for view, s in zip(views, cands, strict=True):
        np.testing.assert_array_equal(view.probs, belief.simulate(s, rng=rng).probs)


# --- refusals ----------------------------------------------------------------------------------
def test_an_expected_look_ahead_from_a_sampled_view_is_refused_by_message():
    belief = CategoricalBelief(4, 3, np.array([2]), C)
    sampled = belief.simulate(_sites([1]), rng=np.random.default_rng(8))
    message = r"^cannot take an expected look-ahead from a sampled view$"
    with pytest.raises(ValueError, match=message):
        sampled.simulate(_sites([2]))
    paths = PathSites(_sites([2]), np.zeros(1, np.int64), np.zeros(1, np.int64), 1, 1)
    with pytest.raises(ValueError, match=message):
        sampled.simulate_paths(paths)


# --- a batch of expected look-ahead paths ------------------------------------------------------
def test_path_states_by_hand():
    """Two paths of two segments over four cells: path 0 sees cells {0, 1} then {1};
    path 1 sees nothing then cell 2 twice (two overlapping images)."""
    belief = CategoricalBelief(4, 3, np.array([0, 2]), C)
    _observe(belief, [0, 1, 2, 2], [0, 2, 1, 1])
    probs = np.array(belief.probs, copy=True)
    ps = PathSites(_sites([0, 1, 1, 2, 2]), np.array([0, 0, 0, 1, 1]),
                   np.array([0, 0, 1, 1, 1]), 2, 2)
    states = belief.simulate_paths(ps)
    counts = np.array([[[0, 0, 0, 0], [1, 1, 0, 0], [1, 2, 0, 0]],
                       [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 2, 0]]])
    np.testing.assert_array_equal(states.counts, counts)
    # the read-only belief interface: E[posterior] is the belief, so probs and p_I are its
    assert states.feature == "discrete"
    assert states.n_classes == 3
    np.testing.assert_array_equal(states.interesting, [0, 2])
    np.testing.assert_allclose(states.probs, probs, atol=0)
    np.testing.assert_allclose(states.interest_probability(), probs[:, 0] + probs[:, 2],
                               atol=1e-12)
    # the uncertainty of the whole batch (default measure: entropy) and of one position
    want = np.array([[[_expected_after(probs[c], C, k) for c, k in enumerate(row)]
                      for row in path] for path in counts])
    np.testing.assert_allclose(states.uncertainty(), want, atol=1e-12)
    np.testing.assert_allclose(states.uncertainty("entropy"), want, atol=1e-12)
    last = states.step(2)
    np.testing.assert_array_equal(last.counts, counts[:, 2])
    want_exp = [[_expected_after(probs[c], C, k, "exp_entropy") for c, k in enumerate(row)]
                for row in counts[:, 2]]
    np.testing.assert_allclose(last.uncertainty("exp_entropy"), want_exp, atol=1e-12)
    np.testing.assert_array_equal(states.step(slice(1, 3)).step(1).counts, counts[:, 2])


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"confusion": np.array([[0.9, 0.2, 0.0], [0.1, 0.8, 0.1], [0.0, 0.1, 0.9]])},
     r"confusion matrix must be probabilities \(every row non-negative, summing to 1\), "
     r"got \[\[0\.9, 0\.2, 0\.0\]"),  # row 0 sums to 1.1
    ({"confusion": np.array([[1.1, -0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])},
     r"confusion matrix must be probabilities"),  # rows sum to 1, one entry negative
    ({"confusion": np.eye(2)}, r"confusion matrix must have shape \(3, 3\) for 3 classes, "
                               r"got \(2, 2\)"),
    ({"prior": np.array([0.5, 0.5, 0.5])}, r"prior must be probabilities \(it non-negative"),
    ({"prior": np.array([0.5, 0.5])}, r"prior must have shape \(3,\)"),
    ({"prior": np.array([np.nan, 0.5, 0.5])}, r"prior must be probabilities"),
    ({"interesting": np.array([3])}, r"interesting classes must be indices in 0\.\.2, got \[3\]"),
    ({"interesting": np.array([-1])}, r"interesting classes must be indices in 0\.\.2"),
])
def test_a_model_that_is_not_one_is_refused_naming_the_value(kwargs, message):
    args = {"interesting": np.array([2]), "confusion": np.eye(3), "prior": None, **kwargs}
    with pytest.raises(IppbenchError, match=message):
        CategoricalBelief(4, 3, args["interesting"], args["confusion"], prior=args["prior"])


def test_a_single_class_map_is_refused():
    with pytest.raises(IppbenchError, match=r"n_classes >= 2, got 1"):
        CategoricalBelief(4, 1, np.array([0]), np.eye(1))


def test_a_computed_confusion_matrix_within_round_off_is_accepted():
    # rows of (1-p) I + p/(K-1) (1 - I) sum to 1 only up to round-off for most p
    for p in (0.1, 0.2, 1 / 3, 0.37):
        CategoricalBelief(4, 5, np.array([4]), confusion_matrix(5, p))
