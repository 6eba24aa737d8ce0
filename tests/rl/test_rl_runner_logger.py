"""SyncFreeLogger: rsl_rl's episode statistics without a host sync per control step."""

import pytest
import torch
from rsl_rl.utils.logger import Logger

from dexmani_warp.rl.runner import SyncFreeLogger


def _logger(cls, num_envs: int = 4) -> Logger:
    lg = cls(
        log_dir=None, cfg={"algorithm": {}}, env_cfg={}, num_envs=num_envs, is_distributed=False,
        gpu_world_size=1, gpu_global_rank=0, device="cpu",
    )  # fmt: skip
    lg.writer = object()  # process_env_step only checks that a writer exists
    return lg


def _stream(steps: int = 30, num_envs: int = 4, seed: int = 0):
    """Random rewards and episode ends of varying length (fewer than 100 episodes in all)."""
    g = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        rew = torch.rand(num_envs, generator=g) - 0.3
        dones = (torch.rand(num_envs, generator=g) < 0.2).long()
        yield rew, dones


def test_means_equal_rsl_rl_over_the_same_episodes(monkeypatch):
    ref, ours = _logger(Logger), _logger(SyncFreeLogger)
    for rew, dones in _stream():
        ref.process_env_step(rew, dones, {"log": {"x": rew.mean()}})
    calls = []
    orig = torch.Tensor.nonzero
    monkeypatch.setattr(torch.Tensor, "nonzero", lambda *a, **k: calls.append(1) or orig(*a, **k))
    for rew, dones in _stream():
        ours.process_env_step(rew, dones, {"log": {"x": rew.mean()}})
    assert not calls, "the per-step path must not look up finished episodes on the host"
    ours.flush_episode_sums()
    assert 0 < len(ref.rewbuffer) < 100  # rsl_rl kept every episode: the two means cover the same ones
    mean = sum(ref.rewbuffer) / len(ref.rewbuffer)
    assert list(ours.rewbuffer) == pytest.approx([mean], rel=1e-5)
    assert list(ours.lenbuffer) == pytest.approx([sum(ref.lenbuffer) / len(ref.lenbuffer)])
    torch.testing.assert_close(ours.cur_reward_sum, ref.cur_reward_sum)  # running episodes carry on alike
    assert len(ours.ep_extras) == len(ref.ep_extras) == 30


def test_an_iteration_without_finished_episodes_has_no_means():
    """Missing, not the previous iteration's values repeated (rsl_rl's log skips empty buffers)."""
    lg = _logger(SyncFreeLogger, num_envs=2)
    lg.process_env_step(torch.tensor([1.0, 2.0]), torch.tensor([1, 0]), {})
    lg.flush_episode_sums()
    assert list(lg.rewbuffer) == [1.0] and list(lg.lenbuffer) == [1.0]
    lg.process_env_step(torch.tensor([1.0, 1.0]), torch.tensor([0, 0]), {})
    lg.flush_episode_sums()
    assert list(lg.rewbuffer) == [] and list(lg.lenbuffer) == []
    lg.process_env_step(torch.tensor([0.5, 0.5]), torch.tensor([1, 1]), {})
    lg.flush_episode_sums()  # env 0: 1.0 + 0.5 over 2 steps, env 1: 2 + 1 + 0.5 over 3 steps
    assert list(lg.rewbuffer) == pytest.approx([(1.5 + 3.5) / 2]) and list(lg.lenbuffer) == [2.5]


class _Writer:
    def __init__(self):
        self.scalars = []

    def add_scalar(self, key, value, step):
        self.scalars.append((key, step))


def test_log_writes_no_mean_reward_point_for_an_iteration_without_episodes(capsys):
    lg = _logger(SyncFreeLogger, num_envs=2)
    lg.writer = _Writer()
    lg.cfg = {"algorithm": {}, "num_steps_per_env": 1}
    kw = dict(collect_time=0.1, learn_time=0.1, loss_dict={}, learning_rate=1e-3, action_std=torch.ones(2),
              rnd_weight=None)  # fmt: skip
    lg.process_env_step(torch.tensor([1.0, 2.0]), torch.tensor([1, 1]), {})
    lg.log(0, 0, 2, **kw)
    lg.process_env_step(torch.tensor([1.0, 2.0]), torch.tensor([0, 0]), {})
    lg.log(1, 0, 2, **kw)
    points = [step for key, step in lg.writer.scalars if key == "Train/mean_reward"]
    assert points == [0]  # iteration 1: a gap, not a repeat
    assert "no episode ended in this iteration" in capsys.readouterr().out
