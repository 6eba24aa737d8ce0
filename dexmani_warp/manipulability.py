"""Contact-conditioned rotational manipulability: the torch/numpy API over ``kernels/manipulability.py``.

``contact_manipulability`` gives M_w and m = vech(log M_w) for one configuration per env;
``candidate_manipulability_change`` scores K candidate joint displacements per env in one launch
(paper Eq. 9: v_hat = (m(a) - m_t) / (|m(a) - m_t| + eps)). Inputs are torch tensors (any device, used
zero-copy when float32 and contiguous) or numpy arrays (-> torch CPU); outputs are torch tensors on the
inputs' device. Math and numerics: docs/kernels.md.
"""

from __future__ import annotations

import torch
import warp as wp

from dexmani_warp.interop import (
    as_bool_mask,
    as_tensor,
    check_finite,
    check_positive,
    check_shape,
    init_warp,
    same_device,
    warp_device,
    warp_stream,
)
from dexmani_warp.kernels.manipulability import (
    candidate_manipulability_kernel,
    contact_manipulability_kernel,
    vec6f,
)

__all__ = ["contact_manipulability", "candidate_manipulability_change"]


def _common(p, J, active, joint_scale, others: dict, validate: bool):
    """Convert and check the shared inputs; returns (tensors dict, B, D, device)."""
    raw = {"p": as_tensor(p, "p"), "J": as_tensor(J, "J"), "active": as_tensor(active, "active")}
    for name, x in others.items():
        if x is not None:
            raw[name] = as_tensor(x, name)
    if joint_scale is not None:
        raw["joint_scale"] = as_tensor(joint_scale, "joint_scale")
    device = same_device(raw)
    t = {n: x.to(torch.float32).contiguous() for n, x in raw.items() if n != "active"}
    t["active"] = as_bool_mask(raw["active"], "active")
    check_shape(t["p"], "p", ("B", 5, 3))
    B = t["p"].shape[0]
    check_shape(t["J"], "J", (B, 5, 3, "D"))
    D = t["J"].shape[3]
    if D < 1:
        raise ValueError("J: needs at least one joint column (D >= 1), got D = 0")
    check_shape(t["active"], "active", (B, 5))
    if joint_scale is None:
        t["joint_scale"] = torch.ones(1, D, dtype=torch.float32, device=device)
    else:
        h = t["joint_scale"]
        if h.dim() == 1:
            h = h.unsqueeze(0)
        if h.dim() != 2 or h.shape[1] != D or h.shape[0] not in (1, B):
            raise ValueError(
                f"joint_scale: expected shape [{D}] or [{B},{D}], got {list(t['joint_scale'].shape)}"
            )
        t["joint_scale"] = h.contiguous()
    if validate:
        for n, x in t.items():
            check_finite(x, n)
        if bool((t["joint_scale"] < 0).any()):
            raise ValueError("joint_scale: H = diag(joint_scale) must be >= 0")
    return t, B, D, device


def contact_manipulability(
    p,
    J,
    active,
    *,
    eps_m: float = 1e-3,
    lambda_g: float = 1e-4,
    joint_scale=None,
    validate: bool = True,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Rotational manipulability of the active contacts.

    Args:
        p: [B, 5, 3] contact positions, m, wrist frame (slots thumb..little).
        J: [B, 5, 3, D] contact position Jacobians, m/rad, wrist frame (any D >= 1).
        active: [B, 5] bool contact mask; inactive slots are ignored entirely.
        eps_m: regulariser, M = ... + eps_m I (> 0).
        lambda_g: damping of the grasp pseudoinverse G+ = G^T (G G^T + lambda_g I)^-1 (> 0).
        joint_scale: H = diag(joint_scale), [D] or [B, D], >= 0; default I.
        validate: check for NaN/Inf and negative joint_scale (one host sync); pass False in hot loops.

    Returns:
        M [B, 3, 3] float32 (SPD, eigenvalues >= eps_m) and m [B, 6] float32 Mandel vech of log M.
    """
    eps_m = check_positive(eps_m, "eps_m")
    lambda_g = check_positive(lambda_g, "lambda_g")
    t, B, _D, device = _common(p, J, active, joint_scale, {}, validate)
    M = torch.empty(B, 3, 3, dtype=torch.float32, device=device)
    m = torch.empty(B, 6, dtype=torch.float32, device=device)
    if B == 0:
        return M, m
    init_warp()
    wp.launch(
        contact_manipulability_kernel,
        dim=B,
        inputs=[
            wp.from_torch(t["p"], dtype=wp.vec3),
            wp.from_torch(t["J"]),
            wp.from_torch(t["active"], dtype=wp.bool),
            wp.from_torch(t["joint_scale"]),
            eps_m,
            lambda_g,
        ],
        outputs=[wp.from_torch(M, dtype=wp.mat33), wp.from_torch(m, dtype=vec6f)],
        device=warp_device(M),
        stream=warp_stream(device),
    )
    return M, m


def candidate_manipulability_change(
    p,
    J,
    J_cand,
    u,
    active,
    *,
    m_t=None,
    eps_m: float = 1e-3,
    lambda_g: float = 1e-4,
    stationary: float = 1e-4,
    joint_scale=None,
    eps_dir: float = 1e-8,
    validate: bool = True,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Manipulability change induced by K candidate joint displacements per env (all B x K in one launch).

    Candidate contacts are p + J u (the current active set is kept); their Jacobians are ``J_cand``.

    Args:
        p: [B, 5, 3] current contact positions, m, wrist frame.
        J: [B, 5, 3, D] current contact Jacobians, m/rad.
        J_cand: [B, K, 5, 3, D] contact Jacobians at the candidate configurations q + u, m/rad.
        u: [B, K, D] candidate joint displacements q_tar(a) - q, rad.
        active: [B, 5] bool contact mask (shared by the K candidates).
        m_t: [B, 6] current descriptor; default ``contact_manipulability(p, J, active)``, same options.
        eps_m, lambda_g, joint_scale, validate: as in :func:`contact_manipulability`.
        stationary: candidates with |m(a) - m_t| < stationary are flagged invalid (>= 0).
        eps_dir: epsilon of the normalisation v_hat = dm / (|dm| + eps_dir) (> 0).

    Returns:
        m_a [B, K, 6], v_hat [B, K, 6] (unit unless dm ~ 0) and valid [B, K] bool
        (False where |dm| < stationary or fewer than two contacts are active).
    """
    eps_m = check_positive(eps_m, "eps_m")
    lambda_g = check_positive(lambda_g, "lambda_g")
    stationary = check_positive(stationary, "stationary", allow_zero=True)
    eps_dir = check_positive(eps_dir, "eps_dir")
    others = {"J_cand": J_cand, "u": u, "m_t": m_t}
    t, B, D, device = _common(p, J, active, joint_scale, others, validate)
    check_shape(t["u"], "u", (B, "K", D))
    K = t["u"].shape[1]
    check_shape(t["J_cand"], "J_cand", (B, K, 5, 3, D))
    if m_t is None:
        _, m_now = contact_manipulability(
            t["p"],
            t["J"],
            t["active"],
            eps_m=eps_m,
            lambda_g=lambda_g,
            joint_scale=t["joint_scale"],
            validate=False,
        )
    else:
        check_shape(t["m_t"], "m_t", (B, 6))
        m_now = t["m_t"]
    m_a = torch.empty(B, K, 6, dtype=torch.float32, device=device)
    v_hat = torch.empty(B, K, 6, dtype=torch.float32, device=device)
    valid = torch.empty(B, K, dtype=torch.bool, device=device)
    if B == 0 or K == 0:
        return m_a, v_hat, valid
    init_warp()
    wp.launch(
        candidate_manipulability_kernel,
        dim=(B, K),
        inputs=[
            wp.from_torch(t["p"], dtype=wp.vec3),
            wp.from_torch(t["J"]),
            wp.from_torch(t["J_cand"].view(B * K, 5, 3, D)),
            wp.from_torch(t["u"]),
            wp.from_torch(t["active"], dtype=wp.bool),
            wp.from_torch(t["joint_scale"]),
            wp.from_torch(m_now, dtype=vec6f),
            eps_m,
            lambda_g,
            stationary,
            eps_dir,
        ],
        outputs=[
            wp.from_torch(m_a, dtype=vec6f),
            wp.from_torch(v_hat, dtype=vec6f),
            wp.from_torch(valid, dtype=wp.bool),
        ],
        device=warp_device(m_a),
        stream=warp_stream(device),
    )
    return m_a, v_hat, valid
