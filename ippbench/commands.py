"""The core subcommands of ``ippbench``: ``run``, ``planners``, ``summarize``, ``tables``,
``data``, ``plot``.

Each command is a function ``(args: list[str]) -> None`` registered by name in
:data:`ippbench.cli.COMMANDS`; nothing here imports the dispatcher or a planner (planners
are reached through :mod:`ippbench.registry` only). ``run`` is a thin Hydra shell around
:func:`ippbench.runner.execute_run`; a user mistake raises
:class:`~ippbench.errors.IppbenchError`, which the dispatcher prints as one line.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import re
import sys
from pathlib import Path

from ippbench.errors import (
    IppbenchError,
    check_path_name,
    require_extras,
    unknown_name_error,
)
from ippbench.resources import conf_dir
from ippbench.shell import (
    check_hydra_args,
    check_known_keys,
    check_launcher,
    command_parser,
    hydra_errors_raised,
    is_empty_dir,
    non_negative_int,
    register_help,
    register_job_logging,
    remove_empty_dirs,
    verbosity_parent,
)

#: The config groups whose ``name`` is a folder of the run directory.
PATH_GROUPS = ("mission", "protocol", "planner", "formulation")


def _run_hash(root) -> str:
    """The ``${ippbench_hash:}`` resolver: the composed config ``root`` as plain data, hashed
    by :func:`ippbench.runner.run_hash` (everything that changes results, and the code and
    data it names)."""
    from omegaconf import OmegaConf

    from ippbench.identity import NON_IDENTITY_KEYS
    from ippbench.runner import run_hash

    for group in PATH_GROUPS:  # before Hydra makes a folder of them
        check_path_name(f"{group}.name", root[group]["name"])
    return run_hash({k: OmegaConf.to_container(root[k], resolve=True, enum_to_str=True)
                     if OmegaConf.is_config(root[k]) else root[k]
                     for k in root if k not in NON_IDENTITY_KEYS})


def register_configs() -> None:
    """Store the run schema, the CLI's job logging and one ``planner`` option per
    registered planner."""
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    from ippbench.config import PlannerConfig, RunConfig
    from ippbench.registry import registry

    if not OmegaConf.has_resolver("ippbench_hash"):
        OmegaConf.register_new_resolver("ippbench_hash", lambda *, _root_: _run_hash(_root_))
    cs = ConfigStore.instance()
    cs.store(name="run_schema", node=RunConfig)
    register_job_logging()
    register_help("run", "Run a benchmark: a planner on n_missions seeded missions, results "
                  "in a run directory\nderived from the config (resumable). Sweeps: -m "
                  "seed=0,1,2 planner=greedy,mcts.",
                  {"planner": planner_options(),
                   **{g: _group_options(g) for g in ("formulation", "mission", "protocol")}})
    for name in registry.names():
        try:
            cls = registry.get(name)
        except IppbenchError:
            continue  # a broken plugin must not break the others; precheck reports it if used
        node = dataclasses.make_dataclass(
            f"{name}_planner_config",
            [("name", str, dataclasses.field(default=name)),
             ("params", cls.Params, dataclasses.field(default_factory=cls.Params))],
            bases=(PlannerConfig,))
        cs.store(group="planner", name=name, node=node)


def _group_options(group: str) -> list[str]:
    return sorted(p.stem for p in (conf_dir() / group).glob("*.yaml"))


def planner_options() -> list[str]:
    """Options of the ``planner`` group: every registered planner, and each variant config
    ``conf/planner/<name>.yaml`` (a registered planner with its own parameters and label)."""
    from ippbench.registry import registry

    return sorted({*registry.names(), *_group_options("planner")})


def precheck_overrides(args: list[str]) -> None:
    """Catch unknown group options with a "did you mean" hint before Hydra composes."""
    from ippbench.registry import registry

    for arg in args:
        if (e := re.fullmatch(r"\+{0,2}experiment=(.+)", arg)) is not None:
            raise IppbenchError(f"{arg!r}: an experiment (conf/experiment/) is a whole paper "
                                f"table of sweeps; run it with `ippbench reproduce "
                                f"{e.group(1)}`, not as a config of `ippbench run`")
        m = re.fullmatch(r"(planner|mission|protocol|formulation)=(.+)", arg)
        if not m:
            continue
        group, value = m.groups()
        if re.fullmatch(r"[a-z_]+\(.*\)", value):
            continue  # Hydra's sweep syntax (choice(...), glob(...), range(...)): Hydra checks
        known = planner_options() if group == "planner" else _group_options(group)
        for choice in value.split(","):
            if choice and choice not in known:
                raise unknown_name_error(group, choice, known)
            if group == "planner" and choice in registry.names():
                cls = registry.get(choice)  # surfaces "cannot be loaded" errors of plugins
                require_extras(cls.extras, f"planner {choice!r}")


def _run_task(cfg) -> None:
    """One job: validate and execute the run in Hydra's run directory.

    A single run exits with status 2 on a user error. A job of a sweep records its outcome
    (:mod:`ippbench.sweep`) and returns, whatever went wrong, so the other jobs still run.
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from ippbench import sweep
    from ippbench.runner import execute_run

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    created = is_empty_dir(run_dir)
    in_sweep = hc.mode == RunMode.MULTIRUN and sweep.active() is not None
    num, job = (int(hc.job.num), list(hc.overrides.task)) if in_sweep else (0, [])

    def clean() -> None:
        if created:  # leave no empty directories behind for a rejected config
            remove_empty_dirs(run_dir, Path(str(cfg.results_dir)))

    if in_sweep and (why := sweep.invalid_reason(num)) is not None:
        clean()
        sweep.record(num, job, "invalid", error=why)
        return
    try:
        obj = OmegaConf.to_object(cfg)
        data = {k: v for k, v in
                OmegaConf.to_container(cfg, resolve=True, enum_to_str=True).items()
                if k != "hydra"}
        check_known_keys(data, dataclasses.asdict(obj))
        from ippbench.registry import registry

        require_extras(registry.get(obj.planner.name).extras, f"planner {obj.planner.name!r}")
        # a sweep job records its own overrides: they reproduce it as a single run, and a
        # launcher's worker (joblib, submitit) has an argv of its own, not the command's
        argv = list(hc.overrides.task) if hc.mode == RunMode.MULTIRUN else sys.argv[1:]
        if in_sweep:  # the sweep prints one table over all its jobs at its end
            with contextlib.redirect_stdout(io.StringIO()):
                execute_run(obj, run_dir, data, argv)
        else:
            execute_run(obj, run_dir, data, argv)
    except IppbenchError as exc:
        clean()
        if not in_sweep:
            print(f"ippbench: error: {exc}", file=sys.stderr)
            sys.exit(2)
        sweep.record(num, job, "failed", run_dir, str(exc))
        print(f"ippbench: error: sweep job {num} ({sweep.describe(job)}) failed: {exc}",
              file=sys.stderr)
    except Exception as exc:
        if not in_sweep:
            raise
        clean()
        sweep.record(num, job, "failed", run_dir, f"{type(exc).__name__}: {exc}", exc)
        print(f"ippbench: error: sweep job {num} ({sweep.describe(job)}) failed with "
              f"{type(exc).__name__}: {exc} (traceback in the sweep record)", file=sys.stderr)
    else:
        if in_sweep:
            sweep.record(num, job, "finished", run_dir)


def run(args: list[str]) -> None:
    """``ippbench run``: compose the config with Hydra and execute the run (or, with
    ``-m``, every job of the sweep: :mod:`ippbench.sweep`)."""
    import hydra

    from ippbench import sweep

    conf = conf_dir()
    if not (conf / "config.yaml").is_file():
        raise IppbenchError(f"config file {conf / 'config.yaml'} is missing; reinstall "
                            "ippbench (pip install ippbench, or pip install -e . in its "
                            "source tree)")
    ns = check_hydra_args(args, "run")
    check_launcher(list(ns.overrides))
    precheck_overrides(args)
    register_configs()
    sys.argv = ["ippbench run", *args]
    main_fn = hydra.main(config_path=str(conf), config_name="config",
                         version_base="1.3")(_run_task)
    if not ns.multirun or ns.cfg or ns.help or ns.hydra_help or ns.info:
        with hydra_errors_raised():
            main_fn()
        return
    with hydra_errors_raised():
        n_jobs, meta, results_dir = sweep.prevalidate(list(ns.overrides), conf)
    with sweep.records(meta, results_dir) as folder, hydra_errors_raised(), \
            sweep.hydra_checks_once():
        sys.argv.append(sweep.records_override(folder))
        try:
            main_fn()
        except Exception as exc:
            if not sweep.is_launcher_failure(exc):
                raise
            # a job the cluster killed: report every job, recorded or not, and exit 2
            sweep.finish(folder, n_jobs, results_dir, f"{type(exc).__name__}: {exc}")
        else:
            sweep.finish(folder, n_jobs, results_dir)


def extras_status(extras: tuple[str, ...]) -> str:
    """``-``, or each extra a planner needs (``[rl]``), marked ``missing`` where its
    modules are not installed here."""
    from ippbench.errors import EXTRAS, missing_module

    if not extras:
        return "-"
    return " ".join(f"[{e}]" + (" missing" if missing_module(EXTRAS.get(e, ())) else "")
                    for e in extras)


def list_planners() -> str:
    """The registry as a table: one line per planner with its versioned id, feature types,
    whether it is stochastic or needs a checkpoint, the extras it needs (``pip install
    'ippbench[rl]'``) and where it was registered from (a planner that cannot be loaded
    gets a line saying why, so one broken plugin shows up without hiding the others)."""
    from ippbench.registry import registry

    header = ("name", "id", "features", "stochastic", "checkpoint", "extras", "source")
    rows, broken = [], []
    for name in registry.names():
        entry = registry.entry(name)
        try:
            cls = registry.get(name)
        except IppbenchError as exc:
            broken.append(f"{name} (cannot load: {exc})")
            continue
        rows.append((name, f"{name}-v{cls.version}", "/".join(sorted(cls.feature_types)),
                     str(cls.stochastic), str(cls.needs_checkpoint),
                     extras_status(tuple(getattr(cls, "extras", ()))), entry.source))
    # columns as wide as their longest entry, so a long plugin name keeps them aligned
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header) - 1)]
    lines = [" ".join([*(f"{v:<{w}}" for v, w in zip(r, widths, strict=False)), r[-1]])
             for r in [header, *rows]] + broken
    if any("missing" in line for line in lines[1:]):
        lines.append("a planner whose extras are missing needs them installed first, e.g. "
                     "pip install 'ippbench[rl]'")
    return "\n".join(lines)


def planners(args: list[str]) -> None:
    """``ippbench planners``: print :func:`list_planners`."""
    command_parser("planners", "list the registered planners, their capabilities and "
                   "the extras they need").parse_args(args)
    print(list_planners())


#: The comparison options shared by summarize, tables and plot.
COMPARISON_HELP = ("sides are LABEL or 'LABEL (FORMULATION)' as rows show them, e.g. greedy, "
                   "'greedy (prev)', 'mcts (unified)'; see docs/tables.md")


def _comparison_args(ap: argparse.ArgumentParser) -> None:
    """Add ``--baseline``, ``--compare`` and ``--metric`` to ``ap``."""
    ap.add_argument("--baseline", metavar="LABEL", default=None,
                    help="compare every other row with this one (paired differences)")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), action="append", default=[],
                    help="the paired difference A − B; may be given several times")
    ap.add_argument("--metric", default="ii",
                    help="the metric of the paired differences (default ii)")


def chosen_comparisons(ns: argparse.Namespace, episodes) -> list | None:
    """The comparisons ``--baseline`` and ``--compare`` name, checked against the labels in
    ``episodes`` (:mod:`ippbench.comparisons`); ``None`` when neither is given."""
    from ippbench.aggregate import METRICS
    from ippbench.comparisons import Comparison, baseline_comparisons, parse_side

    if ns.metric not in METRICS:
        raise unknown_name_error("metric", ns.metric, METRICS)
    if ns.baseline is None and not ns.compare:
        return None
    out = []
    if ns.baseline is not None:
        out += baseline_comparisons(episodes, parse_side(ns.baseline, episodes))
    out += [Comparison(parse_side(a, episodes), parse_side(b, episodes)) for a, b in ns.compare]
    return out


def summarize(args: list[str]) -> None:
    """``ippbench summarize PATH... [--format text|md|csv|json] [--baseline LABEL]
    [--compare A B]... [--metric M]``: mean (std) over seeds of the runs under the paths,
    and the chosen paired differences."""
    import json

    from ippbench.aggregate import (
        ONE_SEED_NOTE,
        aggregate,
        format_summary,
        markdown_table,
        summary_table,
    )
    from ippbench.comparisons import compare
    from ippbench.results import load_episodes

    ap = command_parser("summarize", "mean (std over seeds) of the runs under PATH, and "
                        "paired differences of the rows you choose (" + COMPARISON_HELP + ")")
    ap.add_argument("paths", nargs="+", type=Path, help="results directories or files")
    ap.add_argument("--format", choices=("text", "md", "csv", "json"), default="text",
                    help="text (default), md (markdown tables), csv (one table: the summary, "
                         "or with comparisons the comparisons) or json (both)")
    _comparison_args(ap)
    ns = ap.parse_args(args)
    episodes = load_episodes(ns.paths)
    comparisons = chosen_comparisons(ns, episodes)
    agg = aggregate(episodes)
    results, missing = compare(episodes, comparisons, ns.metric) if comparisons else ([], [])
    table = summary_table(agg)
    paired = _paired_frame(results)
    if ns.format == "json":
        print(json.dumps({"summary": _records(table), "comparisons": _records(paired),
                          "not_compared": missing}, indent=1))
        return
    if ns.format == "csv":
        print((paired if comparisons else table).to_csv(index=False), end="")
        for line in missing:
            print(f"not compared: {line}", file=sys.stderr)
        return
    if ns.format == "md":
        text = ("Mean (std over seeds); accuracy metrics ×100, replanning time in ms.\n\n"
                + markdown_table(table))
        if "one seed" in set(table["flags"]):
            text += f"\n{ONE_SEED_NOTE}\n"
    else:
        note = f"; {ONE_SEED_NOTE}" if "one seed" in set(table["flags"]) else ""
        text = ("mean over missions per seed, then mean (std) over seeds; accuracy metrics "
                f"x100, replanning time in s{note}\n" + format_summary(agg) + "\n")
    if comparisons:
        unit = results[0]["unit"] if results else ""
        text += (f"\nPaired differences A − B of {ns.metric} ({unit}), 95 % intervals "
                 "resampling missions within seeds:\n\n")
        text += markdown_table(paired) if len(paired) else "(none ran on the same missions)\n"
        text += "".join(f"not compared: {line}\n" for line in missing)
    print(text, end="")


#: The columns of a paired result that summarize reports, in order.
PAIRED_COLUMNS = ("a", "b", "mission", "protocol", "metric", "unit", "n", "n_seeds", "mean",
                  "lo", "hi", "seed_std", "iqm_a", "iqm_b", "iqm_diff", "iqm_lo", "iqm_hi",
                  "p_better", "p_better_lo", "p_better_hi", "n_unscored", "flags")


def _paired_frame(results: list[dict]):
    import pandas as pd

    return pd.DataFrame([{k: r[k] for k in PAIRED_COLUMNS} for r in results],
                        columns=list(PAIRED_COLUMNS))


def _records(df) -> list[dict]:
    """Rows of ``df`` as JSON-ready dicts; NaN (undefined, e.g. one seed's std) as null."""
    import json

    return json.loads(df.to_json(orient="records"))


def tables(args: list[str]) -> None:
    """``ippbench tables PATH... [--out DIR] [--baseline LABEL] [--compare A B]...
    [--metric M] [--latex-float [--caption TEXT] [--label PREFIX]]``: Table I / III,
    a comparison with the paper, and the paired differences (``paired.md``)."""
    from ippbench.results import load_episodes
    from ippbench.tables import write_tables

    usage = ("ippbench tables PATH... [--out DIR] [--baseline LABEL] [--compare A B]... "
             "[--metric M] [--latex-float [--caption TEXT] [--label PREFIX]]")
    ap = command_parser("tables", "render paper-style tables from results; paired.md holds "
                        "the paired differences of the paper's claims, or of the comparisons you "
                        "choose (" + COMPARISON_HELP + ")")
    ap.add_argument("paths", nargs="+", type=Path, help="results directories or files")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default: <first path>/tables)")
    _comparison_args(ap)
    ap.add_argument("--latex-float", action="store_true",
                    help="write each table as a complete table float with caption and label "
                         "(needs \\usepackage{booktabs})")
    ap.add_argument("--caption", default=None,
                    help="the floats' caption (LaTeX; default: one per table, with units)")
    ap.add_argument("--label", default=None, metavar="PREFIX",
                    help="the floats' \\label prefix: PREFIX-table1, PREFIX-table3 "
                         "(default tab:ippbench)")
    ns = ap.parse_args(args)
    if (ns.caption is not None or ns.label is not None) and not ns.latex_float:
        raise IppbenchError("tables: --caption and --label shape a float; add --latex-float "
                            f"(usage: {usage})")
    episodes = load_episodes(ns.paths)
    comparisons = chosen_comparisons(ns, episodes)
    out = ns.out or (ns.paths[0] if ns.paths[0].is_dir() else ns.paths[0].parent) / "tables"
    float_args = {"latex_float_caption": ns.caption or "",
                  "label_prefix": ns.label or "tab:ippbench"} if ns.latex_float else {}
    if ns.latex_float:
        from ippbench.tables import latex_float

        latex_float("", "", float_args["label_prefix"] + "-table1")  # refuses a bad label
    for path in write_tables(episodes, out, comparisons, ns.metric, **float_args):
        print(path)


def list_datasets() -> str:
    """The dataset catalogue as a table: name, feature, source package, ground cell size,
    mission config and whether the verified file is here (``cached``), still to fetch
    (``-``) or installed with a dependency (``shipped``)."""
    from ippbench import datasets

    lines = [f"{'name':<18} {'feature':<10} {'source':<20} {'ground cell':<13} "
             f"{'mission':<18} status"]
    for entry in datasets.catalogue().values():
        ns, ew = entry.ground_cell_m
        cached = datasets.is_cached(entry)
        status = ("shipped" if cached else "shipped, CORRUPTED") if entry.shipped \
            else ("cached" if cached else "-")
        lines.append(f"{entry.name:<18} {entry.feature:<10} {entry.requirement:<20} "
                     f"{f'{ns:g}x{ew:g} m':<13} {entry.mission:<18} {status}")
    lines.append(f"cache: {datasets.cache_dir()} (${datasets.CACHE_ENV} overrides); "
                 f"details: {datasets.catalogue_path()}")
    return "\n".join(lines)


def data(args: list[str]) -> None:
    """``ippbench data list`` | ``ippbench data fetch NAME...`` | ``ippbench data prior
    NAME|PATH``: the real-raster catalogue (:mod:`ippbench.datasets`), and a raster's map
    prior from random mission windows (:mod:`ippbench.missions.priors`)."""
    from ippbench import datasets
    from ippbench.missions.priors import add_prior_arguments, run_prior

    ap = command_parser("data", "the catalogue of real rasters, and their download cache "
                        f"(${datasets.CACHE_ENV}, default ~/.cache/ippbench/data)")
    sub = ap.add_subparsers(dest="action", required=True, metavar="{list,fetch,prior}")
    sub.add_parser("list", help="the catalogue, and what is cached here",
                   parents=[verbosity_parent()])
    fetch = sub.add_parser("fetch", help="download, extract and verify rasters",
                           parents=[verbosity_parent()])
    fetch.add_argument("names", nargs="*", metavar="NAME",
                       help=f"datasets: {', '.join(datasets.catalogue())}")
    prior = sub.add_parser("prior", parents=[verbosity_parent()],
                           help="a raster's map prior (prior_mean, signal_var, Matern-3/2 "
                                "lengthscale; class shares of a class map) from random "
                                "mission windows of root seed 1000")
    add_prior_arguments(prior)
    for p in sub.choices.values():
        p.error = ap.error  # type: ignore[method-assign]
    ns = ap.parse_args(args)
    if ns.action == "list":
        print(list_datasets())
        return
    if ns.action == "prior":
        print(run_prior(ns))
        return
    names = ns.names
    if not names:
        raise IppbenchError(f"data fetch needs a dataset name; known: "
                            f"{', '.join(datasets.catalogue())} (usage: ippbench data fetch "
                            "NAME...)")
    for name in names:
        datasets.get(name)  # every name checked before anything is downloaded
    for name in names:
        path, done = datasets.fetch(name)
        print(f"{name}: {path} ({done})")


def plot(args: list[str]) -> None:
    """``ippbench plot PATH... [--out DIR] [--mission-index N] [--baseline LABEL]
    [--compare A B]... [--metric M]``: the figures of the results under the paths
    (:func:`ippbench.figures.make_figures`); prints every file written."""
    from ippbench.figures import make_figures
    from ippbench.results import load_episodes

    ap = command_parser("plot", "draw figures from results; the forest plot shows the "
                        "paired differences of the paper's claims, or of the comparisons you "
                        "choose (" + COMPARISON_HELP + ")")
    ap.add_argument("paths", nargs="+", type=Path, help="results directories or files")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default: <first path>/figures)")
    ap.add_argument("--mission-index", type=str, default="0",
                    help="the mission of every run drawn as a map panel (default 0)")
    _comparison_args(ap)
    ns = ap.parse_args(args)
    index = non_negative_int("--mission-index", ns.mission_index)
    comparisons = None
    if ns.baseline is not None or ns.compare or ns.metric != "ii":
        comparisons = chosen_comparisons(ns, load_episodes(ns.paths))
    out = ns.out or (ns.paths[0] if ns.paths[0].is_dir() else ns.paths[0].parent) / "figures"
    for path in make_figures(ns.paths, out, index, comparisons=comparisons, metric=ns.metric):
        print(path)
