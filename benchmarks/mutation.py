"""Mutation testing of the science core with mutmut 3: which small bugs does the suite miss?

mutmut rewrites each function of the files in :data:`SCIENCE_CORE` into many mutants (an
operator flipped, a constant changed, an argument dropped), runs the tests that cover that
function against each mutant, and counts a mutant *killed* when a test fails. A *survivor*
is a change of the science that no test notices: either a missing test or an equivalent
mutant (one that cannot change behaviour, listed in :data:`EQUIVALENT_FILE` with the reason).

mutmut names a mutant after its file path (``planners/mcts.py`` would be ``planners.mcts``)
and copies only a source folder, while the repository installs ``planners/``, ``missions/``,
``conf/`` and ``paper_tables/`` as sub-packages of ``ippbench`` (pyproject's package-dir). So
this script lays the sources out *as installed* in a staging folder (``build/mutation/``:
``ippbench/planners/…``), writes a ``[tool.mutmut]`` section into the staged
``pyproject.toml``, and runs ``mutmut run`` there; ``mutants/`` (mutmut's copy) is put first
on ``sys.path``, so ``import ippbench`` loads the mutated copy, not the editable install.

It is not part of the default test run (it takes hours on two shared cores). Usage::

    python benchmarks/mutation.py                      # the whole science core
    python benchmarks/mutation.py --only ippbench/metrics.py ippbench/episode.py
    python benchmarks/mutation.py --report-only        # re-read the last run's results
    python benchmarks/mutation.py --resume             # continue an interrupted run
    python benchmarks/mutation.py --rerun-survivors    # after adding tests: the survivors again
    python benchmarks/mutation.py --stage build/mutation-check --only ippbench/sensors.py \
        --tests tests/test_sensor_pins.py --mutants NAME ...   # some mutants, some tests, apart
    python benchmarks/mutation.py --stage build/mutation-new --renumber-equivalents \
        build/mutation-old      # after editing a function: rename its listed equivalents

The summary (killed / survived / timeout / no tests per file, the survivors, the kill rate
over non-equivalent mutants) is printed and written to ``build/mutation/summary.json``.
``mutmut show NAME`` in ``build/mutation/`` prints one mutant's diff.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import shutil
import subprocess
import sys
import tomllib
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STAGE = REPO / "build" / "mutation"
EQUIVALENT_FILE = Path(__file__).with_name("mutation_equivalents.txt")

#: Repository folder -> import path of the package it installs as (pyproject package-dir).
LAYOUT = {"ippbench": "ippbench", "planners": "ippbench/planners",
          "missions": "ippbench/missions", "conf": "ippbench/conf",
          "paper_tables": "ippbench/paper_tables"}

#: The files mutated, as installed (the science: maps, formulations, metrics, episode loop,
#: sensors, and the search planners).
SCIENCE_CORE = [
    "ippbench/maps/*.py", "ippbench/formulations.py", "ippbench/metrics.py",
    "ippbench/episode.py", "ippbench/sensors.py", "ippbench/planners/greedy.py",
    "ippbench/planners/mcts.py", "ippbench/planners/cmaes.py", "ippbench/planners/coverage.py",
]

#: The fast test files that exercise the science core; mutmut runs, per mutant, only those
#: of their tests that call the mutated function (it records that in one run of them all).
TESTS = [
    "tests/test_science_pins.py", "tests/test_metrics.py", "tests/test_maps.py",
    "tests/test_formulations.py", "tests/test_geometry_sensors.py",
    "tests/test_known_answer.py", "tests/test_cmaes.py", "tests/test_objectives.py",
    "tests/test_path_lookahead.py", "tests/test_planner_conformance.py",
    "tests/test_interesting_classes.py", "tests/test_terrains.py",
    "tests/test_conformance_catches_bugs.py", "tests/test_nodata_and_signal.py",
    "tests/test_coverage_lanes.py", "tests/test_mcts_tables.py", "tests/test_sensor_pins.py",
    "tests/test_cmaes_pins.py",
    "tests/test_categorical_pins.py",
    "tests/test_gaussian_pins.py", "tests/test_formulation_pins.py",
    "tests/test_metrics_episode_pins.py", "tests/test_mcts_pins.py",
    "tests/test_mcts_plan_pins.py",
]


def stage(only: list[str], tests: list[str]) -> None:
    """Copy the sources into :data:`STAGE` laid out as installed, with a mutmut config."""
    for sub in ("ippbench", "tests"):
        shutil.rmtree(STAGE / sub, ignore_errors=True)
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", "*.pt")  # policies: not needed
    for folder, target in LAYOUT.items():
        shutil.copytree(REPO / folder, STAGE / target, ignore=skip, dirs_exist_ok=True)
    shutil.copytree(REPO / "tests", STAGE / "tests", ignore=skip)
    write_config(only, tests)


def write_config(only: list[str], tests: list[str]) -> None:
    """The staged ``pyproject.toml``: the repository's plus a ``[tool.mutmut]`` section."""
    pyproject = (REPO / "pyproject.toml").read_text()
    section = "\n".join([
        "", "[tool.mutmut]",
        'source_paths = ["ippbench"]',
        f"only_mutate = {json.dumps(only)}",
        f"pytest_add_cli_args_test_selection = {json.dumps(tests)}",
        # -x: a mutant is killed by its first failing test
        'pytest_add_cli_args = ["-x", "-q", "-p", "no:cacheprovider"]',
        # a mutant that loops (a waypoint never reached) would hold a worker for 15x its
        # tests' time (mutmut's default); 4x + 5 s still leaves room for a loaded machine
        "timeout_multiplier = 4.0", "timeout_constant = 5.0",
        "",
    ])
    (STAGE / "pyproject.toml").write_text(pyproject + section)


def staged_only() -> list[str]:
    """The ``only_mutate`` globs of the staged ``pyproject.toml`` (the last fresh run's)."""
    return tomllib.loads((STAGE / "pyproject.toml").read_text())["tool"]["mutmut"]["only_mutate"]


def mutmut(*args: str, check: bool = True, stage: Path | None = None
           ) -> subprocess.CompletedProcess:
    """Run ``mutmut ARGS`` in ``stage`` (default :data:`STAGE`) with one BLAS thread."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    exe = Path(sys.executable).with_name("mutmut")
    return subprocess.run([str(exe), *args], cwd=stage or STAGE, env=env, check=check,
                          text=True, capture_output=args[0] != "run")


def equivalents() -> dict[str, str]:
    """Mutant name -> why it cannot change behaviour (``name  reason`` lines); a reason that
    starts with ``pending`` marks a survivor in code another change is rewriting."""
    if not EQUIVALENT_FILE.exists():
        return {}
    out = {}
    for line in EQUIVALENT_FILE.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, reason = line.partition(" ")
            out[name] = reason.strip()
    return out


@functools.cache
def mutant_diff(stage: Path, name: str) -> str:
    """The changed lines (``-`` old, ``+`` new) of mutant ``name`` in ``stage``, without the
    file header and line numbers, so a mutant is recognised after its function moved.
    Cached: each ``mutmut show`` takes about a second."""
    out = mutmut("show", name, check=False, stage=stage).stdout
    return "\n".join(line for line in out.splitlines()
                     if line[:1] in "+-" and not line.startswith(("+++", "---")))


def change_of(diff: str) -> tuple[str, str]:
    """What a one-line mutant's diff changes: the removed and the added text between the
    prefix and suffix the two lines share (``("tolfun", "TOLFUN")``)."""
    old = [line[1:] for line in diff.splitlines() if line.startswith("-")]
    new = [line[1:] for line in diff.splitlines() if line.startswith("+")]
    if len(old) != 1 or len(new) != 1:
        return diff, ""
    a, b = old[0], new[0]
    i = 0
    while i < min(len(a), len(b)) and a[i] == b[i]:
        i += 1
    j = 0
    while j < min(len(a), len(b)) - i and a[len(a) - 1 - j] == b[len(b) - 1 - j]:
        j += 1
    return a[i:len(a) - j], b[i:len(b) - j]


def function_source(stage: Path, name: str) -> str | None:
    """The staged source of the function mutant ``name`` mutates (``None`` if absent).

    mutmut numbers a function's mutants from that function's own source, so a function
    whose source is the same in two stages has the same mutant names in both.
    """
    import ast

    module, _, func = name.rsplit("__mutmut_", 1)[0].rpartition(".")
    path = stage / (module.replace(".", "/") + ".py")
    if not path.exists():
        return None
    text = path.read_text()
    parts = func.split("ǁ")  # "xǁClassǁmethod" or "x_function"
    owner, target = (parts[1], parts[2]) if len(parts) == 3 else (None, func[2:])
    for node in ast.walk(ast.parse(text)):
        if owner is not None and not (isinstance(node, ast.ClassDef) and node.name == owner):
            continue
        body = node.body if owner is not None else [node]
        for item in body:
            if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef) \
                    and item.name == target:
                return ast.get_source_segment(text, item)
    return None


def renumber_equivalents(old_stage: Path) -> list[str]:
    """Rename the listed equivalents whose mutants were renumbered by a code edit.

    mutmut numbers a function's mutants in source order, so an edit of a function renames
    the mutants after the edit. For every listed name of a function mutated in :data:`STAGE`
    (a run on the edited sources), the mutant of that function whose diff equals the
    listed mutant's diff in ``old_stage`` (the run the list was made on) takes its place in
    :data:`EQUIVALENT_FILE`; where the edit touched the mutated line itself, the one mutant
    making the same change (:func:`change_of`). Returns a line per renamed name and per
    listed name that no longer matches one mutant (none, or several), for triage by hand.
    Run it once per new stage: the list it writes names this stage's mutants, so a second
    run against ``old_stage`` would look the new names up there.
    """
    res = mutmut("results", "--all", "true").stdout
    new_names = [line.strip().rpartition(": ")[0] for line in res.splitlines()
                 if "__mutmut_" in line]
    by_function: dict[str, list[str]] = {}
    for n in new_names:
        by_function.setdefault(n.rsplit("__mutmut_", 1)[0], []).append(n)
    renamed, problems = {}, []
    for name in equivalents():
        function = name.rsplit("__mutmut_", 1)[0]
        if function not in by_function:
            continue  # not mutated in this stage
        if function_source(old_stage, name) == function_source(STAGE, name) is not None:
            continue  # the function is unchanged: so are its mutants' names
        want = mutant_diff(old_stage, name)
        if name in by_function[function] and mutant_diff(STAGE, name) == want:
            continue
        match = [n for n in by_function[function] if mutant_diff(STAGE, n) == want]
        if not match:  # the edit touched the mutated line itself: compare the change alone
            match = [n for n in by_function[function]
                     if change_of(mutant_diff(STAGE, n)) == change_of(want)]
        if len(match) == 1:
            renamed[name] = match[0]
        else:
            problems.append(f"{name}: {len(match)} mutants with its diff in {STAGE}")
    if renamed:
        lines = EQUIVALENT_FILE.read_text().splitlines()
        out = []
        for line in lines:
            head, sep, reason = line.partition(" ")
            out.append(f"{renamed[head]}{sep}{reason}" if head in renamed else line)
        EQUIVALENT_FILE.write_text("\n".join(out) + "\n")
    return [f"{old} -> {new}" for old, new in renamed.items()] + problems


def summarise() -> dict:
    """Counts per file and status from ``mutmut results --all true``."""
    res = mutmut("results", "--all", "true").stdout
    status: dict[str, str] = {}
    for line in res.splitlines():
        name, sep, st = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            status[name] = st.strip()
    marked = equivalents()
    per_file: dict[str, Counter] = {}
    for name, st in status.items():
        module = name.rsplit(".", 1)[0]
        if st in ("survived", "no tests") and name in marked:
            st = "pending" if marked[name].startswith("pending") else "equivalent"
        per_file.setdefault(module, Counter())[st] += 1
    total = sum(per_file.values(), Counter())
    killed = total["killed"] + total["timeout"]
    scored = killed + total["survived"] + total["no tests"]
    return {
        "per_file": {m: dict(c) for m, c in sorted(per_file.items())},
        "total": dict(total),
        # pending: survivors of code another change is rewriting, left out of the rate
        "kill_rate_non_equivalent": killed / scored if scored else float("nan"),
        "kill_rate_counting_pending": (killed / (scored + total["pending"])
                                       if scored + total["pending"] else float("nan")),
        "survivors": sorted(n for n, st in status.items()
                            if st in ("survived", "no tests") and n not in marked),
        "marked": {n: marked[n] for n in sorted(marked)
                   if status.get(n) in ("survived", "no tests")},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", default=SCIENCE_CORE, metavar="GLOB",
                    help="files to mutate, as installed (default: the science core)")
    ap.add_argument("--tests", nargs="+", default=TESTS, help="test files mutmut may run")
    ap.add_argument("--max-children", type=int, default=2, help="parallel mutant workers")
    ap.add_argument("--report-only", action="store_true",
                    help="summarise the last run without running anything")
    ap.add_argument("--resume", action="store_true",
                    help="continue an interrupted run (mutants not yet checked)")
    ap.add_argument("--mutants", nargs="+", default=[], metavar="PATTERN",
                    help="only the mutants matching these globs or names (a subset)")
    ap.add_argument("--stage", default=None, metavar="DIR",
                    help="staging folder, relative to the repository (default build/mutation); "
                         "another one keeps a second run's mutants and results apart")
    ap.add_argument("--rerun-survivors", action="store_true",
                    help="copy the tests again and re-run the last run's survivors, then "
                         "whatever mutmut reset (every verdict when --tests differs from the "
                         "run's; a function's when an edited test file covered it); the "
                         "sources must be unchanged")
    ap.add_argument("--renumber-equivalents", metavar="OLD_STAGE", default=None,
                    help="after a run on edited sources: rename the listed equivalents "
                         "by matching their diffs in OLD_STAGE (the run they were listed on) "
                         "with this stage's mutants")
    args = ap.parse_args(argv)
    global STAGE
    if args.stage:
        STAGE = REPO / args.stage
    if args.renumber_equivalents:
        old = REPO / args.renumber_equivalents
        if not (old / "mutants").is_dir() or not (STAGE / "mutants").is_dir():
            ap.error(f"--renumber-equivalents needs two mutmut stages; {str(old)!r} and "
                     f"{str(STAGE)!r} must both hold a mutants/ folder (run mutation.py there)")
        for line in renumber_equivalents(old):
            print(line)
        return 0
    if args.resume:
        write_config(args.only, args.tests)
        mutmut("run", "--max-children", str(args.max_children), *args.mutants, check=False)
    elif args.rerun_survivors:
        survivors = json.loads((STAGE / "summary.json").read_text())["survivors"]
        shutil.rmtree(STAGE / "tests")
        shutil.copytree(REPO / "tests", STAGE / "tests",
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        # the staged files to mutate, and the test files as given now (a test file added to
        # TESTS changes mutmut's test selection, which resets every verdict)
        write_config(staged_only(), args.tests)
        if survivors:
            mutmut("run", "--max-children", str(args.max_children), *survivors, check=False)
            # mutmut (3.10) also resets the verdicts of every function an edited test file
            # covered; a plain run re-tests those (and nothing else)
            mutmut("run", "--max-children", str(args.max_children), check=False)
    elif not args.report_only:
        STAGE.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(STAGE / "mutants", ignore_errors=True)  # always a fresh run
        stage(args.only, args.tests)
        mutmut("run", "--max-children", str(args.max_children), *args.mutants, check=False)
    summary = summarise()
    (STAGE / "summary.json").write_text(json.dumps(summary, indent=1, ensure_ascii=False))
    print(json.dumps(summary, indent=1, ensure_ascii=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
