"""Unscrew Cap: a bottle fixed to the table, the cap on a revolute joint about its axis (supplement §4.1).

Success: the cap turned ≥ 2π counter-clockwise (seen from above) within 500 control steps. Reward
``0.5 min(θ, 7) + clamp(θ̇, ±10) + 0.5 exp(-10 d) + 5·success``, with the velocity term zeroed while the
cap turns forward without fingertip contact; d sums the fingertip distances to a point 2 cm below the cap.
"""

from __future__ import annotations

import math

import torch

from .base import DexRotationEnv
from .cfg import CapRewardCfg, TaskCfg
from .rewards import revolute_reward
from .scene import Scene, build_scene

# TaskCfg.object_joint "vtdexmanip": (damping [N·m·s/rad], dry friction [N·m] or None = the manifest's).
# Cap: bottle_cap.py sets every cap's damping to 0.1 (its URDFs say 0.05) and no friction. Faucet:
# screw_faucet.py damping 0.1; its friction 0.5 is PhysX's joint friction coefficient (a share of the force
# the joint transmits, no torque), so the manifest's dry friction stays (docs/tasks.md)
VTDEXMANIP_JOINT: dict[str, tuple[float, float | None]] = {"cap": (0.1, 0.0), "faucet": (0.1, None)}


class RevoluteObjectEnv(DexRotationEnv):
    """Shared by Unscrew Cap and Turn Faucet: the object angle is one revolute joint coordinate."""

    def _build_scene(self) -> Scene:
        from dexmani_warp.objects.loader import load_manifest
        from dexmani_warp.registry import task_spec

        splits = ("seen", "unseen") if self.cfg.split == "all" else (self.cfg.split,)
        root = self.cfg.objects_root or None
        catalogue = task_spec(self.cfg.task).objects  # the task's object catalogue (tasks may share one)
        entries = [e for s in splits for e in load_manifest(catalogue, s, root)]
        if self.cfg.objects:
            known = {e.name for e in entries}
            missing = sorted(set(self.cfg.objects) - known)
            if missing:
                raise ValueError(
                    f"TaskCfg.objects: {missing} not in {self.cfg.task}/{self.cfg.split} ({sorted(known)})"
                )
            entries = [e for e in entries if e.name in self.cfg.objects]
        return build_scene(self.cfg, entries)

    def _init_task(self) -> None:
        import warp as wp

        self._angle0 = torch.zeros(self.num_envs, device=self.device)
        limited = [o.entry.joint and o.entry.joint.get("limit_deg") for o in self.scene.objects]
        self._angle_range = 0.0 if any(limited) else self.cfg.reset.object_angle_range
        dofs_per_world = self.model.joint_dof_count // self.num_envs
        self._obj_dof = torch.arange(self.num_envs, device=self.device) * dofs_per_world + self._od
        self._joint_damping = wp.to_torch(self.model.joint_damping)  # [dofs] views of the model
        self._joint_friction = wp.to_torch(self.model.joint_friction)
        self._damping0 = self._joint_damping[self._obj_dof].clone()  # the manifest's values per world
        self._friction0 = self._joint_friction[self._obj_dof].clone()
        if self.cfg.object_joint == "vtdexmanip":  # TaskCfg.object_joint: VTDexManip's hinge
            damping, friction = VTDEXMANIP_JOINT[self.cfg.task]
            self._damping0.fill_(damping)
            if friction is not None:
                self._friction0.fill_(friction)
            self._joint_damping[self._obj_dof] = self._damping0
            self._joint_friction[self._obj_dof] = self._friction0
            self._publish_dynamics()

    def _randomise_dynamics(self, mask: torch.Tensor) -> None:
        """Worlds where ``mask`` draw the joint's damping and friction (ResetCfg.object_dynamics_scale)."""
        ln = math.log(self.cfg.reset.object_dynamics_scale)
        for base, view in ((self._damping0, self._joint_damping), (self._friction0, self._joint_friction)):
            u = torch.rand(self.num_envs, generator=self._gen, device=self.device) * 2 - 1
            new = base * torch.exp(ln * u)
            view[self._obj_dof] = torch.where(mask, new, view[self._obj_dof])
        self._publish_dynamics()

    def _publish_dynamics(self) -> None:
        """Hand ``Model.joint_damping`` / ``joint_friction`` to MuJoCo-Warp (``dof_damping``,
        ``dof_frictionloss``)."""
        # publish only the passive DOF forces (one kernel; notify_model_changed would also re-validate the
        # joint-limit gains on the host at every reset)
        publish = getattr(self.solver, "_update_joint_dof_friction_damping_properties", None)
        if publish is None:
            raise RuntimeError("SolverMuJoCo: no _update_joint_dof_friction_damping_properties (newton 1.8)")
        publish()

    _replica_state = (*DexRotationEnv._replica_state, "_angle0")

    def _replicate_task(self, src: torch.Tensor, dst: torch.Tensor) -> None:
        """The hinge's per-episode damping and friction (ResetCfg.object_dynamics_scale) go with a replica."""
        if self.cfg.reset.object_dynamics_scale == 1.0:
            return
        for view in (self._joint_damping, self._joint_friction):
            view[self._obj_dof[dst]] = view[self._obj_dof[src]]
        self.solver._update_joint_dof_friction_damping_properties()

    def _reset_object(self, mask: torch.Tensor) -> None:
        if self.cfg.reset.object_dynamics_scale != 1.0:
            self._randomise_dynamics(mask)
        u = torch.rand(self.num_envs, generator=self._gen, device=self.device) * 2.0 - 1.0
        a0 = self._angle_range * u
        self._angle0 = torch.where(mask, a0, self._angle0)
        self._q[:, self._oc] = torch.where(mask, a0, self._q[:, self._oc])
        self._qd[:, self._od] = torch.where(mask, torch.zeros_like(a0), self._qd[:, self._od])

    def _update_task_state(self, reset: torch.Tensor | None) -> None:
        self.theta = self._q[:, self._oc] - self._angle0  # joint axis is oriented in the task turn sense
        self.theta_dot = self._qd[:, self._od]

    def _reward(self, action: torch.Tensor, success: torch.Tensor):
        targets = self.object_to_world(self.tip_target_body)
        return revolute_reward(
            self.theta,
            self.theta_dot,
            self.fingertip_world(),
            targets,
            self.active,
            self.contact.any(-1),
            success,
            self.cfg.reward,
        )

    def _object_obs(self) -> torch.Tensor:
        th = self.theta
        pose = self.object_pose
        return torch.cat(
            [
                torch.stack([th, torch.sin(th), torch.cos(th), self.theta_dot], -1),
                pose[:, :3] - self.wrist_pos,
                pose[:, 3:],
            ],
            -1,
        )


class UnscrewCapEnv(RevoluteObjectEnv):
    """Unscrew Cap (episode 500 steps, touch-gated cap velocity reward)."""


def default_cfg(task: str = "cap", **kw) -> TaskCfg:
    """TaskCfg of Unscrew Cap with the supplement's settings; keyword overrides go to TaskCfg."""
    kw.setdefault("reward", CapRewardCfg(touch_gate=True))
    kw.setdefault("episode_length", 500)
    return TaskCfg(task=task, **kw)
