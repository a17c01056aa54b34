"""A skill's policy in torch, and its weights on disk: ``NAME.pt`` is the policy's state
dict (tensors only: ``torch.load(path, weights_only=True)`` reads it), whose names and
shapes :meth:`btc.runtime.skills.SkillSpec.layer_shapes` lists."""

from __future__ import annotations

import os

import numpy as np
import torch
from torch import nn

from ..skills import OBS_CLIP, OBS_EPS, SkillError, SkillNet, SkillSpec, read_manifest


class SkillPolicy(nn.Module):
    """The Gaussian policy PPO trains: the input normalised by running statistics (the
    buffers ``obs_mean``, ``obs_var``; frozen with the weights), an MLP with tanh between
    its layers giving the mean, and a state-independent log-std.  What the expressions
    run is :class:`~btc.runtime.skills.SkillNet`: the same mean, clipped to the bounds."""

    obs_mean: torch.Tensor
    obs_var: torch.Tensor

    def __init__(self, spec: SkillSpec):
        super().__init__()
        widths = (spec.in_size, *spec.hidden, spec.n_act)
        self.register_buffer("obs_mean", torch.zeros(spec.in_size))
        self.register_buffer("obs_var", torch.ones(spec.in_size))
        linears = [nn.Linear(a, b) for a, b in zip(widths, widths[1:])]
        for i, layer in enumerate(linears):  # CleanRL's initialisation: orthogonal, a small last layer
            nn.init.orthogonal_(layer.weight, 0.01 if i == len(linears) - 1 else float(np.sqrt(2)))
            nn.init.zeros_(layer.bias)
        self.layers = nn.ModuleList(linears)
        self.log_std = nn.Parameter(torch.zeros(spec.n_act))

    def normalise(self, x: torch.Tensor) -> torch.Tensor:
        return torch.clamp((x - self.obs_mean) / torch.sqrt(self.obs_var + OBS_EPS), -OBS_CLIP, OBS_CLIP)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The Gaussian's mean for inputs ``x`` [B, in]."""
        h = self.normalise(x)
        for i, layer in enumerate(self.layers):
            h = layer(h)
            if i < len(self.layers) - 1:
                h = torch.tanh(h)
        return h

    def distribution(self, x: torch.Tensor) -> torch.distributions.Normal:
        mean = self(x)
        return torch.distributions.Normal(mean, self.log_std.exp().expand_as(mean))


def save(policy: SkillPolicy, path: str) -> None:
    """The state dict to ``path``, written atomically (a reader never sees half a file)."""
    state = {key: value.detach().cpu().clone() for key, value in policy.state_dict().items()}
    tmp = f"{path}.tmp{os.getpid()}"
    torch.save(state, tmp)
    os.replace(tmp, path)


def load_state(path: str) -> dict:
    """A skill's state dict as float64 numpy arrays; only tensors are read."""
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises pickle, zip and runtime errors for a bad file
        raise SkillError(f"cannot read {path}: {type(e).__name__}: {e}") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise SkillError(f"{path} is not a state dict of tensors")
    return {str(k): v.detach().double().numpy() for k, v in state.items()}


def load_net(spec: SkillSpec) -> SkillNet:
    """The trained skill, its manifest checked against the declaration first."""
    read_manifest(spec)
    return SkillNet.from_state(spec, load_state(spec.weights_path))
