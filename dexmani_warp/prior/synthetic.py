"""Random dataset-shaped batches for benchmarks and tests (same keys, shapes and dtypes as
``HumanWindowDataset.batches``), with a learnable link between observation and target direction.

The demonstrated direction v+ is a fixed function of the last tactile frame and the task axis, and images
carry a brightness pattern tied to the same contacts, so a working model can beat chance quickly.
"""

from __future__ import annotations

import torch

from .config import ACTION_DIM, MANIP_DIM, PriorConfig


def _unit(x: torch.Tensor) -> torch.Tensor:
    return x / x.norm(dim=-1, keepdim=True).clamp_min(1e-12)


def synthetic_batch(
    cfg: PriorConfig, batch_size: int, device="cpu", generator: torch.Generator | None = None
) -> dict[str, torch.Tensor]:
    """One batch dict [B, ...] for ``cfg`` (image size, history, horizon); see docs/architecture.md."""
    b, h, s = batch_size, cfg.history, cfg.image_size
    g = generator if generator is not None else torch.Generator().manual_seed(0)
    fixed = torch.Generator().manual_seed(1234)  # the "physics" linking contacts to directions
    proj_m = torch.randn(5 + 3, MANIP_DIM, generator=fixed)
    proj_a = torch.randn(5 + 3, ACTION_DIM, generator=fixed)

    tactile = (torch.rand(b, h, 5, generator=g) < 0.5).float()
    d = _unit(torch.randn(b, 3, generator=g))
    feat = torch.cat([tactile[:, -1] * 2 - 1, d], dim=1)  # [B, 8]
    v_pos = _unit(feat @ proj_m + 0.05 * torch.randn(b, MANIP_DIM, generator=g))
    a_dir = _unit(feat @ proj_a + 0.05 * torch.randn(b, ACTION_DIM, generator=g))
    alpha = 0.05 + 0.1 * tactile[:, -1].sum(1) / 5
    m_t = torch.randn(b, MANIP_DIM, generator=g) * 0.5 - 3.0
    action = torch.randn(b, ACTION_DIM, generator=g) * 0.3
    steps = torch.arange(1, cfg.horizon + 1).float()[None, :, None]
    rgb = torch.randint(0, 64, (b, h, 3, s, s), generator=g, dtype=torch.int64)
    rgb = rgb + (tactile.sum(-1) * 30)[..., None, None, None].long()  # contacts brighten the frame
    stationary = torch.rand(b, generator=g) < 0.1
    degenerate = tactile[:, -1].sum(1) < 2
    batch = {
        "rgb": rgb.clamp(0, 255).to(torch.uint8),
        "tactile": tactile,
        "m_t": m_t,
        "d": d,
        "v_pos": v_pos,
        "alpha": alpha,
        "stationary": stationary,
        "degenerate": degenerate,
        "fixed_contacts": torch.ones(b, dtype=torch.bool),
        "m_future": m_t[:, None] + steps * (torch.expm1(alpha) / 4)[:, None, None] * v_pos[:, None],
        "action": action,
        "action_future": action[:, None] + steps * 0.02 * a_dir[:, None],
        "a_dir": a_dir,
        "a_alpha": alpha,
        "a_stationary": stationary,
        "object_id": torch.randint(0, 4, (b,), generator=g),
        "recording": torch.randint(0, 8, (b,), generator=g),
        "t": torch.randint(0, 200, (b,), generator=g),
    }
    return {k: v.to(device) for k, v in batch.items()}


class SyntheticWindows:
    """A fixed set of ``n`` synthetic windows with the ``HumanWindowDataset.batches`` interface."""

    def __init__(self, cfg: PriorConfig, n: int, seed: int = 0):
        self.data = synthetic_batch(cfg, n, "cpu", torch.Generator().manual_seed(seed))
        self.n = n

    def __len__(self) -> int:
        return self.n

    def batches(self, batch_size: int, device="cpu", shuffle: bool = True, generator=None):
        """Yield dicts of [<=batch_size, ...] tensors on ``device``."""
        order = torch.randperm(self.n, generator=generator) if shuffle else torch.arange(self.n)
        for i in range(0, self.n, batch_size):
            idx = order[i : i + batch_size]
            yield {k: v[idx].to(device) for k, v in self.data.items()}
