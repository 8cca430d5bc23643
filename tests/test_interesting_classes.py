"""``mission.interesting_classes``: a discrete mission config fixes F_I (real class maps)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ippbench.config import ProtocolConfig
from ippbench.conformance import small_mission_config
from ippbench.errors import IppbenchError
from ippbench.identity import config_hash, mission_hash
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


def test_unset_classes_keep_the_hashes_of_configs_written_before_the_option():
    """A config without the key (older run directories) and one with its default ``null``
    name the same run and the same missions; a set value changes both."""
    old = {"planner": {"name": "greedy", "params": {}}, "seed": 0,
           "mission": {"name": "discrete", "n_classes": 3}, "protocol": {"name": "static"}}
    new = {**old, "mission": {**old["mission"], "interesting_classes": None}}
    fixed = {**old, "mission": {**old["mission"], "interesting_classes": [1]}}
    assert config_hash(new) == config_hash(old) and mission_hash(new) == mission_hash(old)
    assert config_hash(fixed) != config_hash(old) and mission_hash(fixed) != mission_hash(old)
    assert "interesting_classes" in new["mission"]  # the caller's config is not changed
