"""The files of a training run: the run record beside the policy, ``eval.csv``,
``resume.zip``, the best policy so far, and the resume check.

A training folder (``out_dir``) holds ``train_config.yaml`` (its settings, written when it
starts), ``eval.csv`` (one row per held-out evaluation), ``resume.zip`` (SB3's save of
policy, optimiser and step count) and ``best/<planner>.pt`` (keep-best); beside the exported
policy lies ``<planner>.yaml`` (settings, seed, evaluations, wall time, steps/s) and its
training-curve figure ``<planner>.png``. Every file is replaced atomically.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path
from typing import Any

from ippbench.errors import IppbenchError


def copy_checkpoint(src: Path, dst: Path) -> None:
    """Copy a checkpoint and its ``.sha256`` sidecar (each file atomically, sidecar last)."""
    from ippbench.planners.ppo.checkpoint import sidecar

    dst.parent.mkdir(parents=True, exist_ok=True)
    for a, b in ((src, dst), (sidecar(src), sidecar(dst))):
        tmp = b.with_name(b.name + ".tmp")
        shutil.copyfile(a, tmp)
        tmp.replace(b)


def write_eval_row(path: Path, row: dict[str, Any]) -> None:
    new = not path.is_file()
    fields = ["stage", "iteration", "num_timesteps", "env_steps", "wall_time_s", "ii",
              "ii_continuous", "ii_discrete", "n_unscored", "train_agreement",
              "flown_agreement"]
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerow(row)


def write_run_yaml(ckpt: Path, config: dict[str, Any], training: dict[str, Any]) -> Path:
    """``<planner>.yaml`` beside the checkpoint: the resolved training ``config`` (a
    ``TrainConfig`` as a dict), its seed and the ``training`` record."""
    from omegaconf import OmegaConf

    from ippbench.provenance import code_version

    n = max(int(training.get("num_timesteps", 0)), 1)
    wall = float(training.get("wall_time_s", 0.0))
    doc = {"planner": config["planner"], "seed": int(config["seed"]), "checkpoint": ckpt.name,
           "train_config": config,
           "training": {**training, "steps_per_s": round(n / wall, 1) if wall else None},
           "code_version": code_version()}
    path = ckpt.with_suffix(".yaml")
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(OmegaConf.to_yaml(OmegaConf.create(json.loads(json.dumps(doc)))))
    tmp.replace(path)
    if training.get("eval"):
        from ippbench.planners.ppo.curves import plot_training_curve

        plot_training_curve(path)  # <planner>.png: held-out II against env steps
    return path


#: Settings a resumed training may change: how long it runs, how it reports, where its
#: folder is. Any other change would train the rest of the run with other settings than
#: its record shows, so :func:`check_resume` refuses it.
RESUMABLE_KEYS = ("total_timesteps", "resume", "progress", "torch_threads", "out_dir")
#: The training's settings, written into ``out_dir`` when it starts.
RECORD_NAME = "train_config.yaml"


def check_resume(config: dict[str, Any], out_dir: Path, ckpt: Path) -> None:
    """Refuse to mix two trainings in one ``out_dir`` (``config``: the new training's
    ``TrainConfig`` as a dict).

    ``resume=true`` continues only with the settings recorded when the training started
    (``out_dir/train_config.yaml``; for runs older than that record, the config in the
    exported ``<planner>.yaml``), except :data:`RESUMABLE_KEYS`. A fresh training
    (``resume=false``) refuses an ``out_dir`` that holds another training's ``resume.zip``.

    Raises:
        IppbenchError: Naming the changed settings, or the folder in use, and what to do.
    """
    from omegaconf import OmegaConf

    resume_file = out_dir / "resume.zip"
    if not resume_file.is_file():
        return
    if not config["resume"]:
        raise IppbenchError(
            f"out_dir {str(out_dir)!r} holds another training (resume.zip): continue it with "
            "resume=true, or choose another out_dir (or hydra.run.dir), or remove the folder "
            "to start again")
    record = out_dir / RECORD_NAME
    try:
        if record.is_file():
            old = OmegaConf.to_container(OmegaConf.load(record))
        else:
            doc = OmegaConf.to_container(OmegaConf.load(ckpt.with_suffix(".yaml")))
            old = doc["train_config"]
    except Exception as exc:  # a missing or damaged record: nothing to check against
        raise IppbenchError(
            f"cannot resume the training in {str(out_dir)!r}: neither {RECORD_NAME} nor "
            f"{ckpt.with_suffix('.yaml').name} records its settings ({type(exc).__name__}); "
            "start it again in another out_dir") from None
    new = config
    changed = [f"{k}: {old.get(k)!r} -> {new[k]!r}" for k in new
               if k not in RESUMABLE_KEYS and old.get(k, new[k]) != new[k]]
    if changed:
        raise IppbenchError(
            f"cannot resume the training in {str(out_dir)!r} with changed settings "
            f"({'; '.join(changed)}): the rest of the run would train with other settings "
            "than its record shows; resume with the recorded values, or train afresh in "
            "another out_dir")


def save_resume_file(model, path: Path) -> None:
    """Save the SB3 model (policy, optimiser, step count) atomically: a run killed while
    saving keeps its previous ``resume.zip``."""
    import io

    from ippbench.atomic import atomic_write_bytes

    buf = io.BytesIO()
    model.save(buf)
    atomic_write_bytes(path, buf.getvalue())


def best_so_far(best: Path) -> dict[str, Any] | None:
    """The evaluation row of the policy saved in ``best`` (None if there is none): the last
    row of the training record it was exported with."""
    if not best.is_file():
        return None
    from ippbench.planners.ppo.checkpoint import load_checkpoint

    evals = (load_checkpoint(best).get("training") or {}).get("eval") or []
    return evals[-1] if evals and math.isfinite(evals[-1].get("ii", float("nan"))) else None


def select_best(ckpt: Path, out_dir: Path, config: dict[str, Any], record) -> None:
    """Replace the exported policy by the evaluation-best one and record which it is
    (``training.num_timesteps`` stays the length of the run, ``selected`` names the policy);
    ``record`` is the run's :class:`~ippbench.planners.ppo.callbacks.TrainingRecord`."""
    best, chosen, evals = out_dir / "best" / ckpt.name, record.best, record.evals
    if chosen is None or not best.is_file() or not evals:
        return
    copy_checkpoint(best, ckpt)
    last = evals[-1]
    write_run_yaml(ckpt, config, {"num_timesteps": last["num_timesteps"],
                               "wall_time_s": last["wall_time_s"], "eval": evals,
                               "selected": {**{k: chosen[k] for k in
                                               ("stage", "iteration", "env_steps")
                                               if k in chosen},
                                            "num_timesteps": chosen["num_timesteps"],
                                            "ii": chosen["ii"],
                                            "rule": "highest held-out eval II"}})


def read_run_record(ckpt: Path) -> dict[str, Any]:
    """The ``training`` record of ``<planner>.yaml`` beside ``ckpt`` (empty if none)."""
    path = ckpt.with_suffix(".yaml")
    if not path.is_file():
        return {}
    from omegaconf import OmegaConf

    doc = OmegaConf.to_container(OmegaConf.load(path))
    return dict(doc.get("training", {}) or {})
