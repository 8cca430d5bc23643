"""Same config + seed => identical results; common random numbers across planners
(DESIGN.md §2, §12)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import ippbench.runner as runner_mod
from ippbench.config import FormulationConfig, PlannerConfig, ProtocolConfig, RunConfig
from ippbench.conformance import small_mission_config
from ippbench.episode import run_episode
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.registry import registry
from ippbench.runner import run_missions
from ippbench.seeding import STREAMS, mission_seed

pytestmark = pytest.mark.determinism

FEATURES = ("continuous", "discrete")
PLANNERS = ("greedy", "coverage")


def run_cfg(planner: str, feature: str, seed: int = 3) -> RunConfig:
    return RunConfig(planner=PlannerConfig(name=planner, params={}),
                     formulation=FormulationConfig(name="ours"),
                     mission=small_mission_config(feature, budget_s=25.0),
                     protocol=ProtocolConfig(), n_missions=2, seed=seed, progress=False)


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.mark.parametrize("feature", FEATURES)
@pytest.mark.parametrize("planner", PLANNERS)
def test_same_config_same_episode_rows(planner, feature):
    cfg = run_cfg(planner, feature)
    a = run_missions(cfg, None, [0, 1])
    b = run_missions(run_cfg(planner, feature), None, [0, 1])
    assert len(a) == len(b) == 2
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            if k.startswith("replan_time_"):
                continue
            assert same(ra[k], rb[k]), (k, ra[k], rb[k])
    # the rows are about different missions, so the check above is not vacuous (the
    # terrain description alone may coincide: a gp terrain's names only its lengthscale)
    assert a[0]["mission_index"] == 0 and a[1]["mission_index"] == 1
    truths = [build_mission(cfg.mission, cfg.protocol, cfg.seed, i).truth for i in (0, 1)]
    assert not np.array_equal(*truths)
    assert a[0]["ii"] != a[1]["ii"]


@pytest.mark.parametrize("feature", FEATURES)
def test_missions_identical_across_planners(feature):
    rows = {p: run_missions(run_cfg(p, feature), None, [0, 1]) for p in PLANNERS}
    keys = ("terrain", "start_row", "start_col", "f_th", "l_gp", "interesting_classes",
            "budget_s", "mission_index")
    for ra, rb in zip(rows["greedy"], rows["coverage"], strict=True):
        assert {k: ra[k] for k in keys} == {k: rb[k] for k in keys}
    # ... while the planners themselves behave differently
    assert [r["ii"] for r in rows["greedy"]] != [r["ii"] for r in rows["coverage"]]


def test_runner_seeds_do_not_depend_on_planner(monkeypatch):
    seen: dict[str, list] = {}
    real = runner_mod.run_episode

    def spy(mission, planner, formulation, sensor_seed, planner_seed):
        seen.setdefault(planner.name, []).append(
            (tuple(sensor_seed.generate_state(4)), tuple(planner_seed.generate_state(4))))
        return real(mission, planner, formulation, sensor_seed, planner_seed)

    monkeypatch.setattr(runner_mod, "run_episode", spy)
    for p in PLANNERS:
        run_missions(run_cfg(p, "continuous"), None, [0, 1])
    assert seen["greedy"] == seen["coverage"]
    expected = [tuple(mission_seed(3, "static", "continuous", i, s).generate_state(4))
                for i in (0, 1) for s in ("sensor", "planner")]
    got = [x for pair in seen["greedy"] for x in pair]
    assert got == expected


@pytest.mark.parametrize("feature", FEATURES)
def test_terrain_and_start_depend_on_index_and_seed_only(feature):
    cfg = small_mission_config(feature)
    proto = ProtocolConfig()
    m00, m00b = build_mission(cfg, proto, 0, 0), build_mission(cfg, proto, 0, 0)
    np.testing.assert_array_equal(m00.truth, m00b.truth)
    assert m00.spec.start == m00b.spec.start
    assert m00.spec.interesting_classes == m00b.spec.interesting_classes
    m01, m10 = build_mission(cfg, proto, 0, 1), build_mission(cfg, proto, 1, 0)
    assert not np.array_equal(m00.truth, m01.truth)
    assert not np.array_equal(m00.truth, m10.truth)
    assert m00.spec.terrain == m00b.spec.terrain
    if feature == "continuous":
        # default gp generator with the Static protocol's fixed l_GP = 0.35: the same
        # description for every mission, so only the fields themselves tell them apart
        assert m00.spec.terrain == m01.spec.terrain == m10.spec.terrain \
            == "gp(matern32, l=0.350)"
    else:  # the spectral generator draws α per mission and names it
        assert m00.spec.terrain != m01.spec.terrain != m10.spec.terrain


def _standardised_noise(feature: str, planner_name: str, index: int = 0, seed: int = 0):
    """Run one episode and return the sensor's standard-normal / uniform draws in order."""
    mission = build_mission(small_mission_config(feature), ProtocolConfig(), seed, index)
    draws: list[np.ndarray] = []
    sensor = mission.sensor
    read = sensor.read

    def recording_read(sites, truth, rng):
        state = rng.bit_generator.state
        meas = read(sites, truth, rng)
        replay = np.random.default_rng()
        replay.bit_generator.state = state
        if feature == "continuous":
            z = (meas.values - truth[sites.cells]) / np.sqrt(sites.noise_var)
            np.testing.assert_allclose(z, replay.standard_normal(len(sites)), atol=1e-9)
            draws.append(z)
        else:
            draws.append(replay.random(len(sites)))
        return meas

    sensor.read = recording_read
    planner = registry.make(planner_name)
    run_episode(mission, planner, make_formulation("ours", mission.spec),
                mission_seed(seed, "static", feature, index, "sensor"),
                mission_seed(seed, "static", feature, index, "planner"))
    return np.concatenate(draws)


@pytest.mark.parametrize("feature", FEATURES)
def test_sensor_noise_stream_is_common_across_planners(feature):
    a = _standardised_noise(feature, "greedy")
    b = _standardised_noise(feature, "coverage")
    n = min(len(a), len(b))
    assert n > 10
    # both planners consume the same stream: one is a prefix of the other's
    np.testing.assert_allclose(a[:n], b[:n], atol=1e-9)
    # and it is exactly the mission's sensor stream
    rng = np.random.default_rng(mission_seed(0, "static", feature, 0, "sensor"))
    ref = rng.standard_normal(n) if feature == "continuous" else rng.random(n)
    np.testing.assert_allclose(a[:n], ref, atol=1e-9)
    # other missions and other seeds get other noise
    c = _standardised_noise(feature, "greedy", index=1)
    d = _standardised_noise(feature, "greedy", seed=1)
    m = min(len(a), len(c), len(d))
    assert not np.allclose(a[:m], c[:m])
    assert not np.allclose(a[:m], d[:m])


def test_mission_seed_streams_distinct_and_reproducible():
    states = {s: tuple(mission_seed(0, "static", "continuous", 0, s).generate_state(4))
              for s in STREAMS}
    assert len(set(states.values())) == len(STREAMS)
    again = {s: tuple(mission_seed(0, "static", "continuous", 0, s).generate_state(4))
             for s in STREAMS}
    assert states == again
    keys = [(1, "static", "continuous", 0), (0, "varying", "continuous", 0),
            (0, "static", "discrete", 0), (0, "static", "continuous", 1)]
    for key in keys:
        other = tuple(mission_seed(*key, "sensor").generate_state(4))
        assert other != states["sensor"], key
    with pytest.raises(ValueError, match="unknown stream"):
        mission_seed(0, "static", "continuous", 0, "greedy")


def test_mission_seed_is_process_independent():
    # Python's str hash is salted per process; the seed derivation must not use it.
    code = ("from ippbench.seeding import mission_seed;"
            "print(list(mission_seed(5, 'varying', 'discrete', 7, 'terrain').generate_state(3)))")
    outs = set()
    for hashseed in ("1", "2"):
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env={"PYTHONHASHSEED": hashseed, "PATH": ""}, check=True)
        outs.add(res.stdout.strip())
    here = str(list(mission_seed(5, "varying", "discrete", 7, "terrain").generate_state(3)))
    assert outs == {here}
