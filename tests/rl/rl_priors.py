"""Small priors with the FrozenPrior interface for the RL tests."""

from __future__ import annotations

import torch
from torch import nn

from dexmani_warp.prior.config import make_config
from dexmani_warp.prior.frozen import FrozenPrior


class PlantedPrior(nn.Module):
    """E(v | z, m, d) = -(v . w)(1 + z0) - context * v . P sin(40 z): lowest where v matches the plant.

    ``context=0``: the argmin ignores the context; ``context>0``: it depends on z (per-channel mean colour).
    """

    def __init__(
        self, desc_dim: int = 6, z_dim: int = 4, history: int = 2, seed: int = 0, context: float = 0.0
    ):
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        w = torch.randn(desc_dim, generator=g)
        self.register_buffer("w", w / w.norm())
        self.register_buffer("P", 50.0 * torch.randn(desc_dim, z_dim, generator=g))
        self.context = context
        self.z_dim, self.descriptor_dim, self.has_energy = z_dim, desc_dim, True
        self.config = make_config(variant="dexmani", history=history, image_size=32)

    def encode(self, rgb, tactile):
        """[B,H,3,S,S] uint8, [B,H,5] -> [B, z_dim]: mean colour per channel, then tactile means."""
        feats = torch.cat([rgb.float().mean((1, 3, 4)) / 255.0, tactile.float().mean(1)], -1)
        return feats[:, : self.z_dim]

    def energy(self, v, z, m, d):
        e = -(v @ self.w) * (1.0 + z[:, :1])
        return e - self.context * torch.einsum("bkd,bd->bk", v, torch.sin(40.0 * z) @ self.P.T)


def tiny_frozen_prior(variant: str) -> FrozenPrior:
    """A real FrozenPrior (random weights) at test size: 32 px, history 2, width 24."""
    cfg = make_config(
        variant=variant,
        image_size=32,
        history=2,
        dim=24,
        heads=2,
        depth=1,
        decoder_dim=24,
        decoder_heads=2,
        context_hidden=32,
        energy_hidden=32,
        amp=False,
    )
    torch.manual_seed(0)
    return FrozenPrior(cfg).requires_grad_(False).eval()
