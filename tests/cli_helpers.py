"""Helpers for tests that drive the ``ippbench`` command line in-process."""

from __future__ import annotations

from pathlib import Path

from hydra.core.global_hydra import GlobalHydra

from ippbench.cli import main

#: A mission small enough for a run of a few missions to take about a second.
SMALL = ["progress=false", "mission.grid_size=12", "mission.side_m=20",
         "mission.lattice_spacing_m=4", "mission.budget_s=30"]


def cli(capsys, *args: str) -> tuple[int, str, str]:
    """Run ``ippbench ARGS`` in-process; return (exit code, stdout, stderr)."""
    capsys.readouterr()
    try:
        main(list(args))
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    finally:
        GlobalHydra.instance().clear()
    out, err = capsys.readouterr()
    return code, out, err


def run_dirs(results: Path) -> list[Path]:
    return sorted(p.parent for p in results.rglob("episodes.parquet"))


#: Columns that legitimately differ between two runs of the same config (wall-clock time).
TIMING = ("replan_time_s", "replan_time_median_s", "replan_time_mean_s")


def run_rows(results: Path):
    """The episode and step rows of the one run directory under ``results``, without the
    :data:`TIMING` columns (what two runs of one config must agree on exactly)."""
    import pandas as pd

    (d,) = run_dirs(results)
    ep = pd.read_parquet(d / "episodes.parquet")
    st = pd.read_parquet(d / "steps.parquet")
    return (ep.drop(columns=[c for c in TIMING if c in ep]),
            st.drop(columns=[c for c in TIMING if c in st]))


def assert_user_error(code: int, err: str, pattern: str) -> None:
    """The CLI's contract for a user mistake: exit 2 and, last on stderr, one line
    ``ippbench: error: …`` containing ``pattern``; no traceback. (Progress lines such as
    "resuming …" may come before it.)"""
    assert code == 2, (code, err)
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert lines and lines[-1].startswith("ippbench: error: "), err
    assert sum(line.startswith("ippbench:") for line in lines) == 1, err
    assert pattern in lines[-1], err


def files_of(d: Path) -> dict[str, bytes]:
    """Name -> bytes of every file in ``d`` (to prove a refusal wrote nothing)."""
    return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file()}


def tiny_policy_writer(path: Path):
    """``write(seed)``: save a tiny ``rl_base_c`` policy (random weights from ``seed``) for
    the small continuous mission to ``path``, so a test can swap a checkpoint's bytes.
    Needs torch (call after ``pytest.importorskip("torch")``)."""
    import torch

    from ippbench.config import MissionConfig, ProtocolConfig
    from ippbench.missions.builders import build_mission
    from ippbench.observations import observation_signature
    from ippbench.planners.ppo.checkpoint import save_checkpoint
    from ippbench.planners.ppo.network import PolicyNet, network_config

    spec = build_mission(MissionConfig(grid_size=12, side_m=20, lattice_spacing_m=4,
                                       budget_s=30), ProtocolConfig(), 0, 0).spec
    sig = observation_signature(spec, "prev", 8, True)
    net = network_config(len(sig["channels"]), 8, sig["vector_dim"], sig["n_actions"],
                         [4, 8], 16, 8, [16])

    def write(seed: int) -> None:
        torch.manual_seed(seed)
        save_checkpoint(path, planner="rl_base_c", feature_types=["continuous"],
                        observation_signature=sig, network=net,
                        state_dict=PolicyNet(net).state_dict())

    return write
