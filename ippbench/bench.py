"""``ippbench reproduce TABLE planner=NAME``: one planner against a table's reference rows.

The command runs only ``NAME`` (any registered planner, a plugin's included, with its
``planner.params.*``, ``planner.label`` and ``formulation`` overrides) on the missions of
the table's reference rows (:mod:`ippbench.reference`): the same root seeds, missions per
cell (those of the profile, full or ``--quick``) and mission cells, the cells of the feature
types the planner flies. It then renders the table with ``NAME`` as an extra row (marked
``†``), and the paired differences of ``NAME`` against every reference variant of each cell
(:func:`ippbench.comparisons.compare`: mean of per-mission differences ×100, 95 % bootstrap
intervals stratified by root seed, IQM, P(A better), flags below 10 pairs or for one seed)
into ``<out>/<table>-<label>/``.

The formulation is ``formulation=…`` where given; otherwise each formulation variant the
table's online (not learned) planners fly: ``prev`` in Tables I and II, as the search
baselines there; ``prev``, ``ours`` and ``ours`` normalised by ``H_0`` in Table III, whose
rows compare them. A variant the planner does not serve is left out.

Before anything runs, every job is composed and validated as ``ippbench run`` would
(:func:`ippbench.runner.validate_run`): an unknown planner, bad overrides, a planner that
flies none of the table's feature types or not the formulation asked for, a label of a
reference row, and missions whose hash differs from the reference rows' (another mission
config, a ``mission.*`` override, another raster) are each one line, and nothing is
written. The runs go into ``<out>/results`` like ``reproduce``'s and resume like them; a
planner whose code changed since runs under a new identity (:mod:`ippbench.identity`), and
only rows of the code installed now are compared.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ippbench import reference
from ippbench import reproduce as rp
from ippbench.comparisons import Comparison, Side, compare, formulation_name
from ippbench.errors import IppbenchError, unknown_name_error

#: Override keys that make the user's variant (one value each).
VARIANT_KEYS = ("planner", "planner.label", "formulation")
VARIANT_PREFIXES = ("planner.params.", "formulation.")
#: Override keys the reference rows fix.
FIXED_KEYS = ("mission", "protocol", "seed", "n_missions", "results_dir")
#: The metric of the paired differences (the paper's headline metric).
METRIC = "ii"


def reproduce(args: list[str]) -> None:
    """``ippbench reproduce``: with a ``planner=NAME`` override, :func:`bench`; else the
    table itself (:func:`ippbench.reproduce.reproduce`)."""
    ns = rp.parser().parse_intermixed_args(args)
    if any(o.split("=", 1)[0] == "planner" for o in ns.overrides):
        bench(ns, args)
    else:
        rp.reproduce(args)


def split_overrides(table: str, overrides: list[str]) -> tuple[dict[str, str], list[str]]:
    """``(variant, extra)``: the user's variant overrides (key -> value) and the overrides
    passed to every job as they are (``hydra/launcher=…``, ``mission.*``: the latter change
    the missions, which the mission-hash check then refuses).

    Raises:
        IppbenchError: A key the reference rows fix, a comma list (a sweep: one variant per
            command), or an override without ``=``.
    """
    variant, extra = {}, []
    for o in overrides:
        if "=" not in o:
            raise IppbenchError(f"reproduce: {o!r} is not a Hydra override (KEY=VALUE)")
        key, value = o.split("=", 1)
        if key.lstrip("+~") in FIXED_KEYS:
            raise IppbenchError(f"reproduce {table} planner=…: {o!r} cannot be set: the "
                                "reference rows fix the missions, protocols, seeds and "
                                "missions per cell (--quick picks the smaller profile)")
        if key in VARIANT_KEYS or key.startswith(VARIANT_PREFIXES):
            if "," in value and not value.startswith(("[", "{")):
                raise IppbenchError(f"reproduce {table} planner=…: {o!r} is a sweep; "
                                    "benchmark one variant per command")
            variant[key] = value
        else:
            extra.append(o)
    return variant, extra


def table_formulations(exp: rp.Experiment) -> list[dict[str, str]]:
    """The formulation variants (``formulation`` and ``formulation.*`` overrides) of the
    experiment's jobs whose planner is not a learned one, in job order."""
    from ippbench.registry import registry

    out: list[dict[str, str]] = []
    for job in rp.jobs(exp):
        if registry.get(job["planner"]).needs_checkpoint:
            continue
        form = {k: v for k, v in job.items()
                if k == "formulation" or k.startswith("formulation.")}
        if form not in out:
            out.append(form)
    return out


def planner_formulations(cls: type, exp: rp.Experiment, variant: dict[str, str]
                         ) -> list[dict[str, str]]:
    """The formulation variants to run (module docstring).

    Raises:
        IppbenchError: A ``formulation=`` the planner does not serve.
    """
    own = {k: v for k, v in variant.items() if k.startswith("formulation.")}
    served = cls.formulations
    if "formulation" in variant:
        name = variant["formulation"]
        if served is not None and name not in served:
            raise IppbenchError(f"planner {cls.name!r} serves formulation "
                                f"{'/'.join(sorted(served))} only, not {name!r}")
        return [{"formulation": name, **own}]
    forms = [{**f, **own} for f in table_formulations(exp)
             if served is None or f.get("formulation", "ours") in served]
    return forms or [{"formulation": sorted(served)[0], **own}]


def precheck(name: str, variant: dict[str, str], forms: list[dict[str, str]],
             cells: list[dict[str, str]], prof: rp.Profile, extra: list[str]) -> dict:
    """Compose and validate every job as ``ippbench run`` would; return the identity
    columns of the first (``label``, ``planner_code``, ``mission_hash`` …) with
    ``mission_hashes``, ``(mission, protocol) -> mission_hash`` of every cell, and
    ``config_hashes``, the run identity of every job (of root seed ``prof.seeds[0]``).

    Raises:
        IppbenchError: The first job that cannot be composed or validated, named.
    """
    from ippbench.commands import register_configs
    from ippbench.errors import hydra_error_message
    from ippbench.resources import conf_dir
    from ippbench.runner import validate_run
    from ippbench.shell import is_config_error
    from ippbench.sweep import compose_job

    register_configs()
    own = [f"{k}={v}" for k, v in variant.items() if not k.startswith("formulation")]
    first, hashes, configs = None, {}, set()
    for form in forms:
        for c in cells:
            job = [*own, *(f"{k}={v}" for k, v in form.items()), f"mission={c['mission']}",
                   f"protocol={c['protocol']}", f"seed={prof.seeds[0]}",
                   f"n_missions={prof.n_missions}", *extra]
            where = (f"{c['mission']}/{c['protocol']} "
                     + " ".join(f"{k}={v}" for k, v in form.items()))
            try:
                obj, _ = compose_job(job, conf_dir())
                keys = validate_run(obj).keys
            except Exception as exc:
                if not is_config_error(exc) and not isinstance(exc, IppbenchError):
                    raise
                msg = str(exc) if isinstance(exc, IppbenchError) else hydra_error_message(exc)
                raise IppbenchError(f"planner={name} cannot run {where}: {msg}") from None
            hashes[(c["mission"], c["protocol"])] = keys["mission_hash"]
            configs.add(keys["config_hash"])
            first = first or keys
    return {**first, "mission_hashes": hashes, "config_hashes": configs}


def sweep_runs(name: str, variant: dict[str, str], forms: list[dict[str, str]],
               cells: list[dict[str, str]]) -> list[dict[str, str]]:
    """The sweeps (as an experiment's ``runs``): one per formulation variant and protocol,
    over that protocol's missions."""
    own = {k: v for k, v in variant.items() if not k.startswith("formulation")}
    runs = []
    for form in forms:
        for protocol in dict.fromkeys(c["protocol"] for c in cells):
            missions = [c["mission"] for c in cells if c["protocol"] == protocol]
            runs.append({**own, **form, "mission": ",".join(missions), "protocol": protocol})
    return runs


def paired(episodes: pd.DataFrame, mine: pd.DataFrame, ref: pd.DataFrame
           ) -> tuple[str, pd.DataFrame]:
    """Paired differences of every variant of ``mine`` against every reference variant of
    each cell: ``paired.md`` (:func:`ippbench.tables.paired_markdown`, one table over all
    cells) and its numbers as one row per comparison and cell."""
    from ippbench.tables import paired_markdown

    parts, rows = [], []
    for (mission, protocol), cell_ref in ref.groupby(["mission", "protocol"], sort=False):
        cell_mine = mine[(mine["mission"] == mission) & (mine["protocol"] == protocol)]
        if not len(cell_mine):
            continue
        comps = [Comparison(Side(a, fa), Side(b, fb))
                 for a, fa in cell_mine[["label", "formulation"]].drop_duplicates()
                 .itertuples(index=False)
                 for b, fb in cell_ref[["label", "formulation"]].drop_duplicates()
                 .itertuples(index=False)]
        cell = episodes[(episodes["mission"] == mission) & (episodes["protocol"] == protocol)]
        parts.append(paired_markdown(cell, METRIC, comps))
        rows += compare(cell, comps, METRIC)[0]
    lines, notes = [], []
    for i, part in enumerate(parts):  # one header, every cell's rows, the notes last
        body, _, rest = part.partition("\n\n")
        lines += body.splitlines()[0 if i == 0 else 2:]
        notes += [ln for ln in rest.splitlines() if ln.startswith("- ")]
    text = "\n".join(lines) + "\n" + ("\nNot compared:\n" + "\n".join(notes) + "\n"
                                      if notes else "")
    return text, pd.DataFrame(rows)


def curve_steps(steps: pd.DataFrame, episodes: pd.DataFrame) -> pd.DataFrame:
    """``steps`` of the missions of ``episodes`` with the columns the Unc. curves read
    (:data:`ippbench.figures.curves.STEP_COLUMNS`)."""
    from ippbench.figures.curves import STEP_COLUMNS

    keys = ["config_hash", "mission_index"]
    st = steps.drop(columns=[c for c in ("planner", "budget_s") if c in steps])
    st = st.merge(episodes[[*keys, "planner", "budget_s"]], on=keys, how="inner")
    return st[list(STEP_COLUMNS)]


def figures(episodes: pd.DataFrame, steps: pd.DataFrame, comps: list[Comparison],
            out: Path) -> list[Path]:
    """The Unc. curves of every cell (reference variants and the user's) and the forest
    plot of the paired differences, as PNG and PDF."""
    from ippbench.comparisons import cells_in
    from ippbench.figures.curves import cell_curves, plot_unc_curves
    from ippbench.figures.forest import forest_rows, plot_forest
    from ippbench.figures.output import file_stem, save_figure

    written = []
    for mission, protocol in cells_in(episodes):
        cell = steps[(steps["mission"] == mission) & (steps["protocol"] == protocol)]
        written += save_figure(plot_unc_curves(cell_curves(cell), f"{mission} / {protocol}"),
                               out, file_stem("unc_curves", mission, protocol))
    rows = forest_rows(episodes, METRIC, comps)
    if rows:
        written += save_figure(plot_forest(rows, METRIC), out, file_stem("forest", METRIC))
    return written


@dataclass(frozen=True)
class Plan:
    """A validated ``planner=NAME`` run against a table (:func:`make_plan`).

    Attributes:
        exp: The table's experiment.
        ref: Its reference rows; ``ref_episodes``, ``ref_steps``: those of the profile and
            of the cells the planner runs.
        prof: The profile run (root seeds, missions per cell).
        mine: The user's sweeps, as an experiment (selects the user's rows by identity).
        keys: :func:`precheck`'s identity of the user's variant.
        extra: Overrides passed to every job.
        left_out: Cells of a feature type the planner does not fly.
    """

    exp: rp.Experiment
    ref: reference.ReferenceRows
    ref_episodes: pd.DataFrame
    ref_steps: pd.DataFrame
    prof: rp.Profile
    mine: rp.Experiment
    keys: dict
    extra: list[str]
    left_out: list[dict]

    @property
    def label(self) -> str:
        return self.keys["label"]


def make_plan(ns: argparse.Namespace) -> Plan:
    """Every check of the command (module docstring), before anything is run or written
    (a catalogued raster the missions fly is fetched into the data cache first, unless
    ``--render-only``).

    Raises:
        IppbenchError: The first problem found, in one line.
    """
    from ippbench.registry import registry

    exp = rp.load_experiment(ns.name)
    if ns.export_reference:
        raise IppbenchError("reproduce: --export-reference exports the table's own results; "
                            "it takes no planner=")
    variant, extra = split_overrides(exp.name, ns.overrides)
    name = variant["planner"]
    if name not in registry.names():
        raise unknown_name_error("planner", name, registry.names())
    cls, entry = registry.get(name), registry.entry(name)
    if entry.distribution is None and not ns.render_only:
        raise IppbenchError(f"planner {name!r} is registered in this process only (by "
                            f"{entry.source}); the table's sweeps run as `ippbench run` "
                            "processes, which find a planner through its package's entry "
                            "point: install the package (docs/planners.md)")
    ref = reference.load_reference(exp.name, ns.reference)
    prof = exp.profile(ns.quick)
    ref_eps, ref_steps = ref.covering(prof.seeds, prof.n_missions)
    cells = [c for c in ref.cells() if c["feature"] in cls.feature_types]
    if not cells:
        raise IppbenchError(f"planner {name!r} flies {'/'.join(sorted(cls.feature_types))} "
                            f"missions only; the cells of {exp.name} are "
                            f"{', '.join(c['mission'] + '/' + c['protocol'] for c in ref.cells())}")
    forms = planner_formulations(cls, exp, variant)
    runs = sweep_runs(name, variant, forms, cells)
    if not ns.render_only:  # a raster mission's file, fetched (or verified) first
        rp.fetch_rasters(rp.Experiment(name=exp.name, title=exp.title, tables=exp.tables,
                                       runs=runs))
    keys = precheck(name, variant, forms, cells, prof, extra)
    if keys["label"] in set(ref_eps["label"]):
        raise IppbenchError(f"label {keys['label']!r} names a reference row of {exp.name}; "
                            "give your run a label of its own: planner.label=NAME")
    reference.check_missions(ref, keys["mission_hashes"])
    same = ref_eps[ref_eps["config_hash"].isin(keys["config_hashes"])]
    if len(same):  # a copy of a reference run would pair with itself (and relabel it)
        r = same.iloc[0]
        raise IppbenchError(f"planner={name} with these parameters and this code is the "
                            f"reference variant {r['label']} ({r['formulation']}) of "
                            f"{exp.name} itself (run identity {r['config_hash']}); change a "
                            "planner.params.* value or the formulation")
    ran = {(c["mission"], c["protocol"]) for c in cells}

    def in_cells(df: pd.DataFrame) -> pd.DataFrame:
        keep = [(m, p) in ran for m, p in zip(df["mission"], df["protocol"], strict=True)]
        return df[keep].reset_index(drop=True)

    mine = rp.Experiment(name=f"{exp.name}-{keys['label']}", title=exp.title,
                         tables=exp.tables, runs=runs, full=prof, quick=prof)
    return Plan(exp, ref, in_cells(ref_eps), in_cells(ref_steps), prof, mine, keys, extra,
                [c for c in ref.cells() if c not in cells])


def run_sweeps(plan: Plan, results: Path) -> None:
    """The user's sweeps, each ``ippbench run -m`` (:func:`ippbench.reproduce.
    sweep_commands`) into ``results``.

    Raises:
        IppbenchError: A sweep that did not finish.
    """
    cmds = rp.sweep_commands(plan.mine, False, results, plan.extra)
    for run, cmd in zip(plan.mine.runs, cmds, strict=True):
        print("ippbench reproduce: " + " ".join(cmd[3:]), file=sys.stderr, flush=True)
        if subprocess.run(cmd, check=False).returncode != 0:
            raise IppbenchError(f"reproduce {plan.exp.name} planner={run['planner']}: the "
                                f"sweep {' '.join(f'{k}={v}' for k, v in run.items())} did "
                                "not finish; see the messages above; re-running the same "
                                "command completes what is missing")


def my_rows(plan: Plan, results: Path) -> pd.DataFrame:
    """The user's episode rows under ``results``: the variant's, of the code installed now.

    Raises:
        IppbenchError: No results there, or a job with missions missing.
    """
    from ippbench.results import load_episodes

    if not results.is_dir():
        raise IppbenchError(f"reproduce: no results under {str(results)!r} to render; run "
                            "without --render-only")
    mine = rp.select(load_episodes([results]), plan.mine, False)
    mine = mine[mine["planner_code"] == plan.keys["planner_code"]].reset_index(drop=True)
    gaps = rp.missing_cells(mine, plan.mine, False)
    if gaps:
        raise IppbenchError(f"reproduce {plan.exp.name} planner=…: results are incomplete "
                            f"({len(gaps)} job(s), e.g. {gaps[0]}); run without "
                            "--render-only to complete them")
    return mine


def render(plan: Plan, mine: pd.DataFrame, results: Path, out: Path) -> list[Path]:
    """The table(s) over the reference rows and ``mine``, ``paired.md``, ``paired.csv`` and
    the figures, into ``out``."""
    from ippbench.atomic import atomic_write_bytes
    from ippbench.tables import render_table

    episodes = pd.concat([plan.ref_episodes, mine[list(reference.EPISODE_COLUMNS)]],
                         ignore_index=True)
    files = {f"{t}.tex": render_table(t, episodes) for t in plan.exp.tables}
    text, numbers = paired(episodes, mine, plan.ref_episodes)
    files["paired.md"] = text
    files["paired.csv"] = numbers.to_csv(index=False)
    paths = []
    for fname, body in files.items():
        atomic_write_bytes(out / fname, body.encode())
        paths.append(out / fname)
    run_steps = pd.concat([pd.read_parquet(f.parent / "steps.parquet",
                                           columns=list(reference.STEP_COLUMNS))
                           for f in rp.run_files(results, mine)], ignore_index=True)
    steps = pd.concat([curve_steps(plan.ref_steps, plan.ref_episodes),
                       curve_steps(run_steps, mine)], ignore_index=True)
    comps = [Comparison(Side(r["a_label"], r["a_formulation"]),
                        Side(r["b_label"], r["b_formulation"]))
             for r in numbers.drop_duplicates(["a", "b"]).to_dict("records")] \
        if len(numbers) else []
    return paths + figures(episodes, steps, comps, out / "figures")


def bench(ns: argparse.Namespace, argv: list[str]) -> None:
    """Run ``planner=NAME`` on a table's reference missions and render it beside them
    (module docstring); print the files written."""
    from ippbench.figures.output import file_stem

    plan = make_plan(ns)
    note_versions(plan.ref)
    results = (ns.out / "results").resolve()
    t0 = time.perf_counter()
    if not ns.render_only:
        run_sweeps(plan, results)
    wall_s = time.perf_counter() - t0
    mine = my_rows(plan, results)
    out = ns.out / file_stem(plan.exp.name, plan.label)
    paths = render(plan, mine, results, out)
    paths.append(write_readme(plan, out, argv, ns.quick, mine, wall_s, paths))
    for p in paths:
        print(p)
    print(f"ippbench reproduce: {plan.exp.name}: {len(mine)} episodes of {plan.label} "
          f"compared with {len(plan.ref_episodes)} reference episodes; this invocation ran "
          f"for {wall_s / 60:.1f} min", file=sys.stderr)


def note_versions(ref: reference.ReferenceRows) -> None:
    """A note on stderr where the reference rows were run by another ippbench version: the
    mission hashes compare the mission configs, not the code that builds the missions."""
    from ippbench import __version__

    theirs = sorted({str(c.get("ippbench")) for c in
                     ref.manifest.get("made_by", {}).get("results_code", [])})
    if theirs and theirs != [__version__]:
        print(f"ippbench reproduce: note: the reference rows of {ref.table} were run by "
              f"ippbench {', '.join(theirs)}, this is {__version__}; if the missions' code "
              f"changed between them, {reference.regenerate_hint(ref.table)}",
              file=sys.stderr)


def write_readme(plan: Plan, out: Path, argv: list[str], quick: bool, mine: pd.DataFrame,
                 wall_s: float, files: list[Path]) -> Path:
    """``README.md``: the command, the code, the reference rows compared with, the runs and
    their wall time, the files."""
    import json

    from ippbench.atomic import atomic_write_bytes
    from ippbench.provenance import code_version

    variants = ", ".join(f"{lab} ({formulation_name(f)})" for lab, f in
                         mine[["label", "formulation"]].drop_duplicates().itertuples(index=False))
    made = plan.ref.manifest.get("made_by", {})
    prof = plan.prof
    lines = [f"# {plan.exp.title}: {variants} against the reference rows", "",
             "Produced by", "", "```bash", "ippbench reproduce " + " ".join(argv), "```", "",
             f"- code: {json.dumps(code_version())}",
             f"- planner code: {mine['planner_code'].iloc[0]}",
             f"- profile: {'quick' if quick else 'full'}: root seeds {prof.seeds}, "
             f"{prof.n_missions} missions per seed and cell ({len(mine)} episodes of yours)",
             f"- reference rows: {plan.ref.folder} (made by `{made.get('command', '?')}`, "
             f"run by {json.dumps(made.get('results_code', '?'))}; "
             f"{len(plan.ref_episodes)} episodes compared)",
             f"- wall time of this invocation: {wall_s / 60:.1f} min (runs finished by an "
             "earlier invocation are reused, not re-timed)"]
    if plan.left_out:
        lines.append("- cells left out (a feature type the planner does not fly): " +
                     ", ".join(f"{c['mission']}/{c['protocol']}" for c in plan.left_out))
    lines += ["", "Files:", ""] + [f"- `{p.relative_to(out)}`" for p in files]
    path = out / "README.md"
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path
