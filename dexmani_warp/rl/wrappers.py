"""VecEnv wrapper shared by every method: observation groups, frozen encoder, residual action execution.

Observation groups it adds to the task env's own (``policy``, ``critic``):

| group | shape | when |
|---|---|---|
| ``z`` | [N, Z] frozen visual-tactile feature of the last H frames | methods with an encoder |
| ``manip`` | [N, 6] m_t, or [N, 20] retargeted human pose (VTA, VTA-E) | vtm, vta, vta-e, dexmani |
| ``guidance`` | [N, D+15+15D+5+3] flat (q, p, J, tactile, d) for the guidance | residual methods |

The encoder's history takes a frame at the human recordings' rate (``WrapperConfig.frame_hz``, 30 Hz): every
``frame_every = round(control_hz / frame_hz)`` control steps (2 at the ``paper`` protocol's 60 Hz, 1 at the
default 20 Hz); only those steps render, push and encode, the others keep z.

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
    # control steps between encoder passes, rounded up to whole frames of the history (below); 1 = z of every
    # new frame, the paper's per-step encoder
    encode_every: int = 1
    # Hz, the frame rate of the human recordings the frozen encoder was pretrained on (docs/human_data.md,
    # ``fps``: 30, as in the paper): the history takes a frame every round(control_hz / frame_hz) control
    # steps (at least 1), so its H frames span the time they spanned in pretraining (8 frames = 0.27 s);
    # frame steps render, push and encode, steps between them keep z. None: a frame every control step
    frame_hz: float | None = 30.0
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
        if self.frame_hz is not None and not self.frame_hz > 0:
            raise ValueError(f"WrapperConfig.frame_hz: must be > 0 or None, got {self.frame_hz}")


def frame_steps(control_hz: float | None, frame_hz: float | None) -> int:
    """Control steps between two frames of the encoder's history: round(control_hz / frame_hz), at least 1
    (1 where either rate is unknown)."""
    if not control_hz or frame_hz is None:
        return 1
    return max(1, round(float(control_hz) / float(frame_hz)))


def env_control_hz(env) -> float | None:
    """The task env's control rate (``env.cfg.sim.control_hz``), None where it has none."""
    return getattr(getattr(getattr(env, "cfg", None), "sim", None), "control_hz", None)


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
        # frame cadence (WrapperConfig.frame_hz) and z cadence in frames (encode_every rounded up to frames)
        self.frame_every = frame_steps(env_control_hz(env), cfg.frame_hz)
        self.encode_every_frames = -(-int(cfg.encode_every) // self.frame_every)
        self._steps = 0  # control steps observed (host counters: no sync)
        self._frames = 0  # frames pushed
        self._pending: torch.Tensor | None = None  # [N] bool envs reset since the last frame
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
        # z is refreshed every encode_every_frames frames for all envs at once (an env that just reset keeps
        # the previous z until then); 1 is the paper's per-step encoder
        if self._z is None or self._frames % self.encode_every_frames == 0:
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
            # a frame every frame_every steps; envs reset in between restart their history at the next frame
            # (until then they keep z, at most frame_every - 1 steps)
            pending = reset if self._pending is None else self._pending | reset
            if self._steps % self.frame_every == 0:
                self._pending = None
                self._update_history(pending)
            else:
                self._pending = pending
            self._steps += 1
            groups["z"] = self._z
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
        method's own per-world state: the encoder's frame history, z, a reset waiting for the next frame and
        the observation groups."""
        self.env.replicate_worlds(src, dst)
        if self._pending is not None:
            self._pending[dst] = self._pending[src]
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
