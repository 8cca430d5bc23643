"""What ``ippbench reproduce table1``, ``table2`` and ``table3`` cost here, predicted from a slice.

For every distinct job of the three experiments (``conf/experiment/table*.yaml``: each sweep's
override product; a job a later table shares with an earlier one, e.g. Table III's ``prev``
rows from Table I, is counted once, as the results folder resumes it), the script runs
``--missions`` missions of its first seed (missions 0, 1, …) the way a sweep's worker runs a
job (:func:`ippbench.runner.execute_run`: validation, the results store, every mission, the
summary; one BLAS thread) into a scratch folder, and splits the time into the job's fixed
cost and its cost per mission. The slice runs on ``--cores`` worker processes at once, as the
sweeps do: two jobs side by side share the memory bus and the last-level cache, and each ran
10-20 % slower than alone (measured against a full run on 2026-12-21, ``docs/scaling.md``).

The prediction then replays what ``ippbench reproduce`` does: the tables in order, each
table's sweeps one after another (``ippbench run -m``, a fresh process each, jobs on
``--cores`` joblib workers in Hydra's order: the first override varies slowest, seeds
fastest), every job ``fixed + n_missions x per mission``, a job already done by an earlier
table ``fixed`` only; each sweep pays the start-up of its process and workers, measured here
by one small real sweep; each table ends with its rendering (:data:`RENDER_S`, measured on
the full results, since a slice cannot show it). Printed: per job its slice and predicted
seconds, per table the CPU time and the predicted wall time, and the total.

The slice's sampling error: ``n`` missions of 100 estimate a job's mean cost per mission;
mission costs vary by about 10-20 % (terrain, budget ends), so a table's total over dozens of
jobs is far tighter than any one job.

Usage: python benchmarks/bench_protocol.py [--missions N] [--cores N] [--tables t1,t2]
       [--quick]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import ippbench.runner
from ippbench.commands import register_configs
from ippbench.identity import NON_IDENTITY_KEYS
from ippbench.reproduce import fetch_rasters, load_experiment, sweep_jobs
from ippbench.resources import conf_dir
from ippbench.runner import execute_run, run_hash
from ippbench.sweep import compose_job

#: Seconds ``reproduce`` spends after a table's last job: loading its episodes and writing
#: the table, paired intervals, figures and report. A slice cannot show it (it grows with the
#: full table's episodes), so it is this measurement: ``reproduce tableN --render-only`` on
#: the full results of f5a6a13's run, 2026-12-21 06:30 UTC with the code of e869bc2 (the
#: figures drawn beside the report), the machine otherwise quiet; at f5a6a13 itself they
#: took 108, 91 and 73 s.
RENDER_S = {"table1": 97.0, "table2": 76.0, "table3": 71.0}


@dataclass(eq=False)  # identity: one object per distinct job
class Job:
    """One job of a sweep: its overrides (seed apart) and its measured slice."""

    overrides: dict[str, str]
    key: str  # run hash of the composed config (seed apart): the same job, resumed
    n_missions: int  # per seed in the full protocol (of the first table that runs it)
    fixed_s: float = 0.0  # validation, store, summary: once per job
    per_mission_s: float = 0.0
    median_plan_ms: float = float("nan")

    def label(self) -> str:
        return " ".join(f"{k}={v}" for k, v in self.overrides.items())


def job_key(overrides: dict[str, str]) -> str:
    """The run hash of a job (as its run folder's), seed 0: equal for the same job."""
    _, data = compose_job([*(f"{k}={v}" for k, v in overrides.items()), "seed=0"], conf_dir())
    return run_hash({k: v for k, v in data.items() if k not in NON_IDENTITY_KEYS})


@contextlib.contextmanager
def timed_missions(out: list[float]):
    """Records the seconds ``execute_run`` spends in ``run_missions`` (the missions alone)."""
    real = ippbench.runner.run_missions

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return real(*args, **kwargs)
        finally:
            out.append(time.perf_counter() - t0)

    ippbench.runner.run_missions = timed
    try:
        yield
    finally:
        ippbench.runner.run_missions = real


def forget_mission_priors() -> None:
    """Empty the per-process caches of a lengthscale's prior: the terrain generator's
    Cholesky factor and its kept fields, and the Kalman map's prior covariance.

    A Varying protocol draws every mission's ``l_GP``, so in a full job (100 missions, more
    than the caches hold) every mission pays for its own. A slice of the first missions of a
    seed flies the same missions in every job, so without this the caches would hand a
    worker's later slices their factors from an earlier job's (the first prediction of
    2026-12-21 10:15 UTC under-predicted the cheap Varying continuous jobs 1.4-1.7x). A
    Static protocol's one lengthscale stays cached, as in a sweep's worker after its first
    mission. The terrains a job shares through its results folder (``.terrains``) stay
    there: a table's later jobs read them, and so do the later slices.
    """
    from ippbench.maps.gaussian import _shared_prior
    from ippbench.missions.terrains import _KEPT, _matern32_factor

    _matern32_factor.cache_clear()
    _KEPT.clear()
    _shared_prior.cache_clear()


def measure(overrides: dict[str, str], key: str, seed: int, n: int, scratch: str
            ) -> tuple[float, float, float]:
    """Run ``n`` missions of a job at ``seed`` as a sweep worker would.

    Returns:
        Its fixed seconds (validation, store, summary), seconds per mission, and median
        ``plan()`` milliseconds.
    """
    import pandas as pd

    # the slices share one results folder, as a table's jobs do: the first slice of a
    # seed's Varying continuous missions makes their terrains, the later ones read them
    # (ippbench.missions.terrains.shared_fields), as the later jobs of a sweep do
    cfg, data = compose_job([*(f"{k}={v}" for k, v in overrides.items()), f"seed={seed}",
                             f"n_missions={n}", "progress=false", f"results_dir={scratch}"],
                            conf_dir())
    if cfg.protocol.l_gp is None:
        forget_mission_priors()
    spent: list[float] = []
    t0 = time.perf_counter()
    with timed_missions(spent), contextlib.redirect_stdout(io.StringIO()):
        execute_run(cfg, Path(scratch) / key, data, [])
    total = time.perf_counter() - t0
    episodes = pd.read_parquet(Path(scratch) / key / "episodes.parquet")
    return total - spent[0], spent[0] / n, float(episodes["replan_time_median_s"].median() * 1e3)


def warm_worker(jobs: list[tuple[dict[str, str], str]], seed: int, scratch: str) -> None:
    """A slice worker's start: one untimed mission of the first job per mission and planner,
    so the slice sees a warm process (imports, cached terrain factors, loaded policies), as
    a sweep's worker is after its first job."""
    register_configs()
    seen = set()
    for overrides, key in jobs:
        k = (overrides.get("mission"), overrides.get("planner"))
        if k not in seen:
            seen.add(k)
            measure(overrides, f"warm-{os.getpid()}-{key}", seed, 1, scratch)


def sweep_start_s(cores: int, scratch: Path) -> float:
    """Start-up of one ``ippbench run -m`` sweep on ``cores`` joblib workers: the wall time
    of a real sweep of ``cores`` one-mission coverage jobs, less those jobs' own time."""
    cmd = [sys.executable, "-m", "ippbench.cli", "run", "-m", "planner=coverage",
           f"seed={','.join(str(s) for s in range(100, 100 + cores))}", "n_missions=1",
           f"results_dir={scratch / 'start'}", "progress=false", "hydra/launcher=joblib",
           f"hydra.launcher.n_jobs={cores}"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    fixed, per_mission, _ = measure({"planner": "coverage"}, "start-probe", 100, 1, str(scratch))
    return max(wall - (fixed + per_mission), 0.0)


def makespan(durations: list[float], cores: int) -> float:
    """Wall time of ``durations`` run in order on ``cores`` workers, each job going to the
    worker that frees first (joblib's dispatch with batches of one)."""
    free = [0.0] * cores
    for d in durations:
        i = int(np.argmin(free))
        free[i] += d
    return max(free, default=0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=3, help="missions per job in the slice")
    ap.add_argument("--cores", type=int, default=os.cpu_count() or 1,
                    help="joblib workers of each sweep (reproduce uses every core)")
    ap.add_argument("--tables", default="table1,table2,table3",
                    help="experiments in the order they are reproduced")
    ap.add_argument("--quick", action="store_true", help="one mission per job (smoke run)")
    args = ap.parse_args()
    n = 1 if args.quick else args.missions
    if n < 1 or args.cores < 1:
        ap.error("--missions and --cores must be >= 1")
    register_configs()
    experiments = [load_experiment(t.strip()) for t in args.tables.split(",")]

    distinct: dict[str, Job] = {}
    plan = []  # (experiment, [[(job, seed) of each sweep]])
    for exp in experiments:
        fetch_rasters(exp)
        sweeps = []
        for run in exp.runs:
            entries = []
            for overrides in sweep_jobs(run):
                key = job_key(overrides)
                job = distinct.setdefault(key, Job(overrides, key, exp.full.n_missions))
                entries += [(job, seed) for seed in exp.full.seeds]
            sweeps.append(entries)
        plan.append((exp, sweeps))

    with tempfile.TemporaryDirectory(prefix="bench-protocol-") as tmp:
        scratch = Path(tmp)
        first_seed = experiments[0].full.seeds[0]
        t_bench = time.perf_counter()
        start_s = sweep_start_s(args.cores, scratch)
        jobs = [(job.overrides, job.key) for job in distinct.values()]
        print(f"Slice: {n} mission(s) of seed {first_seed} per distinct job, one BLAS thread, "
              f"on {args.cores} worker(s) at once as the sweeps run (so the jobs share the "
              f"memory bus as they do there); sweep start-up {start_s:.1f} s (measured).\n")
        print("| job | fixed s | s / mission | median plan() ms | predicted s / job |")
        print("|---|---|---|---|---|")
        # spawn: fresh interpreters, as loky's workers are (no torch state forked)
        with ProcessPoolExecutor(args.cores, mp_context=multiprocessing.get_context("spawn"),
                                 initializer=warm_worker,
                                 initargs=(jobs, first_seed, str(scratch))) as pool:
            futures = {job.key: pool.submit(measure, job.overrides, job.key, first_seed, n,
                                            str(scratch)) for job in distinct.values()}
            for job in distinct.values():  # in the order the tables first run them
                job.fixed_s, job.per_mission_s, job.median_plan_ms = futures[job.key].result()
                print(f"| {job.label()} | {job.fixed_s:.2f} | {job.per_mission_s:.3f} | "
                      f"{job.median_plan_ms:.1f} | "
                      f"{job.fixed_s + job.n_missions * job.per_mission_s:.0f} |", flush=True)
        bench_s = time.perf_counter() - t_bench

    print(f"\nPrediction for {args.cores} core(s), tables in the order given "
          f"(slice measured in {bench_s / 60:.1f} min):\n")
    print("| table | sweeps | jobs (new) | CPU min | predicted wall min (render included) |")
    print("|---|---|---|---|---|")
    done: set[tuple[str, int]] = set()
    total_wall = total_cpu = 0.0
    by_planner: dict[str, float] = {}  # mission seconds of the jobs run (not resumed)
    for exp, sweeps in plan:
        n_missions = exp.full.n_missions
        wall = cpu = 0.0
        n_jobs = n_new = 0
        for entries in sweeps:
            durations = []
            for job, seed in entries:
                new = (job.key, seed) not in done
                done.add((job.key, seed))
                missions_s = n_missions * job.per_mission_s if new else 0.0
                durations.append(job.fixed_s + missions_s)
                p = job.overrides.get("planner", "greedy")
                by_planner[p] = by_planner.get(p, 0.0) + missions_s
                n_jobs, n_new = n_jobs + 1, n_new + new
            cpu += sum(durations)
            wall += start_s + makespan(durations, args.cores)
        wall += RENDER_S.get(exp.name, 0.0)
        total_wall, total_cpu = total_wall + wall, total_cpu + cpu
        print(f"| {exp.name} | {len(sweeps)} | {n_jobs} ({n_new}) | {cpu / 60:.1f} | "
              f"{wall / 60:.1f} |")
    print(f"| **all** | | | **{total_cpu / 60:.1f}** | **{total_wall / 60:.1f}** |")
    work = sum(by_planner.values())
    print("\nshare of mission CPU time: " + ", ".join(
        f"{k} {v / work:.0%}" for k, v in sorted(by_planner.items(), key=lambda kv: -kv[1])))


if __name__ == "__main__":
    main()
