"""The policy network: an IMPALA CNN over the grid channels and an MLP over the vector.

* :class:`IPPEncoder` (plain torch): IMPALA stacks (conv 3×3 → max-pool 3×3/2 → two
  residual blocks ``x + conv(relu(conv(relu(x))))``), one stack per entry of
  ``cnn_channels``; ReLU, flatten, ``Linear → cnn_features`` + ReLU; in parallel
  ``Linear(vector_dim → vector_features)`` + ReLU; the two are concatenated.
* :class:`IPPFeaturesExtractor`: the encoder as a Stable-Baselines3 features extractor
  (for ``MaskablePPO`` with ``MaskableActorCriticPolicy``; the policy and value heads are
  SB3's MLP heads, ``net_arch = dict(pi=head_units, vf=head_units)``).
* :class:`PolicyNet` (plain torch): encoder + policy head + action logits, rebuilt from a
  checkpoint's ``network`` description and actor ``state_dict`` for inference, so shipped
  files never contain pickled SB3 objects.
* **Residual policies over a teacher** (``teacher_scores``; the observation's ``scores``,
  greedy's one-step score of every action, best = 1): the scores join the encoder's
  features, and the policy head's output is concatenated with them before the action layer,
  whose score block starts as :data:`TEACHER_LOGIT_SCALE` · identity
  (:class:`TeacherResidualPolicy`). The untrained policy's arg-max is therefore greedy's
  move, and PPO learns a correction to it (residual policy learning: Silver et al. 2018,
  Johannink et al. 2019), rather than having to rediscover a strong myopic teacher from
  pooled maps.

A network is described by a plain dict (:func:`network_config`), stored in checkpoints.
"""

from __future__ import annotations

from typing import Any

import torch
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
from torch import nn
from torch.nn import functional as F

ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}
ACTIVATION_FUNCTIONS = {"tanh": torch.tanh, "relu": torch.relu}
#: Initial weight of the teacher scores in a residual policy's logits: the greedy move
#: (score 1) starts e² ≈ 7x as likely as a move scoring 0.8 of it, so the untrained policy
#: follows the teacher and still explores near-ties.
TEACHER_LOGIT_SCALE = 10.0


def network_config(in_channels: int, obs_size: int, vector_dim: int, n_actions: int,
                   cnn_channels: list[int], cnn_features: int, vector_features: int,
                   head_units: list[int], activation: str = "tanh",
                   teacher_scores: bool = False) -> dict[str, Any]:
    """The plain-data description of a network (what :class:`PolicyNet` needs); the
    ``teacher_scores`` key is present only for residual policies."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
    return {"in_channels": int(in_channels), "obs_size": int(obs_size),
            "vector_dim": int(vector_dim), "n_actions": int(n_actions),
            "cnn_channels": [int(c) for c in cnn_channels], "cnn_features": int(cnn_features),
            "vector_features": int(vector_features), "head_units": [int(u) for u in head_units],
            "activation": activation} | ({"teacher_scores": True} if teacher_scores else {})


# Layer calls: the forward passes apply the layers' parameters with torch.nn.functional
# (conv2d, max_pool2d, linear) from flat tuples of them (each module's ``layers()``), instead
# of calling the layer modules and reading their parameters through nn.Module attribute
# lookups. At batch 1 on a 16x16 grid each module call or lookup costs about as much Python
# as the layer's arithmetic: for the ~35 layers, 1.0 ms per forward pass with module calls,
# 0.88 ms with functional calls, 0.73-0.79 ms from a prebuilt tuple (quiet machine, warm), the same
# logits bit for bit. The modules stay, as the holders of the parameters and of the
# checkpoints' state_dict keys, and the tuples carry each layer's own settings (stride,
# padding, kernel). Nothing here registers hooks.


def _conv_args(conv: nn.Conv2d) -> tuple:
    """``F.conv2d``'s arguments after the input (zero padding, no dilation or groups, as
    every convolution here is built)."""
    return conv.weight, conv.bias, conv.stride, conv.padding


def _linear_args(layer: nn.Linear) -> tuple:
    return layer.weight, layer.bias


def _residual(layers: tuple, x: torch.Tensor) -> torch.Tensor:
    c0, c1 = layers
    return x + F.conv2d(torch.relu(F.conv2d(torch.relu(x), *c0)), *c1)


def _impala(layers: tuple, x: torch.Tensor) -> torch.Tensor:
    conv, pool, blocks = layers
    x = F.max_pool2d(F.conv2d(x, *conv), *pool)
    for block in blocks:
        x = _residual(block, x)
    return x


def _encode(layers: tuple, grid: torch.Tensor, vector: torch.Tensor) -> torch.Tensor:
    stacks, cnn_head, vec_head = layers
    x = grid
    for stack in stacks:
        x = _impala(stack, x)
    x = torch.relu(x).flatten(1)
    return torch.cat([torch.relu(F.linear(x, *cnn_head)),
                      torch.relu(F.linear(vector, *vec_head))], 1)


class ResidualBlock(nn.Module):
    """``x + conv(relu(conv(relu(x))))`` with 3×3 convolutions keeping the channel count."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.conv0 = nn.Conv2d(channels, channels, 3, padding=1)
        self.conv1 = nn.Conv2d(channels, channels, 3, padding=1)

    def layers(self) -> tuple:
        return _conv_args(self.conv0), _conv_args(self.conv1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return _residual(self.layers(), x)


class ImpalaStack(nn.Module):
    """conv 3×3 → max-pool 3×3 stride 2 (halves the side, rounding up) → 2 residual blocks."""

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(in_channels, out_channels, 3, padding=1)
        self.pool = nn.MaxPool2d(3, stride=2, padding=1)
        self.res0 = ResidualBlock(out_channels)
        self.res1 = ResidualBlock(out_channels)

    def layers(self) -> tuple:
        p = self.pool
        return (_conv_args(self.conv), (p.kernel_size, p.stride, p.padding),
                (self.res0.layers(), self.res1.layers()))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return _impala(self.layers(), x)


class IPPEncoder(nn.Module):
    """IMPALA CNN over ``grid`` (B, C, S, S) ⊕ MLP over ``vector`` (B, d) -> (B, F)."""

    def __init__(self, in_channels: int, obs_size: int, vector_dim: int,
                 cnn_channels: list[int], cnn_features: int, vector_features: int) -> None:
        super().__init__()
        stacks, c, s = [], in_channels, obs_size
        for out in cnn_channels:
            stacks.append(ImpalaStack(c, out))
            c, s = out, (s + 1) // 2
        self.cnn = nn.Sequential(*stacks)
        self.cnn_head = nn.Linear(c * s * s, cnn_features)
        self.vec_head = nn.Linear(vector_dim, vector_features)
        self.features_dim = cnn_features + vector_features

    def layers(self) -> tuple:
        return (tuple(stack.layers() for stack in self.cnn), _linear_args(self.cnn_head),
                _linear_args(self.vec_head))

    def forward(self, grid: torch.Tensor, vector: torch.Tensor) -> torch.Tensor:
        return _encode(self.layers(), grid, vector)


class IPPFeaturesExtractor(BaseFeaturesExtractor):
    """:class:`IPPEncoder` as an SB3 features extractor over a ``Dict(grid, vector)`` space;
    with a ``scores`` entry (residual policies) the scores are appended to the features."""

    def __init__(self, observation_space, cnn_channels: list[int] = (16, 32, 32),
                 cnn_features: int = 256, vector_features: int = 64) -> None:
        c, s, _ = observation_space["grid"].shape
        d = observation_space["vector"].shape[0]
        encoder = IPPEncoder(c, s, d, list(cnn_channels), cnn_features, vector_features)
        self.n_scores = observation_space["scores"].shape[0] \
            if "scores" in observation_space.spaces else 0
        super().__init__(observation_space, encoder.features_dim + self.n_scores)
        self.encoder = encoder

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        f = self.encoder(observations["grid"], observations["vector"])
        return torch.cat([f, observations["scores"]], 1) if self.n_scores else f


class TeacherMlpExtractor(MlpExtractor):
    """SB3's policy/value MLPs, with the last ``n_scores`` features (the teacher scores)
    passed on beside the policy latent: ``latent_pi = [mlp(features), scores]``."""

    def __init__(self, feature_dim: int, net_arch, activation_fn, device, n_scores: int) -> None:
        super().__init__(feature_dim, net_arch, activation_fn, device)
        self.n_scores = int(n_scores)
        self.latent_dim_pi += self.n_scores

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.policy_net(features), features[:, -self.n_scores:]], 1)

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)


class TeacherResidualPolicy(MaskableActorCriticPolicy):
    """``MaskableActorCriticPolicy`` whose logits start as ``TEACHER_LOGIT_SCALE · scores``
    (plus SB3's near-zero initial head): the residual policy of the module docstring."""

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = TeacherMlpExtractor(
            self.features_dim, self.net_arch, self.activation_fn, self.device,
            n_scores=self.observation_space["scores"].shape[0])

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)  # builds action_net over [latent, scores], orthogonal init
        n = self.mlp_extractor.n_scores
        with torch.no_grad():  # in place: the optimiser already holds these parameters
            self.action_net.weight[:, -n:] = TEACHER_LOGIT_SCALE * torch.eye(n)


def _mlp(in_dim: int, units: list[int], activation: str) -> nn.Sequential:
    # The same layout as SB3's MlpExtractor.policy_net, so state_dict keys carry over.
    layers: list[nn.Module] = []
    for u in units:
        layers += [nn.Linear(in_dim, u), ACTIVATIONS[activation]()]
        in_dim = u
    return nn.Sequential(*layers)


class PolicyNet(nn.Module):
    """Inference policy: action logits ``(B, n_actions)`` from ``(grid, vector)`` (and the
    teacher ``scores`` ``(B, n_actions)`` for a residual policy)."""

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__()
        self.config = dict(config)
        self.encoder = IPPEncoder(config["in_channels"], config["obs_size"],
                                  config["vector_dim"], config["cnn_channels"],
                                  config["cnn_features"], config["vector_features"])
        self.n_scores = int(config["n_actions"]) if config.get("teacher_scores") else 0
        features = self.encoder.features_dim + self.n_scores
        self.pi = _mlp(features, config["head_units"], config["activation"])
        last = config["head_units"][-1] if config["head_units"] else features
        self.action_net = nn.Linear(last + self.n_scores, config["n_actions"])
        self._layers: tuple | None = None  # eval mode's parameter tuple (layers())

    def layers(self) -> tuple:
        """The parameters in forward order (see the comment above ``_conv_args``). In eval
        mode the tuple is built once and kept: it holds the parameter tensors themselves,
        which in-place updates (``load_state_dict``, optimiser steps) reach; ``train()`` and
        ``eval()`` rebuild it."""
        if self._layers is not None and not self.training:
            return self._layers
        act = ACTIVATION_FUNCTIONS[self.config["activation"]]
        pi = tuple(_linear_args(layer) for layer in self.pi if isinstance(layer, nn.Linear))
        layers = (self.encoder.layers(), pi, act, _linear_args(self.action_net))
        if not self.training:
            self._layers = layers
        return layers

    def train(self, mode: bool = True):
        self._layers = None
        return super().train(mode)

    def forward(self, grid: torch.Tensor, vector: torch.Tensor,
                scores: torch.Tensor | None = None) -> torch.Tensor:
        encoder, pi, act, action_net = self.layers()
        f = _encode(encoder, grid, vector)
        if self.n_scores:
            f = torch.cat([f, scores], 1)
        for layer in pi:
            f = act(F.linear(f, *layer))
        if self.n_scores:
            f = torch.cat([f, scores], 1)
        return F.linear(f, *action_net)


def frozen_for_inference(net: PolicyNet):
    """``net``'s forward pass as a frozen TorchScript graph, for batch-1 inference.

    The graph runs the same aten operations on the same tensors as :meth:`PolicyNet.forward`
    (traced from it, frozen without the passes that may change numerics), so it gives the
    same logits bit for bit (tested on every shipped policy); it skips the Python
    interpreter between the ~50 layer calls: 0.64 -> 0.54 ms per call warm on this machine,
    more inside a mission, whose numpy work leaves the weights out of cache. The first two
    calls are slower (TorchScript's profiling runs).

    TorchScript is deprecated from torch 2.13 on (in favour of ``torch.compile``, which
    needs a C++ toolchain at run time and fuses operations, changing round-off); the
    warning is silenced here, and where tracing fails (a torch without it) the eager
    ``net`` is returned, which gives the same logits more slowly. ``net`` must not change
    afterwards: the graph holds copies of its parameters.
    """
    import warnings

    cfg = net.config
    example = [torch.zeros(1, cfg["in_channels"], cfg["obs_size"], cfg["obs_size"]),
               torch.zeros(1, cfg["vector_dim"])]
    if net.n_scores:
        example.append(torch.zeros(1, net.n_scores))
    was_training = net.training
    net.eval()
    try:
        with warnings.catch_warnings(), torch.inference_mode():
            warnings.simplefilter("ignore", DeprecationWarning)
            return torch.jit.freeze(torch.jit.trace(net, tuple(example)),
                                    optimize_numerics=False)
    except (AttributeError, RuntimeError):  # no torch.jit, or an operation it cannot trace
        return net
    finally:
        net.train(was_training)


def actor_state_dict(sb3_policy) -> dict[str, torch.Tensor]:
    """The :class:`PolicyNet` state of an SB3 ``MaskableActorCriticPolicy`` (copied tensors)."""
    out: dict[str, torch.Tensor] = {}
    parts = {"encoder": sb3_policy.features_extractor.encoder,
             "pi": sb3_policy.mlp_extractor.policy_net, "action_net": sb3_policy.action_net}
    for prefix, module in parts.items():
        for k, v in module.state_dict().items():
            out[f"{prefix}.{k}"] = v.detach().clone().cpu()
    return out


def load_actor_state(sb3_policy, state_dict: dict[str, torch.Tensor]) -> None:
    """Copy a :class:`PolicyNet` state (an imitation policy's) into the actor of an SB3
    ``MaskableActorCriticPolicy`` built with the same network config: the inverse of
    :func:`actor_state_dict`. The value head keeps its fresh initialisation."""
    parts = {"encoder": sb3_policy.features_extractor.encoder,
             "pi": sb3_policy.mlp_extractor.policy_net, "action_net": sb3_policy.action_net}
    for prefix, module in parts.items():
        sub = {k[len(prefix) + 1:]: v for k, v in state_dict.items()
               if k.startswith(prefix + ".")}
        module.load_state_dict(sub, strict=True)
