"""The ``ippbench`` command line.

::

    ippbench run [HYDRA OVERRIDES...]     run a benchmark (Hydra app; -m for multirun)
    ippbench train [HYDRA OVERRIDES...]   train a PPO policy (rl_ours / rl_base_c / rl_base_d)
    ippbench planners                     list the registered planners and capabilities
    ippbench summarize PATH...            aggregate the episodes.parquet files under PATH
    ippbench tables PATH... [--out DIR]   paper-style LaTeX tables + comparison with the paper
    ippbench --version

``run`` is a thin Hydra shell around :func:`ippbench.runner.execute_run`. User mistakes
(:class:`~ippbench.errors.IppbenchError`) print one line ``ippbench: error: …`` and exit
with status 2, without a traceback.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from pathlib import Path

from ippbench.errors import IppbenchError, unknown_name_error

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"

USAGE = """usage: ippbench {run,train,planners,summarize,tables} ...

  run [OVERRIDES]      run a benchmark; e.g. ippbench run planner=greedy mission=discrete
                       (Hydra overrides; -m/--multirun for sweeps, --cfg job to print config)
  train [OVERRIDES]    train a PPO policy: planner=rl_ours|rl_base_c|rl_base_d
                       total_timesteps=... (Hydra, like run; resumable)
  planners             list registered planners
  summarize PATH...    aggregate episodes.parquet files (mean over missions per seed,
                       mean (std) over seeds)
  tables PATH... [--out DIR]
                       LaTeX fragments shaped like the paper's Tables I and III, and a
                       markdown comparison with the paper's reference numbers
  --version            print the version
"""


def config_hash(root) -> str:
    """8-hex digest naming the run directory (:func:`ippbench.identity.config_hash`):
    everything in the config that changes results, and a learned planner's policy file."""
    from omegaconf import OmegaConf

    from ippbench import identity

    data = {k: OmegaConf.to_container(root[k], resolve=True) if OmegaConf.is_config(root[k])
            else root[k] for k in root if k not in identity.NON_IDENTITY_KEYS}
    try:
        sha = identity.planner_checkpoint_sha256(data["planner"])
    except IppbenchError:
        sha = ""  # the run's validation reports it before the directory is used
    return identity.config_hash(data, sha)


def register_configs() -> None:
    """Store the run schema and one ``planner`` option per registered planner."""
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    from ippbench.config import PlannerConfig, RunConfig
    from ippbench.registry import registry

    if not OmegaConf.has_resolver("ippbench_hash"):
        OmegaConf.register_new_resolver("ippbench_hash", lambda *, _root_: config_hash(_root_))
    cs = ConfigStore.instance()
    cs.store(name="run_schema", node=RunConfig)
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
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def planner_options() -> list[str]:
    """Options of the ``planner`` group: every registered planner, and each variant config
    ``conf/planner/<name>.yaml`` (a registered planner with its own parameters and label)."""
    from ippbench.registry import registry

    return sorted({*registry.names(), *_group_options("planner")})


def precheck_overrides(args: list[str]) -> None:
    """Catch unknown group options with a "did you mean" hint before Hydra composes."""
    from ippbench.registry import registry

    for arg in args:
        m = re.fullmatch(r"(planner|mission|protocol|formulation|experiment)=(.+)", arg)
        if not m:
            continue
        group, value = m.groups()
        known = planner_options() if group == "planner" else _group_options(group)
        for choice in value.split(","):
            if choice and choice not in known:
                raise unknown_name_error(group, choice, known)
            if group == "planner" and choice in registry.names():
                registry.get(choice)  # surfaces "cannot be loaded" errors of plugins


def is_empty_dir(path: Path) -> bool:
    """True if ``path`` is an existing directory with nothing in it (a run dir Hydra has just
    created), so that a rejected config may remove it again with :func:`remove_empty_dirs`."""
    return path.is_dir() and not any(path.iterdir())


def remove_empty_dirs(leaf: Path, stop: Path) -> None:
    """Remove ``leaf`` and its ancestors while they are empty, never ``stop`` or above it."""
    leaf, stop = leaf.resolve(), stop.resolve()
    for d in [leaf, *leaf.parents]:
        if d == stop or (stop not in d.parents and d != leaf):
            break
        if not d.is_dir() or any(d.iterdir()):
            break
        d.rmdir()


def _run_task(cfg) -> None:
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from ippbench.runner import execute_run

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    created = is_empty_dir(run_dir)
    try:
        obj = OmegaConf.to_object(cfg)
        data = {k: v for k, v in OmegaConf.to_container(cfg, resolve=True).items()
                if k != "hydra"}
        execute_run(obj, run_dir, data, sys.argv[1:])
    except IppbenchError as exc:
        if created:  # leave no empty directories behind for a rejected config
            remove_empty_dirs(run_dir, Path(str(cfg.results_dir)))
        print(f"ippbench: error: {exc}", file=sys.stderr)
        sys.exit(2)


def run_app(args: list[str]) -> None:
    """``ippbench run``: compose the config with Hydra and execute the run."""
    import hydra

    if not (CONF_DIR / "config.yaml").is_file():
        raise IppbenchError(f"config directory {CONF_DIR} is missing; install ippbench from "
                            "its source tree with `pip install -e .`")
    precheck_overrides(args)
    register_configs()
    sys.argv = ["ippbench run", *args]
    hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")(_run_task)()


def list_planners() -> str:
    from ippbench.registry import registry

    lines = [f"{'name':<12} {'id':<14} {'features':<22} {'stochastic':<10} {'checkpoint':<10} "
             "source"]
    for name in registry.names():
        entry = registry.entry(name)
        try:
            cls = registry.get(name)
        except IppbenchError as exc:
            lines.append(f"{name:<12} (cannot load: {exc})")
            continue
        lines.append(f"{name:<12} {name + '-v' + str(cls.version):<14} "
                     f"{'/'.join(sorted(cls.feature_types)):<22} {cls.stochastic!s:<10} "
                     f"{cls.needs_checkpoint!s:<10} {entry.source}")
    return "\n".join(lines)


def write_tables_cli(args: list[str]) -> None:
    """``ippbench tables PATH... [--out DIR]``: Table I / III fragments and a comparison."""
    import argparse

    from ippbench.results import load_episodes
    from ippbench.tables import write_tables

    ap = argparse.ArgumentParser(prog="ippbench tables",
                                 description="render paper-style tables from results")
    ap.add_argument("paths", nargs="+", type=Path, help="results directories or files")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder (default: <first path>/tables)")
    ns = ap.parse_args(args)
    episodes = load_episodes(ns.paths)
    out = ns.out or (ns.paths[0] if ns.paths[0].is_dir() else ns.paths[0].parent) / "tables"
    for path in write_tables(episodes, out):
        print(path)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        if not argv or argv[0] in ("-h", "--help", "help"):
            print(USAGE)
            return
        cmd, rest = argv[0], argv[1:]
        if cmd == "--version":
            from ippbench import __version__

            print(f"ippbench {__version__}")
        elif cmd == "run":
            run_app(rest)
        elif cmd == "planners":
            print(list_planners())
        elif cmd == "train":
            from planners.ppo.cli import train_app

            train_app(rest)
        elif cmd == "tables":
            write_tables_cli(rest)
        elif cmd == "summarize":
            from ippbench.runner import summarize

            if not rest:
                raise IppbenchError("summarize needs at least one results directory or file")
            print(summarize([Path(p) for p in rest]))
        else:
            raise unknown_name_error("command", cmd,
                                     ["run", "train", "planners", "summarize", "tables"])
    except IppbenchError as exc:
        print(f"ippbench: error: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
