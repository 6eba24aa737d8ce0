"""Newton task environments (installed as ``dexmani_warp.tasks``): Unscrew Cap, Rotate Object, Turn Faucet.

``make_env(task, hand, num_envs, device, **overrides)`` returns a :class:`DexRotationEnv` (an rsl_rl VecEnv).
Overrides are TaskCfg fields (``split="unseen"``, ``seed=3``, ``sim=SimCfg(dt=1/480)``, ...).
"""

from __future__ import annotations

import dataclasses

from .base import DexRotationEnv
from .cfg import CapRewardCfg, ObsCfg, ResetCfg, RotateRewardCfg, SimCfg, TaskCfg

TASKS = ("cap", "rotate", "faucet")


def task_cfg(task: str, **overrides) -> TaskCfg:
    """The default TaskCfg of ``task`` with ``overrides`` (TaskCfg field names) applied."""
    from . import rotate_object, turn_faucet, unscrew_cap

    mods = {"cap": unscrew_cap, "rotate": rotate_object, "faucet": turn_faucet}
    if task not in mods:
        raise ValueError(f"task: expected one of {TASKS}, got {task!r}")
    fields = {f.name for f in dataclasses.fields(TaskCfg)}
    bad = sorted(set(overrides) - fields)
    if bad:
        raise ValueError(f"make_env: unknown TaskCfg field(s) {bad}; valid: {sorted(fields)}")
    return mods[task].default_cfg(**overrides)


def make_env(
    task: str, hand: str = "leap", num_envs: int = 2, device: str = "cpu", **overrides
) -> DexRotationEnv:
    """The batched environment of ``task`` (cap | rotate | faucet) on ``hand`` with ``num_envs`` worlds."""
    from .rotate_object import RotateObjectEnv
    from .turn_faucet import TurnFaucetEnv
    from .unscrew_cap import UnscrewCapEnv

    if num_envs < 1:
        raise ValueError(f"num_envs: must be >= 1, got {num_envs}")
    cfg = task_cfg(task, hand=hand, num_envs=num_envs, device=device, **overrides)
    cls = {"cap": UnscrewCapEnv, "rotate": RotateObjectEnv, "faucet": TurnFaucetEnv}[task]
    return cls(cfg)


__all__ = [
    "TASKS",
    "CapRewardCfg",
    "DexRotationEnv",
    "ObsCfg",
    "ResetCfg",
    "RotateRewardCfg",
    "SimCfg",
    "TaskCfg",
    "make_env",
    "task_cfg",
]
