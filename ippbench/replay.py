"""Re-fly a recorded mission: the final map of one mission of a run directory.

A run directory stores each mission's path (``row``, ``col`` and ``action`` of every step in
``steps.parquet``), not its maps. The maps follow from the path: a mission is deterministic
given its config, root seed and index (terrain, start and sensor noise come from its own seed
streams, :mod:`ippbench.seeding`, never from the planner), so :func:`replay_mission` rebuilds
the mission from the run's ``config.yaml`` and flies the recorded actions through it, with no
planner. It checks every step against the record (start, position, budget used) and the
final Unc. against the recorded one, and refuses a replay that departs from the record, e.g.
a run made by another code version.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from ippbench.config import MissionConfig, ProtocolConfig
from ippbench.episode import MetricRecorder
from ippbench.errors import IppbenchError
from ippbench.mission import Mission
from ippbench.missions.builders import build_mission
from ippbench.seeding import mission_seed
from ippbench.threads import one_blas_thread

#: Largest difference between the replayed and the recorded budget used (seconds) and Unc.
#: (a ratio in [0, 1]) accepted as the same flight: round-off only.
BUDGET_TOL_S = 1e-6
UNC_TOL = 1e-6


@dataclass(frozen=True)
class Replay:
    """One recorded mission flown again.

    Attributes:
        mission: The mission after the flight (``mission.belief`` is the final map,
            ``mission.truth`` the ground truth, flat ``(G*G,)``).
        path_rc: Lattice index ``(row, col)`` at every step, shape ``(k + 1, 2)`` (step 0 is
            the start).
        path_m: The same points as ``(x, y)`` in metres, shape ``(k + 1, 2)``.
        measurements_m: Where every measurement was taken (point samples, or camera images'
            capture points), ``(x, y)`` in metres, shape ``(m, 2)``, in flight order.
        unc: The final Unc. of the replayed map (equal to the recorded one).
    """

    mission: Mission
    path_rc: np.ndarray
    path_m: np.ndarray
    measurements_m: np.ndarray
    unc: float


def read_run_config(run_dir: Path) -> dict[str, Any]:
    """The run config recorded in ``run_dir/config.yaml``.

    Raises:
        IppbenchError: If the file is missing, unreadable or not a run config.
    """
    path = Path(run_dir) / "config.yaml"
    try:
        config = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise IppbenchError(f"{str(run_dir)!r} has no config.yaml, which a replay of its "
                            "missions needs (is it a run directory of ippbench run?)") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise IppbenchError(f"cannot read {str(path)!r}: {exc}") from None
    if not isinstance(config, dict) or not all(k in config for k in ("mission", "protocol",
                                                                     "seed")):
        raise IppbenchError(f"{str(path)!r} is not a run config (it needs mission, protocol "
                            "and seed)")
    return config


def mission_configs(config: dict[str, Any], where: Path) -> tuple[MissionConfig,
                                                                  ProtocolConfig]:
    """The mission and protocol schemas of a run config, validated as a run composes them.

    Raises:
        IppbenchError: If ``config``'s mission or protocol does not fit the schemas.
    """
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        return tuple(OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema),
                                                         config[key]))
                     for key, schema in (("mission", MissionConfig),
                                         ("protocol", ProtocolConfig)))  # type: ignore[return-value]
    except OmegaConfBaseException as exc:
        reason = " ".join(str(exc).split())
        raise IppbenchError(f"the config.yaml of {str(where)!r} does not fit this ippbench "
                            f"version's mission/protocol schema: {reason}") from None


def read_mission_steps(run_dir: Path, mission_index: int) -> pd.DataFrame:
    """The recorded steps ``0..k`` of mission ``mission_index`` of a finished run.

    Raises:
        IppbenchError: If the tables are missing or unreadable, or the run has no finished
            mission ``mission_index`` (the message lists those it has).
    """
    run_dir = Path(run_dir)
    tables = {}
    for name in ("episodes", "steps"):
        path = run_dir / f"{name}.parquet"
        try:
            tables[name] = pd.read_parquet(path)
        except FileNotFoundError:
            raise IppbenchError(f"{str(run_dir)!r} has no {name}.parquet") from None
        except Exception as exc:  # pyarrow raises several types for a damaged file
            raise IppbenchError(f"cannot read {str(path)!r}: {exc}") from None
    done = sorted(int(i) for i in tables["episodes"]["mission_index"])
    if mission_index not in done:
        listed = (f"{done[0]}..{done[-1]}" if done == list(range(done[0], done[-1] + 1))
                  else ", ".join(map(str, done[:20]))) if done else "none"
        raise IppbenchError(f"{str(run_dir)!r} has no finished mission with index "
                            f"{mission_index} (finished: {listed})")
    steps = tables["steps"]
    return steps[steps["mission_index"] == mission_index].sort_values("step",
                                                                      ignore_index=True)


def replay_mission(run_dir: Path, mission_index: int) -> Replay:
    """Rebuild mission ``mission_index`` of ``run_dir`` and fly its recorded actions.

    Args:
        run_dir: A run directory (``config.yaml``, ``episodes.parquet``,
            ``steps.parquet``).
        mission_index: Index of a finished mission of the run (>= 0).

    Returns:
        The flown mission with its path and measurement points (:class:`Replay`).

    Raises:
        IppbenchError: Missing or unreadable files, an unknown mission index, or a replay
            that does not reproduce the record (start, a position, the budget used or the
            final Unc. differs), naming the first difference.
    """
    run_dir = Path(run_dir)
    config = read_run_config(run_dir)
    mission_cfg, protocol = mission_configs(config, run_dir)
    steps = read_mission_steps(run_dir, int(mission_index))
    seed = int(config["seed"])
    mission = build_mission(mission_cfg, protocol, seed, int(mission_index))
    spec = mission.spec
    what = f"replaying mission {mission_index} of {str(run_dir)!r}"
    why = ("; the run was made by another version of the code or its missions (its "
           "provenance.json names it): re-run it to draw its maps")
    recorded = steps[["row", "col"]].to_numpy(dtype=np.int64)
    if steps["step"].tolist() != list(range(len(steps))) or not len(steps):
        raise IppbenchError(f"{what}: its steps in steps.parquet are not 0..k")
    if tuple(recorded[0]) != tuple(spec.start):
        raise IppbenchError(f"{what}: the mission starts at {tuple(spec.start)}, the record at "
                            f"{tuple(int(v) for v in recorded[0])}{why}")
    key = (seed, protocol.name, spec.feature, int(mission_index))
    lattice = spec.lattice
    measurements: list[np.ndarray] = []
    with one_blas_thread():  # as the run computed it (ippbench.threads)
        mission.reset(seed=mission_seed(*key, "sensor"))
        recorder = MetricRecorder(spec, mission.truth, mission.belief, mission.valid)
        for k in range(1, len(steps)):
            action = int(steps["action"].iloc[k])
            start_m = lattice.position_m(mission.position)
            try:
                outcome = mission.step(action)
            except ValueError as exc:
                raise IppbenchError(f"{what}: the recorded action of step {k} cannot be "
                                    f"flown ({exc}){why}") from None
            if tuple(mission.position) != tuple(recorded[k]):
                raise IppbenchError(f"{what}: step {k} flies to {tuple(mission.position)}, "
                                    f"the record says {tuple(int(v) for v in recorded[k])}"
                                    f"{why}")
            used = float(steps["budget_used_s"].iloc[k])
            if abs(mission.budget_used_s - used) > BUDGET_TOL_S:
                raise IppbenchError(f"{what}: after step {k} the flight has used "
                                    f"{mission.budget_used_s:.6f} s, the record says "
                                    f"{used:.6f} s{why}")
            frac = np.unique(outcome.measurement.sites.frac)  # one per sample or image
            end_m = lattice.position_m(mission.position)
            measurements.append(start_m + frac[:, None] * (end_m - start_m))
        unc = float(recorder.unc(mission.belief))
    final = float(steps["unc"].iloc[-1])
    if not (abs(unc - final) <= UNC_TOL or (np.isnan(unc) and np.isnan(final))):
        raise IppbenchError(f"{what}: the replayed map ends at Unc. {unc:.9f}, the record at "
                            f"{final:.9f}{why}")
    return Replay(mission=mission, path_rc=recorded, path_m=lattice.position_m(recorded),
                  measurements_m=np.concatenate(measurements) if measurements
                  else np.zeros((0, 2)), unc=unc)


__all__ = ["Replay", "read_mission_steps", "read_run_config", "replay_mission"]
