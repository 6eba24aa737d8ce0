"""Rotate Object: turn a free object standing on the table by 2π about the vertical (supplement §4.1).

The object has a FREE joint; its task angle is the unwrapped twist about world +z since reset (summed per
control step). The episode ends on success, toppling (tilt > 45°), drift (> 5 cm) or after 600 steps.
"""

from __future__ import annotations

import torch

from dexmani_warp.quat import quat_mul, quat_rotate

from .base import DexRotationEnv, wrap_angle
from .cfg import RotateRewardCfg, TaskCfg
from .rewards import rotate_reward
from .scene import Scene
from .unscrew_cap import RevoluteObjectEnv

#: [m] height of the lowest active fingertip point above the object's top at the action-0 pose. The shared
#: placement puts the mean fingertip at the object's mid-height, which leaves LEAP's index and middle tips
#: 2-3 cm from the axis, inside every object: a free object was knocked 1.1-3.4 cm away in the control step
#: the fingers reached that pose (docs/tasks.md, "Rotate Object at rest"). 1.5 cm: a fingertip pad's radius
#: (about 1 cm) and a margin.
TIP_CLEARANCE = 0.015


class RotateObjectEnv(RevoluteObjectEnv):
    """Rotate Object; reuses the manifest/scene code of the revolute tasks, with a free-body task state.

    Each world's hand is raised until its fingertips at the action-0 pose (mid-range joints) lie
    ``TIP_CLEARANCE`` above the object (``lift_clear_of_object``), so an episode of action 0 leaves the
    object where it was placed.
    """

    def _build_scene(self) -> Scene:
        # called unbound with any object that has ``cfg`` (tests build scenes without an env): no super()
        scene = RevoluteObjectEnv._build_scene(self)
        lift_clear_of_object(scene, TIP_CLEARANCE)
        return scene

    def _init_task(self) -> None:
        n, dev = self.num_envs, self.device
        rest = self._t(self.model.joint_q).view(n, -1)[:, self._oc : self._oc + 7].clone()
        self._rest = rest  # [N,7] object pose at rest on the table (world)
        self._start = rest.clone()  # pose at the last reset
        self._yaw_prev = torch.zeros(n, device=dev)
        self.tilt = torch.zeros(n, device=dev)
        self.drift = torch.zeros(n, device=dev)
        self._ez = torch.tensor([0.0, 0.0, 1.0], device=dev).expand(n, 3)

    _replica_state = (*DexRotationEnv._replica_state, "_start", "_yaw_prev", "tilt", "drift")
    _replicate_task = DexRotationEnv._replicate_task  # a free body: no per-episode joint dynamics

    def _reset_object(self, mask: torch.Tensor) -> None:
        n, r = self.num_envs, self.cfg.reset
        u = torch.rand(n, 3, generator=self._gen, device=self.device) * 2.0 - 1.0
        yaw = r.object_angle_range * u[:, 2]
        qz = torch.stack(
            [torch.zeros_like(yaw), torch.zeros_like(yaw), torch.sin(yaw / 2), torch.cos(yaw / 2)], -1
        )
        pose = self._rest.clone()
        pose[:, :2] += r.object_xy_noise * u[:, :2]
        pose[:, 3:] = quat_mul(qz, self._rest[:, 3:])
        m = mask[:, None]
        self._start = torch.where(m, pose, self._start)
        obj_q = self._q[:, self._oc : self._oc + 7]
        obj_q.copy_(torch.where(m, pose, obj_q))
        obj_qd = self._qd[:, self._od : self._od + 6]
        obj_qd.copy_(torch.where(m, torch.zeros_like(obj_qd), obj_qd))

    def _update_task_state(self, reset: torch.Tensor | None) -> None:
        pose = self.object_pose
        q_rel = quat_mul(pose[:, 3:], self._inv(self._start[:, 3:]))
        yaw = 2.0 * torch.atan2(q_rel[:, 2], q_rel[:, 3])
        self.theta = self.theta + wrap_angle(yaw - self._yaw_prev)  # unwrapped: per-step increments < π
        if reset is not None:
            self.theta = torch.where(reset, torch.zeros_like(self.theta), self.theta)
        self._yaw_prev = yaw
        self.theta_dot = self._body_qd[:, self._obj_local, 5]
        z = quat_rotate(quat_mul(pose[:, 3:], self._inv(self._rest[:, 3:])), self._ez)
        self.tilt = torch.acos(z[:, 2].clamp(-1.0, 1.0))
        self.drift = (pose[:, :2] - self._start[:, :2]).norm(dim=-1)

    @staticmethod
    def _inv(q: torch.Tensor) -> torch.Tensor:
        return torch.cat([-q[..., :3], q[..., 3:]], -1)

    def _failed(self) -> torch.Tensor:
        c = self.cfg.reward
        return (self.tilt > c.max_tilt) | (self.drift > c.max_drift)

    def _reward(self, action: torch.Tensor, success: torch.Tensor):
        obj_z = self.object_to_world(self.ref_point_body[:, None])[:, 0, 2]
        return rotate_reward(
            self.theta,
            self.theta_dot,
            self.fingertip_world()[..., 2],
            obj_z,
            self.active,
            self.drift,
            self.tilt,
            action,
            success,
            self.cfg.success_angle,
            self.cfg.reward,
        )

    def _object_obs(self) -> torch.Tensor:
        base = super()._object_obs()
        return torch.cat(
            [base, self.tilt[:, None], self.drift[:, None], self._body_qd[:, self._obj_local]], -1
        )


def lift_clear_of_object(scene: Scene, clearance: float) -> None:
    """Raise each world's hand (its root joint frame and ``scene.wrist_pose``) so that at the action-0 pose
    (mid-range joints) its lowest active fingertip point lies ``clearance`` [m] above the object's top; a
    hand already that high stays. Forward kinematics of the built model, any hand; in place."""
    import newton
    import numpy as np
    import warp as wp

    model, spec, n = scene.model, scene.spec, len(scene.wrist_pose)
    d = spec.num_dofs
    mid = 0.5 * (np.asarray(spec.joint_lower) + np.asarray(spec.joint_upper))
    q = model.joint_q.numpy()
    saved = q.copy()
    cpw = scene.coords_per_world
    for w in range(n):
        q[w * cpw + scene.hand_coord : w * cpw + scene.hand_coord + d] = mid
    model.joint_q.assign(q)
    state = model.state()
    newton.eval_fk(model, model.joint_q, model.joint_qd, state)
    model.joint_q.assign(saved)
    bq = state.body_q.numpy()  # [bodies, 7] world poses
    low = np.full(n, np.inf)
    for w in range(n):
        for s, body in enumerate(scene.tip_body[w]):
            if body < 0:
                continue
            off = spec.fingertip_offsets[s] or (0.0, 0.0, 0.0)
            x = wp.transform(wp.vec3(*bq[body, :3]), wp.quat(*bq[body, 3:]))
            low[w] = min(low[w], float(wp.transform_point(x, wp.vec3(*off))[2]))
    dz = np.maximum(scene.object_top + clearance - low, 0.0).astype(np.float32)
    joints_per_world = model.joint_count // n
    root = np.arange(n) * joints_per_world + scene.hands[0].joint_offset
    xp = model.joint_X_p.numpy()
    xp[root, 2] += dz
    model.joint_X_p.assign(xp)
    scene.wrist_pose[:, 2] += dz


def default_cfg(task: str = "rotate", **kw) -> TaskCfg:
    """TaskCfg of Rotate Object with the supplement's settings; keyword overrides go to TaskCfg."""
    kw.setdefault("reward", RotateRewardCfg())
    kw.setdefault("episode_length", 600)
    return TaskCfg(task=task, **kw)
