"""``ippbench new-planner`` and docs/planners.md, followed verbatim as a user would.

The shell blocks of the guide's "From nothing to a first run" are read from
docs/planners.md and run in order with bash, in an empty folder, with a fresh virtual
environment first on ``PATH``: the scaffold, a non-editable ``pip install``, ``ippbench
planners``, the scaffolded conformance tests and a first run. The environment sees this
interpreter's packages (ippbench included) through a ``.pth`` file, as
/work/wt/setup_worktree.sh makes a worktree's; its ``ippbench`` command is the console script
pip writes. About 40 s.
"""

from __future__ import annotations

import os
import re
import site
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
GUIDE = REPO / "docs" / "planners.md"
NAME, FOLDER = "my_planner", "my-planner"


def guide_blocks(section: str = "From nothing to a first run") -> list[tuple[str, str]]:
    """``(language, code)`` of every fenced block of ``section`` of docs/planners.md."""
    text = GUIDE.read_text()
    body = text.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```(\w+)\n(.*?)```", body, flags=re.S)


def make_venv(root: Path) -> Path:
    """A virtual environment at ``root`` that sees this interpreter's site-packages (each
    added as a site dir, so their ``.pth`` files, the editable ippbench's among them, work)
    and has an ``ippbench`` console script; returns its ``bin`` folder."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root)], check=True,
                   capture_output=True, timeout=120)
    (own,) = root.glob("lib/python*/site-packages")
    dirs = [d for d in site.getsitepackages() if Path(d).is_dir()]
    (own / "zz_host_site.pth").write_text(
        "".join(f"import site; site.addsitedir({d!r})\n" for d in dirs))
    script = root / "bin" / "ippbench"
    script.write_text(f"#!{root / 'bin' / 'python'}\nfrom ippbench.cli import main\nmain()\n")
    script.chmod(0o755)
    return root / "bin"


def sh(env: dict, code: str) -> subprocess.CompletedProcess:
    """Run ``code`` with bash (stopping at the first failing command) in the user's
    folder."""
    return subprocess.run(["bash", "-euo", "pipefail", "-c", code], cwd=env["cwd"],
                          env=env["environ"], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def env(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("new_planner")
    bin_dir = make_venv(tmp / "venv")
    cwd = tmp / "work"
    cwd.mkdir()
    environ = {k: v for k, v in os.environ.items()
               if k not in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME")}
    environ["PATH"] = f"{bin_dir}{os.pathsep}{environ.get('PATH', '')}"
    environ["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return {"cwd": cwd, "environ": environ, "bin": bin_dir}


def run_identity(env: dict, overrides: str = "") -> tuple[set[str], str]:
    """Run the guide's run command again (plus ``overrides``): the run folders that hold
    the planner's results afterwards (their names end in the run's config hash: its
    identity), and what the run printed on stderr."""
    (run_cmd,) = [code for lang, code in guide_blocks() if "ippbench run" in code]
    res = sh(env, run_cmd.strip() + (f" {overrides}" if overrides else ""))
    assert res.returncode == 0, res.stderr
    dirs = {p.parent.name for p in env["cwd"].rglob(f"{NAME}-ours/*/episodes.parquet")}
    return dirs, res.stderr


def edit_plugin(env: dict) -> None:
    """Change the installed plugin's code as its author would, and reinstall it with the
    guide's install command: the policy scores rewards per move instead of per second of
    flight. Its name, ``version`` and ``Params`` stay as they were, so only a digest of the
    code can tell the new results from the old."""
    planner = env["cwd"] / FOLDER / NAME / "planner.py"
    text = planner.read_text()
    old = "scores = one_step_scores(ctx, self.formulation, actions)"
    assert old in text
    planner.write_text(text.replace(old, old[:-1] + ", per_cost=False)"))
    (install,) = [code for lang, code in guide_blocks() if "pip install" in code]
    res = sh(env, install)
    assert res.returncode == 0, res.stderr


def test_the_guide_verbatim_scaffold_install_list_test_run(env):
    blocks = guide_blocks()
    assert [lang for lang, _ in blocks] == ["bash"] * 5
    scaffold, install, listing, tests, run = (code for _, code in blocks)

    res = sh(env, scaffold)
    assert res.returncode == 0, res.stderr
    pkg = env["cwd"] / FOLDER
    assert sorted(p.relative_to(pkg).as_posix() for p in pkg.rglob("*") if p.is_file()) == [
        "README.md", f"{NAME}/__init__.py", f"{NAME}/planner.py", "pyproject.toml",
        f"tests/test_{NAME}.py"]
    # the guide shows the package's whole pyproject.toml: the one written
    (toml,) = [code for lang, code in guide_blocks("The package") if lang == "toml"]
    assert (pkg / "pyproject.toml").read_text() == toml

    res = sh(env, install)
    assert res.returncode == 0, res.stderr
    site_dir = next((env["bin"].parent / "lib").glob("python*/site-packages"))
    assert (site_dir / NAME / "planner.py").is_file()  # installed, not a link to the source

    res = sh(env, listing)
    assert res.returncode == 0, res.stderr
    (line,) = [ln for ln in res.stdout.splitlines() if ln.startswith(f"{NAME} ")]
    assert f"{NAME}-v1" in line and line.endswith("entry point of ippbench-my-planner")
    assert "greedy-v1" in res.stdout  # the built-in planners beside it

    res = sh(env, tests)
    assert res.returncode == 0, res.stdout + res.stderr
    # 7 checks for each of the two classes; the refusal check is skipped (both features)
    assert re.search(r"\b14 passed, 2 skipped\b", res.stdout), res.stdout

    res = sh(env, run)
    assert res.returncode == 0, res.stderr
    (episodes,) = env["cwd"].rglob(f"results/continuous-static/{NAME}-ours/*/episodes.parquet")
    rows = pd.read_parquet(episodes)
    assert len(rows) == 2 and set(rows["planner_id"]) == {f"{NAME}-v1"}
    assert rows["budget_used_s"].max() <= rows["budget_s"].max() + 1e-9

    # the same code again resumes the same run; an edit of the plugin's code (name,
    # version and Params unchanged) recomputes under a new identity, beside the old run
    first, err = run_identity(env)
    assert first == {episodes.parent.name} and "0 to run" in err
    edit_plugin(env)
    after, err = run_identity(env)
    new = after - first
    assert len(new) == 1 and "resuming" not in err, err
    (new_rows,) = env["cwd"].rglob(f"results/continuous-static/{NAME}-ours/{new.pop()}/"
                                   "episodes.parquet")
    code = set(pd.read_parquet(new_rows)["planner_code"]) | set(rows["planner_code"])
    assert len(code) == 2  # each run's rows carry its own code digest


def test_a_name_or_folder_it_cannot_use_is_one_line(tmp_path, capsys):
    from cli_helpers import cli

    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("mine")
    (tmp_path / "file").write_text("")
    for args, message in [
        (["My-Planner", "d"], "NAME 'My-Planner' must be a lower-case Python identifier"),
        (["x;rm", "d"], "must be a lower-case Python identifier"),
        (["class", "d"], "NAME 'class' is taken by Python"),
        (["json", "d"], "NAME 'json' is taken by Python"),
        (["greedy", "d"], "a planner named 'greedy' is already registered"),
        (["ok_name", str(tmp_path / "full")], "is not empty"),
        (["ok_name", str(tmp_path / "file")], "is a file"),
        (["ok_name"], "the following arguments are required: DIR"),
    ]:
        code, out, err = cli(capsys, "new-planner", *args)
        assert code == 2 and out == "", (args, err)
        assert err.startswith("ippbench: error: new-planner: ") and err.count("\n") == 1
        assert message in err, err
    assert [p.name for p in (tmp_path / "full").iterdir()] == ["x.txt"]
    assert not (Path.cwd() / "d").exists()


def test_the_scaffolded_planner_passes_check_planner(tmp_path):
    """The written planner module, imported as it is, passes every conformance check, and
    its parameter check refuses an out-of-range epsilon in one line."""
    import importlib.util

    from ippbench.conformance import check_planner
    from ippbench.errors import IppbenchError
    from ippbench.scaffold import write_package

    write_package("scaffold_probe", tmp_path / "p")
    spec = importlib.util.spec_from_file_location(
        "scaffold_probe_planner", tmp_path / "p" / "scaffold_probe" / "planner.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # importable by name: the pickling check needs it
    spec.loader.exec_module(module)
    cls = module.ScaffoldProbePlanner
    ran = check_planner(cls, {"epsilon": 0.5})
    assert "valid_actions_and_budget[ours]" in ran and "valid_actions_and_budget[prev]" in ran
    with pytest.raises(IppbenchError, match=r"planner.params.epsilon must be in "
                                            r"\[0.0, 1.0\], got 1.5"):
        cls(epsilon=1.5)
