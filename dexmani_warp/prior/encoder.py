"""Visual-tactile encoder F_eta: RGB-history patch tokens + 5 finger contact tokens, transformer fusion.

Token layout (per sample): ``H*N`` image tokens (frame-major, row-major patches) followed by ``H*5`` tactile
tokens (frame-major, fingers thumb..little). Every token gets a modality and a time embedding; image tokens a
spatial one, tactile tokens a per-finger one. MAE-style masking keeps a random subset of each modality; the
fused representation ``z`` is the mean of the visible output tokens (all tokens at inference).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from .config import PriorConfig

NUM_FINGERS = 5
PIXEL_MEAN = 0.5  # after /255
PIXEL_STD = 0.25


def normalize_rgb(rgb: torch.Tensor) -> torch.Tensor:
    """uint8 [..., 3, S, S] -> float32 roughly zero-mean, unit-scale."""
    return (rgb.float() / 255.0 - PIXEL_MEAN) / PIXEL_STD


def patchify(img: torch.Tensor, patch: int) -> torch.Tensor:
    """[B, H, 3, S, S] float -> [B, H*N, 3*P*P] (frame-major, row-major patches, channel-last per patch)."""
    b, h, c, s, _ = img.shape
    g = s // patch
    x = img.reshape(b, h, c, g, patch, g, patch).permute(0, 1, 3, 5, 4, 6, 2)
    return x.reshape(b, h * g * g, patch * patch * c)


def random_masking(
    batch: int, n: int, ratio: float, device, generator: torch.Generator | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Mask exactly ``round(ratio*n)`` of ``n`` tokens per sample (at least one kept).

    Returns ``keep`` [batch, n_keep] int64 (sorted token indices) and ``masked`` [batch, n] bool.
    """
    n_mask = min(int(round(ratio * n)), n - 1)
    noise = torch.rand(batch, n, device=device, generator=generator)
    order = torch.argsort(noise, dim=1)
    keep = torch.sort(order[:, : n - n_mask], dim=1).values
    masked = torch.ones(batch, n, dtype=torch.bool, device=device)
    masked.scatter_(1, keep, False)
    return keep, masked


def gather_tokens(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x [B, n, D], idx [B, k] -> [B, k, D]."""
    return torch.gather(x, 1, idx.unsqueeze(-1).expand(-1, -1, x.shape[-1]))


def transformer(dim: int, depth: int, heads: int, mlp_ratio: float, dropout: float) -> nn.TransformerEncoder:
    """Pre-norm ViT-style transformer stack (torch's own layers, SDPA attention)."""
    layer = nn.TransformerEncoderLayer(
        dim, heads, int(dim * mlp_ratio), dropout, activation="gelu", batch_first=True, norm_first=True
    )
    return nn.TransformerEncoder(layer, depth, enable_nested_tensor=False)


@dataclass
class EncoderOutput:
    """z [B, dim]; h_v [B, n_v, dim] and h_c [B, n_c, dim] visible modality tokens (all when unmasked);
    keep_v / keep_c [B, n] token indices of those rows; masked_v [B, H*N], masked_c [B, H*5] bool."""

    z: torch.Tensor
    h_v: torch.Tensor
    h_c: torch.Tensor
    keep_v: torch.Tensor | None = None
    keep_c: torch.Tensor | None = None
    masked_v: torch.Tensor | None = None
    masked_c: torch.Tensor | None = None


class VisualTactileEncoder(nn.Module):
    """F_eta(V_{t-H+1:t}, T_{t-H+1:t}) -> (z^VT, h_v, h_c)."""

    def __init__(self, cfg: PriorConfig):
        super().__init__()
        self.cfg = cfg
        d, h = cfg.dim, cfg.history
        self.patch_embed = nn.Conv2d(3, d, cfg.patch, stride=cfg.patch)
        self.tactile_weight = nn.Parameter(torch.randn(NUM_FINGERS, d) * 0.02)  # per-finger Linear(1, d)
        self.finger_embed = nn.Parameter(torch.randn(NUM_FINGERS, d) * 0.02)
        self.spatial_embed = nn.Parameter(torch.randn(cfg.num_patches, d) * 0.02)
        self.time_embed = nn.Parameter(torch.randn(h, d) * 0.02)
        self.modality_embed = nn.Parameter(torch.randn(2, d) * 0.02)
        self.blocks = transformer(d, cfg.depth, cfg.heads, cfg.mlp_ratio, cfg.dropout)
        self.norm = nn.LayerNorm(d)

    def check_inputs(self, rgb: torch.Tensor, tactile: torch.Tensor) -> None:
        c = self.cfg
        want = (c.history, 3, c.image_size, c.image_size)
        if rgb.dim() != 5 or tuple(rgb.shape[1:]) != want:
            raise ValueError(f"rgb: expected shape [B,{','.join(map(str, want))}], got {list(rgb.shape)}")
        if rgb.dtype != torch.uint8:
            raise ValueError(f"rgb: expected dtype uint8, got {rgb.dtype}")
        if tuple(tactile.shape) != (rgb.shape[0], c.history, NUM_FINGERS):
            raise ValueError(
                f"tactile: expected shape [{rgb.shape[0]},{c.history},{NUM_FINGERS}], "
                f"got {list(tactile.shape)}"
            )

    def tokens(self, rgb: torch.Tensor, tactile: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Embedded tokens: image [B, H*N, d], tactile [B, H*5, d]."""
        b, h = rgb.shape[:2]
        x = self.patch_embed(normalize_rgb(rgb).flatten(0, 1))  # [B*H, d, g, g]
        x = x.flatten(2).transpose(1, 2).reshape(b, h, -1, self.cfg.dim)
        x = x + self.spatial_embed + self.time_embed[:, None] + self.modality_embed[0]
        c = tactile.float()[..., None] * self.tactile_weight + self.finger_embed  # [B, H, 5, d]
        c = c + self.time_embed[:, None] + self.modality_embed[1]
        return x.flatten(1, 2), c.flatten(1, 2)

    def forward(
        self,
        rgb: torch.Tensor,
        tactile: torch.Tensor,
        *,
        mask: bool = False,
        generator: torch.Generator | None = None,
    ) -> EncoderOutput:
        """rgb [B, H, 3, S, S] uint8, tactile [B, H, 5] {0,1}; ``mask`` applies the config's MAE ratios."""
        self.check_inputs(rgb, tactile)
        tok_v, tok_c = self.tokens(rgb, tactile)
        out = EncoderOutput(z=tok_v, h_v=tok_v, h_c=tok_c)
        if mask:
            b = rgb.shape[0]
            out.keep_v, out.masked_v = random_masking(
                b, tok_v.shape[1], self.cfg.mask_image, rgb.device, generator
            )
            out.keep_c, out.masked_c = random_masking(
                b, tok_c.shape[1], self.cfg.mask_tactile, rgb.device, generator
            )
            tok_v, tok_c = gather_tokens(tok_v, out.keep_v), gather_tokens(tok_c, out.keep_c)
        nv = tok_v.shape[1]
        y = self.norm(self.blocks(torch.cat([tok_v, tok_c], dim=1)))
        out.h_v, out.h_c = y[:, :nv], y[:, nv:]
        out.z = y.mean(dim=1)
        return out
