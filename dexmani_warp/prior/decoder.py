"""Light MAE decoder for L_rec (discarded after pretraining).

It scatters the visible encoder tokens back into the full token grid, fills the masked slots with a learned
mask token, adds its own position / finger / time embeddings and predicts every image patch
(``3*P*P`` normalised pixels) and every finger contact value.
"""

from __future__ import annotations

import torch
from torch import nn

from .config import PriorConfig
from .encoder import NUM_FINGERS, EncoderOutput, transformer


def scatter_tokens(vis: torch.Tensor, keep: torch.Tensor, n: int, fill: torch.Tensor) -> torch.Tensor:
    """vis [B, k, D] at token indices keep [B, k] -> [B, n, D] with ``fill`` [D] elsewhere."""
    out = fill.to(vis.dtype).expand(vis.shape[0], n, vis.shape[-1]).clone()
    out.scatter_(1, keep.unsqueeze(-1).expand(-1, -1, vis.shape[-1]), vis)
    return out


class MaskedDecoder(nn.Module):
    """(visible h_v, h_c) -> image patch prediction [B, H*N, 3*P*P], tactile prediction [B, H*5]."""

    def __init__(self, cfg: PriorConfig):
        super().__init__()
        self.cfg = cfg
        d = cfg.decoder_dim
        self.proj = nn.Linear(cfg.dim, d)
        self.mask_token = nn.Parameter(torch.zeros(d))
        self.spatial_embed = nn.Parameter(torch.randn(cfg.num_patches, d) * 0.02)
        self.finger_embed = nn.Parameter(torch.randn(NUM_FINGERS, d) * 0.02)
        self.time_embed = nn.Parameter(torch.randn(cfg.history, d) * 0.02)
        self.modality_embed = nn.Parameter(torch.randn(2, d) * 0.02)
        self.blocks = transformer(d, cfg.decoder_depth, cfg.decoder_heads, cfg.mlp_ratio, 0.0)
        self.norm = nn.LayerNorm(d)
        self.image_head = nn.Linear(d, 3 * cfg.patch * cfg.patch)
        self.tactile_head = nn.Linear(d, 1)

    def forward(self, enc: EncoderOutput) -> tuple[torch.Tensor, torch.Tensor]:
        c = self.cfg
        h, n = c.history, c.num_patches
        if enc.keep_v is None or enc.keep_c is None:
            raise ValueError("MaskedDecoder needs a masked EncoderOutput (encoder(..., mask=True))")
        v = scatter_tokens(self.proj(enc.h_v), enc.keep_v, h * n, self.mask_token)
        t = scatter_tokens(self.proj(enc.h_c), enc.keep_c, h * NUM_FINGERS, self.mask_token)
        pos_v = (self.spatial_embed + self.time_embed[:, None] + self.modality_embed[0]).flatten(0, 1)
        pos_c = (self.finger_embed + self.time_embed[:, None] + self.modality_embed[1]).flatten(0, 1)
        y = self.norm(self.blocks(torch.cat([v + pos_v, t + pos_c], dim=1)))
        return self.image_head(y[:, : h * n]), self.tactile_head(y[:, h * n :]).squeeze(-1)
