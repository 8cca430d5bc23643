"""The training curve of a policy: held-out II against env steps, as a figure beside it.

``<planner>.png`` next to ``<planner>.pt`` plots the held-out evaluations recorded in the
policy's ``<planner>.yaml`` (``training.eval``: mean II over the held-out training-distribution
missions, overall and per feature type) and marks the evaluation ``keep_best`` selected.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


def plot_training_curve(run_yaml: Path, out: Path | None = None) -> Path:
    """Draw the held-out II of every evaluation in ``run_yaml`` against env steps.

    Args:
        run_yaml: A policy's training record (``<planner>.yaml``).
        out: Where to write the PNG; default ``run_yaml`` with suffix ``.png``.

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    doc: dict[str, Any] = yaml.safe_load(Path(run_yaml).read_text())
    training = doc.get("training") or {}
    evals = training.get("eval") or []
    out = Path(run_yaml).with_suffix(".png") if out is None else Path(out)
    fig, ax = plt.subplots(figsize=(5.0, 3.2), dpi=120)
    # env steps of the whole training: imitation rows, then PPO steps after them
    steps = [e.get("env_steps", e["num_timesteps"]) for e in evals]
    per_feature = [k for k in ("ii_continuous", "ii_discrete")
                   if any(e.get(k) is not None for e in evals)]
    for key, style, label in (("ii", "-o", "all held-out missions"),
                              ("ii_continuous", "--", "continuous"),
                              ("ii_discrete", ":", "discrete")):
        if key == "ii" or (len(per_feature) > 1 and key in per_feature):
            ys = [float("nan") if e.get(key) is None else float(e[key]) for e in evals]
            ax.plot(steps, ys, style, ms=3, label=label)
    imitation = [x for x, e in zip(steps, evals, strict=True) if e.get("stage") == "imitation"]
    if imitation:  # the env steps the imitation stage flew (its rows)
        ax.axvspan(0, max(imitation), color="0.92", label="imitation (DAgger)")
    chosen = training.get("selected")
    if chosen:
        at = chosen.get("env_steps", chosen["num_timesteps"])
        ax.axvline(at, color="grey", lw=0.8,
                   label=f"selected ({chosen.get('stage', 'ppo')}, {at:,} steps)")
    ax.xaxis.set_major_formatter(lambda x, _: f"{x / 1000:.0f}k")
    ax.set_xlabel("env steps")
    ax.set_ylabel("held-out II (mean)")
    ax.set_title(f"{doc.get('planner', '')}: training curve (seed {doc.get('seed', '?')})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out
