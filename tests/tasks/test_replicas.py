"""DexRotationEnv.replicate_worlds: replicas of a state given one action step identically, under every
protocol (the guidance-signal probe compares candidates on such replicas)."""

import pytest
import torch
from dexmani_warp.tasks import make_env
from dexmani_warp.tasks.cfg import task_overrides


def _diverged_env(task: str, protocol: str, n: int = 4):
    """n worlds of one object, stepped apart by random actions (the protocol's per-episode draws differ)."""
    obj = {"cap": "cap_00"}.get(task)
    kw = task_overrides([], protocol)
    env = make_env(task, "leap", n, "cpu", seed=3, **kw, **({"objects": (obj,)} if obj else {}))
    g = torch.Generator().manual_seed(0)
    for _ in range(3):
        env.step((0.6 * torch.randn(n, env.num_actions, generator=g)).clamp(-1, 1))
    return env


@pytest.mark.parametrize("protocol", ["default", "paper"])
def test_replicas_of_a_state_turn_the_cap_identically(protocol):
    env = _diverged_env("cap", protocol)
    n = env.num_envs
    assert not torch.allclose(env.joint_q[0], env.joint_q[1])  # the worlds differ before
    env.replicate_worlds(torch.zeros(n - 1, dtype=torch.long), torch.arange(1, n))
    env.cfg.action_noise = 0.0  # the noise stream is shared by the worlds: off for identical steps
    theta0 = env.theta.clone()
    a = (0.5 * torch.randn(1, env.num_actions, generator=torch.Generator().manual_seed(1))).clamp(-1, 1)
    for _ in range(2):
        env.step(a.expand(n, -1))
    turn = env.theta - theta0
    assert float(turn.max() - turn.min()) < 1e-5, turn
    assert float((env.joint_q - env.joint_q[:1]).abs().max()) < 1e-4


def test_replicas_refuse_worlds_of_another_object():
    env = make_env("cap", "leap", 2, "cpu", objects=("cap_00", "cap_05"))
    assert int(env.world_object[0]) != int(env.world_object[1])
    with pytest.raises(ValueError, match="same one"):
        env.replicate_worlds(torch.tensor([0]), torch.tensor([1]))
