"""Every command in the README and the docs works: each fenced ``bash`` block of
``README.md``, ``docs/*.md`` (every file there, picked up automatically) and
``benchmarks/README.md`` is read by bash itself (variables, quotes, line continuations), with
``ippbench``, ``python``, ``python3`` and ``pip`` replaced by functions that record their
arguments.

Every recorded command is **parsed** (the fast test): ``ippbench run`` and ``train``
compose their config (``--cfg job``; a sweep: every job composed), another subcommand must
accept every ``--flag`` used (its ``--help`` lists it), and a ``python benchmarks/X.py``
script must answer ``--help`` with those flags; ``pip`` and ``python -m ...`` are left to
the check the block's marker names.

The slow test (``-m slow``) also **runs** every block without a marker, in order, in one
empty folder per document: ``ippbench run`` with a tiny mission (:data:`TINY`: one 12x12
mission of 30 s, results in ``./results``), every other ``ippbench`` command as written
(``summarize results/`` then reads what the runs before it wrote); each must exit 0. A block
after ``<!-- not-run: REASON -->`` is not run (a download, a cluster, an hour of training, a
fresh venv: REASON says which test or check covers it).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from cli_helpers import SMALL, cli

pytestmark = [pytest.mark.usefixtures("isolate_cli")]

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")),
        REPO / "benchmarks" / "README.md"]
#: The opt-out marker; it applies to the next ``bash`` block.
NOT_RUN = re.compile(r"<!--\s*not-run:\s*(.*?)\s*-->", re.S)
BLOCK = re.compile(r"^```bash\n(.*?)^```", re.S | re.M)
#: What every executed ``ippbench run`` gets, replacing the command's own value of a key.
TINY = [*SMALL, "n_missions=1", "results_dir=results"]
RECORDED = ("ippbench", "python", "python3", "pip")


def bash_blocks(text: str) -> list[tuple[str, str | None]]:
    """``(code, not-run reason or None)`` of every ``bash`` block, in order."""
    blocks, pending, pos = [], None, 0
    events = sorted([(m.start(), "marker", m) for m in NOT_RUN.finditer(text)]
                    + [(m.start(), "block", m) for m in BLOCK.finditer(text)],
                    key=lambda e: e[0])
    for start, kind, m in events:
        if start < pos:
            continue  # a marker quoted inside a block
        if kind == "marker":
            pending = m.group(1)
        else:
            blocks.append((m.group(1), pending))
            pending, pos = None, m.end()
    return blocks


def invocations(code: str, cwd: Path) -> list[list[str]]:
    """The argument lists of every recorded command of ``code``, as bash expands them."""
    rec = cwd / ".calls"
    rec.mkdir(exist_ok=True)
    for old in rec.iterdir():
        old.unlink()
    (cwd / ".venv" / "bin").mkdir(parents=True, exist_ok=True)
    (cwd / ".venv" / "bin" / "activate").write_text("")  # `. .venv/bin/activate` works
    stubs = "n=0\n_rec() { n=$((n+1)); printf '%s\\0' \"$@\" > \"$REC/$(printf %04d $n)\"; }\n"
    stubs += "".join(f"{c}() {{ _rec {c} \"$@\"; }}\n" for c in RECORDED)
    res = subprocess.run(["bash", "-c", stubs + code], cwd=cwd, env={"REC": str(rec),
                         "PATH": "/usr/bin:/bin", "HOME": str(cwd)}, capture_output=True,
                         text=True, timeout=60, check=False)
    assert res.returncode == 0, f"bash cannot run the block:\n{code}\n{res.stderr}"
    return [p.read_text().split("\0")[:-1] for p in sorted(rec.iterdir())]


def _key(override: str) -> str:
    return override.lstrip("+~").split("=", 1)[0]


def tiny(args: list[str]) -> list[str]:
    """``ippbench run`` arguments with the tiny mission's values in place of their own."""
    keys = {_key(o) for o in TINY}
    return [a for a in args if a.startswith("-") or _key(a) not in keys] + TINY


def execute(capsys, argv: list[str], where: str) -> None:
    tool, *args = argv
    assert tool == "ippbench", (f"{where}: `{' '.join(argv)}` cannot run in a test; mark "
                                "its block <!-- not-run: which check covers it -->")
    assert not args or args[0] != "train", f"{where}: a training: mark its block not-run"
    if args and args[0] == "run" and not {"-h", "--help", "--cfg", "-c"} & set(args):
        args = ["run", *tiny(args[1:])]
    code, _, err = cli(capsys, *args)
    assert code == 0, f"{where}: `ippbench {' '.join(args)}` exited {code}:\n{err[-2000:]}"


def parses(capsys, argv: list[str], where: str) -> None:
    tool, *args = argv
    if tool == "pip" or (tool in ("python", "python3") and (not args or args[0] == "-m")):
        return  # pip, venvs, pytest: covered by the check the marker names
    if tool != "ippbench":
        script = REPO / args[0]
        assert script.is_file(), f"{where}: no such script {args[0]}"
        if script.parent.name == "benchmarks":
            res = subprocess.run([sys.executable, str(script), "--help"], capture_output=True,
                                 text=True, timeout=120, check=False, cwd=REPO)
            assert res.returncode == 0, f"{where}: {args[0]} --help: {res.stderr[-1000:]}"
            for flag in (a.split("=")[0] for a in args[1:] if a.startswith("--")):
                assert flag in res.stdout, f"{where}: {args[0]} has no option {flag}"
        return
    cmd, rest = args[0], [a for a in args[1:] if not a.startswith(("hydra/", "hydra."))]
    if cmd == "run" and {"-m", "--multirun"} & set(rest):
        from ippbench.commands import register_configs
        from ippbench.resources import conf_dir
        from ippbench.sweep import compose_job, sweep_jobs

        register_configs()
        overrides = [a for a in rest if not a.startswith("-")]
        seen: set[str] = set()
        for job in sweep_jobs(overrides, conf_dir()):
            if set(job) - seen:  # jobs that cover every swept value once: a bad key or
                seen |= set(job)  # option fails in each job that has it
                compose_job(job, conf_dir())
        return
    if cmd in ("run", "train"):
        code, _, err = cli(capsys, cmd, *rest, "--cfg", "job")
        assert code == 0, f"{where}: `ippbench {' '.join(args)}` does not compose:\n{err}"
        return
    from ippbench.cli import COMMANDS

    assert cmd in COMMANDS, f"{where}: no command `ippbench {cmd}`"
    code, out, err = cli(capsys, cmd, "--help")
    assert code == 0, f"{where}: `ippbench {cmd} --help` exited {code}: {err}"
    sub = rest[0] if rest and re.search(rf"[{{,]{re.escape(rest[0])}[,}}]", out) else None
    if sub is not None:  # a subcommand (data prior ...): its options are in its own help
        code, out, err = cli(capsys, cmd, sub, "--help")
        assert code == 0, f"{where}: `ippbench {cmd} {sub} --help` exited {code}: {err}"
    for flag in (a.split("=")[0] for a in rest if a.startswith("--")):
        assert flag in out, f"{where}: `ippbench {cmd}` has no option {flag}"
    if cmd == "reproduce":
        assert rest[0] in out, f"{where}: no experiment {rest[0]!r}"



_IDS = [str(d.relative_to(REPO)) for d in DOCS]


def _blocks(doc: Path, tmp_path: Path):
    for i, (code, reason) in enumerate(bash_blocks(doc.read_text())):
        where = f"{doc.relative_to(REPO)}, bash block {i + 1}"
        calls = invocations(code, tmp_path)
        assert calls, f"{where} records no command"
        yield where, calls, reason


@pytest.mark.parametrize("doc", DOCS, ids=_IDS)
def test_every_command_of_the_document_parses(doc, tmp_path, monkeypatch, capsys):
    """Fast: every command of every block, run or not-run, composes or parses. A planner
    the document itself scaffolds (``ippbench new-planner NAME``) is not installed here:
    its run commands compose with a built-in planner in its place (tests/test_new_planner.py
    installs and runs it)."""
    monkeypatch.chdir(tmp_path)
    scaffolded: set[str] = set()
    for where, calls, _ in _blocks(doc, tmp_path):
        for argv in calls:
            if argv[1:2] == ["new-planner"] and len(argv) > 2:
                scaffolded.add(argv[2])
            argv = ["planner=greedy" if a.startswith("planner=")
                    and a.split("=", 1)[1] in scaffolded else a for a in argv]
            parses(capsys, argv, where)


@pytest.mark.slow
@pytest.mark.parametrize("doc", DOCS, ids=_IDS)
def test_every_command_of_the_document_runs(doc, tmp_path, monkeypatch, capsys):
    """The blocks without a marker, run in order with a tiny mission (minutes on 2 cores:
    the sweeps, the figures of every run)."""
    monkeypatch.chdir(tmp_path)
    for where, calls, reason in _blocks(doc, tmp_path):
        if reason is None:
            for argv in calls:
                execute(capsys, argv, where)


def test_the_marker_and_the_blocks_are_found(tmp_path):
    text = ("```bash\nippbench planners\n```\n<!-- not-run: a reason\n on two lines -->\n"
            "prose\n```bash\nR=1\nippbench run \\\n  seed=$R  # comment\n```\n"
            "```bash\n# <!-- not-run: quoted in a block, no marker -->\nippbench planners\n```\n")
    blocks = bash_blocks(text)
    assert [r for _, r in blocks] == [None, "a reason\n on two lines", None]
    assert invocations(blocks[1][0], tmp_path) == [["ippbench", "run", "seed=1"]]


def test_a_broken_command_is_caught(capsys, tmp_path, monkeypatch):
    """The checks fail for a misspelled key, an unknown option and a failing run."""
    monkeypatch.chdir(tmp_path)
    for check, argv in ((parses, ["ippbench", "run", "mision.budget_s=3"]),
                        (parses, ["ippbench", "run", "-m", "seed=0,1", "planer=greedy"]),
                        (parses, ["ippbench", "tables", "results/", "--outt", "x"]),
                        (execute, ["ippbench", "run", "planner=nope"]),
                        (execute, ["pip", "install", "x"])):
        with pytest.raises(Exception):  # noqa: B017 - an assertion or a config error
            check(capsys, argv, "test")


def test_the_gym_guide_runs_and_prints_what_it_says():
    """docs/gym.md's Python block, run as it stands; the output the guide quotes."""
    text = (REPO / "docs" / "gym.md").read_text()
    (code,) = re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == ["{'grid': (3, 16, 16), 'vector': (5,)} Discrete(12) 39",
                                       "(400, 1500, 3) uint8"]
    assert "`{'grid': (3, 16, 16), 'vector': (5,)} Discrete(12) 39`" in text
