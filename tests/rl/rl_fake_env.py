"""A tiny kinematic stand-in for ``DexRotationEnv`` (tasks contract) on the Allegro Newton model.

Fingertips come from the real candidate-kinematics kernel, m_t from the real manipulability kernel; the
"object" is a sphere between the fingertips, touched fingers turn it (reward = its angle increment about d).
"""

from __future__ import annotations

import newton
import numpy as np
import torch
import warp as wp
from rl_assets import ALLEGRO_TIPS, ALLEGRO_URDF
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from dexmani_warp.hands.spec import HandSpec
from dexmani_warp.manipulability import contact_manipulability
from dexmani_warp.rl.candidate_kinematics import CandidateKinematics


def allegro_spec(model) -> HandSpec:
    names = tuple(
        lab.rsplit("/", 1)[-1]
        for lab, t in zip(model.joint_label, model.joint_type.numpy())
        if t == int(newton.JointType.REVOLUTE)
    )[:16]
    lo, hi = model.joint_limit_lower.numpy()[:16], model.joint_limit_upper.numpy()[:16]
    q0 = np.clip(0.3 * np.ones(16), lo, hi)
    one = (1.0,) * 16
    return HandSpec(
        name="allegro_test", usd_path=ALLEGRO_URDF, root_body="base_link", joint_names=names,
        joint_lower=tuple(lo.tolist()), joint_upper=tuple(hi.tolist()), default_q=tuple(q0.tolist()),
        stiffness=one, damping=one, effort_limit=one, armature=one, fingertip_bodies=ALLEGRO_TIPS,
        fingertip_offsets=((0.0, 0.0, 0.0),) * 4 + (None,), tactile_bodies=((),) * 5,
        root_to_wrist=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
    )  # fmt: skip


class FakeRotationEnv(VecEnv):
    def __init__(self, model, episode_length: int = 16, device: str = "cpu"):
        self.model, self.state = model, model.state()
        self.hand = allegro_spec(model)
        self.num_envs = int(model.world_count)
        self.num_actions = D = self.hand.num_dofs
        self.max_episode_length, self.device = episode_length, device
        self.cfg = {"name": "fake_rotation"}
        self.kin = CandidateKinematics.from_spec(model, self.hand)
        n = self.num_envs
        self.q0 = torch.tensor(self.hand.default_q, dtype=torch.float32).repeat(n, 1)
        p0, _ = self.kin(self.q0)
        self.center = p0[:, :4].mean(1).clone()  # sphere centre between the fingertips
        self.radius = (p0[:, :4] - self.center[:, None]).norm(dim=-1).mean(1).clone()
        self.task_axis = torch.tensor([0.0, 0.0, 1.0]).repeat(n, 1)
        self.episode_length_buf = torch.zeros(n, dtype=torch.long)
        self.joint_q, self.joint_qd = self.q0.clone(), torch.zeros(n, D)
        self.angle = torch.zeros(n)
        self._refresh()

    def action_to_target(self, a):
        return self.hand.action_to_target(a)

    def _refresh(self):
        p, J = self.kin(self.joint_q)
        self.fingertip_pos, self.fingertip_jac = p.clone(), J.clone()
        dist = (p - self.center[:, None]).norm(dim=-1)
        self.tactile = (dist < self.radius[:, None] * 1.1) & torch.tensor([True] * 4 + [False])
        self.m_t = contact_manipulability(p, J, self.tactile, validate=False)[1]
        wp.to_torch(self.state.joint_q)[: self.joint_q.numel()] = self.joint_q.flatten()
        newton.eval_fk(self.model, self.state.joint_q, self.state.joint_qd, self.state)

    def get_observations(self) -> TensorDict:
        pol = torch.cat(
            [self.joint_q, 0.1 * self.joint_qd, self.angle.sin()[:, None], self.angle.cos()[:, None]], -1
        )
        cri = torch.cat([pol, self.angle[:, None]], -1)
        return TensorDict({"policy": pol, "critic": cri}, batch_size=[self.num_envs])

    def step(self, actions):
        p_old = self.fingertip_pos
        q_tar = self.action_to_target(actions.clamp(-1, 1))
        q_new = self.joint_q + 0.3 * (q_tar - self.joint_q)
        self.joint_qd = (q_new - self.joint_q) / 0.05
        self.joint_q = q_new
        touch = self.tactile.float()
        self._refresh()
        r = p_old - self.center[:, None]
        dp = self.fingertip_pos - p_old
        w = (torch.cross(r, dp, dim=-1) * self.task_axis[:, None]).sum(-1) / self.radius[:, None] ** 2
        dtheta = (w * touch).sum(-1) / touch.sum(-1).clamp_min(1.0)
        self.angle = self.angle + dtheta
        self.episode_length_buf += 1
        time_outs = self.episode_length_buf >= self.max_episode_length
        done = time_outs.clone()
        self.episode_length_buf = torch.where(done, 0, self.episode_length_buf)
        self.joint_q = torch.where(done[:, None], self.q0, self.joint_q)
        self.angle = torch.where(done, 0.0, self.angle)
        self._refresh()
        extras = {"time_outs": time_outs, "log": {"/task/angle": self.angle.mean()}}
        return self.get_observations(), dtheta, done.long(), extras
