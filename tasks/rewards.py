"""Reward terms of the three tasks (supplement §4.1), as pure torch functions of the task state.

Angles are *task angles*: unwrapped rotation since reset about the task axis, positive in the task's turn
sense, so the same formulas serve the counter-clockwise cap and the clockwise faucet.
"""

from __future__ import annotations

import torch

from .cfg import CapRewardCfg, RotateRewardCfg


def revolute_reward(
    theta: torch.Tensor,
    theta_dot: torch.Tensor,
    tip_pos: torch.Tensor,
    tip_target: torch.Tensor,
    active: torch.Tensor,
    touching: torch.Tensor,
    success: torch.Tensor,
    cfg: CapRewardCfg,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Unscrew Cap / Turn Faucet reward ``λ1 r_p + λ2 r_v + λ3 r_d + λ4 r_s``.

    theta, theta_dot [N] rad, rad/s (task sense); tip_pos, tip_target [N,5,3] m (same frame); active [5] bool
    (slots the hand has); touching [N] bool (any fingertip in contact); success [N] bool.
    ``cfg.touch_gate`` zeroes r_v where θ̇ > 0 without contact (Unscrew Cap); the faucet runs ungated.
    Returns the reward [N] and the weighted terms.
    """
    r_p = torch.clamp(theta, max=cfg.pos_clip)
    r_v = torch.clamp(theta_dot, -cfg.vel_clip, cfg.vel_clip)
    if cfg.touch_gate:
        r_v = torch.where((theta_dot > 0) & ~touching, torch.zeros_like(r_v), r_v)
    d = ((tip_pos - tip_target).norm(dim=-1) * active.to(tip_pos.dtype)).sum(-1)
    r_d = torch.exp(-cfg.dist_scale * d)
    r_s = success.to(theta.dtype) * cfg.success_bonus
    terms = {
        "rot_pos": cfg.w_pos * r_p,
        "rot_vel": cfg.w_vel * r_v,
        "tip_dist": cfg.w_dist * r_d,
        "success": cfg.w_success * r_s,
    }
    return sum(terms.values()), terms


def rotate_reward(
    theta: torch.Tensor,
    omega: torch.Tensor,
    tip_z: torch.Tensor,
    obj_z: torch.Tensor,
    active: torch.Tensor,
    drift: torch.Tensor,
    tilt: torch.Tensor,
    action: torch.Tensor,
    success: torch.Tensor,
    goal: float,
    cfg: RotateRewardCfg,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Rotate Object reward ``λ1ᵀ[exp(-10 d1), d2] + λ2 r_rot + λ3 ||a|| + λ4 r_v + r_b``.

    theta [N] rad turned about the task axis; omega [N] rad/s about it; tip_z [N,5] m fingertip heights;
    obj_z [N] m object height; drift [N] m planar distance to the start; tilt [N] rad between the object's
    axis and the vertical; action [N,D]; goal rad (2π). r_rot = 1 / (|goal - θ| + tilt + 0.1).
    """
    d1 = ((tip_z - obj_z[:, None]).abs() * active.to(tip_z.dtype)).sum(-1)
    r_rot = 1.0 / ((goal - theta).abs() + tilt + 0.1)
    terms = {
        "tip_height": cfg.w_tip_height * torch.exp(-cfg.dist_scale * d1),
        "drift": cfg.w_drift * drift,
        "pose": cfg.w_pose * r_rot,
        "action": cfg.w_action * action.norm(dim=-1),
        "rot_vel": cfg.w_vel * torch.clamp(omega, -cfg.vel_clip, cfg.vel_clip),
        "success": success.to(theta.dtype) * cfg.success_bonus,
    }
    return sum(terms.values()), terms
