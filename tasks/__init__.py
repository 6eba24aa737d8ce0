"""Newton task environments (installed as ``dexmani_warp.tasks``): Unscrew Cap, Rotate Object, Turn Faucet.

``make_env(task, hand, num_envs, device, **overrides)`` returns a :class:`DexRotationEnv` (an rsl_rl VecEnv).
Overrides are TaskCfg fields (``split="unseen"``, ``seed=3``, ``sim=SimCfg(dt=1/480)``, ...). The tasks are
those of ``dexmani_warp.registry`` (``task_names()``); each names its env class and default config there.
"""

from __future__ import annotations

import dataclasses

from dexmani_warp.registry import load, task_names, task_spec

from .base import DexRotationEnv
from .cfg import CapRewardCfg, ObsCfg, ResetCfg, RotateRewardCfg, SimCfg, TaskCfg, apply_reward_fields


def task_cfg(task: str, **overrides) -> TaskCfg:
    """The default TaskCfg of ``task`` with ``overrides`` (TaskCfg field names) applied; ``reward`` may be a
    config or a dict of fields set on the task's own reward config."""
    if task not in task_names():
        raise ValueError(f"task: expected one of {task_names()}, got {task!r}")
    fields = {f.name for f in dataclasses.fields(TaskCfg)}
    bad = sorted(set(overrides) - fields)
    if bad:
        raise ValueError(f"make_env: unknown TaskCfg field(s) {bad}; valid: {sorted(fields)}")
    reward = overrides.pop("reward", None)
    if isinstance(reward, dict):  # reward.* fields (tasks.cfg.task_overrides) over the task's own reward
        return apply_reward_fields(load(task_spec(task).default_cfg)(task, **overrides), reward)
    if reward is not None:
        overrides["reward"] = reward
    return load(task_spec(task).default_cfg)(task, **overrides)


def make_env(
    task: str, hand: str = "leap", num_envs: int = 2, device: str = "cpu", **overrides
) -> DexRotationEnv:
    """The batched environment of ``task`` (a registered task: cap | rotate | faucet | ...) on ``hand`` with
    ``num_envs`` worlds."""
    if num_envs < 1:
        raise ValueError(f"num_envs: must be >= 1, got {num_envs}")
    cfg = task_cfg(task, hand=hand, num_envs=num_envs, device=device, **overrides)
    return load(task_spec(task).env)(cfg)


__all__ = [
    "CapRewardCfg",
    "DexRotationEnv",
    "ObsCfg",
    "ResetCfg",
    "RotateRewardCfg",
    "SimCfg",
    "TaskCfg",
    "make_env",
    "task_cfg",
    "task_names",
    "task_spec",
]
