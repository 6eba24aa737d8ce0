"""Every hand × task builds with N = 2 and runs 20 control steps without NaN (CPU, rsl_rl VecEnv contract)."""

import pytest
import torch

from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.registry import task_names


@pytest.mark.parametrize("task", task_names())
@pytest.mark.parametrize("hand", list(BUILTIN))
def test_build_and_step(env_factory, task, hand):
    env = env_factory(task, hand)
    n, d = env.num_envs, env.num_actions
    assert n == 2 and d == env.hand.num_dofs
    gen = torch.Generator().manual_seed(0)
    for _ in range(20):
        obs, rew, dones, extras = env.step(torch.rand(n, d, generator=gen) * 2 - 1)
        for k in ("policy", "critic"):
            assert obs[k].shape[0] == n and torch.isfinite(obs[k]).all(), k
        assert rew.shape == (n,) and torch.isfinite(rew).all()
        assert dones.shape == (n,) and extras["time_outs"].dtype == torch.bool
    assert env.fingertip_pos.shape == (n, 5, 3) and env.fingertip_jac.shape == (n, 5, 3, d)
    assert env.tactile.dtype == torch.bool and env.m_t.shape == (n, 6) and torch.isfinite(env.m_t).all()
    assert torch.equal(env.fingertip_pos[:, ~env.active], torch.zeros_like(env.fingertip_pos[:, ~env.active]))
    # d: the desired turn axis with its sense, seen from the palm-down wrist frame (world +z -> wrist -z);
    # the faucet turns clockwise seen from above (world -z)
    sense = 1.0 if task == "faucet" else -1.0
    assert torch.allclose(env.task_axis, torch.tensor([0.0, 0.0, sense]).expand(n, 3), atol=1e-5)
    # PPO's input: joint positions and velocities, tactile, last action (no m_t, no fingertip points)
    assert obs["policy"].shape[1] == 2 * d + 5 + d
