"""Typed PPO settings and their rsl-rl-lib 5.5.1 runner config.

Presets: ``paper`` = supplement §3 (200 envs, 32 steps, 4 minibatches, 10 epochs, [1024, 1024, 512] ELU,
lr 3e-4, clip 0.2, γ 0.96, λ 0.95, init std 0.8, KL 0.016, no entropy); ``throughput`` = the same algorithm
sized for thousands of GPU envs (8192 envs, 16 steps, 8 minibatches, 5 epochs); ``cpu`` = a small smoke-test
configuration for machines without a GPU (8 envs, 8 steps, [128, 128] nets).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

OBS_GROUPS = ("policy", "critic", "joints")  # the task env's groups (tasks/base.py get_observations)


@dataclass
class PPOCfg:
    """PPO hyperparameters (names follow rsl_rl) plus the env count the preset is meant for."""

    num_envs: int = 200  # the paper preset is the supplement's PPO table (§3), field by field
    num_steps_per_env: int = 32  # supplement §3
    num_learning_epochs: int = 10  # supplement §3
    num_mini_batches: int = 4  # supplement §3
    learning_rate: float = 3e-4  # supplement §3
    schedule: str = "adaptive"  # supplement §3: the learning rate follows the KL to desired_kl
    desired_kl: float = 0.016  # supplement §3
    clip_param: float = 0.2  # supplement §3
    gamma: float = 0.96  # supplement §3
    lam: float = 0.95  # supplement §3 (GAE lambda)
    entropy_coef: float = 0.0  # supplement §3: no entropy bonus
    value_loss_coef: float = 1.0  # rsl_rl's default (the supplement gives none)
    max_grad_norm: float = 1.0  # rsl_rl's default (the supplement gives none)
    init_std: float = 0.8  # supplement §3: initial action std, on actions normalised to [-1, 1]
    actor_hidden: list[int] = field(default_factory=lambda: [1024, 1024, 512])  # supplement §3
    critic_hidden: list[int] = field(default_factory=lambda: [1024, 1024, 512])  # supplement §3
    activation: str = "elu"  # supplement §3
    # running mean / std of the inputs: joint angles, velocities, fingertip positions, forces and m_t differ
    # in scale and unit
    obs_normalization: bool = True
    # the task env's observation groups PPO's actor and critic read (the guided methods choose their own,
    # rl/methods.py): "policy" = joint positions and velocities, sensed tactile, last action; "critic" =
    # the privileged state (TaskCfg.privileged_critic) or "policy"; "joints" = VTDexManip's PPO input
    # (base/shadow_hand.py compute_robot_state: joint positions scaled to [-1, 1] and 0.2 x velocities)
    actor_obs: str = "policy"
    critic_obs: str = "critic"  # the critic's group, one of the same ("joints" for both = VTDexManip's)
    save_interval: int = 50  # iterations between checkpoints
    # rsl_rl's NaN check of every observation group, rewards and dones: a host sync per group and step. Off:
    # the task envs return finite values by construction (nan_to_num, exploded worlds reset and counted)
    check_for_nan: bool = False

    def __post_init__(self) -> None:
        for name in ("actor_obs", "critic_obs"):
            if getattr(self, name) not in OBS_GROUPS:
                raise ValueError(f"PPOCfg.{name}: expected one of {OBS_GROUPS}, got {getattr(self, name)!r}")

    def to_runner_cfg(self, run_name: str = "", logger: str = "tensorboard") -> dict:
        """The ``train_cfg`` dict of rsl_rl's ``OnPolicyRunner`` (actor and critic as separate MLPModels)."""
        if self.num_envs * self.num_steps_per_env < self.num_mini_batches:
            raise ValueError(
                f"PPOCfg: num_envs*num_steps_per_env={self.num_envs * self.num_steps_per_env} < "
                f"num_mini_batches={self.num_mini_batches}"
            )
        return {
            "num_steps_per_env": self.num_steps_per_env,
            "save_interval": self.save_interval,
            "run_name": run_name,
            "logger": logger,
            "check_for_nan": self.check_for_nan,
            "obs_groups": {"actor": [self.actor_obs], "critic": [self.critic_obs]},
            "algorithm": {
                "class_name": "PPO",
                "learning_rate": self.learning_rate,
                "num_learning_epochs": self.num_learning_epochs,
                "num_mini_batches": self.num_mini_batches,
                "clip_param": self.clip_param,
                "gamma": self.gamma,
                "lam": self.lam,
                "entropy_coef": self.entropy_coef,
                "desired_kl": self.desired_kl,
                "schedule": self.schedule,
                "max_grad_norm": self.max_grad_norm,
                "value_loss_coef": self.value_loss_coef,
            },
            "actor": {
                "class_name": "MLPModel",
                "hidden_dims": list(self.actor_hidden),
                "activation": self.activation,
                "obs_normalization": self.obs_normalization,
                "distribution_cfg": {
                    "class_name": "GaussianDistribution",
                    "init_std": self.init_std,
                    "std_type": "scalar",
                },
            },
            "critic": {
                "class_name": "MLPModel",
                "hidden_dims": list(self.critic_hidden),
                "activation": self.activation,
                "obs_normalization": self.obs_normalization,
            },
        }


PRESETS: dict[str, PPOCfg] = {
    "paper": PPOCfg(),
    "throughput": PPOCfg(num_envs=8192, num_steps_per_env=16, num_learning_epochs=5, num_mini_batches=8),
    "cpu": PPOCfg(
        num_envs=8,
        num_steps_per_env=8,
        num_learning_epochs=2,
        num_mini_batches=2,
        actor_hidden=[128, 128],
        critic_hidden=[128, 128],
        save_interval=5,
    ),
}


def check_preset(name: str, where: str = "PPO preset") -> str:
    """``name`` if it is a preset of ``PRESETS``, else a ValueError naming ``where`` and the presets."""
    if name not in PRESETS:
        raise ValueError(f"{where}: expected one of {sorted(PRESETS)}, got {name!r}")
    return name


def ppo_preset(name: str, **overrides) -> PPOCfg:
    """A copy of preset ``name`` (paper | throughput | cpu) with field ``overrides``."""
    check_preset(name)
    fields = {f.name for f in dataclasses.fields(PPOCfg)}
    bad = sorted(set(overrides) - fields)
    if bad:
        raise ValueError(f"PPO preset {name!r}: unknown field(s) {bad}")
    return dataclasses.replace(PRESETS[name], **overrides)


#: the PPOCfg field types ``--env ppo.FIELD=VALUE`` sets (``list[int]``: ``ppo.actor_hidden=256,128``)
ENV_TYPES = ("bool", "int", "float", "str", "list[int]")


def ppo_overrides(
    items: list[str] | tuple[str, ...] = (), protocol: str = "default", settings: dict | None = None
) -> tuple[str | None, dict]:
    """-> (the PPO preset the protocol fixes or None, PPOCfg field overrides) from the ``ppo.*`` entries of
    the protocol's settings and of ``items`` (``ppo.actor_obs=policy``, ``ppo.preset=throughput``)."""
    from dataclasses import fields

    from dexmani_warp.tasks.cfg import merged_settings, parse_field

    types = {f.name: f.type for f in fields(PPOCfg)}
    preset, out = None, {}
    for key, text in merged_settings(items, protocol, settings).items():
        grp, _, name = key.rpartition(".")
        if grp != "ppo":
            continue
        if name == "num_envs":
            raise ValueError(f"--env {key}={text}: the world count is --num-envs")
        if name == "preset":
            preset = check_preset(text, f"--env {key}={text}")
        elif types.get(name) in ENV_TYPES:
            out[name] = parse_field(f"--env {key}", text, types[name], f"PPOCfg.{name}")
        else:
            allowed = ["preset", *(k for k, t in types.items() if t in ENV_TYPES and k != "num_envs")]
            raise ValueError(f"--env {key}={text}: unknown PPO setting (ppo.*: {allowed})")
    return preset, out
