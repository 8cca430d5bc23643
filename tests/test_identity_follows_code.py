"""A run's identity follows the code and data it names: an edited planner, a policy file
swapped during a run and a raster replaced at the same path each give other results a
directory (and rows) of their own, or a refusal naming what changed; never a silent
resume or a pool of two codes under one label."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ippbench import codedigest
from ippbench.registry import registry

from cli_helpers import SMALL, assert_user_error, cli, files_of, run_dirs, tiny_policy_writer

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]

#: A user's plugin package: the planner module imports a helper of its own package (part of
#: its code) and the harness (not part of it); ``unused.py`` is imported by nobody.
PLANNER_SOURCE = '''
from dataclasses import dataclass

import numpy as np

from ippbench.planner import Planner

from . import helper


class EditedPlanner(Planner):
    name = "edited_planner_for_identity_tests"

    @dataclass
    class Params:
        pass

    def plan(self, ctx):
        return helper.pick(ctx.valid_mask)
'''
HELPER_SOURCE = '''
import numpy as np


def pick(mask):
    return int(np.flatnonzero(mask)[0])
'''
PACKAGE = "identity_plugin_pkg"
NAME = "edited_planner_for_identity_tests"


@pytest.fixture(scope="module")
def plugin(tmp_path_factory):
    """The plugin package on ``sys.path``, registered in-process (as ``register()`` would)."""
    root = tmp_path_factory.mktemp("plugin")
    pkg = root / PACKAGE
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "planner.py").write_text(PLANNER_SOURCE)
    (pkg / "helper.py").write_text(HELPER_SOURCE)
    (pkg / "unused.py").write_text("X = 1\n")
    sys.path.insert(0, str(root))
    if NAME not in registry.names():
        registry.register(NAME, f"{PACKAGE}.planner:EditedPlanner", source="a test")
    yield pkg
    sys.path.remove(str(root))


def sha(*texts: str) -> str:
    return hashlib.sha256("".join(texts).encode()).hexdigest()


def test_the_code_digest_covers_the_planner_module_and_the_helpers_it_imports(plugin):
    """Worked out by hand: the digest is SHA-256 over ``name\\0sha256(file)\\n`` of the
    planner module and its package's modules it imports (``from . import helper``: the
    package's empty ``__init__`` and the helper), sorted by name; an edit to a module
    nobody imports changes nothing."""
    module = f"{PACKAGE}.planner"
    files = codedigest.module_files(module)
    assert sorted(files) == [PACKAGE, f"{PACKAGE}.helper", f"{PACKAGE}.planner"]
    expected = sha(f"{PACKAGE}\0{sha('')}\n", f"{PACKAGE}.helper\0{sha(HELPER_SOURCE)}\n",
                   f"{PACKAGE}.planner\0{sha(PLANNER_SOURCE)}\n")
    assert codedigest.planner_code_sha256(module) == expected
    assert registry.identity(NAME).code_sha256 == expected
    (plugin / "unused.py").write_text("X = 2  # edited\n")
    assert codedigest.planner_code_sha256(module) == expected
    (plugin / "helper.py").write_text(HELPER_SOURCE + "\n# edited\n")
    try:
        assert codedigest.planner_code_sha256(module) != expected
    finally:
        (plugin / "helper.py").write_text(HELPER_SOURCE)
    assert codedigest.planner_code_sha256(module) == expected


def test_built_in_planners_hash_their_own_files_only():
    """greedy's digest is its module alone; MCTS's covers the objectives it imports; no
    built-in planner's digest reads the harness (an edit there renames no run directory)."""
    greedy = codedigest.module_files("ippbench.planners.greedy")
    assert list(greedy) == ["ippbench.planners.greedy"]
    mcts = codedigest.module_files("ippbench.planners.mcts")
    assert "ippbench.planners.objectives" in mcts
    for name in registry.names():
        module = registry.get(name).__module__
        if module.startswith("ippbench.planners."):
            assert all(m.startswith("ippbench.planners.")
                       for m in codedigest.module_files(module)), name
    rl = codedigest.module_files("ippbench.planners.rl")
    assert "ippbench.planners.ppo.network" in rl  # imported inside a function, not at load


def test_finding_the_files_imports_nothing(tmp_path):
    """The files are found on disk, not imported: the RL planner's helpers (which import
    torch) stay unloaded."""
    code = ("import sys; from ippbench.registry import registry; "
            "i = registry.identity('rl_ours'); "
            "print(len(i.code_sha256), 'torch' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["64", "False"]


def run(capsys, results: Path, *extra: str) -> tuple[int, str, str]:
    return cli(capsys, "run", f"results_dir={results}", *SMALL, "n_missions=2", *extra)


def test_an_edited_plugin_recomputes_in_a_new_directory(plugin, capsys, tmp_path):
    code, _, err = run(capsys, tmp_path, f"planner={NAME}")
    assert code == 0, err
    (first,) = run_dirs(tmp_path)
    ep = pd.read_parquet(first / "episodes.parquet")
    recorded = json.loads(ep["planner_code"].iloc[0])
    assert recorded == {"distribution": "", "distribution_version": "",
                        "code_sha256": registry.identity(NAME).code_sha256}
    prov = json.loads((first / "provenance.json").read_text())
    assert prov["planner"]["code_sha256"] == recorded["code_sha256"]

    # unchanged: resumed, nothing recomputed
    code, _, err = run(capsys, tmp_path, f"planner={NAME}")
    assert code == 0 and "2 missions done, 0 to run" in err, err
    pinned = ["hydra.run.dir=" + str(first)]

    (plugin / "planner.py").write_text(PLANNER_SOURCE + "\n# an edit\n")
    try:
        code, _, err = run(capsys, tmp_path, f"planner={NAME}")
        assert code == 0, err
        assert "missions done" not in err  # recomputed, not resumed
        dirs = run_dirs(tmp_path)
        assert len(dirs) == 2
        (second,) = [d for d in dirs if d != first]
        ep2 = pd.read_parquet(second / "episodes.parquet")
        assert ep2["config_hash"].iloc[0] != ep["config_hash"].iloc[0]
        assert ep2["config_hash"].iloc[0] == second.name.split("-")[-1]
        # the two codes are never pooled under one label
        code, _, err = cli(capsys, "summarize", str(tmp_path))
        assert_user_error(code, err, "stands for 2 different variants")
        assert "the planner's code" in err
        # in the old, pinned directory: refused, naming what changed; nothing written
        before = files_of(first)
        code, _, err = run(capsys, tmp_path, f"planner={NAME}", *pinned)
        assert_user_error(code, err, "planner_code")
        assert "the planner's code (its distribution, version or source) has changed" in err
        assert files_of(first) == before
    finally:
        (plugin / "planner.py").write_text(PLANNER_SOURCE)


# --- a learned planner's checkpoint, swapped during a run ------------------------------------
def _file_planner():
    """A planner that follows a file, as a learned planner does (no torch needed)."""
    from dataclasses import dataclass

    from ippbench.digest import sha256_file
    from ippbench.planner import Planner

    class _FilePlanner(Planner):
        name = "file_planner_for_identity_tests"
        needs_checkpoint = True

        @dataclass
        class Params:
            checkpoint: str = ""

        @property
        def checkpoint_path(self) -> Path:
            return Path(self.params.checkpoint)

        def checkpoint_sha256(self) -> str:
            return sha256_file(self.params.checkpoint)

        def plan(self, ctx):
            return int(np.flatnonzero(ctx.valid_mask)[0])

    if _FilePlanner.name not in registry.names():
        registry.register(_FilePlanner.name, _FilePlanner, source="a test")
    return registry.get(_FilePlanner.name)


def test_a_checkpoint_swapped_mid_run_is_refused_and_nothing_is_written(capsys, tmp_path,
                                                                         monkeypatch):
    from ippbench import runner

    cls = _file_planner()
    policy = tmp_path / "policy.bin"
    policy.write_bytes(b"first policy")
    first, second = sha("first policy"), sha("second policy")
    real = runner.run_episode

    def swap_after_the_first_mission(*args, **kw):
        res = real(*args, **kw)
        policy.write_bytes(b"second policy")  # replaced while the run goes on
        return res

    monkeypatch.setattr(runner, "run_episode", swap_after_the_first_mission)
    d = tmp_path / "run"
    code, _, err = run(capsys, tmp_path, f"planner={cls.name}",
                       f"planner.params.checkpoint={policy}", f"hydra.run.dir={d}",
                       "n_missions=3")
    assert_user_error(code, err, f"policy checkpoint {str(policy)!r} changed during the run")
    assert f"SHA-256 {second}, but the run recorded {first}" in err
    ep = pd.read_parquet(d / "episodes.parquet")
    st = pd.read_parquet(d / "steps.parquet")
    assert ep["mission_index"].tolist() == [0]  # mission 1 was not flown, nor written
    assert set(st["mission_index"]) == {0}
    assert set(ep["checkpoint_sha256"]) == set(st["checkpoint_sha256"]) == {first}
    monkeypatch.setattr(runner, "run_episode", real)
    # resuming the pinned directory with the new file: refused, the old rows stay alone
    code, _, err = run(capsys, tmp_path, f"planner={cls.name}",
                       f"planner.params.checkpoint={policy}", f"hydra.run.dir={d}")
    assert_user_error(code, err, "the policy file has changed")
    assert len(pd.read_parquet(d / "episodes.parquet")) == 1


def test_the_rl_planner_refuses_a_policy_replaced_between_missions(tmp_path):
    """The planner itself pins the policy it first loaded (a sweep worker, the gym env)."""
    pytest.importorskip("torch")
    from ippbench.config import MissionConfig, ProtocolConfig
    from ippbench.errors import IppbenchError
    from ippbench.formulations import make_formulation
    from ippbench.missions.builders import build_mission

    spec = build_mission(MissionConfig(grid_size=12, side_m=20, lattice_spacing_m=4,
                                       budget_s=30), ProtocolConfig(), 0, 0).spec
    path = tmp_path / "p.pt"
    policy = tiny_policy_writer(path)

    policy(0)
    planner = registry.make("rl_base_c", checkpoint=str(path))
    form = make_formulation("prev", spec)
    planner.reset(spec, form, np.random.default_rng(0))
    first = planner.checkpoint_sha256()
    planner.reset(spec, form, np.random.default_rng(1))  # same file: fine
    policy(1)
    with pytest.raises(IppbenchError, match=rf"changed since planner 'rl_base_c' first "
                                            rf"loaded it: SHA-256 \w{{64}}, but it loaded "
                                            rf"{first}"):
        planner.reset(spec, form, np.random.default_rng(2))


# --- a raster replaced at the same path -------------------------------------------------------
def test_a_raster_replaced_at_the_same_path_is_other_missions(capsys, tmp_path):
    field = tmp_path / "field.npy"
    ramp = np.add.outer(np.linspace(0, 1, 12), np.linspace(0, 0.5, 12))
    raster = ["mission.terrain.source=raster", f"mission.terrain.path={field}",
              "mission.name=my_field"]
    results = tmp_path / "results"
    np.save(field, ramp)
    code, _, err = run(capsys, results, *raster)
    assert code == 0, err
    (first,) = run_dirs(results)
    ep1 = pd.read_parquet(first / "episodes.parquet")
    assert ep1["terrain_sha256"].iloc[0] == hashlib.sha256(field.read_bytes()).hexdigest()

    np.save(field, ramp.T ** 2)  # other bytes, same path
    code, _, err = run(capsys, results, *raster)
    assert code == 0, err
    assert "missions done" not in err
    (second,) = [d for d in run_dirs(results) if d != first]
    ep2 = pd.read_parquet(second / "episodes.parquet")
    assert ep2["mission_hash"].iloc[0] != ep1["mission_hash"].iloc[0]  # never paired
    assert ep2["terrain_sha256"].iloc[0] != ep1["terrain_sha256"].iloc[0]
    code, _, err = cli(capsys, "summarize", str(results))
    assert_user_error(code, err, "own mission.name")  # never averaged together
    before = files_of(first)
    code, _, err = run(capsys, results, *raster, f"hydra.run.dir={first}")
    assert_user_error(code, err, "terrain_sha256")
    assert "the raster file's bytes have changed" in err
    assert files_of(first) == before


# --- an installed (non-editable) third-party distribution -----------------------------------
def test_an_installed_distribution_is_identified_by_name_version_and_installed_files(
        tmp_path):
    src = tmp_path / "src"
    (src / "my_dist_pkg").mkdir(parents=True)
    (src / "my_dist_pkg" / "__init__.py").write_text("")
    (src / "my_dist_pkg" / "planner.py").write_text(
        PLANNER_SOURCE.replace(NAME, "installed_planner").replace("EditedPlanner", "P"))
    (src / "my_dist_pkg" / "helper.py").write_text(HELPER_SOURCE)
    (src / "pyproject.toml").write_text(textwrap.dedent("""\
        [build-system]
        requires = ["setuptools>=68"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "my-dist"
        version = "1.2.3"

        [tool.setuptools]
        packages = ["my_dist_pkg"]

        [project.entry-points."ippbench.planners"]
        installed_planner = "my_dist_pkg.planner:P"
        """))
    site = tmp_path / "site"
    res = subprocess.run([sys.executable, "-m", "pip", "--disable-pip-version-check", "-q",
                          "install", "--no-deps", "--no-build-isolation", "--no-index",
                          "--target", str(site), str(src)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    installed = site / "my_dist_pkg" / "planner.py"
    code = ("import json; from ippbench.registry import registry; "
            "i = registry.identity('installed_planner'); "
            "print(json.dumps([i.distribution, i.distribution_version, i.code_sha256, "
            "registry.get('installed_planner').__module__]))")
    env = {**os.environ, "PYTHONPATH": str(site)}

    def identity() -> list[str]:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=120, env=env, cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    dist, version, digest, module = identity()
    assert (dist, version, module) == ("my-dist", "1.2.3", "my_dist_pkg.planner")
    assert digest == sha(f"my_dist_pkg\0{sha('')}\n",
                         f"my_dist_pkg.helper\0{sha(HELPER_SOURCE)}\n",
                         "my_dist_pkg.planner\0"
                         f"{hashlib.sha256(installed.read_bytes()).hexdigest()}\n")
    installed.write_text(installed.read_text() + "\n# edited in site-packages\n")
    assert identity()[2] != digest


# --- the core stays pure ----------------------------------------------------------------------
def test_the_identity_core_importing_the_registry_breaks_a_contract(tmp_path):
    from test_import_contracts import installed_layout, lint_imports

    layout = installed_layout(tmp_path)
    with open(layout / "ippbench" / "identity.py", "a") as f:
        f.write("\nimport ippbench.registry\n")
    res = lint_imports(layout)
    assert res.returncode == 1, res.stdout + res.stderr
    out = " ".join(res.stdout.split())
    assert "they import no planner code BROKEN" in out
    assert "ippbench.identity -> ippbench.registry" in out


# --- each run object is built once -----------------------------------------------------------
def test_a_run_builds_its_planner_once(capsys, tmp_path, monkeypatch):
    """validate_run builds the planner and mission 0's formulation; execute_run flies every
    mission with that planner (a formulation is bound per mission: 1 + n_missions)."""
    from ippbench import runner
    from ippbench.planner import Planner

    built = {"planner": 0, "formulation": 0}
    init, make = Planner.__init__, runner.make_formulation

    def counting_init(self, **params):
        built["planner"] += 1
        init(self, **params)

    def counting_make(*args, **kw):
        built["formulation"] += 1
        return make(*args, **kw)

    monkeypatch.setattr(Planner, "__init__", counting_init)
    monkeypatch.setattr(runner, "make_formulation", counting_make)
    code, _, err = run(capsys, tmp_path, "n_missions=3")
    assert code == 0, err
    assert built == {"planner": 1, "formulation": 1 + 3}
