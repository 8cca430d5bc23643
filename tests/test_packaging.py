"""A non-editable install works from any directory.

The wheel is built from a copy of the source tree and installed, with pip, into a fresh
virtual environment created without pip. That environment reaches the dependencies through
a ``.pth`` file naming this environment's ``site-packages``: a path line in a ``.pth`` file
only extends ``sys.path``, it does not run the ``.pth`` files found there, so the editable
install's finder (which maps ``ippbench.planners`` to ``planners/``) stays inactive and
cannot stand in for a missing piece of the wheel. The commands run from an empty folder.
About 15 s (a learned planner's run, torch included, is left to the manual check).
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import tomllib
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
#: Never copied into the build tree: local state, caches, outputs.
NOT_SOURCE = (".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
              ".ruff_cache", "results", "outputs", "multirun")


def test_every_source_package_is_listed_for_the_wheel():
    """``packages`` is listed by hand (package-dir maps folders that setuptools' finder
    would install under their own names), so a new sub-package must be added to it or the
    wheel would silently lack it."""
    setup = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = set()
    for package, folder in setup["package-dir"].items():
        for init in (REPO / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(REPO / folder).parts
            found.add(".".join((package, *rel)))
    assert found == set(setup["packages"])


def _run(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path, dict[str, str]]:
    """(venv folder, empty working folder, environment) of a wheel install of ippbench."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(*NOT_SOURCE))
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSAFEPATH")}
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    res = _run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"),
                str(src)], tmp, env)
    assert res.returncode == 0, res.stderr
    (wheel,) = (tmp / "dist").glob("ippbench-*.whl")
    venv = tmp / "venv"
    res = _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp, env)
    assert res.returncode == 0, res.stderr
    python = venv / "bin" / "python"
    res = _run([*pip, "--python", str(python), "install", "--no-deps", "--no-index",
                str(wheel)], tmp, env)
    assert res.returncode == 0, res.stderr
    purelib = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                   tmp, env).stdout.strip()
    (Path(purelib) / "ippbench_test_deps.pth").write_text("\n".join(site.getsitepackages()))
    empty = tmp / "empty"
    empty.mkdir()
    return venv, empty, env


def test_wheel_holds_one_import_name_and_the_package_data(installed):
    venv, empty, env = installed
    code = ("import ippbench, ippbench.planners, ippbench.missions\n"
            "from ippbench.resources import conf_dir, paper_reference_csv, source_root\n"
            "from ippbench.planners.rl import shipped_checkpoint\n"
            "from ippbench.datasets import catalogue, catalogue_path\n"
            "assert catalogue()\n"
            "print(ippbench.__file__, ippbench.planners.__file__, ippbench.missions.__file__,"
            " conf_dir() / 'config.yaml', conf_dir() / 'train' / 'train.yaml',"
            " paper_reference_csv(), catalogue_path(),"
            " *(shipped_checkpoint(n) for n in ('rl_ours', 'rl_base_c', 'rl_base_d')),"
            " shipped_checkpoint('rl_ours').with_suffix('.pt.sha256'),"
            " source_root(), sep='\\n')")
    res = _run([str(venv / "bin" / "python"), "-c", code], empty, env)
    assert res.returncode == 0, res.stderr
    *paths, root = res.stdout.splitlines()
    for p in paths:
        assert Path(p).resolve().is_relative_to(venv.resolve()), p
        assert Path(p).is_file(), p
    assert root == "None"  # an installed copy records no git commit
    for generic in ("planners", "missions", "conf"):
        res = _run([str(venv / "bin" / "python"), "-c", f"import {generic}"], empty, env)
        assert res.returncode == 1 and f"No module named '{generic}'" in res.stderr, res.stderr


def test_installed_commands_run_from_an_empty_directory(installed):
    venv, empty, env = installed
    ippbench = str(venv / "bin" / "ippbench")  # the console script pip wrote
    res = _run([ippbench, "planners"], empty, env)
    assert res.returncode == 0, res.stderr
    names = [line.split()[0] for line in res.stdout.splitlines()[1:]]
    assert names == ["cmaes", "coverage", "greedy", "mcts", "rl_base_c", "rl_base_d", "rl_ours",
                     "rl_ours_residual"]

    res = _run([ippbench, "run", "n_missions=2", "progress=false"], empty, env)
    assert res.returncode == 0, res.stderr
    (episodes,) = (empty / "results").rglob("episodes.parquet")
    assert len(pd.read_parquet(episodes)) == 2

    res = _run([ippbench, "train", "--cfg", "job"], empty, env)
    assert res.returncode == 0, res.stderr
    assert "planner: rl_ours" in res.stdout
