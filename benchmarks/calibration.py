"""Calibration report: does the experiment measure what it claims, on the default missions?

Checks, on missions of a calibration root seed (never the evaluation seeds 0-5):

1. **The map learns the field** (continuous): prior vs final RMSE and MLL on the true ROI,
   the share of missions whose final map beats the prior mean, and the RMS of the
   standardised errors ``(F − μ_T)/σ_T`` over all ROI cells at the end (≈ 1 when the map
   prior describes the fields; > 1 means an over-confident map).
2. **Every planner gets the sensing the sensor gives**: measurements (point samples or
   camera images) and steps per mission, per planner.
3. **The metric can reach its best value** (discrete): prior vs final mIoU / F1.
4. **How sensitive the coverage baseline is**: its II against lane spacing.
5. **Paired differences** behind the paper's claims (greedy − coverage, MCTS − greedy,
   ours − prev), II ×100 with a 95 % bootstrap interval, on the same missions.
6. **The ablations that keep an option** (docs/options.md): the named variant configs
   ``conf/planner/greedy_raw.yaml`` and ``mcts_reference.yaml`` against the defaults.

Usage (repository root, venv active)::

    python benchmarks/calibration.py                 # 50 paired missions per cell (~25 min)
    python benchmarks/calibration.py --quick         # 6 missions per cell, a smoke run
    python benchmarks/calibration.py --out docs/calibration_report.md
    python benchmarks/calibration.py --quick --no-mcts --set v_max=2 a_max=2   # an alternative

Nothing here chooses a default: the report checks the documented ones
(``docs/calibration.md`` says where each comes from).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from ippbench import metrics
from ippbench.aggregate import bootstrap_mean_ci
from ippbench.episode import run_episode
from ippbench.formulations import make_formulation
from ippbench.missions.builders import build_mission
from ippbench.missions.sampler import load_mission_config, load_protocol_config
from ippbench.registry import registry
from ippbench.resources import conf_dir
from ippbench.seeding import mission_seed
from ippbench.threads import one_blas_thread

#: The calibration root seed: disjoint from the seeds the reference tables use (0-5).
CALIBRATION_SEED = 1000


@dataclasses.dataclass(frozen=True)
class Variant:
    """A planner under a formulation, as one column of the report."""

    label: str
    planner: str
    formulation: str = "ours"
    params: tuple[tuple[str, object], ...] = ()
    formulation_params: tuple[tuple[str, object], ...] = ()


GREEDY = Variant("greedy", "greedy")
GREEDY_H0 = Variant("greedy (ours-H0)", "greedy", formulation_params=(("normalise", "prior"),))
GREEDY_PREV = Variant("greedy (prev)", "greedy", "prev")
COVERAGE = Variant("coverage", "coverage")
COVERAGE_FIT = Variant("coverage (fit_budget)", "coverage", params=(("fit_budget", True),))
MCTS = Variant("mcts", "mcts")


def config_variant(label: str, config: str) -> Variant:
    """The variant of the planner config ``conf/planner/<config>.yaml`` (its ``params``)."""
    import yaml

    doc = yaml.safe_load((conf_dir() / "planner" / f"{config}.yaml").read_text())
    planner = next(d for d in doc["defaults"] if d != "_self_")
    return Variant(label, planner, params=tuple(sorted(doc.get("params", {}).items())))


GREEDY_RAW = config_variant("greedy (greedy_raw)", "greedy_raw")
MCTS_REFERENCE = config_variant("mcts (mcts_reference)", "mcts_reference")
MAP_VARIANTS = (GREEDY, GREEDY_H0, GREEDY_PREV, GREEDY_RAW, COVERAGE, COVERAGE_FIT)
LANES = (1, 2, 3, 4)
#: (label, A, B) of the paired differences A − B.
PAIRS = (("greedy − coverage", GREEDY, COVERAGE),
         ("mcts − greedy", MCTS, GREEDY),
         ("greedy: ours − prev", GREEDY, GREEDY_PREV),
         ("greedy: ours-H0 − prev", GREEDY_H0, GREEDY_PREV),
         ("greedy − greedy_raw", GREEDY, GREEDY_RAW),
         ("mcts − mcts_reference", MCTS, MCTS_REFERENCE))
CELLS = (("continuous", "static"), ("continuous", "varying"), ("discrete", "static"),
         ("discrete", "varying"))


def mission_config(name: str, overrides: tuple[str, ...] = ()):
    """``conf/mission/<name>.yaml`` with ``key=value`` overrides of its fields applied."""
    cfg = load_mission_config(name)
    if not overrides:
        return cfg
    from omegaconf import OmegaConf

    merged = OmegaConf.merge(OmegaConf.structured(cfg), OmegaConf.from_dotlist(list(overrides)))
    return OmegaConf.to_object(merged)


def run_one(variant: Variant, mission_name: str, protocol_name: str, seed: int,
            index: int, overrides: tuple[str, ...] = ()) -> dict:
    """One episode; the summary plus the standardised-error sums of the final map."""
    cfg = mission_config(mission_name, overrides)
    proto = load_protocol_config(protocol_name)
    with one_blas_thread():
        mission = build_mission(cfg, proto, seed, index)
        spec = mission.spec
        planner = registry.make(variant.planner, **dict(variant.params))
        form = make_formulation(variant.formulation, spec, **dict(variant.formulation_params))
        key = (seed, proto.name, spec.feature, index)
        res = run_episode(mission, planner, form, mission_seed(*key, "sensor"),
                          mission_seed(*key, "planner"))
    out = {"label": variant.label, "mission": mission_name, "protocol": protocol_name,
           "index": index, **res.summary}
    if spec.feature == "continuous":
        truth, mean, var = mission.truth, mission.belief.mean, mission.belief.variance
        roi = metrics.roi_continuous(truth, spec.f_th) & mission.valid
        z = (truth[roi] - mean[roi]) / np.sqrt(var[roi])
        out["z2_sum"], out["z_n"] = float(np.sum(z**2)), int(roi.sum())
        # the whole (valid) field too: the ROI is selected by the truth, which biases it
        v = mission.valid
        out["field_rmse"] = float(np.sqrt(np.mean((mean[v] - truth[v]) ** 2)))
        out["field_prior_rmse"] = float(np.sqrt(np.mean((spec.prior_mean - truth[v]) ** 2)))
        zf = (truth[v] - mean[v]) / np.sqrt(var[v])
        out["field_z2_sum"], out["field_z_n"] = float(np.sum(zf**2)), int(v.sum())
    else:
        # the ROI-only scores the harness reported before mIoU / F1 counted false positives
        # outside the ROI (kept here to show the difference on the same flights)
        truth, pred = mission.truth, np.argmax(mission.belief.probs, axis=1)
        roi = metrics.roi_discrete(truth, np.array(spec.interesting_classes)) & mission.valid
        labels = np.unique(truth[roi]).astype(np.int64)
        out["miou_roi_only"] = metrics.miou(pred, truth, roi, spec.n_classes, labels)
        out["f1_roi_only"] = metrics.f1(pred, truth, roi, spec.n_classes, labels)
    return out


#: How to read the map tables (printed once, above them).
MAP_NOTE = (
    "Reading the map tables: *beats prior* is the share of missions whose final map has a "
    "lower RMSE than the prior mean, on the true ROI and (*field*) over every valid cell; "
    "*z RMS* is the RMS of the standardised errors (F − μ)/σ of the final map, on the ROI "
    "and over the field (≈ 1: the map's confidence is right; > 1: over-confident). The ROI "
    "is chosen by the truth (values ≥ f_th), so its cells sit in the upper tail of the "
    "prior: where the ROI's values lie near the prior mean the prior is already close there "
    "and a map that has not flown over them cannot beat it, while over the whole field the "
    "sampled cells pull the RMSE well below the prior's. Continuous tables count point "
    "samples, discrete tables camera images, per metre flown (one per sensor spacing of "
    "path, whatever the direction of the moves).\n")


def run_all(tasks: list[tuple], jobs: int) -> list[dict]:
    return Parallel(n_jobs=jobs)(delayed(run_one)(*t) for t in tasks)


def _by(rows: list[dict], **match) -> list[dict]:
    return [r for r in rows if all(r[k] == v for k, v in match.items())]


def _mean(rows: list[dict], key: str) -> float:
    return float(np.nanmean([r[key] for r in rows])) if rows else float("nan")


def map_table(rows: list[dict], mission: str, protocol: str) -> str:
    """Continuous: does the map learn the field, and what does each planner measure."""
    head = ("| planner | RMSE prior | RMSE final | final/prior | beats prior | MLL prior | "
            "MLL final | z RMS | field final/prior | field beats prior | field z RMS | "
            "samples | samples/m | steps | II ×100 | empty ROI |")
    lines = [head, "|" + "---|" * 16]
    for v in MAP_VARIANTS:
        every = _by(rows, label=v.label, mission=mission, protocol=protocol)
        r = [x for x in every if x["roi_cells"] > 0]  # an empty ROI scores nothing
        if not r:
            continue
        prior, final = np.array([x["prior_rmse"] for x in r]), np.array([x["rmse"] for x in r])
        fp = np.array([x["field_prior_rmse"] for x in every])
        ff = np.array([x["field_rmse"] for x in every])
        z = np.sqrt(sum(x["z2_sum"] for x in r) / sum(x["z_n"] for x in r))
        zf = np.sqrt(sum(x["field_z2_sum"] for x in every) / sum(x["field_z_n"] for x in every))
        lines.append(f"| {v.label} | {prior.mean():.3f} | {final.mean():.3f} | "
                     f"{final.mean() / prior.mean():.2f} | {np.mean(final < prior):.0%} | "
                     f"{_mean(r, 'prior_mll'):.3f} | {_mean(r, 'mll'):.3f} | {z:.2f} | "
                     f"{ff.mean() / fp.mean():.2f} | {np.mean(ff < fp):.0%} | {zf:.2f} | "
                     f"{_mean(every, 'n_measurements'):.1f} | {_per_metre(every)} | "
                     f"{_mean(every, 'n_steps'):.1f} | "
                     f"{100 * _mean(r, 'ii'):.2f} | {len(every) - len(r)} |")
    return "\n".join(lines)


def _per_metre(rows: list[dict]) -> str:
    """Measurements per metre flown, pooled over ``rows``."""
    flown = sum(x["flown_m"] for x in rows)
    return f"{sum(x['n_measurements'] for x in rows) / flown:.3f}" if flown else "-"


def class_table(rows: list[dict], mission: str, protocol: str) -> str:
    """Discrete: what each planner images and how far mIoU / F1 move from the prior.

    mIoU / F1 count every valid cell (false positives outside the ROI cost); the ROI-only
    columns are the scores of the same final maps on the true ROI alone, for comparison.
    """
    lines = ["| planner | images | images/m | steps | mIoU prior | mIoU final | "
             "mIoU final (ROI only) | F1 prior | F1 final | F1 final (ROI only) | II ×100 |",
             "|" + "---|" * 11]  # discrete synthetic fields hold every class
    for v in MAP_VARIANTS:
        r = _by(rows, label=v.label, mission=mission, protocol=protocol)
        if not r:
            continue
        lines.append(f"| {v.label} | {_mean(r, 'n_measurements'):.1f} | {_per_metre(r)} | "
                     f"{_mean(r, 'n_steps'):.1f} | {100 * _mean(r, 'prior_miou'):.1f} | "
                     f"{100 * _mean(r, 'miou'):.1f} | {100 * _mean(r, 'miou_roi_only'):.1f} | "
                     f"{100 * _mean(r, 'prior_f1'):.1f} | {100 * _mean(r, 'f1'):.1f} | "
                     f"{100 * _mean(r, 'f1_roi_only'):.1f} | {100 * _mean(r, 'ii'):.2f} |")
    return "\n".join(lines)


def lane_table(rows: list[dict]) -> str:
    labels = ["coverage", *(f"lanes {s}" for s in LANES), "coverage (fit_budget)"]
    lines = ["| mission | " + " | ".join(labels) + " |", "|" + "---|" * (len(labels) + 1)]
    for mission in ("continuous", "discrete"):
        cells = []
        for lab in labels:
            r = _by(rows, label=lab, mission=mission, protocol="static")
            cells.append(f"{100 * _mean(r, 'ii'):.2f} ({_mean(r, 'n_measurements'):.0f})"
                         if r else "-")
        lines.append(f"| {mission} static | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def paired_table(rows: list[dict]) -> str:
    lines = ["| A − B | cell | A | B | A − B [95 % CI] | n |", "|" + "---|" * 6]
    for label, a, b in PAIRS:
        for mission, protocol in CELLS:
            ra = {x["index"]: x["ii"] for x in _by(rows, label=a.label, mission=mission,
                                                      protocol=protocol)}
            rb = {x["index"]: x["ii"] for x in _by(rows, label=b.label, mission=mission,
                                                      protocol=protocol)}
            common = sorted(i for i in set(ra) & set(rb)
                            if np.isfinite(ra[i]) and np.isfinite(rb[i]))  # empty ROIs out
            if not common:
                continue
            d = 100 * np.array([ra[i] - rb[i] for i in common])
            lo, hi = bootstrap_mean_ci(d)
            lines.append(f"| {label} | {mission} {protocol} | "
                         f"{100 * np.mean([ra[i] for i in common]):.2f} | "
                         f"{100 * np.mean([rb[i] for i in common]):.2f} | "
                         f"{d.mean():+.2f} [{lo:+.2f}, {hi:+.2f}] | {len(common)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--missions", type=int, default=50, help="paired missions per cell")
    ap.add_argument("--seed", type=int, default=CALIBRATION_SEED)
    ap.add_argument("--jobs", type=int, default=-1, help="joblib processes (-1: all cores)")
    ap.add_argument("--quick", action="store_true", help="6 missions per cell")
    ap.add_argument("--no-mcts", action="store_true", help="skip the (slowest) MCTS rows")
    ap.add_argument("--out", type=Path, help="also write the report (markdown) here")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="override mission fields of both mission types, e.g. v_max=2 "
                         "sensor.noise_std=0.1 (to measure an alternative to a default)")
    args = ap.parse_args(argv)
    overrides = tuple(args.set)
    n = 6 if args.quick else args.missions
    idx = range(n)
    lane_variants = [Variant(f"lanes {s}", "coverage", params=(("lane_spacing_steps", s),))
                     for s in LANES]
    tasks = [(v, m, p, args.seed, i, overrides) for m, p in CELLS for v in MAP_VARIANTS
             for i in idx]
    tasks += [(v, m, "static", args.seed, i, overrides) for m in ("continuous", "discrete")
              for v in lane_variants for i in idx]
    if not args.no_mcts:
        tasks += [(v, m, p, args.seed, i, overrides) for v in (MCTS, MCTS_REFERENCE)
                  for m, p in CELLS for i in idx]
    t0 = time.perf_counter()
    rows = run_all(tasks, args.jobs)
    wall = time.perf_counter() - t0
    parts = [f"# Calibration report\n\nRoot seed {args.seed}, {n} paired missions per cell, "
             f"default missions (`conf/mission/continuous.yaml`, `discrete.yaml`)"
             f"{' with ' + ', '.join(overrides) if overrides else ''}; "
             f"{len(tasks)} episodes in {wall:.0f} s. Command: `python benchmarks/"
             f"calibration.py {' '.join(argv if argv is not None else sys.argv[1:])}`.\n"]
    parts.append(MAP_NOTE)
    for mission, protocol in CELLS:
        table = map_table if mission == "continuous" else class_table
        parts.append(f"## {mission} {protocol}\n\n{table(rows, mission, protocol)}\n")
    parts.append("## Coverage: II ×100 (measurements) against lane spacing (lattice steps)\n\n"
                 f"{lane_table(rows)}\n")
    parts.append(f"## Paired differences of II ×100\n\n{paired_table(rows)}\n")
    report = "\n".join(parts)
    print(report)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(report)
    return report


if __name__ == "__main__":
    main()
