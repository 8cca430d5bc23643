"""Policy checkpoints: the ``ippbench-policy-v1`` file format.

A checkpoint is one ``torch.save`` file holding only plain containers (str, int, float,
bool, None, list, dict) and tensors, so it loads with ``torch.load(weights_only=True)``
(no pickled code runs)::

    {"format": "ippbench-policy-v1",
     "planner": "rl_ours",                       # which planner it was trained for
     "feature_types": ["continuous", "discrete"],
     "observation_signature": {...},             # ippbench.observations.observation_signature
     "network": {...},                           # ippbench.planners.ppo.network.network_config
     "train_config": {...},                      # the TrainConfig, as plain data
     "training": {"num_timesteps": ..., "eval": [...]},
     "code_version": {"ippbench": "0.1.0", "git": {"commit": ..., "dirty": ...}},
     "tensor_sha256": "...",                     # digest of the tensors (names, shapes, bytes)
     "state_dict": {name: tensor}}               # the PolicyNet's actor (ppo.network)

Beside it, ``<file>.sha256`` holds the SHA-256 of the whole file (``sha256sum`` format).
:func:`load_checkpoint` checks the sidecar (when present) and the embedded tensor digest;
:func:`check_signature` checks a checkpoint against the mission it is about to serve.
Every failure is an :class:`~ippbench.errors.IppbenchError` naming the file.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path
from typing import Any

from ippbench.digest import sha256_file
from ippbench.errors import IppbenchError
from ippbench.provenance import code_version

FORMAT = "ippbench-policy-v1"
REQUIRED_KEYS = ("format", "planner", "feature_types", "observation_signature", "network",
                 "state_dict", "tensor_sha256")


def tensor_digest(state_dict: dict) -> str:
    """SHA-256 over the sorted tensor names, dtypes, shapes and raw bytes."""
    h = hashlib.sha256()
    for name in sorted(state_dict):
        t = state_dict[name].detach().cpu().contiguous()
        h.update(f"{name}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.numpy().tobytes())
    return h.hexdigest()


def sidecar(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def save_checkpoint(path: str | Path, *, planner: str, feature_types: list[str],
                    observation_signature: dict[str, Any], network: dict[str, Any],
                    state_dict: dict, train_config: dict[str, Any] | None = None,
                    training: dict[str, Any] | None = None) -> Path:
    """Write a checkpoint and its ``.sha256`` sidecar atomically; return the path."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sd = {k: v.detach().cpu().clone() for k, v in state_dict.items()}
    payload = {
        "format": FORMAT, "planner": str(planner), "feature_types": sorted(feature_types),
        "observation_signature": dict(observation_signature), "network": dict(network),
        "train_config": dict(train_config or {}), "training": dict(training or {}),
        "code_version": code_version(),
        "tensor_sha256": tensor_digest(sd), "state_dict": sd}
    fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        torch.save(payload, tmp)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; a shipped file is world-readable
        digest = sha256_file(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    side = sidecar(path)
    side_tmp = side.with_name(side.name + ".tmp")
    side_tmp.write_text(f"{digest}  {path.name}\n")
    os.replace(side_tmp, side)
    return path


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read and verify a checkpoint (sidecar checksum, format, tensor digest).

    Raises:
        IppbenchError: Missing file, checksum mismatch, unreadable or not a policy file,
            unknown format, missing keys, or tensors that do not match their digest.
    """
    import torch

    path = Path(path).expanduser()
    if not path.is_file():
        raise IppbenchError(f"policy checkpoint {str(path)!r} does not exist")
    side = sidecar(path)
    if side.is_file():
        expected = side.read_text().split()[:1]
        actual = sha256_file(path)
        if not expected or expected[0] != actual:
            raise IppbenchError(f"policy checkpoint {str(path)!r} is corrupted: its SHA-256 "
                                f"{actual[:12]}… does not match {side.name} "
                                f"({(expected or ['(empty)'])[0][:12]}…)")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a damaged or foreign file
        raise IppbenchError(f"policy checkpoint {str(path)!r} is corrupted or not a "
                            f"checkpoint: {type(exc).__name__}: {str(exc)[:200]}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        fmt = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise IppbenchError(f"policy checkpoint {str(path)!r} has format {fmt!r}; "
                            f"expected {FORMAT!r}")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise IppbenchError(f"policy checkpoint {str(path)!r} lacks {', '.join(missing)}")
    if tensor_digest(data["state_dict"]) != data["tensor_sha256"]:
        raise IppbenchError(f"policy checkpoint {str(path)!r} is corrupted: its tensors do "
                            "not match their embedded SHA-256")
    return data


def check_signature(data: dict[str, Any], expected: dict[str, Any], feature: str,
                    planner: str, path: str | Path) -> None:
    """Raise unless checkpoint ``data`` fits a mission with observation ``expected``.

    Args:
        data: A loaded checkpoint.
        expected: :func:`ippbench.observations.observation_signature` of the mission.
        feature: The mission's feature type.
        planner: The planner that is loading it.
        path: For messages.
    """
    if data["planner"] != planner:
        raise IppbenchError(f"policy checkpoint {str(path)!r} was trained for planner "
                            f"{data['planner']!r}, not {planner!r}")
    if feature not in data["feature_types"]:
        raise IppbenchError(f"policy checkpoint {str(path)!r} serves "
                            f"{'/'.join(data['feature_types'])} missions, not {feature!r}")
    got = data["observation_signature"]
    bad = [k for k in sorted(set(expected) | set(got)) if expected.get(k) != got.get(k)]
    if bad:
        detail = "; ".join(f"{k}: checkpoint {got.get(k)!r}, mission {expected.get(k)!r}"
                           for k in bad)
        raise IppbenchError(f"policy checkpoint {str(path)!r} does not match this mission's "
                            f"observation/action signature ({detail})")
    net = data["network"]
    if net.get("in_channels") != len(got["channels"]) or net.get("n_actions") != \
            got["n_actions"] or net.get("vector_dim") != got["vector_dim"] or \
            net.get("obs_size") != int(got["obs_size"]):
        raise IppbenchError(f"policy checkpoint {str(path)!r} is inconsistent: its network "
                            f"{net} does not fit its own observation signature")


def build_policy(data: dict[str, Any]):
    """The :class:`~ippbench.planners.ppo.network.PolicyNet` of a loaded checkpoint, in eval
    mode."""
    from ippbench.planners.ppo.network import PolicyNet

    net = PolicyNet(data["network"])
    try:
        net.load_state_dict(data["state_dict"], strict=True)
    except RuntimeError as exc:
        raise IppbenchError(f"policy checkpoint tensors do not fit its network description: "
                            f"{str(exc)[:300]}") from None
    net.eval()
    for p in net.parameters():
        p.requires_grad_(False)
    return net
