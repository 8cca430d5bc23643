"""How a run's cost grows with the map and the budget: seconds per mission and peak memory.

For every planner, map grid size ``G`` and mission budget, one fresh interpreter (so its peak
resident memory is that cell's alone) builds and flies ``--missions`` default continuous
missions (root seed 0, formulation ``ours``, one BLAS thread) and reports the mean wall time
per mission (building the mission, reset, every ``plan()`` and step) and its peak RSS. A
cell the mission size check refuses (``ippbench.missions.builders.check_mission_size``:
the dense ``n×n`` map and ground-truth factor at large ``G``) is shown as refused, with the
memory it would need, instead of being run.

The map: ``--map auto`` (the default) flies the exact dense ``kf`` map, the default for every
``G``, up to ``G = 48`` and above it the ``gp`` map on ``spectral`` terrain (the setting the
memory check names when it refuses a dense mission; ``docs/scaling.md`` gives its error
against ``kf``); ``--map kf`` or ``--map gp`` fly one map throughout (``gp`` then on its
default terrain). A cell that runs past ``--cell-timeout`` seconds is killed and shown as
such, so one slow cell cannot hold up the table.

Then, per planner, least-squares exponents of ``log time`` against ``log n`` (``n = G²``
cells, at the smallest budget) and against ``log budget`` (at the smallest ``G``):
``time ∝ n^a`` and ``time ∝ budget^b``; the same for the peak RSS above the interpreter's
baseline. A 1024² Cholesky timed before and after the table (the yardstick of
``benchmarks/README.md``) turns seconds into machine-independent units.

Usage: python benchmarks/bench_scaling.py [--quick] [--missions N] [--planners a,b]
       [--grid 16,32,64,128] [--budget 100,200,400] [--map auto|kf|gp] [--cell-timeout S]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from yardstick import cholesky_s

WORKER = r'''
import json, resource, sys, time
import numpy as np
from ippbench.config import MissionConfig, ProtocolConfig, TerrainConfig
from ippbench.errors import IppbenchError
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission, check_mission_size, memory_estimate_bytes
from ippbench.missions.builders import max_steps
from ippbench.registry import registry
from ippbench.threads import one_blas_thread

name, g, budget, n = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
map_kind, generator = sys.argv[5], (sys.argv[6] or None)
cfg = MissionConfig(grid_size=g, budget_s=budget, map=map_kind,
                    terrain=TerrainConfig(generator=generator))
try:
    check_mission_size(cfg)
except IppbenchError as e:
    need = memory_estimate_bytes(cfg, max_steps(cfg)[0])
    print(json.dumps({"refused": str(e), "need_gib": need / 2**30}))
    sys.exit(0)
base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
times, steps = [], 0
with one_blas_thread():
    for i in range(n):
        t0 = time.perf_counter()
        m = build_mission(cfg, ProtocolConfig(), 0, i)
        ctx = m.reset(seed=i)
        p = registry.make(name)
        p.reset(m.spec, make_formulation("ours", m.spec), np.random.default_rng(i))
        while not m.done:
            m.step(p.plan(ctx))
            ctx = m.context()
            steps += 1
        times.append(time.perf_counter() - t0)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"s_per_mission": float(np.mean(times)), "steps": steps / n,
                  "peak_mb": peak, "base_mb": base_rss}))
'''


def slope(x: list[float], y: list[float]) -> float | None:
    """Least-squares slope of ``log y`` on ``log x`` (``None`` with fewer than two points)."""
    ok = [(a, b) for a, b in zip(x, y, strict=True) if b is not None and b > 0]
    if len(ok) < 2:
        return None
    lx, ly = np.log([a for a, _ in ok]), np.log([b for _, b in ok])
    return float(np.polyfit(lx, ly, 1)[0])


def fmt(v: float | None, spec: str = ".2f") -> str:
    return "-" if v is None else format(v, spec)


def ints(text: str, what: str, ap: argparse.ArgumentParser) -> list[int]:
    try:
        out = [int(v) for v in text.split(",")]
    except ValueError:
        ap.error(f"--{what}: {text!r} is not a comma list of integers")
    if not out or min(out) < 2:
        ap.error(f"--{what}: {text!r}; every value must be an integer >= 2")
    return out


#: ``--map auto``: the largest G flown on the exact dense ``kf`` map (the scalable ``gp`` map
#: on ``spectral`` terrain above it; the issue's "the default for G <= 48 stays exact").
AUTO_KF_MAX_G = 48


def map_of(choice: str, g: int) -> tuple[str, str]:
    """``(mission.map, mission.terrain.generator)`` of a cell (``""``: the default terrain)."""
    if choice == "auto":
        return ("kf", "") if g <= AUTO_KF_MAX_G else ("gp", "spectral")
    return choice, ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="G in {16, 32}, budgets {100, 200}, one mission (smoke run)")
    ap.add_argument("--missions", type=int, default=3, help="missions per cell")
    ap.add_argument("--planners", default="coverage,greedy,mcts,cmaes,rl_ours")
    ap.add_argument("--grid", default="16,32,64,128", help="comma list of grid sizes G")
    ap.add_argument("--budget", default="100,200,400", help="comma list of budgets, s")
    ap.add_argument("--map", default="auto", choices=("auto", "kf", "gp"),
                    help=f"auto: kf up to G = {AUTO_KF_MAX_G}, gp on spectral terrain above")
    ap.add_argument("--cell-timeout", type=float, default=1800.0,
                    help="seconds after which a cell is killed and shown as timed out")
    args = ap.parse_args()
    if args.missions < 1:
        ap.error(f"--missions: {args.missions}; must be >= 1")
    if not args.cell_timeout > 0:
        ap.error(f"--cell-timeout: {args.cell_timeout}; must be > 0 seconds")
    grids = [16, 32] if args.quick else ints(args.grid, "grid", ap)
    budgets = [100, 200] if args.quick else ints(args.budget, "budget", ap)
    n = 1 if args.quick else args.missions
    planners = args.planners.split(",")
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    chol0 = cholesky_s()
    rows, fits = [], []
    with tempfile.TemporaryDirectory() as tmp:
        worker = Path(tmp) / "worker.py"
        worker.write_text(WORKER)
        for name in planners:
            res = {}
            for g in grids:
                for b in budgets:
                    kind, generator = map_of(args.map, g)
                    try:
                        out = subprocess.run([sys.executable, str(worker), name, str(g),
                                              str(b), str(n), kind, generator],
                                             capture_output=True, text=True, cwd=tmp, env=env,
                                             timeout=args.cell_timeout)
                    except subprocess.TimeoutExpired:
                        out = None
                    if out is None:
                        res[g, b] = {"timeout": args.cell_timeout}
                    elif out.returncode != 0:
                        tail = (out.stderr.strip().splitlines() or ["?"])[-1]
                        res[g, b] = {"error": tail}
                    else:
                        res[g, b] = json.loads(out.stdout.strip().splitlines()[-1])
                    res[g, b]["map"] = kind + (f"/{generator}" if generator else "")
                    rows.append((name, g, b, res[g, b]))
                    print(f"  {name} G={g} budget={b}: {res[g, b]}", file=sys.stderr)
            b0, g0 = budgets[0], grids[0]
            t_g = [res[g, b0].get("s_per_mission") for g in grids]
            m_g = [_extra_mb(res[g, b0]) for g in grids]
            t_b = [res[g0, b].get("s_per_mission") for b in budgets]
            fits.append((name, slope([g * g for g in grids], t_g),
                         slope([g * g for g in grids], m_g), slope(budgets, t_b)))
    chol1 = cholesky_s()
    chol = 0.5 * (chol0 + chol1)
    print(f"Yardstick: 1024² Cholesky {chol0 * 1e3:.0f} ms before, {chol1 * 1e3:.0f} ms after "
          f"(one BLAS thread); units = seconds / {chol * 1e3:.0f} ms. {n} mission(s) per cell, "
          "default continuous mission, formulation ours.\n")
    print("| planner | G | cells | map | budget s | s / mission | units / mission | steps | "
          "peak RSS MB |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, g, b, r in rows:
        if "refused" in r:
            cells = f"refused: needs {r['need_gib']:.1f} GiB | - | - | -"
        elif "timeout" in r:
            cells = f"timed out (> {r['timeout']:.0f} s) | - | - | -"
        elif "error" in r:
            cells = f"error: {r['error'][:60]} | - | - | -"
        else:
            cells = (f"{r['s_per_mission']:.2f} | {r['s_per_mission'] / chol:.0f} | "
                     f"{r['steps']:.0f} | {r['peak_mb']:.0f}")
        print(f"| {name} | {g} | {g * g} | {r['map']} | {b:g} | {cells} |")
    print(f"\nFitted exponents (over the maps of the table): time ∝ n^a and peak RSS above "
          f"the interpreter's ∝ n^c at "
          f"budget {budgets[0]:g} s; time ∝ budget^b at G = {grids[0]}")
    print("| planner | a (time vs cells) | c (memory vs cells) | b (time vs budget) |")
    print("|---|---|---|---|")
    for name, a, c, b in fits:
        print(f"| {name} | {fmt(a)} | {fmt(c)} | {fmt(b)} |")


def _extra_mb(r: dict) -> float | None:
    """Peak RSS above the interpreter's, MB; ``None`` below 1 MB (a map too small to show
    in the RSS, which would only fit noise)."""
    if "peak_mb" not in r or r["peak_mb"] - r["base_mb"] < 1.0:
        return None
    return r["peak_mb"] - r["base_mb"]


if __name__ == "__main__":
    main()
