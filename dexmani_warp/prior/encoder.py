"""Visual-tactile encoder F_eta: RGB-history patch tokens + 5 finger contact tokens, transformer fusion.

Token layout (per sample): ``H*N`` image tokens (frame-major, row-major patches) followed by ``H*5`` tactile
tokens (frame-major, fingers thumb..little). Every token gets a modality and a time embedding; image tokens a
spatial one, tactile tokens a per-finger one. MAE-style masking keeps a random subset of each modality; the
fused representation ``z`` is the mean of the visible output tokens (all tokens at inference).

Cost at RL scale (8192 envs x 168 tokens of width 192; docs/policy.md, "Vision: the camera and encoder"): the
uint8 frames are cast once to the compute dtype and the ``(x / 255 - mean) / std`` normalisation is folded
into the patch embedding's weights, so no float copy of the frames is made; attention runs through
``F.scaled_dot_product_attention`` (flash attention on CUDA in bf16). ``time_index`` lets the frames come in
any storage order (a ring buffer): besides the time embedding the encoder has no notion of order (attention
is permutation-equivariant and z is a mean over tokens).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .config import PriorConfig

NUM_FINGERS = 5
PIXEL_MEAN = 0.5  # after /255
PIXEL_STD = 0.25


def normalize_rgb(rgb: torch.Tensor) -> torch.Tensor:
    """uint8 [..., 3, S, S] -> float32 roughly zero-mean, unit-scale (the MAE reconstruction target)."""
    return (rgb.float() / 255.0 - PIXEL_MEAN) / PIXEL_STD


def patchify(img: torch.Tensor, patch: int) -> torch.Tensor:
    """[B, H, 3, S, S] (any dtype) -> [B, H*N, 3*P*P] (frame-major, row-major patches, channel-last)."""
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


def layer_forward(layer: nn.TransformerEncoderLayer, x: torch.Tensor) -> torch.Tensor:
    """A pre-norm GELU encoder layer on x [B, T, d] with the layer's own parameters, its attention through
    ``F.scaled_dot_product_attention``: the function ``layer(x)`` computes (tests/prior/test_encoder.py)."""
    att = layer.self_attn
    b, t, d = x.shape
    h = att.num_heads
    qkv = F.linear(layer.norm1(x), att.in_proj_weight, att.in_proj_bias)
    q, k, v = qkv.view(b, t, 3, h, d // h).permute(2, 0, 3, 1, 4).unbind(0)  # [B, heads, T, d/heads] each
    p = att.dropout if layer.training else 0.0
    y = F.scaled_dot_product_attention(q, k, v, dropout_p=p).transpose(1, 2).reshape(b, t, d)
    x = x + layer.dropout1(att.out_proj(y))
    return x + layer.dropout2(layer.linear2(layer.dropout(F.gelu(layer.linear1(layer.norm2(x))))))


class Transformer(nn.TransformerEncoder):
    """torch's ``TransformerEncoder`` of pre-norm GELU layers (same parameters, initialisation and state_dict
    keys, so every saved prior loads unchanged), run as explicit ops around
    ``F.scaled_dot_product_attention``: one fused attention kernel instead of ``nn.MultiheadAttention``'s
    path, and plain tensor ops that ``torch.compile`` fuses and a CUDA graph records."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        for layer in self.layers:
            x = layer_forward(layer, x)
        return x


def transformer(dim: int, depth: int, heads: int, mlp_ratio: float, dropout: float) -> Transformer:
    """Pre-norm ViT-style transformer stack (torch's layers and initialisation, SDPA attention)."""
    layer = nn.TransformerEncoderLayer(
        dim, heads, int(dim * mlp_ratio), dropout, activation="gelu", batch_first=True, norm_first=True
    )
    return Transformer(layer, depth, enable_nested_tensor=False)


def compute_dtype(device: torch.device) -> torch.dtype:
    """The dtype matmuls on ``device`` run in here: the autocast dtype inside autocast, else float32."""
    if torch.is_autocast_enabled(device.type):
        return torch.get_autocast_dtype(device.type)
    return torch.float32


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

    def check_inputs(
        self, rgb: torch.Tensor, tactile: torch.Tensor, time_index: torch.Tensor | None = None
    ) -> None:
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
        if time_index is not None and (
            tuple(time_index.shape) != (c.history,) or time_index.dtype not in (torch.int32, torch.int64)
        ):
            raise ValueError(
                f"time_index: expected an integer tensor of shape [{c.history}], "
                f"got {time_index.dtype} {list(time_index.shape)}"
            )

    def patch_weights(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The patch embedding with the pixel normalisation folded in: W' [d, P*P*3] (patchify order) and
        b' [d], so that ``W' x + b' = conv(W, (x / 255 - PIXEL_MEAN) / PIXEL_STD) + b`` for 0..255 pixels."""
        w = self.patch_embed.weight  # [d, 3, P, P]
        bias = self.patch_embed.bias - (PIXEL_MEAN / PIXEL_STD) * w.sum((1, 2, 3))
        return w.permute(0, 2, 3, 1).flatten(1) / (255.0 * PIXEL_STD), bias

    def tokens(
        self, rgb: torch.Tensor, tactile: torch.Tensor, time_index: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Embedded tokens: image [B, H*N, d], tactile [B, H*5, d].

        ``time_index`` [H] int: the time-embedding row of each stored frame (default: frame h is row h,
        oldest first); a ring buffer passes ``(slot - oldest) mod H``.
        """
        b, h = rgb.shape[:2]
        w, bias = self.patch_weights()
        # uint8 -> compute dtype once (0..255 is exact in bf16); the normalisation lives in w and bias
        x = F.linear(patchify(rgb, self.cfg.patch).to(compute_dtype(rgb.device)), w, bias)  # [B, H*N, d]
        te = self.time_embed if time_index is None else self.time_embed[time_index]  # [H, d]
        x = x.view(b, h, -1, self.cfg.dim) + self.spatial_embed + te[:, None] + self.modality_embed[0]
        c = tactile.float()[..., None] * self.tactile_weight + self.finger_embed  # [B, H, 5, d]
        c = c + te[:, None] + self.modality_embed[1]
        return x.flatten(1, 2), c.flatten(1, 2)

    def z(
        self, rgb: torch.Tensor, tactile: torch.Tensor, time_index: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Unmasked inference, no input checks: rgb [B, H, 3, S, S] uint8, tactile [B, H, 5] -> z [B, d]."""
        tok_v, tok_c = self.tokens(rgb, tactile, time_index)
        return self.norm(self.blocks(torch.cat([tok_v, tok_c], dim=1))).mean(dim=1)

    def forward(
        self,
        rgb: torch.Tensor,
        tactile: torch.Tensor,
        *,
        mask: bool = False,
        generator: torch.Generator | None = None,
        time_index: torch.Tensor | None = None,
    ) -> EncoderOutput:
        """rgb [B, H, 3, S, S] uint8, tactile [B, H, 5] {0,1}; ``mask`` applies the config's MAE ratios."""
        self.check_inputs(rgb, tactile, time_index)
        tok_v, tok_c = self.tokens(rgb, tactile, time_index)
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
