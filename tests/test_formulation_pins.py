"""The formulations' arguments pinned: prev's β and δ are checked by name and range, with
the message a user sees (DESIGN.md §7; errors are part of the API)."""

from __future__ import annotations

import pytest

from ippbench.conformance import small_mission
from ippbench.errors import IppbenchError
from ippbench.formulations import PrevFormulation, make_formulation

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
