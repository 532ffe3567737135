"""Actor and twin critic of TD3 (README "The protocol": MLP 256-256, ReLU, tanh-bounded actor)."""

from __future__ import annotations

import math

import torch
from torch import nn


def mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(fan_in, fan_out))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Deterministic policy a = center + scale * tanh(MLP(s)); for symmetric ranges, max_action * tanh."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int], action_low, action_high):
        super().__init__()
        self.net = mlp([obs_dim, *hidden, act_dim])
        low = torch.as_tensor(action_low, dtype=torch.float32)
        high = torch.as_tensor(action_high, dtype=torch.float32)
        self.register_buffer("center", (high + low) / 2)
        self.register_buffer("scale", (high - low) / 2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.center + self.scale * torch.tanh(self.net(obs))


class TwinCritic(nn.Module):
    """Two Q-networks Q1, Q2 on concat(s, a), evaluated together as one batched matmul.

    Weights are stacked as [2, fan_in, fan_out], so both critics cost one GEMM per layer
    instead of two. Each critic is initialised like nn.Linear (U(-1/sqrt(fan_in), +)).
    `q1` runs critic 1 alone, for the actor loss and every other Q-based quantity.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int]):
        super().__init__()
        sizes = [obs_dim + act_dim, *hidden, 1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
            bound = 1.0 / math.sqrt(fan_in)
            self.weights.append(nn.Parameter(torch.empty(2, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(2, 1, fan_out).uniform_(-bound, bound)))

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """Both critics: [2, batch]."""
        x = torch.cat([obs, act], dim=-1)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(b, x.expand(2, *x.shape[-2:]), w) if i == 0 else torch.baddbmm(b, x, w)
            if i < last:
                x = torch.relu(x)
        return x.squeeze(-1)

    def q1(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """Critic 1 only: [batch] (any leading batch shape)."""
        x = torch.cat([obs, act], dim=-1)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.addmm(b[0], x, w[0]) if x.dim() == 2 else x @ w[0] + b[0]
            if i < last:
                x = torch.relu(x)
        return x.squeeze(-1)
