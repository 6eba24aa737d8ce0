"""Motion-quality metrics of the paper's Table 4: LDLJ and SPARC (via ``monalysa``) and the TCI.

- SPARC (Balasubramanian et al. 2015) of a speed profile; higher (closer to 0) is smoother.
- LDLJ (Hogan & Sternad 2009) of a velocity profile; higher is smoother.
- TCI (Chiu 1988) along the task axis d for the rotational manipulability M_w: the velocity transmission ratio
  alpha_d = (d^T M^-1 d)^(-1/2). The paper reports a scale-free index in [0, 1] without its normalisation; we
  use ``tci = alpha_d^2 / lambda_max(M)``: 1 when d is the axis of largest rotational capability, -> 0 when
  the hand cannot turn the object about d. ``chiu_index`` gives the raw weighted sum form.

Signals (our choice, also used by the evaluation code): object angular speed about d for the robot rollouts
and fingertip speed in the wrist frame for human data, sampled at the control / recording rate.
``rotation_smoothness`` is the per-episode pair (LDLJ, SPARC) of ``train/evaluate.py``; ``tci`` also takes
torch tensors (batched, on their device) for the per-step TCI of a rollout (protocol: docs/evaluation.md).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from monalysa.quality.smoothness import log_dimensionless_jerk
from monalysa.quality.smoothness import sparc as _sparc

__all__ = ["sparc", "ldlj", "speed", "rotation_smoothness", "transmission_ratios", "tci", "chiu_index"]


def _as_np(x, name: str) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    a = np.asarray(x, dtype=np.float64)
    if not np.isfinite(a).all():
        raise ValueError(f"{name}: contains NaN or Inf")
    return a


def _check_fs(fs: float) -> float:
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"fs: sampling rate must be > 0 Hz, got {fs}")
    return float(fs)


def speed(positions, fs: float) -> np.ndarray:
    """Speed profile [T-1] (units/s) of positions [T,3] or [T,D] by finite differences at rate fs (Hz)."""
    p = _as_np(positions, "positions")
    if p.ndim != 2 or p.shape[0] < 2:
        raise ValueError(f"positions: expected [T,D] with T >= 2, got {list(p.shape)}")
    return np.linalg.norm(np.diff(p, axis=0), axis=1) * _check_fs(fs)


def sparc(speed_profile, fs: float, *, padlevel: int = 4, fc: float = 10.0, amp_th: float = 0.05) -> float:
    """Spectral arc length of a speed profile [T] (>= 0) sampled at fs Hz (monalysa implementation)."""
    v = _as_np(speed_profile, "speed_profile")
    if v.ndim != 1 or v.size < 4:
        raise ValueError(f"speed_profile: expected a 1-D profile with >= 4 samples, got {list(v.shape)}")
    if v.max() <= 0:
        raise ValueError("speed_profile: all zero (no movement), SPARC is undefined")
    return float(_sparc(v, _check_fs(fs), padlevel=padlevel, fc=fc, amp_th=amp_th)[0])


def ldlj(velocity, fs: float) -> float:
    """Log dimensionless jerk of a velocity profile [T] or [T,D] at fs Hz (monalysa, data_type='vel')."""
    v = _as_np(velocity, "velocity")
    v = v[:, None] if v.ndim == 1 else v
    if v.ndim != 2 or v.shape[0] < 4:
        raise ValueError(f"velocity: expected [T] or [T,D] with T >= 4, got {list(v.shape)}")
    if not np.abs(v).max() > 0:
        raise ValueError("velocity: all zero (no movement), LDLJ is undefined")
    return float(log_dimensionless_jerk(v, _check_fs(fs), data_type="vel"))


def rotation_smoothness(omega, fs: float) -> tuple[float, float]:
    """(LDLJ, SPARC) of one episode's angular velocity about the task axis ``omega`` [T] rad/s at fs Hz.

    LDLJ of the signed velocity profile, SPARC of the speed |omega|. Both are NaN where they are undefined:
    fewer than 4 samples or no motion at all (an episode in which the object never turned).
    """
    w = _as_np(omega, "omega")
    if w.ndim != 1:
        raise ValueError(f"omega: expected a 1-D profile [T], got {list(w.shape)}")
    _check_fs(fs)
    if w.size < 4 or not np.abs(w).max() > 0:
        return float("nan"), float("nan")
    return ldlj(w, fs), sparc(np.abs(w), fs)


def _spd(M, name="M") -> np.ndarray:
    A = _as_np(M, name)
    if A.shape[-2:] != (3, 3):
        raise ValueError(f"{name}: expected [...,3,3], got {list(A.shape)}")
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    if (np.linalg.eigvalsh(A)[..., 0] <= 0).any():
        raise ValueError(f"{name}: must be positive definite")
    return A


def _unit(d, shape) -> np.ndarray:
    u = np.broadcast_to(_as_np(d, "d"), shape[:-2] + (3,))
    n = np.linalg.norm(u, axis=-1, keepdims=True)
    if (n < 1e-12).any():
        raise ValueError("d: task axis must be non-zero")
    return u / n


def transmission_ratios(M, d) -> tuple[np.ndarray, np.ndarray]:
    """Chiu's ratios along unit d for SPD M [...,3,3]: velocity alpha = (d^T M^-1 d)^-1/2, force beta =
    (d^T M d)^-1/2, each [...]."""
    A = _spd(M)
    u = _unit(d, A.shape)
    alpha = np.einsum("...i,...i->...", u, np.linalg.solve(A, u[..., None])[..., 0]) ** -0.5
    beta = np.einsum("...i,...ij,...j->...", u, A, u) ** -0.5
    return alpha, beta


def tci(M, d=(0.0, 0.0, 1.0)):
    """Task compatibility index in (0, 1] for M_w [...,3,3] and task axis d [3] or [...,3]: alpha_d^2 /
    lambda_max(M). numpy in, numpy out; torch tensors in (same device), a float32 tensor [...] out, computed
    in float64 without validation (hot loop: M from ``contact_manipulability`` is SPD by construction)."""
    if isinstance(M, torch.Tensor):
        A = 0.5 * (M + M.transpose(-1, -2)).double()
        u = torch.as_tensor(d, device=A.device).double().expand(*A.shape[:-2], 3)
        u = u / u.norm(dim=-1, keepdim=True)
        alpha2 = 1.0 / (u * torch.linalg.solve(A, u[..., None])[..., 0]).sum(-1)
        return (alpha2 / torch.linalg.eigvalsh(A)[..., -1]).float()
    A = _spd(M)
    alpha, _ = transmission_ratios(A, d)
    return alpha**2 / np.linalg.eigvalsh(A)[..., -1]


def chiu_index(
    M,
    velocity_dirs: Sequence[tuple[Sequence[float], int]] = (),
    force_dirs: Sequence[tuple[Sequence[float], int]] = (),
) -> np.ndarray:
    """Chiu's c = sum_i alpha_i^(2 s_i) + sum_j beta_j^(2 s_j); dirs are (u, s) with s = +1 to maximise the
    ratio along u, -1 where precision is needed."""
    A = _spd(M)
    c = np.zeros(A.shape[:-2])
    for u, s in velocity_dirs:
        c = c + transmission_ratios(A, u)[0] ** (2 * s)
    for u, s in force_dirs:
        c = c + transmission_ratios(A, u)[1] ** (2 * s)
    return c
