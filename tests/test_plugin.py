"""The README's "Adding a planner" section works verbatim for a planner in a user's own
package, outside the repository.

The code blocks are read from the README itself, in order: the planner module, the
``check_planner`` call, the ``pyproject.toml`` entry point, the ``register()`` script and
the pytest class. Everything runs in subprocesses from an empty folder, with the user's
package on ``PYTHONPATH``: once as plain source (the ``register()`` route) and once
installed with pip into a folder of its own (the entry-point route; ``--target``, so the
environment running the tests is left as it was). About 10 s.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
#: What a user's pyproject.toml has around the README's entry-point block.
PYPROJECT_HEAD = """[build-system]
requires = ["setuptools>=68"]
build-backend = "setuptools.build_meta"

[project]
name = "my-package"
version = "0.1.0"

[tool.setuptools]
packages = ["my_package"]

"""


def readme_blocks() -> list[tuple[str, str]]:
    """``(language, code)`` of every fenced block of the README's "Adding a planner"."""
    text = (REPO / "README.md").read_text()
    section = text.split("\n## Adding a planner\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```(\w+)\n(.*?)```", section, flags=re.S)


def _run(args: list[str], cwd: Path, pythonpath: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def user_package(tmp_path_factory) -> dict:
    """The user's package built from the README blocks, and an empty folder to run in."""
    blocks = readme_blocks()
    assert [lang for lang, _ in blocks] == ["python", "python", "toml", "python", "python"]
    tmp = tmp_path_factory.mktemp("plugin")
    src = tmp / "src"
    (src / "my_package").mkdir(parents=True)
    (src / "my_package" / "__init__.py").write_text("")
    (src / "my_package" / "planners.py").write_text(blocks[0][1])
    (src / "pyproject.toml").write_text(PYPROJECT_HEAD + blocks[2][1])
    empty = tmp / "empty"
    empty.mkdir()
    return {"blocks": blocks, "tmp": tmp, "src": src, "empty": empty}


def test_check_planner_and_register_from_a_script(user_package):
    blocks, src, empty = user_package["blocks"], user_package["src"], user_package["empty"]
    res = _run([sys.executable, "-c", blocks[1][1]], empty, src)
    assert res.returncode == 0, res.stderr
    assert "'valid_actions_and_budget[ours]'" in res.stdout  # the checks that ran

    res = _run([sys.executable, "-c", blocks[3][1]], empty, src)
    assert res.returncode == 0, res.stderr
    (episodes,) = (empty / "results").rglob("episodes.parquet")
    assert "/random-ours/" in episodes.as_posix()


def test_installed_entry_point_serves_the_command_and_the_pytest_suite(user_package):
    tmp, src, blocks = user_package["tmp"], user_package["src"], user_package["blocks"]
    site = tmp / "site"
    res = subprocess.run([sys.executable, "-m", "pip", "--disable-pip-version-check", "-q",
                          "install", "--no-deps", "--no-build-isolation", "--no-index",
                          "--target", str(site), str(src)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    work = tmp / "installed"
    work.mkdir()
    ippbench = [sys.executable, "-m", "ippbench.cli"]

    res = _run([*ippbench, "planners"], work, site)
    assert res.returncode == 0, res.stderr
    (line,) = [ln for ln in res.stdout.splitlines() if ln.startswith("random ")]
    assert "random-v1" in line and line.endswith("entry point of my-package")

    res = _run([*ippbench, "run", "planner=random", "n_missions=1", "progress=false"], work,
               site)
    assert res.returncode == 0, res.stderr
    assert list((work / "results").rglob("random-ours/*/episodes.parquet"))

    (work / "test_random.py").write_text(blocks[4][1])
    res = _run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                "test_random.py"], work, site)
    assert res.returncode == 0, res.stdout + res.stderr
    assert re.search(r"\b7 passed, 1 skipped\b", res.stdout), res.stdout
