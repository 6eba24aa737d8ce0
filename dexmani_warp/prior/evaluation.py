"""Evaluation of a prior on held-out recordings, and the energy landscape of one frame.

Works with a training ``PriorModel`` or a ``FrozenPrior`` (both expose ``encode``, ``energy`` and
``magnitude_of``). Metrics over valid frames (not stationary / degenerate):

- ``rank_acc``: the demonstrated direction has the lowest energy among the K+1 candidates (training sampler)
- ``reversed_acc``: E(v+ | d) < E(-v+ | d)
- ``flipped_d_acc``: E(-v+ | -d) < E(v+ | -d): with the turn sense flipped the prior prefers the mirrored
  change (the demonstrations of one sense are the other's, traversed backwards)
- ``energy_gap``: mean energy of 8 random unit directions minus E(v+) (energy units; τ = 0.1 scale)
- ``magnitude_mae``: |alpha_hat - alpha| over all frames
"""

from __future__ import annotations

import math

import torch

from .config import PriorConfig
from .model import select_targets
from .negatives import KIND_RANDOM, negative_kinds, random_unit, sample_negatives


@torch.no_grad()
def evaluate_prior(
    prior, data, *, batch_size: int = 512, device="cpu", max_batches: int | None = None, seed: int = 0
) -> dict[str, float]:
    """Metrics of ``prior`` on ``data`` (anything with ``batches(batch_size, device, shuffle=False)``)."""
    cfg: PriorConfig = prior.config if hasattr(prior, "config") else prior.cfg
    was_training = prior.training
    prior.eval()
    g = torch.Generator(device=device).manual_seed(seed)
    kinds = negative_kinds(cfg.negatives).to(device)
    sums: dict[str, float] = {}
    n_all = n_valid = 0
    for i, batch in enumerate(data.batches(batch_size, device, shuffle=False)):
        if max_batches is not None and i >= max_batches:
            break
        tg = select_targets(cfg, batch)
        z = prior.encode(batch["rgb"], batch["tactile"].float())
        n_all += z.shape[0]
        valid = tg.valid
        n_valid += int(valid.sum())

        def add(key: str, values: torch.Tensor) -> None:
            sums[key] = sums.get(key, 0.0) + float(values.sum())

        if getattr(prior, "magnitude", None) is not None:
            add("magnitude_mae", (prior.magnitude_of(z, tg.m, batch["d"]) - tg.alpha).abs())
        if getattr(prior, "energy_head", None) is not None and bool(valid.any()):
            zv, m, d, vp = z[valid], tg.m[valid], batch["d"][valid], tg.v_pos[valid].float()
            neg = sample_negatives(vp, cfg.negatives, valid=None, generator=g)
            rnd = random_unit((vp.shape[0], 8), vp.shape[1], device, g)
            e = prior.energy(torch.cat([vp[:, None], neg, rnd], 1), zv, m, d)
            e_pos, e_neg, e_rnd = e[:, 0], e[:, 1 : 1 + len(kinds)], e[:, 1 + len(kinds) :]
            add("rank_acc", (e_neg.min(1).values > e_pos).float())
            add("reversed_acc", (e_neg[:, 0] > e_pos).float())
            add("energy_gap", e_rnd.mean(1) - e_pos)
            add("random_neg_acc", (e_neg[:, kinds == KIND_RANDOM].min(1).values > e_pos).float())
            e_flip = prior.energy(torch.stack([vp, -vp], 1), zv, m, -d)
            add("flipped_d_acc", (e_flip[:, 1] < e_flip[:, 0]).float())
    prior.train(was_training)
    out = {"frames": float(n_all), "valid_frames": float(n_valid)}
    for k, v in sums.items():
        out[k] = v / max(n_all if k == "magnitude_mae" else n_valid, 1)
    return out


def landscape_basis(v_pos: torch.Tensor, spread: torch.Tensor | None = None) -> torch.Tensor:
    """Orthonormal [3, Dd] basis (v+, u1, u2): u1, u2 = top principal directions of ``spread`` [N, Dd]
    (e.g. demonstrated directions of the split) orthogonal to v+; random if not given."""
    dd = v_pos.shape[0]
    v = v_pos / v_pos.norm()
    if spread is None or spread.shape[0] < 3:
        spread = torch.randn(16, dd, generator=torch.Generator().manual_seed(0), dtype=v.dtype).to(v)
    x = spread - (spread @ v)[:, None] * v
    _, _, vt = torch.linalg.svd(x - x.mean(0), full_matrices=False)
    u1 = vt[0] - (vt[0] @ v) * v
    u1 = u1 / u1.norm()
    u2 = vt[1] - (vt[1] @ v) * v - (vt[1] @ u1) * u1
    return torch.stack([v, u1, u2 / u2.norm()])


@torch.no_grad()
def energy_landscape(
    prior, z: torch.Tensor, m: torch.Tensor, d: torch.Tensor, basis: torch.Tensor, resolution: int = 91
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Energy over the unit 2-sphere spanned by ``basis`` [3, Dd] (row 0 = v+) for one frame.

    z [1, z_dim], m [1, Dd], d [1, 3]. Direction(θ, φ) = cos φ (cos θ b0 + sin θ b1) + sin φ b2, so v+ sits at
    (0, 0) and -v+ at (±π, 0). Returns θ [R2] and φ [R] (rad) and E [R, R2] with R2 = 2R - 1.
    """
    theta = torch.linspace(-math.pi, math.pi, 2 * resolution - 1, device=z.device)
    phi = torch.linspace(-math.pi / 2, math.pi / 2, resolution, device=z.device)
    ph, th = torch.meshgrid(phi, theta, indexing="ij")
    coeff = torch.stack([ph.cos() * th.cos(), ph.cos() * th.sin(), ph.sin()], -1).reshape(-1, 3)
    v = (coeff @ basis.to(z)).unsqueeze(0)  # [1, R*R2, Dd]
    return theta, phi, prior.energy(v, z, m, d).reshape(ph.shape)
