"""The import contracts of ``pyproject.toml`` (``[tool.importlinter]``) hold.

import-linter finds a package's modules by walking the package's folder, so it would not
see ``ippbench.planners`` in ``planners/`` (and a plain ``lint-imports`` in the repository
fails with "Missing layer"). :func:`installed_layout` therefore first copies the sources as
a wheel lays them out, following ``[tool.setuptools.package-dir]``. About 1 s.

Run ``python tests/test_import_contracts.py`` for the linter's full report.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = REPO / "pyproject.toml"
LINT = "import sys; from importlinter.cli import lint_imports_command; lint_imports_command()"


def installed_layout(dest: Path) -> Path:
    """Copy every ``.py`` file of the packages in ``package-dir`` into ``dest`` where an
    install puts it (``planners/x.py`` -> ``dest/ippbench/planners/x.py``); returns ``dest``."""
    package_dir = tomllib.loads(PYPROJECT.read_text())["tool"]["setuptools"]["package-dir"]
    for package, folder in package_dir.items():
        for src in (REPO / folder).rglob("*.py"):
            target = dest.joinpath(*package.split("."), src.relative_to(REPO / folder))
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, target)
    return dest


def lint_imports(layout: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` with the repository's contracts over ``layout`` (run from there, so
    that ``ippbench`` is imported from it and not from the source tree)."""
    pytest.importorskip("importlinter")
    return subprocess.run([sys.executable, "-c", LINT, "--config", str(PYPROJECT),
                           "--no-cache", "--no-logo"], cwd=layout, capture_output=True, text=True,
                          timeout=120)


def test_import_contracts_are_kept(tmp_path):
    res = lint_imports(installed_layout(tmp_path))
    assert res.returncode == 0, f"import contracts broken:\n{res.stdout}{res.stderr}"
    assert "0 broken" in res.stdout


def test_import_contracts_catch_upward_imports_and_cycles(tmp_path):
    """A core module importing a planner, and the checkpoint module importing the trainer
    back (the trainer imports it: a cycle), are both reported."""
    layout = installed_layout(tmp_path)
    pkg = layout / "ippbench"
    with open(pkg / "runner.py", "a") as f:
        f.write("\nimport ippbench.planners.greedy\n")
    with open(pkg / "planners" / "ppo" / "checkpoint.py", "a") as f:
        f.write("\nimport ippbench.planners.ppo.train\n")
    res = lint_imports(layout)
    assert res.returncode == 1, res.stdout + res.stderr
    out = " ".join(res.stdout.split())
    assert "No import cycles between sibling modules, at any depth BROKEN" in out
    assert "No cycles are allowed in ippbench.planners.ppo" in out
    assert "core never imports ippbench.planners BROKEN" in out
    assert "ippbench.runner -> ippbench.planners.greedy" in out
    assert "2 broken" in out


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        result = lint_imports(installed_layout(Path(tmp)))
    print(result.stdout, result.stderr, sep="")
    sys.exit(result.returncode)
