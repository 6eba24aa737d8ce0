"""Robot -> human-hand retargeting for VTA / VTA-E: fingertip positions -> 20 human joint angles.

The paper retargets with AnyTeleop; dex-retargeting (its open version) solves the other direction (human ->
robot) and needs Pinocchio plus a robot URDF per call site, so it does not fit a batched GPU step. We use a
documented fingertip-position retargeting on the project's human hand model
(``dexmani_warp.human.kinematics``: Buchholz segment ratios; each digit is a planar 3-bone chain in its
base frame, abducted about -z_b):

1. scale: robot fingertips (wrist frame) are scaled by ``s = mean|p_human_rest| / mean|p_robot_default|``;
2. abduction is exact: the chain lies in the plane of u(abd) and z_b, so abd = atan2(-d_y, d_x) of the
   target d in the digit's base frame;
3. in that plane, (flex, j3) solve the 2-D tip position by ``iters`` projected damped Gauss-Newton steps, the
   distal joint coupled as j4 = ``coupling`` * j3 (DIP ~ 2/3 PIP, Rijpkema & Girard 1991), started on the
   positive-curl branch by the two-link law of cosines; angles are then clamped to the human joint limits;
4. empty robot slots (four-finger hands) copy the ring finger's angles (``little_from_ring``).

Output order = human action order (thumb CMC flex, CMC abd, MCP, IP; then per finger MCP flex, MCP abd,
PIP, DIP).
Fixed iteration count, all torch: runs on the GPU without host synchronisation.
"""

from __future__ import annotations

import numpy as np
import torch

from dexmani_warp.human.kinematics import JOINT_LOWER, JOINT_UPPER, TIP_INDEX, HandModel, base_frames

REST_POSE = np.tile([0.3, 0.0, 0.5, 0.3], 5)  # a relaxed, slightly curled human hand [20] rad


class FingertipRetarget:
    """``__call__(tips [...,5,3] m wrist frame) -> human joint angles [...,20] rad``.

    Args:
        scale: robot -> human length scale s (see module doc).
        active: [5] bool robot finger slots that exist.
        hand: human HandModel (default: ``HandModel.from_size()``, hand length 0.19 m).
        iters: Gauss-Newton iterations; coupling: j4 / j3 ratio; damping: Levenberg-Marquardt term (m^2);
        max_step: per-iteration step limit (rad). Iterates are projected onto the joint limits, so unreachable
        targets end at the nearest reachable pose instead of diverging.
    """

    def __init__(
        self,
        scale: float,
        active=(True,) * 5,
        hand: HandModel | None = None,
        *,
        iters: int = 12,
        coupling: float = 2.0 / 3.0,
        damping: float = 1e-6,
        max_step: float = 0.3,
        little_from_ring: bool = True,
    ):
        if not scale > 0:
            raise ValueError(f"scale: must be > 0, got {scale}")
        self.hand = hand or HandModel.from_size()
        self.scale, self.iters, self.coupling = float(scale), int(iters), float(coupling)
        self.damping, self.max_step = float(damping), float(max_step)
        self.active = torch.as_tensor(np.asarray(active, bool))
        self.little_from_ring = little_from_ring and not bool(self.active[4])
        rest = np.zeros((21, 3))
        rest[[1, 5, 9, 13, 17]] = self.hand.bases
        self._R = torch.tensor(base_frames(rest), dtype=torch.float32)  # [5,3,3] columns x_b, y_b, z_b
        self._base = torch.tensor(self.hand.bases, dtype=torch.float32)  # [5,3]
        self._L = torch.tensor(self.hand.bones, dtype=torch.float32)  # [5,3]
        self._lo = torch.tensor(JOINT_LOWER, dtype=torch.float32).view(5, 4)
        self._hi = torch.tensor(JOINT_UPPER, dtype=torch.float32).view(5, 4)

    @classmethod
    def from_env(cls, env, **kw) -> FingertipRetarget:
        """Scale from the robot's fingertips at its default pose vs the human model at ``REST_POSE``."""
        from .candidate_kinematics import CandidateKinematics

        kin = CandidateKinematics.from_spec(env.model, env.hand)
        q0 = torch.tensor(env.hand.default_q, dtype=torch.float32, device=env.joint_q.device)[None]
        p0, _ = kin(q0)
        active = np.asarray(env.hand.active_slots, bool)
        robot = p0[0].cpu().numpy()[active]
        human = HandModel.from_size().forward(REST_POSE)[TIP_INDEX][active]
        scale = float(
            np.linalg.norm(human, axis=-1).mean() / max(np.linalg.norm(robot, axis=-1).mean(), 1e-6)
        )
        return cls(scale, active, **kw)

    def _planar_tip(self, flex, j3, L):
        """Tip (x along u, y along z_b) of the 3-bone chain and its 2x2 Jacobian wrt (flex, j3)."""
        c = self.coupling
        phis = (flex, flex + j3, flex + (1.0 + c) * j3)
        dphi_dj3 = (0.0, 1.0, 1.0 + c)
        x = sum(L[..., i] * torch.cos(phis[i]) for i in range(3))
        y = sum(L[..., i] * torch.sin(phis[i]) for i in range(3))
        dx_df, dy_df = -y, x
        dx_dj = sum(-L[..., i] * torch.sin(phis[i]) * dphi_dj3[i] for i in range(3))
        dy_dj = sum(L[..., i] * torch.cos(phis[i]) * dphi_dj3[i] for i in range(3))
        return x, y, (dx_df, dx_dj, dy_df, dy_dj)

    def __call__(self, tips: torch.Tensor) -> torch.Tensor:
        if tips.shape[-2:] != (5, 3):
            raise ValueError(f"tips: expected shape [...,5,3], got {list(tips.shape)}")
        dev = tips.device
        R, base, L = self._R.to(dev), self._base.to(dev), self._L.to(dev)
        d = torch.einsum(
            "fji,...fj->...fi", R, self.scale * tips.float() - base
        )  # base-frame target [...,5,3]
        abd = torch.atan2(-d[..., 1], d[..., 0])
        tx, ty = torch.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2), d[..., 2]  # (no hypot in ONNX)
        # initial guess on the positive-curl branch: two links L1 = bone 1, L2 = bones 2+3 (law of cosines)
        L1, L2 = L[..., 0], L[..., 1] + L[..., 2]
        cos3 = (tx * tx + ty * ty - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
        j3 = torch.acos(cos3.clamp(-0.999, 0.999))
        flex = torch.atan2(ty, tx) - torch.atan2(L2 * torch.sin(j3), L1 + L2 * torch.cos(j3))
        lo, hi = self._lo.to(dev), self._hi.to(dev)
        c = self.coupling  # j3 range that keeps j4 = c j3 inside its own limits too
        j3_lo, j3_hi = torch.maximum(lo[:, 2], lo[:, 3] / c), torch.minimum(hi[:, 2], hi[:, 3] / c)
        flex, j3 = flex.clamp(-3.2, 3.2), j3.clamp(0.0, 3.2)
        for _ in range(self.iters):  # projected, step-limited damped Gauss-Newton on the 2x2 system
            x, y, (a, b, cc, e) = self._planar_tip(flex, j3, L)
            rx, ry = tx - x, ty - y
            g0, g1 = a * rx + cc * ry, b * rx + e * ry  # J^T r
            h00, h01, h11 = a * a + cc * cc + self.damping, a * b + cc * e, b * b + e * e + self.damping
            det = h00 * h11 - h01 * h01
            step_f = ((h11 * g0 - h01 * g1) / det).clamp(-self.max_step, self.max_step)
            step_j = ((h00 * g1 - h01 * g0) / det).clamp(-self.max_step, self.max_step)
            flex = torch.maximum(torch.minimum(flex + step_f, hi[:, 0]), lo[:, 0])
            j3 = torch.maximum(torch.minimum(j3 + step_j, j3_hi), j3_lo)
        q = torch.stack([flex, abd, j3, c * j3], -1)  # [...,5,4]
        q = torch.maximum(torch.minimum(q, hi), lo)
        if self.little_from_ring:
            q = torch.cat([q[..., :4, :], q[..., 3:4, :]], -2)
        return q.flatten(-2)
