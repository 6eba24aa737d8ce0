"""DexRotationEnv: N Newton worlds (one hand, one object each) as an rsl_rl ``VecEnv`` (rsl-rl-lib 5.5.1).

Per control step (``SimCfg.control_hz``): actions -> joint targets (zero-copy into
``control.joint_target_q``) -> the captured substep loop (collide + SolverMuJoCo step, then SensorContact,
fingertip Jacobians) -> torch observations, reward, dones -> masked reset of the worlds that ended. No host
sync in the step. Subclasses (one module per task) provide the objects, the task angle, the reward and the
failure test.
"""

from __future__ import annotations

import contextlib
import math
import warnings

import newton
import numpy as np
import torch
import warp as wp
from mujoco_warp import OverflowType
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from dexmani_warp.interop import warp_stream
from dexmani_warp.quat import quat_conjugate, quat_mul, quat_rotate, quat_rotate_inv

from .cfg import TaskCfg
from .scene import Scene
from .sensing import FingertipForces, FingertipKinematics


@wp.kernel
def contact_peak_kernel(count: wp.array[wp.int32], peak: wp.array[wp.int32]):
    """peak[0] = max(peak[0], count[0]): the most contacts one collision pass found (pooled over the worlds;
    Newton's narrow phase counts past the buffer's capacity)."""
    peak[0] = wp.max(peak[0], count[0])


class DexRotationEnv(VecEnv):
    """Shared base of the three rotation tasks; see docs/tasks.md for the observation layout.

    Observation groups: ``policy`` [N, 2D+5+D] = noisy joint positions and velocities, sensed tactile
    contacts and the last action (PPO's input; methods add their own groups in ``rl.wrappers``); ``critic``
    = the privileged state when ``TaskCfg.privileged_critic``, else the same as ``policy``; ``joints`` [N, 2D]
    = VTDexManip's PPO input, joint positions scaled to [-1, 1] and 0.2 x velocities (``PPOCfg.actor_obs``).
    """

    # the desired rotation, world frame, right-hand rule: theta grows when the object turns about this axis
    turn_axis_world: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __init__(self, cfg: TaskCfg):
        from dexmani_warp.manipulability import contact_manipulability
        from dexmani_warp.tactile import robot_tactile_binary

        self._manip, self._tactile_fn = contact_manipulability, robot_tactile_binary
        self.cfg = cfg
        self.num_envs = n = cfg.num_envs
        self.device = cfg.device
        self.max_episode_length = cfg.episode_length
        self.scene: Scene = self._build_scene()
        sc, self.model, self.hand = self.scene, self.scene.model, self.scene.spec
        self.num_actions = d = self.hand.num_dofs
        sim = cfg.sim
        self._substeps = sim.substeps
        self.solver = make_solver(self.model, sim)
        _quiet_linesearch(self.solver)
        self._s0, self._s1, self.control = self.model.state(), self.model.state(), self.model.control()
        newton.eval_fk(self.model, self.model.joint_q, self.model.joint_qd, self._s0)
        self._pipe = make_collision_pipeline(self.model, self.solver, sim)
        self._contacts = self._pipe.contacts()
        self.forces = FingertipForces(
            self.model, self.solver, self._contacts, sc.tactile_body, sc.object_body
        )
        offsets = np.array([o or (0.0, 0.0, 0.0) for o in self.hand.fingertip_offsets], dtype=np.float32)
        self.kin = FingertipKinematics(self.model, sc.tip_body, offsets, sc.hand_art, sc.wrist_pose, d)
        # the hand's fixed root joint per world: its parent frame (joint_X_p) places the hand in the world
        joints_per_world = self.model.joint_count // n
        self._root_joint = torch.arange(n, device=cfg.device) * joints_per_world + sc.hands[0].joint_offset
        self._joint_X_p = wp.to_torch(self.model.joint_X_p)  # [J,7] view
        self._root0 = self._joint_X_p[self._root_joint].clone()  # [N,7] nominal root pose
        self._kin_wrist = wp.to_torch(self.kin._wrist)  # [N,7] view read by the fingertip kernel

        # zero-copy torch views (the current state always lives in self._s0: even substep count)
        t = self._t = wp.to_torch
        self._q = t(self._s0.joint_q).view(n, sc.coords_per_world)
        self._qd = t(self._s0.joint_qd).view(n, sc.dofs_per_world)
        self._tgt = t(self.control.joint_target_q).view(n, sc.coords_per_world)
        bodies = self.model.body_count // n
        self._body_q = t(self._s0.body_q).view(n, bodies, 7)
        self._body_qd = t(self._s0.body_qd).view(n, bodies, 6)
        self._obj_local = int(sc.object_body[0]) % bodies
        self._hc, self._hd = sc.hand_coord, sc.hand_dof
        dev = self.device
        f32 = {"dtype": torch.float32, "device": dev}
        self._lo = torch.tensor(self.hand.joint_lower, **f32)
        self._hi = torch.tensor(self.hand.joint_upper, **f32)
        # the reset pose: the hand's default pose, or every joint at 0 (clipped to its limits) where the hand
        # starts as VTDexManip's does (TaskCfg.hand_placement "vtdexmanip": a flat open hand)
        q0 = np.zeros(d) if cfg.hand_placement == "vtdexmanip" else np.asarray(self.hand.default_q)
        self._q0 = torch.tensor(np.clip(q0, self.hand.joint_lower, self.hand.joint_upper), **f32)
        self.active = torch.tensor(self.hand.active_slots, dtype=torch.bool, device=dev)
        names = list(self.hand.joint_names)
        mim = [
            (names.index(f), names.index(ld), o, k)
            for f, (ld, o, k) in self.hand.mimic.items()
            if f in names and ld in names
        ]  # coupled joints: follower target = offset + k * leader target
        self._mimic = [torch.tensor([m[i] for m in mim], device=dev) for i in range(4)] if mim else None
        wrist = torch.tensor(sc.wrist_pose, **f32)
        self._wrist0 = wrist.clone()  # [N,7] nominal wrist pose per world
        self.wrist_pos, self.wrist_quat = wrist[:, :3], wrist[:, 3:]  # current (per-episode) wrist pose
        self._turn_axis_w = axis_w = torch.tensor(self.turn_axis_world, **f32).expand(n, 3)
        # d of the paper: the desired rotation axis with its sense [N,3], wrist frame (right-hand rule)
        self.task_axis = quat_rotate_inv(self.wrist_quat, axis_w)
        self.ref_point_body = torch.tensor(sc.ref_point, **f32)  # [N,3] m, object body frame
        self.tip_target_body = torch.tensor(sc.tip_target, **f32)  # [N,5,3] m, object body frame
        self._oc, self._od = sc.obj_coord, sc.obj_dof
        self.world_object = torch.tensor(sc.world_object, dtype=torch.long, device=dev)
        self.art_per_world = self.model.articulation_count // n
        self._art_mask = torch.zeros(self.model.articulation_count, dtype=torch.bool, device=dev)
        mjw = getattr(self.solver, "mjw_data", None)  # MuJoCo-Warp's Data (None for other solvers)
        self._warm = t(mjw.qacc_warmstart) if mjw is not None else None
        # [N] int32 MuJoCo-Warp overflow bits per world (OR-ed by the substeps, zeroed every control step)
        self._overflow = t(mjw.overflow) if mjw is not None else None
        self._nefc_overflow_bit = int(OverflowType.NEFC)
        self._nefc = t(mjw.nefc) if mjw is not None else None  # [N] constraint rows per world
        # [1] int32: the most contacts one collision pass of this control step found (zeroed every step)
        self._contact_peak = wp.zeros(1, dtype=wp.int32, device=self.model.device)
        self._contact_peak_t = t(self._contact_peak)
        self._contact_capacity = int(self._contacts.rigid_contact_max)  # slots, pooled over the worlds

        # buffers
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        self.last_action = torch.zeros(n, d, **f32)
        self._q_tar = self._q0.expand(n, d).clone()
        self.theta = torch.zeros(n, **f32)  # task angle since reset [rad], unwrapped
        self.theta_dot = torch.zeros(n, **f32)  # [rad/s]
        self.theta_max = torch.zeros(n, **f32)  # largest task angle of the running episode [rad]
        self.last_success = torch.zeros(n, dtype=torch.bool, device=dev)  # last episode's outcome per world
        self.last_episode_angle = torch.zeros(n, **f32)  # theta_max of each world's last episode [rad]
        self.tactile = torch.zeros(n, 5, dtype=torch.bool, device=dev)
        self.contact = torch.zeros(n, 5, dtype=torch.bool, device=dev)  # noise-free contact (reward gating)
        self.m_t = torch.zeros(n, 6, **f32)
        self._gen = torch.Generator(device=dev).manual_seed(cfg.seed)
        self._step_ctr = torch.zeros(1, dtype=torch.int32, device=dev)
        # finished episodes, their successes and angle sum; worlds that exploded; (world, control step) pairs
        # whose constraint rows overflowed SimCfg.njmax (MuJoCo-Warp dropped the rows past it); the most rows
        # a world needed at the end of a control step (a max, not a sum: sizes njmax); the most contacts per
        # world any collision pass found (pooled: the pass's count / N, a max that sizes nconmax) and the
        # control steps in which a pass found more than the buffer holds (contacts past it are dropped)
        keys = ("episodes", "successes", "angle", "exploded", "row_overflow", "rows_peak")
        keys += ("contacts_peak", "contact_overflow")
        # sensed contacts on active fingers whose true force is at or below the threshold, and the
        # finger-steps with no true contact (their ratio is the sensor's phantom-contact rate)
        keys += ("tactile_phantom", "tactile_free")
        # world-steps, the sensed contacts summed over them and the world-steps with >= 2 sensed contacts
        # (contacts per state, the share of two-contact states the guidance needs)
        keys += ("states", "tactile_sum", "tactile_two")
        self.stats = {k: torch.zeros((), **f32) for k in keys}
        self._graph = None
        self._use_graph = cfg.sim.use_graph  # turned off if the capture fails (with a warning)
        self._init_task()
        with self._stream():
            self._reset_worlds(torch.ones(n, dtype=torch.bool, device=dev))

    # ---- task hooks -------------------------------------------------------------------------------------
    def _build_scene(self) -> Scene:
        raise NotImplementedError

    def _init_task(self) -> None:
        """Allocate task buffers (called before the first reset)."""

    def _reset_object(self, mask: torch.Tensor) -> None:
        raise NotImplementedError

    def _update_task_state(self, reset: torch.Tensor | None) -> None:
        """Refresh ``theta``, ``theta_dot`` (and task extras); ``reset`` marks worlds that just reset."""
        raise NotImplementedError

    def _reward(self, action: torch.Tensor, success: torch.Tensor) -> tuple[torch.Tensor, dict]:
        raise NotImplementedError

    def _failed(self) -> torch.Tensor:
        return torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)

    def _object_obs(self) -> torch.Tensor:
        """Privileged object state for the critic [N, k]."""
        raise NotImplementedError

    # ---- public views (refreshed every control step) -----------------------------------------------------
    @property
    def state(self) -> newton.State:
        return self._s0

    @property
    def joint_q(self) -> torch.Tensor:
        """[N, D] rad, hand joints (view)."""
        return self._q[:, self._hc : self._hc + self.num_actions]

    @property
    def joint_qd(self) -> torch.Tensor:
        """[N, D] rad/s, hand joints (view)."""
        return self._qd[:, self._hd : self._hd + self.num_actions]

    @property
    def fingertip_pos(self) -> torch.Tensor:
        """[N, 5, 3] m, wrist frame (zeros in empty slots)."""
        return self.kin.pos

    @property
    def fingertip_jac(self) -> torch.Tensor:
        """[N, 5, 3, D] m/rad, wrist frame."""
        return self.kin.jac

    @property
    def object_pose(self) -> torch.Tensor:
        """[N, 7] world pose of the moving object body (p, quat xyzw)."""
        return self._body_q[:, self._obj_local]

    def fingertip_world(self) -> torch.Tensor:
        """[N, 5, 3] m fingertip points in the world frame."""
        return self.wrist_pos[:, None] + quat_rotate(self.wrist_quat[:, None].expand(-1, 5, 4), self.kin.pos)

    def object_to_world(self, pts: torch.Tensor) -> torch.Tensor:
        """Points [N, K, 3] in the object body frame -> world [N, K, 3] m."""
        pose = self.object_pose
        k = pts.shape[1]
        return pose[:, None, :3] + quat_rotate(pose[:, None, 3:].expand(-1, k, 4), pts)

    def action_to_target(self, a: torch.Tensor) -> torch.Tensor:
        """Actions [N, D] in [-1, 1] -> joint targets [N, D] rad (linear onto the joint limits)."""
        return self._lo + 0.5 * (a.clamp(-1.0, 1.0) + 1.0) * (self._hi - self._lo)

    @property
    def graph_captured(self) -> bool:
        """True once the substep loop replays as a captured graph (CUDA graph on GPU)."""
        return self._graph is not None

    # ---- simulation -------------------------------------------------------------------------------------
    def _physics(self) -> None:
        for i in range(self._substeps):
            if i % self.cfg.sim.collide_every == 0:
                self._pipe.collide(self._s0, self._contacts)
                wp.launch(
                    contact_peak_kernel,
                    dim=1,
                    inputs=[self._contacts.rigid_contact_count, self._contact_peak],
                    device=self.model.device,
                )
            self._s0.clear_forces()
            self.solver.step(
                self._s0,
                self._s1,
                self.control,
                self._contacts,
                self.cfg.sim.dt,
                observables=self.forces.observables,
            )
            self._s0, self._s1 = self._s1, self._s0
        self.forces.update_sensor(self._s0)
        self.kin.update(self._s0)

    def _stream(self):
        """Run Warp work on torch's current CUDA stream (ordered with torch, no host sync); no-op on CPU."""
        if not self.model.device.is_cuda:
            return contextlib.nullcontext()
        # One Warp wrapper per torch stream, shared with the kernel wrappers (interop.warp_stream).
        return wp.ScopedStream(warp_stream(torch.device(self.device)))

    def _simulate(self) -> None:
        """One control step of physics + sensing; from the second call on, a replay of the captured graph."""
        if not self._use_graph:
            self._physics()
        elif self._graph is None:
            self._physics()  # eager first step: loads every kernel module and warms solver buffers
            dev = self.model.device
            # CUDA: capture on a side stream (torch's legacy default stream cannot capture); ScopedCapture
            # does not redirect launches, so the side stream is also made current (it waits on torch's first)
            side = wp.Stream(dev) if dev.is_cuda else None
            scope = wp.ScopedStream(side, sync_enter=True) if side is not None else contextlib.nullcontext()
            s0, s1 = self._s0, self._s1
            try:
                with scope, wp.ScopedCapture(device=dev, stream=side) as cap:
                    self._physics()  # recorded, not executed
                self._graph = cap.graph
            except Exception as err:  # a failed capture must not end a training run: stay eager, loudly
                self._s0, self._s1 = s0, s1
                self._use_graph = False
                warnings.warn(
                    f"graph capture of the substep loop failed on {dev} ({type(err).__name__}: {err}); "
                    "running the physics eagerly (slower)",
                    RuntimeWarning,
                    stacklevel=2,
                )
        else:
            dev = self.model.device
            wp.capture_launch(self._graph, stream=wp.get_stream(dev) if dev.is_cuda else None)

    def _sense(self) -> None:
        """Tactile (sensed, ``ObsCfg``'s sensor model) and contact (noise-free); m_t from the sensed set."""
        fn = self.forces.refresh()
        o = self.cfg.obs
        self.contact = (fn > o.tactile_threshold) & self.active
        sigma_0, sigma_rel = o.tactile_noise()
        tac = self._tactile_fn(
            fn,
            threshold=o.tactile_threshold,
            noise_std=sigma_0,
            noise_rel=sigma_rel,
            seed=self.cfg.seed,
            step=self._step_ctr,
            validate=False,
        )
        self.tactile = tac & self.active
        free = self.active & ~self.contact
        self.stats["tactile_phantom"] += (self.tactile & free).float().sum()
        self.stats["tactile_free"] += free.float().sum()
        sensed = self.tactile.sum(-1)
        self.stats["states"] += self.num_envs
        self.stats["tactile_sum"] += sensed.sum().float()
        self.stats["tactile_two"] += (sensed >= 2).float().sum()
        self.m_t = self._manip(self.kin.pos, self.kin.jac, self.tactile, validate=False)[1]

    def simulate(self, actions: torch.Tensor | None = None) -> None:
        """Advance the physics (and sensing) by one control step (benchmarks): with new ``actions`` [N, D] if
        given, else with the current targets."""
        with self._stream():
            if actions is not None:
                self.apply_actions(actions)
            self._simulate()

    # ---- VecEnv -----------------------------------------------------------------------------------------
    def step(self, actions: torch.Tensor):
        with self._stream():
            return self._step(actions)

    def apply_actions(self, actions: torch.Tensor) -> torch.Tensor:
        """Actions [N, D] in [-1, 1] -> joint targets of the next physics step; returns the clean actions."""
        a = torch.nan_to_num(actions.to(self.device), 0.0)
        if self.cfg.action_noise > 0.0:
            a = a + self.cfg.action_noise * torch.randn(a.shape, generator=self._gen, device=self.device)
        a = a.clamp(-1.0, 1.0)
        ema = self.cfg.action_ema
        self._q_tar = ema * self.action_to_target(a) + (1.0 - ema) * self._q_tar
        if self._mimic is not None:
            f, ld, off, k = self._mimic
            self._q_tar[:, f] = off + k * self._q_tar[:, ld]
        self._tgt[:, self._hc : self._hc + self.num_actions] = self._q_tar
        return a

    def _step(self, actions: torch.Tensor):
        a = self.apply_actions(actions)
        self._simulate()
        self._step_ctr += 1
        overflow = self.take_row_overflow().float().sum()  # worlds past njmax in this control step
        self._sense()
        self._update_task_state(None)
        exploded = ~(torch.isfinite(self._q).all(-1) & torch.isfinite(self._qd).all(-1))
        exploded |= self._qd.abs().amax(-1) > self.cfg.sim.explode_speed
        self.theta_max = torch.maximum(self.theta_max, self.theta)
        success = (self.theta >= self.cfg.success_angle) & ~exploded
        rew, terms = self._reward(a, success)
        rew = torch.where(exploded, torch.zeros_like(rew), torch.nan_to_num(rew, 0.0, 0.0, 0.0))
        terminated = success | self._failed() | exploded
        self.episode_length_buf += 1
        time_outs = (self.episode_length_buf >= self.max_episode_length) & ~terminated
        dones = terminated | time_outs
        d = dones.float()
        self.stats["episodes"] += d.sum()
        self.stats["successes"] += (success.float() * d).sum()
        self.stats["angle"] += (torch.nan_to_num(self.theta_max) * d).sum()
        self.stats["exploded"] += exploded.float().sum()
        self.stats["row_overflow"] += overflow
        if self._nefc is not None:
            torch.maximum(self.stats["rows_peak"], self._nefc.amax().float(), out=self.stats["rows_peak"])
        found = self._contact_peak_t[0]
        per_world = found.float() / self.num_envs
        torch.maximum(self.stats["contacts_peak"], per_world, out=self.stats["contacts_peak"])
        self.stats["contact_overflow"] += (found > self._contact_capacity).float()
        self._contact_peak_t.zero_()
        self.last_success = torch.where(dones, success, self.last_success)
        self.last_episode_angle = torch.where(
            dones, torch.nan_to_num(self.theta_max), self.last_episode_angle
        )
        log = {f"/reward/{k}": v.mean() for k, v in terms.items()}
        log.update(
            {
                "/task/theta": self.theta.mean(),
                "/task/contacts": self.contact.float().sum(-1).mean(),
                "/task/successes": success.float().sum(),  # success events per step
                "/task/exploded": exploded.float().sum(),
                "/task/row_overflow": overflow,
            }
        )
        self.last_action = a
        self._reset_worlds(dones)
        return self.get_observations(), rew, dones.long(), {"time_outs": time_outs, "log": log}

    def _place_wrists(self, mask: torch.Tensor) -> None:
        """Worlds where ``mask`` get a new wrist pose (``ResetCfg.wrist_*_noise`` around the nominal one):
        the root joint's parent frame, the wrist frame of the sensing and d move together."""
        rc = self.cfg.reset
        n, dev = self.num_envs, self.device
        dp = (torch.rand(n, 3, generator=self._gen, device=dev) * 2 - 1) * rc.wrist_pos_noise
        axis = torch.randn(n, 3, generator=self._gen, device=dev)
        axis = axis / axis.norm(dim=-1, keepdim=True).clamp_min(1e-9)
        ang = (torch.rand(n, 1, generator=self._gen, device=dev) * 2 - 1) * rc.wrist_rot_noise
        dq = torch.cat([axis * torch.sin(0.5 * ang), torch.cos(0.5 * ang)], -1)
        w0p, w0q = self._wrist0[:, :3], self._wrist0[:, 3:]
        wq = quat_mul(dq, w0q)
        wp_ = w0p + dp
        # root = wrist' * inv(wrist0) * root0 (the hand moves rigidly with its wrist)
        r0p, r0q = self._root0[:, :3], self._root0[:, 3:]
        rel_q = quat_mul(wq, quat_conjugate(w0q))
        rp = wp_ + quat_rotate(rel_q, r0p - w0p)
        rq = quat_mul(rel_q, r0q)
        m = mask[:, None]
        wrist = torch.where(m, torch.cat([wp_, wq], -1), torch.cat([self.wrist_pos, self.wrist_quat], -1))
        root = torch.where(m, torch.cat([rp, rq], -1), self._joint_X_p[self._root_joint])
        self._joint_X_p[self._root_joint] = root
        self.wrist_pos.copy_(wrist[:, :3])
        self.wrist_quat.copy_(wrist[:, 3:])
        self._kin_wrist.copy_(wrist)
        self.task_axis.copy_(quat_rotate_inv(self.wrist_quat, self._turn_axis_w))
        notify = getattr(self.solver, "notify_model_changed", None)
        if notify is not None:  # MuJoCo poses the fixed (mocap) hand roots from the joint frames
            notify(newton.ModelFlags.JOINT_PROPERTIES)

    def _reset_worlds(self, mask: torch.Tensor) -> None:
        """Masked reset (no host sync): worlds where ``mask`` get a randomized hand pose and object state."""
        n, d = self.num_envs, self.num_actions
        m = mask[:, None]
        if self.cfg.reset.wrist_pos_noise > 0 or self.cfg.reset.wrist_rot_noise > 0:
            self._place_wrists(mask)
        rc = self.cfg.reset
        u = torch.rand(n, d, generator=self._gen, device=self.device) * 2.0 - 1.0
        q_new = self._q0 + rc.joint_noise * u
        if rc.joint_range_noise > 0:  # VTDexManip: q0 + f * U(lo - q0, hi - q0)
            u01 = torch.rand(n, d, generator=self._gen, device=self.device)
            q_new = q_new + rc.joint_range_noise * (self._lo - self._q0 + u01 * (self._hi - self._lo))
        q_new = torch.clamp(q_new, self._lo, self._hi)
        hq = self._q[:, self._hc : self._hc + d]
        hq.copy_(torch.where(m, q_new, hq))
        hqd = self._qd[:, self._hd : self._hd + d]
        qd_new = torch.zeros_like(hqd)
        if rc.joint_vel_noise > 0:
            qd_new = rc.joint_vel_noise * (torch.rand(n, d, generator=self._gen, device=self.device) * 2 - 1)
        self._q_tar = torch.where(m, q_new, self._q_tar)
        self._tgt[:, self._hc : self._hc + d] = self._q_tar
        self._reset_object(mask)
        # a world that exploded may hold NaN anywhere: clear its whole state
        bad = mask & ~(torch.isfinite(self._q).all(-1) & torch.isfinite(self._qd).all(-1))
        self._q.copy_(torch.where(bad[:, None], torch.zeros_like(self._q), self._q))
        self._qd.copy_(torch.where(mask[:, None], torch.zeros_like(self._qd), self._qd))
        hqd.copy_(torch.where(m, qd_new, hqd))  # the hand's reset velocities (after the clearing above)
        if self._warm is not None:
            self._warm.copy_(torch.where(mask[:, None], torch.zeros_like(self._warm), self._warm))
        self._art_mask.copy_(mask.repeat_interleave(self.art_per_world))
        newton.eval_fk(
            self.model,
            self._s0.joint_q,
            self._s0.joint_qd,
            self._s0,
            mask=wp.from_torch(self._art_mask, dtype=wp.bool),
        )
        self.kin.update(self._s0)
        self.forces.normal.masked_fill_(m, 0.0)
        self.episode_length_buf.masked_fill_(mask, 0)
        self.last_action = torch.where(m, torch.zeros_like(self.last_action), self.last_action)
        self.theta_max.masked_fill_(mask, 0.0)
        self._update_task_state(mask)
        self.tactile = self.tactile & ~m
        self.contact = self.contact & ~m
        self.m_t = self._manip(self.kin.pos, self.kin.jac, self.tactile, validate=False)[1]

    def get_observations(self) -> TensorDict:
        o = self.cfg.obs
        q, qd = self.joint_q, self.joint_qd
        qn, qdn = q, qd
        if o.enable_noise:
            qn = q + o.joint_pos_noise * torch.randn(q.shape, generator=self._gen, device=self.device)
            qdn = qd + o.joint_vel_noise * torch.randn(qd.shape, generator=self._gen, device=self.device)
        policy = torch.cat([qn, qdn, self.tactile.float(), self.last_action], -1)
        # VTDexManip's PPO input (base/shadow_hand.py compute_robot_state: unscale(q) to [-1, 1], 0.2 x qdot,
        # clipped to +-5 as its clip_observations): PPO's actor and critic under the paper protocol
        span = (self._hi - self._lo).clamp_min(1e-6)
        joints = torch.cat([2.0 * (qn - self._lo) / span - 1.0, 0.2 * qdn], -1).clamp(-5.0, 5.0)
        if self.cfg.privileged_critic:
            tips = self.kin.pos.reshape(self.num_envs, 15)
            privileged = [self.last_action, tips, self.m_t, self.task_axis, self._object_obs()]
            forces = self.forces.normal.clamp(max=20.0)
            critic = torch.cat([q, qd, self.contact.float(), *privileged, forces], -1)
        else:
            critic = policy
        # insurance for long runs: a non-finite entry would abort rsl_rl's NaN check for all worlds
        policy, critic, joints = (torch.nan_to_num(x, 0.0, 1e4, -1e4) for x in (policy, critic, joints))
        return TensorDict(
            {"policy": policy, "critic": critic, "joints": joints},
            batch_size=[self.num_envs],
            device=self.device,
        )

    # per-world state a replica copies, beside the simulator's joint state, targets and warm start: the
    # task's bookkeeping, the sensing of the last control step and the per-episode wrist pose. Index and
    # geometry tensors (world_object, _root_joint, ref_point_body, ...) are never copied: they belong to the
    # world, not to its state. Subclasses extend the tuple with their own task state.
    _replica_state: tuple[str, ...] = (
        "_q_tar", "last_action", "episode_length_buf", "theta", "theta_dot", "theta_max", "last_success",
        "last_episode_angle", "tactile", "contact", "m_t", "wrist_pos", "wrist_quat", "task_axis",
    )  # fmt: skip

    def replicate_worlds(self, src: torch.Tensor, dst: torch.Tensor) -> None:
        """Worlds ``dst`` [K] become exact copies of worlds ``src`` [K] (int64): joint state, joint targets,
        MuJoCo's warm start, task and sensing state, the wrist pose and the object's joint dynamics that the
        protocol draws per episode. Given the same action afterwards, a world and its replica step
        identically (to float rounding). ``src`` and ``dst`` must hold the same object (ValueError, one host
        sync). Random streams (action noise, observation noise) are not per world: a caller that needs
        identical steps turns ``TaskCfg.action_noise`` off for them."""
        src, dst = src.to(self.device).long(), dst.to(self.device).long()
        if bool((self.world_object[src] != self.world_object[dst]).any()):
            bad = int(torch.nonzero(self.world_object[src] != self.world_object[dst])[0, 0])
            o_src, o_dst = int(self.world_object[src[bad]]), int(self.world_object[dst[bad]])
            raise ValueError(
                f"replicate_worlds: world {int(src[bad])} holds object {o_src}, world {int(dst[bad])} "
                f"object {o_dst} (replicas need the same one)"
            )
        with self._stream():
            for rows in (self._q, self._qd, self._tgt, self.forces.normal, self._kin_wrist):
                rows[dst] = rows[src]
            if self._warm is not None:
                self._warm[dst] = self._warm[src]
            for name in self._replica_state:
                v = getattr(self, name)
                v[dst] = v[src]
            self._joint_X_p[self._root_joint[dst]] = self._joint_X_p[self._root_joint[src]]
            notify = getattr(self.solver, "notify_model_changed", None)
            if notify is not None:  # MuJoCo poses the fixed (mocap) hand roots from the joint frames
                notify(newton.ModelFlags.JOINT_PROPERTIES)
            self._replicate_task(src, dst)
            newton.eval_fk(self.model, self._s0.joint_q, self._s0.joint_qd, self._s0)
            self.kin.update(self._s0)

    def _replicate_task(self, src: torch.Tensor, dst: torch.Tensor) -> None:
        """Task hook of ``replicate_worlds``: copy per-world model data the task draws (after the state)."""

    def take_row_overflow(self) -> torch.Tensor:
        """[N] bool: the world's constraint rows overflowed ``SimCfg.njmax`` in a substep since the last call
        (``env.step`` calls it every control step; MuJoCo-Warp keeps the first ``njmax`` rows and drops the
        rest); clears the overflow bits."""
        if self._overflow is None:
            return torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        over = (self._overflow & self._nefc_overflow_bit) != 0
        self._overflow.zero_()
        return over

    def pop_episode_stats(self) -> dict[str, float]:
        """Finished-episode totals and the other stats (``rows_peak`` and ``contacts_peak`` maxima) since the
        last call (one host sync), then zero them. ``phantom_rate`` = sensed contacts on fingers with no true
        contact / such finger-steps (NaN when there were none)."""
        out = {k: float(v) for k, v in self.stats.items()}
        free = out["tactile_free"]
        out["phantom_rate"] = out["tactile_phantom"] / free if free > 0 else float("nan")
        for v in self.stats.values():
            v.zero_()
        return out


def _quiet_linesearch(solver) -> None:
    """Drop mujoco_warp's per-world prints when the line search or the solver hits its iteration cap
    (``ls_iterations`` / ``iterations``). Both caps are deliberate here: with thousands of worlds a few reach
    them every substep and the prints would flood stdout (``bench/sim_profile.py`` reports the fraction of
    worlds at the cap). Other overflow warnings (contacts, constraint rows) stay."""
    opt = getattr(getattr(solver, "mjw_model", None), "opt", None)
    if opt is not None:
        quiet = int(OverflowType.LS_ITERATIONS) | int(OverflowType.ITERATIONS)
        opt.warn_overflow = int(opt.warn_overflow) & ~quiet


def make_solver(model: newton.Model, sim) -> newton.solvers.SolverMuJoCo:
    """SolverMuJoCo (mujoco_warp, Newton's collision pipeline) with the settings of ``sim`` (a ``SimCfg``)."""
    solver = newton.solvers.SolverMuJoCo(
        model,
        use_mujoco_contacts=False,
        solver="newton",
        integrator=sim.integrator,
        cone=sim.cone,
        impratio=sim.impratio,
        iterations=sim.iterations,
        ls_iterations=sim.ls_iterations,
        tolerance=sim.tolerance,
        ls_tolerance=sim.ls_tolerance,
        njmax=sim.njmax,
        nconmax=sim.nconmax,
    )
    if sim.solver_loop == "unrolled":  # read by mujoco_warp's solve() each time it is launched or captured
        solver.mjw_model.opt.graph_conditional = False
    return solver


def make_collision_pipeline(model: newton.Model, solver, sim) -> newton.CollisionPipeline:
    """Newton's collision pipeline sized by ``sim`` (a ``SimCfg``).

    ``rigid_contact_max=-1`` sizes the contact buffer to what the solver can take (``nconmax`` per world):
    Newton's own estimate is ~2.6k slots per world here (21.7 M, 2 GB at 8192 LEAP worlds), and kernels
    launched over the whole buffer (the contact sensor) pay for every slot.
    """
    kw = {"soft_contact_max": 0}
    if sim.rigid_contact_max == -1:
        kw["rigid_contact_max"] = solver.get_max_contact_count()
    elif sim.rigid_contact_max > 0:
        kw["rigid_contact_max"] = sim.rigid_contact_max
    if sim.broad_phase:
        kw["broad_phase"] = sim.broad_phase
    return newton.CollisionPipeline(model, **kw)


def wrap_angle(x: torch.Tensor) -> torch.Tensor:
    """Wrap to (-π, π]."""
    return torch.remainder(x + math.pi, 2.0 * math.pi) - math.pi
