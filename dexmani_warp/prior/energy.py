"""Context encoder and energy model E_theta(v | c), c = [z, m_t, d].

The energy is factorised for RL throughput: the context ``h = g([z, norm(m), d])`` is computed once per env
and each of the K candidates only adds a projection of its direction before a small MLP, so scoring
``[B, K]`` candidates costs one batched call and ``K`` times a ``hidden²`` MLP, not K encoder passes.
Both run in float32 even inside a bf16 autocast region (they are tiny, and bf16 energies would tie when
candidates are ranked).
"""

from __future__ import annotations

import torch
from torch import nn


def mlp(sizes: list[int]) -> nn.Sequential:
    """Linear-GELU stack without an activation after the last layer."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.GELU())
    return nn.Sequential(*layers)


class ContextEncoder(nn.Module):
    """[z [B, z_dim], m [B, Dm], d [B, 3]] -> h [B, hidden]; m is standardised with stored statistics."""

    def __init__(self, z_dim: int, desc_dim: int, hidden: int):
        super().__init__()
        self.desc_dim = desc_dim
        self.register_buffer("m_mean", torch.zeros(desc_dim))
        self.register_buffer("m_std", torch.ones(desc_dim))
        self.z_norm = nn.LayerNorm(z_dim)
        self.net = mlp([z_dim + desc_dim + 3, hidden, hidden])
        self.out_norm = nn.LayerNorm(hidden)

    @torch.no_grad()
    def set_normalization(self, mean: torch.Tensor, std: torch.Tensor, min_std: float = 1e-3) -> None:
        """Store per-dimension statistics of m (from the training set)."""
        self.m_mean.copy_(mean.to(self.m_mean))
        self.m_std.copy_(std.to(self.m_std).clamp_min(min_std))

    def normalize(self, m: torch.Tensor) -> torch.Tensor:
        return (m.float() - self.m_mean) / self.m_std

    def forward(self, z: torch.Tensor, m: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        with torch.autocast(z.device.type, enabled=False):
            x = torch.cat([self.z_norm(z.float()), self.normalize(m), d.float()], dim=-1)
            return self.out_norm(self.net(x))


class EnergyHead(nn.Module):
    """E(v [B, K, Dd] unit directions | h [B, hidden]) -> [B, K]; lower = more human-like."""

    def __init__(self, hidden: int, desc_dim: int, energy_hidden: int):
        super().__init__()
        self.desc_dim = desc_dim
        self.ctx = nn.Linear(hidden, energy_hidden)
        self.cand = nn.Linear(desc_dim, energy_hidden, bias=False)
        self.net = nn.Sequential(
            nn.GELU(), nn.Linear(energy_hidden, energy_hidden), nn.GELU(), nn.Linear(energy_hidden, 1)
        )

    def forward(self, v: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        with torch.autocast(h.device.type, enabled=False):
            x = self.ctx(h.float()).unsqueeze(1) + self.cand(v.float())  # [B, K, E]
            return self.net(x).squeeze(-1)


class ScalarHead(nn.Module):
    """h [B, hidden] -> non-negative scalar [B] (magnitude alpha_hat = softplus(MLP(h)))."""

    def __init__(self, hidden: int):
        super().__init__()
        self.net = mlp([hidden, hidden, 1])

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        with torch.autocast(h.device.type, enabled=False):
            return nn.functional.softplus(self.net(h.float()).squeeze(-1))
