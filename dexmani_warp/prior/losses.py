"""Loss terms of L_pre = λ_rec L_rec + λ_pred L_pred + λ_dir L_dir + λ_α L_α + λ_E L_E (paper eq. 11-13).

Every masked term takes a ``weight`` [B] (1 = counts, 0 = excluded) and returns the mean over counted rows
(0 when none count), so stationary / degenerate frames drop out of the directional terms cleanly.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def masked_mean(x: torch.Tensor, weight: torch.Tensor | None) -> torch.Tensor:
    """Mean of x [B] over rows with weight > 0 (weighted); 0 if the weights sum to 0."""
    x = x.float()
    if weight is None:
        return x.mean()
    w = weight.to(x.dtype)
    return (x * w).sum() / w.sum().clamp_min(1.0)


def info_nce(energy: torch.Tensor, tau: float, weight: torch.Tensor | None = None) -> torch.Tensor:
    """Contrastive energy loss: energy [B, 1+K] with the positive in column 0.

    ``-log( exp(-E+/τ) / Σ_v exp(-E_v/τ) )`` averaged over counted rows.
    """
    logits = -energy.float() / tau
    nll = torch.logsumexp(logits, dim=1) - logits[:, 0]
    return masked_mean(nll, weight)


def reconstruction_loss(pred: torch.Tensor, target: torch.Tensor, masked: torch.Tensor) -> torch.Tensor:
    """MSE over masked tokens only: pred/target [B, n, C] or [B, n], masked [B, n] bool."""
    err = (pred.float() - target.float()) ** 2
    if err.dim() == 3:
        err = err.mean(-1)
    m = masked.float()
    return (err * m).sum() / m.sum().clamp_min(1.0)


def direction_loss(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """1 - cos(pred, target), pred/target [B, Dd]."""
    return masked_mean(1.0 - F.cosine_similarity(pred.float(), target.float(), dim=-1), weight)


def magnitude_loss(alpha_hat: torch.Tensor, alpha: torch.Tensor) -> torch.Tensor:
    """L1 on the log-magnitude alpha = log(1 + |m_{t+Δ} - m_t|), [B]."""
    return (alpha_hat.float() - alpha.float()).abs().mean()


def prediction_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """MSE of the future descriptors (both standardised): [B, horizon, Dd]."""
    return F.mse_loss(pred.float(), target.float())
