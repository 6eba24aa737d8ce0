"""VecEnv wrapper shared by every method: observation groups, frozen encoder, residual action execution.

Observation groups it adds to the task env's own (``policy``, ``critic``):

| group | shape | when |
|---|---|---|
| ``z`` | [N, Z] frozen visual-tactile feature of the last H frames | methods with an encoder |
| ``manip`` | [N, 6] m_t, or [N, 20] retargeted human pose (VTA, VTA-E) | vtm, vta, vta-e, dexmani |
| ``guidance`` | [N, D+15+15D+5+3] flat (q, p, J, tactile, d) for the guidance | residual methods |

Actions: with ``residual=True`` rsl_rl's action is ``u = [a0, Δa, b]`` (3A); the env receives
``clip(a0 + lam_R Δa, -1, 1)`` and b is ignored (it is stored by rsl_rl only for the log-prob).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from .guidance import pack_context


@dataclass
class WrapperConfig:
    residual: bool = False  # latent action [a0, Δa, b] executed as clip(a0 + lam_r Δa)
    lam_r: float = 0.5  # lambda_R, residual scale (Δa starts at 0: zero-initialised output layer)
    use_encoder: bool = False  # add group "z" from the frozen prior's encoder
    encode_every: int = 1  # control steps between encoder passes (frames are still pushed every step)
    manip: str | None = None  # "m_t" | "human" | None: content of group "manip"
    guidance: bool = False  # add the flat "guidance" context group
    policy_group: str = "policy"  # the task env's actor group
    critic_group: str = "critic"  # the task env's critic group

    def __post_init__(self) -> None:
        if self.manip not in (None, "m_t", "human"):
            raise ValueError(f"WrapperConfig.manip: {self.manip!r} is not one of None, 'm_t', 'human'")
        if self.lam_r <= 0:
            raise ValueError(f"WrapperConfig.lam_r: must be > 0, got {self.lam_r}")
        if int(self.encode_every) != self.encode_every or self.encode_every < 1:
            raise ValueError(f"WrapperConfig.encode_every: must be an integer >= 1, got {self.encode_every}")


class MethodEnv(VecEnv):
    """Wraps a ``DexRotationEnv`` (tasks contract) for one method.

    Args:
        env: task env with ``joint_q [N,D]``, ``fingertip_pos``, ``fingertip_jac``, ``tactile``, ``m_t``,
            ``task_axis`` and the rsl_rl VecEnv interface.
        cfg: WrapperConfig.
        prior: frozen prior (``encode``) when ``cfg.use_encoder``.
        camera: ``RobotCamera``-like object with ``render() -> [N,3,S,S] uint8`` and ``reset(mask [N] bool)``.
        retarget: ``fingertips [N,5,3] -> human pose [N,20]`` when ``cfg.manip == "human"``.
    """

    def __init__(self, env, cfg: WrapperConfig, *, prior=None, camera=None, retarget: Callable | None = None):
        self.env, self.cfg = env, cfg
        self.prior, self.camera, self.retarget = prior, camera, retarget
        self.num_envs, self.device = env.num_envs, env.device
        self.max_episode_length = env.max_episode_length
        self.base_actions = env.num_actions
        self.num_actions = 3 * env.num_actions if cfg.residual else env.num_actions
        self.num_dofs = env.joint_q.shape[-1]
        if cfg.use_encoder and (prior is None or camera is None):
            raise ValueError("WrapperConfig.use_encoder needs a prior (encode) and a camera (render)")
        if cfg.manip == "human" and retarget is None:
            raise ValueError("WrapperConfig.manip='human' needs a retarget function")
        self.history = int(prior.config.history) if cfg.use_encoder else 0
        self._hist = None  # FrameHistory: the encoder's input frames as ring buffers
        if cfg.use_encoder:
            from .frame_history import FrameHistory

            self._hist = FrameHistory(self.num_envs, self.history, prior.config.image_size, self.device)
            # an encoder that takes time_index reads the rings in place; others get the frames oldest first
            self._ring_encoder = "time_index" in inspect.signature(prior.encode).parameters
        self._z: torch.Tensor | None = None  # last encoder output [N,Z]
        self._frames = 0  # control steps observed (host counter: no sync)
        self._obs = self._observe(torch.ones(self.num_envs, dtype=torch.bool, device=self.device))

    # rsl_rl writes episode_length_buf (init_at_random_ep_len); keep it the env's own tensor
    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self.env.episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        self.env.episode_length_buf = value

    def __getattr__(self, name):  # model, state, hand, joint_q ... of the task env
        if name == "env":
            raise AttributeError(name)
        return getattr(self.env, name)

    # ---- observations -------------------------------------------------------------------------------------
    def _update_history(self, reset: torch.Tensor) -> torch.Tensor:
        """Push the current frame; envs in ``reset`` [N] bool restart with H copies of it. -> z [N,Z]."""
        self.camera.reset(reset)
        hist = self._hist
        hist.push(self.camera.render(), self.env.tactile, reset)  # in place: no copy of the history
        # z is refreshed every encode_every steps for all envs at once (an env that just reset keeps the
        # previous z for at most encode_every - 1 steps); encode_every = 1 is the paper's per-step encoder
        if self._z is None or self._frames % self.cfg.encode_every == 0:
            if self._ring_encoder:
                self._z = self.prior.encode(hist.rgb, hist.tactile, time_index=hist.time_index)
            else:
                self._z = self.prior.encode(*hist.ordered())
        self._frames += 1
        return self._z

    def _observe(self, reset: torch.Tensor) -> TensorDict:
        base = self.env.get_observations()
        groups = {k: base[k] for k in base.keys()}
        e = self.env
        if self.cfg.use_encoder:
            groups["z"] = self._update_history(reset)
        if self.cfg.manip == "m_t":
            groups["manip"] = e.m_t
        elif self.cfg.manip == "human":
            groups["manip"] = self.retarget(e.fingertip_pos)
        if self.cfg.guidance:
            groups["guidance"] = pack_context(
                e.joint_q, e.fingertip_pos, e.fingertip_jac, e.tactile, e.task_axis
            )
        # finite by construction, as the task env's own groups (PPOCfg.check_for_nan is off: no host sync)
        for k in ("z", "manip", "guidance"):
            if k in groups:
                groups[k] = torch.nan_to_num(groups[k], 0.0, 1e4, -1e4)
        return TensorDict(groups, batch_size=[self.num_envs], device=self.device)

    def get_observations(self) -> TensorDict:
        return self._obs

    def rewrap(self, env) -> MethodEnv:
        """The same method around another task env of the same hand (e.g. an evaluation split).

        Shares the prior and retargeting; builds a new camera for ``env`` (same config and image size).
        """
        camera = None
        if self.camera is not None:
            from .vision import RobotCamera

            camera = RobotCamera(env, self.camera.cfg, image_size=self.camera.S)
        return MethodEnv(env, self.cfg, prior=self.prior, camera=camera, retarget=self.retarget)

    def replicate_worlds(self, src: torch.Tensor, dst: torch.Tensor) -> None:
        """Worlds ``dst`` become exact copies of worlds ``src`` (the task env's ``replicate_worlds``) with the
        method's own per-world state: the encoder's frame history, z and the observation groups."""
        self.env.replicate_worlds(src, dst)
        if self._hist is not None:
            for ring in (self._hist.rgb, self._hist.tactile):
                ring[dst] = ring[src]
        if self._z is not None:
            self._z[dst] = self._z[src]
        for k in self._obs.keys():
            self._obs[k][dst] = self._obs[k][src]

    # ---- actions ------------------------------------------------------------------------------------------
    def executed_action(self, u: torch.Tensor) -> torch.Tensor:
        """rsl_rl action -> env action in [-1,1]^A."""
        if not self.cfg.residual:
            return u.clamp(-1.0, 1.0)
        a0, da = u[:, : self.base_actions], u[:, self.base_actions : 2 * self.base_actions]
        return (a0 + self.cfg.lam_r * da).clamp(-1.0, 1.0)

    def step(self, actions: torch.Tensor):
        _, rew, dones, extras = self.env.step(self.executed_action(actions))
        self._obs = self._observe(dones.bool())
        return self._obs, rew, dones, extras
