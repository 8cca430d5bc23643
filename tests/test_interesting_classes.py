"""``mission.interesting_classes``: a discrete mission config fixes F_I (real class maps)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ippbench.config import ProtocolConfig
from ippbench.conformance import small_mission_config
from ippbench.errors import IppbenchError
from ippbench.identity import PlannerIdentity, config_hash, mission_hash
from ippbench.missions.builders import build_mission

VARYING = ProtocolConfig(name="varying", f_th=None, l_gp=None, f_th_range=[0.0, 0.8],
                         l_gp_range=[0.15, 0.55])


@pytest.mark.parametrize("protocol", [ProtocolConfig(), VARYING], ids=["static", "varying"])
def test_fixed_classes_replace_the_draw_and_nothing_else(protocol):
    """F_I is the config's; f_th its encoding 1 - |F_I|/K; terrain, start and l_GP are the
    missions' without the option (the hyper stream is used the same way)."""
    free = small_mission_config("discrete")
    fixed = dataclasses.replace(free, interesting_classes=[2, 0])
    for index in range(4):
        a = build_mission(free, protocol, 0, index)
        b = build_mission(fixed, protocol, 0, index)
        assert b.spec.interesting_classes == (0, 2)
        assert b.spec.f_th == pytest.approx(1 - 2 / 3)
        assert b.spec.start == a.spec.start and b.spec.l_gp == a.spec.l_gp
        np.testing.assert_array_equal(b.truth, a.truth)


@pytest.mark.parametrize("bad", [[], [3], [-1], [0.5], "a"])
def test_bad_classes_are_one_clear_error(bad):
    cfg = dataclasses.replace(small_mission_config("discrete"), interesting_classes=bad)
    with pytest.raises(IppbenchError, match=r"interesting_classes must be a non-empty list of "
                                            r"class ids in 0\.\.2"):
        build_mission(cfg, ProtocolConfig(), 0, 0)


def test_continuous_missions_refuse_classes():
    cfg = dataclasses.replace(small_mission_config("continuous"), interesting_classes=[0])
    with pytest.raises(IppbenchError, match="applies to discrete missions only"):
        build_mission(cfg, ProtocolConfig(), 0, 0)


def test_set_classes_are_other_missions():
    """Fixed classes change the missions' hash and the run's; the caller's config is
    left as it was."""
    code = PlannerIdentity("greedy-v1", "ippbench", "0.1.0", "0" * 64)
    new = {"planner": {"name": "greedy", "params": {}}, "seed": 0,
           "mission": {"name": "discrete", "n_classes": 3, "interesting_classes": None},
           "protocol": {"name": "static"}}
    fixed = {**new, "mission": {**new["mission"], "interesting_classes": [1]}}
    assert config_hash(fixed, code) != config_hash(new, code)
    assert mission_hash(fixed) != mission_hash(new)
    assert "interesting_classes" in new["mission"]  # the caller's config is not changed
