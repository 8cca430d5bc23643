"""``ippbench reproduce table1|table2|table3``: one command per table of the paper.

An experiment is a config, ``conf/experiment/<name>.yaml`` (schema :class:`Experiment`):
the sweeps that make the table (each a set of ``ippbench run -m`` overrides whose values
are comma lists, expanded as Hydra expands them), the root seeds and missions per cell, and
a ``quick`` profile. ``reproduce`` runs every sweep with ``ippbench run -m`` into
``<out>/results`` (so the run directories, their resume and their locks are the ones of
``ippbench run``: re-running the command completes what is missing and recomputes nothing),
then selects the experiment's own episodes from everything there and writes the table's
``.tex``, ``comparison.md``, ``paired.md``, the figures and a ``README.md`` saying exactly
what was run into ``<out>/<name>/``.

Selection is by identity, never by directory: an episode belongs to the experiment when
its planner at its installed version (``planner_id``), formulation (and any ``formulation.*``
/ ``planner.params.*`` / ``planner.label`` override), mission, protocol and root seed are
those of one of its jobs, a learned planner's
policy file is the one the job names (by default the shipped one, by its SHA-256), and its
mission index is below the experiment's ``n_missions``; several experiments (or a quick and a full
run) can share one results folder, and results gathered from several machines merge there.

Extra arguments are Hydra overrides passed to every sweep, e.g. ``hydra/launcher=
submitit_slurm`` for a cluster, or ``hydra.launcher.n_jobs=2``.

``--export-reference`` runs and renders nothing: it writes the selected (complete) episodes
and their steps as the experiment's reference rows (:mod:`ippbench.reference`), which
``ippbench reproduce NAME planner=…`` (:mod:`ippbench.bench`) compares a planner with.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import pandas as pd

from ippbench.errors import IppbenchError, unknown_name_error
from ippbench.resources import conf_dir

#: Override keys an experiment job may set and the episodes column each selects by.
SELECT_COLUMNS = {"planner": "planner", "formulation": "formulation", "mission": "mission",
                  "protocol": "protocol", "planner.label": "label"}
#: Prefixes of overrides selected through a JSON column of the episodes.
SELECT_JSON = {"formulation.": "formulation_params", "planner.params.": "planner_params"}


@dataclass
class Profile:
    """Root seeds and missions per cell of one profile (full or quick)."""

    seeds: list[int] = field(default_factory=lambda: [3, 4, 5])
    n_missions: int = 100


@dataclass
class Experiment:
    """One table of the paper: its sweeps and how many missions they run."""

    name: str
    title: str
    tables: list[str]  # what to render: table1 | table2 | table3
    runs: list[dict[str, str]]  # each: override key -> value or comma list
    full: Profile = field(default_factory=Profile)
    quick: Profile = field(default_factory=lambda: Profile(seeds=[3], n_missions=3))

    def profile(self, quick: bool) -> Profile:
        return self.quick if quick else self.full


def experiment_names() -> list[str]:
    return sorted(p.stem for p in (conf_dir() / "experiment").glob("*.yaml"))


def load_experiment(name: str) -> Experiment:
    """``conf/experiment/<name>.yaml``, validated.

    Raises:
        IppbenchError: For an unknown name (listing the known ones) or a malformed file.
    """
    import yaml

    names = experiment_names()
    if name not in names:
        raise unknown_name_error("experiment", name, names)
    from ippbench.tables import TABLE_RENDERERS

    path = conf_dir() / "experiment" / f"{name}.yaml"
    try:
        doc = yaml.safe_load(path.read_text())
        exp = Experiment(name=name, title=str(doc["title"]), tables=list(doc["tables"]),
                         runs=[{str(k): str(v) for k, v in r.items()} for r in doc["runs"]],
                         full=Profile(**doc.get("full", {})),
                         quick=Profile(**doc.get("quick", {"seeds": [3], "n_missions": 3})))
    except (KeyError, TypeError, AttributeError, yaml.YAMLError) as exc:
        raise IppbenchError(f"experiment config {str(path)!r} is malformed "
                            f"({type(exc).__name__}: {exc})") from None
    unknown = [t for t in exp.tables if t not in TABLE_RENDERERS]
    if unknown:
        raise IppbenchError(f"experiment {name!r}: unknown table {unknown[0]!r} (known: "
                            f"{', '.join(TABLE_RENDERERS)})")
    for run in exp.runs:
        for key in run:
            if key not in SELECT_COLUMNS and not key.startswith(tuple(SELECT_JSON)):
                raise IppbenchError(
                    f"experiment {name!r}: a job cannot set {key!r} (allowed: "
                    f"{', '.join(SELECT_COLUMNS)}, formulation.*, planner.params.*), since "
                    "its episodes could not be told apart from other runs")
    return exp


def sweep_jobs(run: dict[str, str]) -> list[dict[str, str]]:
    """The jobs of one sweep (one dict of overrides per job, seeds apart) in the order Hydra
    launches them: the product of the overrides as given, the first varying slowest."""
    keys = list(run)
    return [dict(zip(keys, (v.strip() for v in values), strict=True))
            for values in itertools.product(*(run[k].split(",") for k in keys))]


def jobs(exp: Experiment) -> list[dict[str, str]]:
    """Every job of the experiment's sweeps (one dict of overrides per job, seeds apart)."""
    return [job for run in exp.runs for job in sweep_jobs(run)]


def sweep_commands(exp: Experiment, quick: bool, results: Path, extra: list[str]
                   ) -> list[list[str]]:
    """The ``ippbench run -m`` command of each sweep of ``exp`` (in ``exp.runs`` order).

    Without a ``hydra/launcher=`` override the jobs run with joblib on every core (each job
    pins itself to one BLAS thread)."""
    prof = exp.profile(quick)
    launcher = [] if any(a.startswith("hydra/launcher=") for a in extra) else \
        ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={os.cpu_count() or 1}"]
    return [[sys.executable, "-m", "ippbench.cli", "run", "-m",
             *(f"{k}={v}" for k, v in run.items()),
             f"seed={','.join(map(str, prof.seeds))}", f"n_missions={prof.n_missions}",
             f"results_dir={results}", "progress=false", *launcher, *extra]
            for run in exp.runs]


def _defaults(job: dict[str, str]) -> dict[str, dict]:
    """Default planner and formulation parameters of ``job`` (before its overrides)."""
    import dataclasses

    from ippbench.config import FormulationConfig
    from ippbench.identity import formulation_params
    from ippbench.registry import registry

    form = dataclasses.asdict(FormulationConfig(name=job.get("formulation", "ours")))
    planner = dataclasses.asdict(registry.get(job["planner"]).Params())
    return {"formulation_params": formulation_params(form), "planner_params": planner}


def _matches(episodes: pd.DataFrame, job: dict[str, str]) -> pd.Series:
    """Rows of ``job``: its columns equal, and its planner and formulation parameters the
    defaults except where the job overrides them (so a variant run with other parameters in
    the same folder is not taken for the job)."""
    import yaml

    keep = pd.Series(True, index=episodes.index)
    expected = _defaults(job)
    for key, value in job.items():
        want = yaml.safe_load(value)  # "prior" -> str, "0.5" -> float, "true" -> bool
        if key == "formulation":  # results record ours normalised by H_0 as "ours-H0"
            prior = str(job.get("formulation.normalise", "step")) == "prior"
            keep &= episodes["formulation"] == ("ours-H0" if want == "ours" and prior else want)
        elif key in SELECT_COLUMNS:
            keep &= episodes[SELECT_COLUMNS[key]].astype(str) == str(want)
        else:
            prefix = next(p for p in SELECT_JSON if key.startswith(p))
            expected[SELECT_JSON[prefix]][key[len(prefix):]] = want
    for col, want in expected.items():
        def agrees(params: str, want=want) -> bool:
            got = json.loads(params)
            return all(got[k] == v for k, v in want.items() if k in got)
        # a table's rows hold a handful of distinct parameter strings: decide each once
        # (decoding every row's JSON took 9 s of Table I's rendering)
        column = episodes[col]
        verdict = {params: agrees(params) for params in column.unique()}
        keep &= column.map(verdict).astype(bool)
    from ippbench.registry import registry

    cls = registry.get(job["planner"])
    # the installed version only: results of a planner since changed are not this one's
    keep &= episodes["planner_id"] == f"{cls.name}-v{cls.version}"
    if cls.needs_checkpoint:  # the policy file is part of the identity
        planner = registry.make(job["planner"], **expected["planner_params"])
        keep &= episodes["checkpoint_sha256"] == planner.checkpoint_sha256()
    return keep


def _job_rows(episodes: pd.DataFrame, job: dict[str, str]) -> pd.Series:
    """:func:`_matches` of ``job``; a job that leaves ``planner.label`` unset selects the
    planner's default label only, so a labelled variant in the same folder is not mistaken
    for the default."""
    return _matches(episodes, {"planner.label": job["planner"], **job})


def select(episodes: pd.DataFrame, exp: Experiment, quick: bool) -> pd.DataFrame:
    """The experiment's own episodes among ``episodes`` (module docstring)."""
    prof = exp.profile(quick)
    base = episodes["seed"].isin(prof.seeds) & (episodes["mission_index"] < prof.n_missions)
    keep = pd.Series(False, index=episodes.index)
    for job in jobs(exp):
        keep |= _job_rows(episodes, job)
    return episodes[base & keep].reset_index(drop=True)


def missing_cells(episodes: pd.DataFrame, exp: Experiment, quick: bool) -> list[str]:
    """Jobs × seeds with fewer episodes than the profile asks for, described."""
    prof = exp.profile(quick)
    out = []
    for job in jobs(exp):
        sel = episodes[_job_rows(episodes, job)]
        for seed in prof.seeds:
            n = int((sel["seed"] == seed).sum())
            if n < prof.n_missions:
                out.append(f"{' '.join(f'{k}={v}' for k, v in job.items())} seed={seed}: "
                           f"{n}/{prof.n_missions} missions")
    return out


def fetch_rasters(exp: Experiment) -> None:
    """Fetch (or verify) the catalogued rasters the experiment's missions fly
    (``mission.terrain.path: data:NAME``), before any sweep starts."""
    from ippbench import datasets
    from ippbench.missions.sampler import load_mission_config

    names = sorted({j["mission"] for j in jobs(exp) if "mission" in j})
    for mission in names:
        path = load_mission_config(mission).terrain.path or ""
        if path.startswith(datasets.DATA_SCHEME):
            where, done = datasets.fetch(path[len(datasets.DATA_SCHEME):])
            print(f"ippbench reproduce: {mission}: {where} ({done})", file=sys.stderr)


def run_files(results: Path, episodes: pd.DataFrame) -> list[Path]:
    """The ``episodes.parquet`` files under ``results`` holding any of ``episodes``' runs
    (by config hash, read from the files, not from directory names)."""
    hashes = set(episodes["config_hash"])
    out = []
    for f in sorted(results.rglob("episodes.parquet")):
        if set(pd.read_parquet(f, columns=["config_hash"])["config_hash"]) & hashes:
            out.append(f)
    return out


def render(exp: Experiment, episodes: pd.DataFrame, runs: list[Path], out: Path,
           panel_seed: int) -> list[Path]:
    """Write the experiment's tables, comparisons, paired differences and figures
    (Unc. curves, the forest plot, and a Fig. 3-like panel of mission 0 of every run of
    root seed ``panel_seed``) into ``out``, and the results browser of those runs into
    ``out/report`` (:mod:`ippbench.webreport`)."""
    from concurrent.futures import ProcessPoolExecutor

    from ippbench.atomic import atomic_write_bytes
    from ippbench.figures import make_figures
    from ippbench.tables import comparison_markdown, paired_markdown, render_table
    from ippbench.webreport import build_report

    files = {f"{t}.tex": render_table(t, episodes) for t in exp.tables}
    files["comparison.md"] = comparison_markdown(episodes)
    files["paired.md"] = paired_markdown(episodes)
    paths = []
    for name, text in files.items():
        atomic_write_bytes(out / name, text.encode())
        paths.append(out / name)
    # the figures (about half of a full table's rendering, in one process) are drawn in a
    # second process while this one builds the report, whose own work is partly parallel;
    # the report's panels are the figures' (the same missions, drawn by the same code), so
    # it waits for them and copies them rather than replaying each mission a second time
    with ProcessPoolExecutor(max_workers=1) as pool:
        figures = pool.submit(make_figures, runs, out / "figures", 0, panel_seed=panel_seed)
        report = build_report(runs, out / "report", only=episodes,
                              drawn=figures.result)["out"] / "index.html"
        paths += figures.result()
    return [*paths, report]


def signal_lines(episodes: pd.DataFrame) -> list[str]:
    """A warning per variant whose formulation gave no signal on some steps (every move's
    reward ~0: the moves came from the planner's tie-break); empty when none did."""
    if "zero_reward_steps" not in episodes or not episodes["zero_reward_steps"].fillna(0).any():
        return []
    lines = ["", "**Steps without signal** (every valid move's formulation reward <= 1e-12: "
             "those moves came from the planner's tie-break, not from the map):", ""]
    keys = ["mission", "protocol", "label", "formulation"]
    for key, g in episodes.groupby(keys, sort=True):
        zero = g["zero_reward_steps"].fillna(0)
        if zero.sum():
            lines.append(f"- {' / '.join(map(str, key))}: {int(zero.sum())} of "
                         f"{int(g['n_steps'].sum())} steps, in {int((zero > 0).sum())} of "
                         f"{len(g)} missions")
    return lines


def calibration_lines(episodes: pd.DataFrame) -> list[str]:
    """Continuous missions: each variant's final/prior RMSE and the z-RMS of its final map
    beside its II, so a miscalibrated map (over-confident: z-RMS well above 1, whose II
    can still read high) is visible where its II is."""
    cont = episodes[episodes["feature"] == "continuous"] if "feature" in episodes else []
    if not len(cont) or "z_rms" not in cont:
        return []
    lines = ["", "Map calibration (continuous missions; means over episodes): a z-RMS well "
             "above 1 is an over-confident map, whose II overstates what it knows.", "",
             "| mission | protocol | label | formulation | II ×100 | RMSE final/prior | "
             "z-RMS |", "|---|---|---|---|---|---|---|"]
    keys = ["mission", "protocol", "label", "formulation"]
    for key, g in cont.groupby(keys, sort=True):
        ratio = g["rmse"].mean() / g["prior_rmse"].mean()
        lines.append(f"| {' | '.join(map(str, key))} | {100 * g['ii'].mean():.2f} | "
                     f"{ratio:.2f} | {g['z_rms'].mean():.2f} |")
    return lines


def write_readme(exp: Experiment, out: Path, argv: list[str], quick: bool, wall_s: float,
                 episodes: pd.DataFrame, files: list[Path]) -> Path:
    """``README.md`` of the output: the exact command, code version, profile and wall time."""
    from ippbench.atomic import atomic_write_bytes
    from ippbench.provenance import code_version

    prof = exp.profile(quick)
    ver = code_version()
    lines = [f"# {exp.title}", "",
             "Produced by", "", "```bash", "ippbench reproduce " + " ".join(argv), "```", "",
             f"- code: {json.dumps(ver)}",
             f"- profile: {'quick' if quick else 'full'}: root seeds {prof.seeds}, "
             f"{prof.n_missions} missions per seed and cell "
             f"({len(episodes)} episodes selected)",
             f"- wall time of this invocation: {wall_s / 60:.1f} min on {os.cpu_count()} "
             "cores (runs finished by an earlier invocation are reused, not re-timed)",
             "- replanning times come from jobs that ran side by side and are inflated when "
             "jobs shared cores; `benchmarks/bench_replanning.py` measures them alone", "",
             "Sweeps (each `ippbench run -m` with the seeds and missions above):", ""]
    lines += [f"- `{' '.join(f'{k}={v}' for k, v in run.items())}`" for run in exp.runs]
    lines += signal_lines(episodes) + calibration_lines(episodes)
    lines += ["", "Files:", ""] + [f"- `{p.relative_to(out)}`" for p in files]
    path = out / "README.md"
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path


def parser() -> argparse.ArgumentParser:
    """The arguments of ``ippbench reproduce`` (also those of a planner's run against a
    table's reference rows, :mod:`ippbench.bench`); a parse error is one
    :class:`IppbenchError`."""
    from ippbench.shell import verbosity_parent

    ap = argparse.ArgumentParser(prog="ippbench reproduce",
                                 description="reproduce one table of the paper",
                                 parents=[verbosity_parent()])
    ap.add_argument("name", help=f"experiment: {', '.join(experiment_names())}")
    ap.add_argument("--quick", action="store_true", help="smoke profile (minutes)")
    ap.add_argument("--out", type=Path, default=Path("reproduce"),
                    help="output folder (default: ./reproduce; results in <out>/results)")
    ap.add_argument("--render-only", action="store_true",
                    help="do not run anything; render from the results already there")
    ap.add_argument("--export-reference", action="store_true",
                    help="do not run anything; write the table's finished results in "
                         "<out>/results as its reference rows (into --reference)")
    ap.add_argument("--reference", type=Path, default=None, metavar="DIR",
                    help="the folder of the tables' reference rows (default: the ones "
                         "shipped in the package, ippbench/data/reference)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for every sweep")

    def error(message: str) -> NoReturn:
        raise IppbenchError(f"reproduce: {message} (usage: ippbench reproduce "
                            f"{'|'.join(experiment_names())} [planner=NAME] [--quick] "
                            "[--out DIR] [overrides...])")

    ap.error = error  # type: ignore[method-assign]
    return ap


def export_reference(exp: Experiment, episodes: pd.DataFrame, runs: list[Path],
                     quick: bool, root: Path | None, argv: list[str]) -> list[Path]:
    """Write ``episodes`` (the experiment's selected, complete results) and their steps,
    read from the run directories of ``runs``, as the experiment's reference rows
    (:func:`ippbench.reference.write_reference`, a folder named after the experiment)."""
    from ippbench import reference
    from ippbench.provenance import code_version

    steps = pd.concat([pd.read_parquet(f.parent / "steps.parquet",
                                       columns=list(reference.STEP_COLUMNS)) for f in runs],
                      ignore_index=True)
    ran = []
    for f in runs:  # the code that ran the rows, as each run directory recorded it
        prov = json.loads((f.parent / "provenance.json").read_text())
        ran.append({"ippbench": prov.get("ippbench"), **(prov.get("git") or {})})
    exported_by = code_version()
    if exported_by["git"].get("dirty") or any(r.get("dirty") for r in ran):
        print("ippbench reproduce: note: the source tree that exported or ran these rows has "
              "uncommitted changes (the manifest records it); shipped rows come from a clean "
              "clone", file=sys.stderr)
    made_by = {"command": "ippbench reproduce " + " ".join(argv), "exported_by": exported_by,
               "results_code": [dict(t) for t in sorted({tuple(sorted(r.items(), key=str))
                                                         for r in ran}, key=str)]}
    prof = exp.profile(quick)
    return reference.write_reference(
        exp.name, episodes, steps, {"seeds": prof.seeds, "n_missions": prof.n_missions},
        reference.default_root() if root is None else root, made_by)


def reproduce(args: list[str]) -> None:
    """``ippbench reproduce NAME [--quick] [--out DIR] [--render-only | --export-reference]
    [overrides…]``."""
    from ippbench.results import load_episodes

    ns = parser().parse_intermixed_args(args)  # options and overrides in any order
    exp = load_experiment(ns.name)
    bad = [o for o in ns.overrides if "=" not in o]
    if bad:
        raise IppbenchError(f"reproduce: {bad[0]!r} is not a Hydra override (KEY=VALUE)")
    if ns.export_reference and ns.render_only:
        raise IppbenchError("reproduce: --export-reference runs nothing and renders nothing; "
                            "leave out --render-only")
    if ns.export_reference and ns.overrides:
        raise IppbenchError(f"reproduce: --export-reference runs nothing, so an override "
                            f"({ns.overrides[0]!r}) changes nothing; leave it out")
    results = (ns.out / "results").resolve()
    t0 = time.perf_counter()
    if not ns.render_only and not ns.export_reference:
        fetch_rasters(exp)
        failed = []
        for run, cmd in zip(exp.runs, sweep_commands(exp, ns.quick, results, ns.overrides),
                            strict=True):
            print("ippbench reproduce: " + " ".join(cmd[3:]), file=sys.stderr, flush=True)
            if subprocess.run(cmd, check=False).returncode != 0:
                failed.append(" ".join(f"{k}={v}" for k, v in run.items()))
        if failed:
            raise IppbenchError(f"reproduce {exp.name}: {len(failed)} sweep(s) did not "
                                f"finish ({'; '.join(failed)}); see the messages above; "
                                "re-running the same command completes what is missing")
    if not results.is_dir():
        raise IppbenchError(f"reproduce: no results under {str(results)!r} to render; run "
                            "without --render-only")
    episodes = select(load_episodes([results]), exp, ns.quick)
    gaps = missing_cells(episodes, exp, ns.quick)
    if gaps:
        raise IppbenchError(f"reproduce {exp.name}: results are incomplete "
                            f"({len(gaps)} job(s), e.g. {gaps[0]}); run without "
                            "--render-only to complete them")
    if ns.export_reference:
        for p in export_reference(exp, episodes, run_files(results, episodes), ns.quick,
                                  ns.reference, args):
            print(p)
        return
    out = ns.out / exp.name
    files = render(exp, episodes, run_files(results, episodes), out,
                   exp.profile(ns.quick).seeds[0])
    readme = write_readme(exp, out, args, ns.quick, time.perf_counter() - t0, episodes,
                          files)
    for p in [*files, readme]:
        print(p)
