"""ntk_sac's files and pytorch_sac's networks in PyTorch, shared by the scripts that check them.

read_safetensors reads a safetensors file (docs/checkpoints.md) into torch tensors;
DoubleQCritic is pytorch_sac's (agent/critic.py: two MLPs on concat(obs, action)), with the
hidden widths as a list, so that an ntk_sac critic loads into it with strict=True;
SquashedNormal is its actor's distribution (agent/actor.py): tanh of a Normal, with the numerically
stable log-determinant.
"""
import math

import torch
import torch.nn.functional as F
from torch import distributions as pyd
from torch import nn

import safetensors_raw


def read_safetensors(path):
    """The tensors (name -> torch tensor) and the string metadata of a safetensors file."""
    raw, meta = safetensors_raw.read(path)
    dtypes = {"F32": torch.float32, "F64": torch.float64, "U8": torch.uint8}
    tensors = {}
    for name, (dtype, shape, data) in raw.items():
        if not data:  # an empty tensor (torch.frombuffer refuses an empty buffer)
            tensors[name] = torch.zeros(shape, dtype=dtypes[dtype])
        else:
            tensors[name] = torch.frombuffer(bytearray(data), dtype=dtypes[dtype]).reshape(shape)
    return tensors, meta


def mlp(inputs, hidden, outputs, activation):
    """pytorch_sac's utils.mlp with a list of hidden widths: Linear, activation, ..., Linear."""
    layers, width = [], inputs
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU() if activation == "relu" else nn.Tanh()]
        width = h
    layers.append(nn.Linear(width, outputs))
    return nn.Sequential(*layers)


class DoubleQCritic(nn.Module):
    def __init__(self, obs_dim, action_dim, hidden, activation):
        super().__init__()
        self.Q1 = mlp(obs_dim + action_dim, hidden, 1, activation)
        self.Q2 = mlp(obs_dim + action_dim, hidden, 1, activation)

    def forward(self, obs, action):
        obs_action = torch.cat([obs, action], dim=-1)
        return self.Q1(obs_action), self.Q2(obs_action)


class TanhTransform(pyd.transforms.Transform):
    domain = pyd.constraints.real
    codomain = pyd.constraints.interval(-1.0, 1.0)
    bijective = True
    sign = +1

    def __init__(self, cache_size=1):
        super().__init__(cache_size=cache_size)

    def __eq__(self, other):
        return isinstance(other, TanhTransform)

    def _call(self, x):
        return x.tanh()

    def _inverse(self, y):
        return 0.5 * (y.log1p() - (-y).log1p())

    def log_abs_det_jacobian(self, x, y):
        return 2.0 * (math.log(2.0) - x - F.softplus(-2.0 * x))


class SquashedNormal(pyd.transformed_distribution.TransformedDistribution):
    def __init__(self, loc, scale):
        self.loc = loc
        super().__init__(pyd.Normal(loc, scale), [TanhTransform()])
