"""The policy of a checkpoint, rebuilt as training built it: ``TrainingAssembly``."""

from __future__ import annotations

import os
from pathlib import Path

from dexmani_warp.registry import guided_methods, method_spec

from .provenance import file_sha256


class TrainingAssembly:
    """Rebuilds what train/run.py built for a checkpoint: method, prior, task settings, wrapper, runner.

    Everything comes from the checkpoint's recorded ``BuildCfg`` (``dexmani_warp.rl.build``): the same task
    env settings (protocol, ``--env``, objects root, episode length) as training, so the policy
    is evaluated on the env it was trained for.

    Args:
        ckpt: checkpoint.pt written by train/run.py.
        device: torch / warp device of the evaluation.
        prior: overrides the prior path saved in the checkpoint (None: as in training).
    """

    def __init__(self, ckpt: Path, device: str, prior: str | None = None):
        from dexmani_warp.rl.build import checkpoint_build_cfg
        from dexmani_warp.rl.runner import read_checkpoint

        try:
            payload = read_checkpoint(ckpt)
        except (ValueError, FileNotFoundError) as err:
            raise SystemExit(f"{err}: not a train/run.py checkpoint") from None
        infos = payload.get("infos")
        if not isinstance(infos, dict):
            raise SystemExit(f"{ckpt}: not a train/run.py checkpoint (no 'infos' with the run's settings)")
        changes = {"device": device, "compile_encoder": device.startswith("cuda")}
        if prior:
            changes["prior"] = prior
        try:
            self.cfg = checkpoint_build_cfg(ckpt, infos, **changes)
        except ValueError as err:
            raise SystemExit(str(err)) from None
        if method_spec(self.cfg.method).prior is not None and not os.path.isfile(self.cfg.prior):
            raise SystemExit(f"{ckpt}: its prior {self.cfg.prior} does not exist (--prior PATH if it moved)")
        self.ckpt, self.device, self.infos, self._payload = ckpt, device, infos, payload
        self.method, self.prior_path = self.cfg.method, self.cfg.prior
        # residual methods: their guidance mode is part of the run
        self.guidance_mode = self.cfg.guidance if self.method in guided_methods() else None
        self.task, self.hand = self.cfg.task, self.cfg.hand
        self.saved_args = dict(infos.get("args") or {})
        self._wrapper = None  # the first env's method wrapper (its runner holds the policy)
        self.runner_cfg: dict | None = None
        self.policy = None

    def env_overrides(self) -> dict:
        """TaskCfg overrides of the training run (the recorded BuildCfg's)."""
        try:
            return self.cfg.env_overrides()
        except ValueError as err:
            raise SystemExit(f"{self.ckpt}: recorded task settings: {err}") from None

    def wrap(self, env):
        """The env the policy steps: the method wrapper around ``env`` (the task env itself for ppo).

        The first call builds the wrapper and the runner on ``env`` and loads the checkpoint's actor."""
        if self._wrapper is not None:
            w = self._wrapper
            return w.rewrap(env) if hasattr(type(w), "rewrap") else env
        from dexmani_warp.rl.build import build

        built = build(self.cfg, env=env)
        try:
            built.runner.alg.load(self._payload, {"actor": True}, True)
        except (RuntimeError, KeyError) as err:
            first = str(err).strip().splitlines()[0]
            msg = f"{self.ckpt}: its networks do not match its recorded settings ({first})"
            raise SystemExit(msg) from None
        self.preset = self.cfg.preset
        self._wrapper, self.runner_cfg = built.train_env, built.runner_cfg
        self.policy = built.runner.get_inference_policy(device=self.device)
        return built.train_env

    @property
    def guidance(self):
        """The residual actor's ``Guidance`` object (None for methods without one, or before ``wrap``)."""
        actor = (self.runner_cfg or {}).get("actor") or {}
        return actor.get("guidance") if isinstance(actor, dict) else None

    def act(self, mode: str):
        """obs -> rsl_rl action [N, A or 3A]: the mean action or one sampled as in training."""
        pol = self.policy
        return pol if mode == "mean" else (lambda obs: pol(obs, stochastic_output=True))

    def describe(self) -> dict:
        curve = self.infos.get("curve") or []
        return {
            "checkpoint": str(self.ckpt),
            "task": self.task,
            "hand": self.hand,
            "method": self.method,
            "guidance": self.guidance_mode,
            "prior": self.prior_path,
            "prior_sha256": file_sha256(self.prior_path) if self.prior_path else None,
            "train_seed": self.cfg.seed,
            "protocol": self.cfg.protocol,
            "env": list(self.cfg.env),
            "iterations": int(self.infos.get("next_iter", 0)),
            "env_steps": int(curve[-1]["env_steps"]) if curve else 0,
            "preset": getattr(self, "preset", None),
            "args": self.saved_args,
        }
