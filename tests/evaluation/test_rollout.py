"""dexmani_warp.evaluation.rollout: exact episodes per object, unbiased quotas, world counts."""

import itertools
import types

import numpy as np
import pytest
import torch

from dexmani_warp import evaluation

torch.set_num_threads(1)


def test_world_quotas_share_exactly():
    q = evaluation.world_quotas(torch.tensor([0, 0, 0, 1, 1, 2]), 3, 4)
    assert q.tolist() == [2, 1, 1, 2, 2, 4]
    for k, n in ((0, 3), (1, 2), (2, 1)):
        assert int(q[torch.tensor([0, 0, 0, 1, 1, 2]) == k].sum()) == 4, (k, n)
    with pytest.raises(ValueError, match="no world holds it"):
        evaluation.world_quotas(torch.tensor([0, 0]), 2, 3)
    # the fewest worlds with the smallest largest quota: 1000 x 10 caps on 4096 worlds is quota 3 either way
    assert evaluation.world_count(1000, 10, 4096) == 3340 and evaluation.world_count(1000, 4, 4096) == 4000
    for E, k, n in itertools.product((1, 2, 7, 1000), (1, 2, 3, 10), (3, 4, 100, 1000)):
        if k > n:  # evaluate_run splits such a split into object groups first
            with pytest.raises(ValueError, match="world_count"):
                evaluation.world_count(E, k, n)
            continue
        w = evaluation.world_count(E, k, n)
        assert k <= w <= min(n, E * k) and w % k == 0, (E, k, n, w)


class _CoinEnv:
    """Worlds whose episodes succeed with p = 0.5; a success ends after 2 steps, a failure after 10."""

    def __init__(self, world_object, names, seed=0):
        self.world_object = torch.tensor(world_object)
        self.num_envs, self.device, self.max_episode_length = len(world_object), "cpu", 10
        self.scene = types.SimpleNamespace(object_names=names)
        self.cfg = types.SimpleNamespace(sim=types.SimpleNamespace(control_hz=20.0))
        self.gen = torch.Generator().manual_seed(seed)
        n = self.num_envs
        self.t, self.will = torch.zeros(n, dtype=torch.long), torch.zeros(n, dtype=torch.bool)
        self.last_success = torch.zeros(n, dtype=torch.bool)
        self.last_episode_angle = torch.zeros(n)
        self._draw(torch.ones(n, dtype=torch.bool))

    def _draw(self, mask):
        self.will = torch.where(mask, torch.rand(self.num_envs, generator=self.gen) < 0.5, self.will)

    def get_observations(self):
        return torch.zeros(self.num_envs, 1)

    def step(self, action):
        self.t += 1
        done = self.t >= torch.where(self.will, 2, 10)
        self.last_success = torch.where(done, self.will, self.last_success)
        self.last_episode_angle = torch.where(done, self.will.float() * 6.3, self.last_episode_angle)
        self.t.masked_fill_(done, 0)
        self._draw(done)
        return self.get_observations(), torch.zeros(self.num_envs), done.long(), {}


def test_rollout_counts_exact_episodes_without_favouring_short_ones():
    env = _CoinEnv([0, 0, 0, 1, 1], ["a", "b"])
    eps, counts = evaluation.rollout(env, env, lambda obs: obs, 200, quality=False)
    assert [sum(e["object"] == o for e in eps) for o in ("a", "b")] == [200, 200]
    # successes end 5x sooner: counting the first 200 episodes to end would give ~0.83, the quotas ~0.5
    for o in ("a", "b"):
        rate = np.mean([e["success"] for e in eps if e["object"] == o])
        assert abs(rate - 0.5) < 0.12, (o, rate)
    assert all(e["length"] == (2 if e["success"] else 10) for e in eps)
    assert counts["worlds"] == 5 and counts["finished_past_quota"] > 0  # quick worlds ran on, not counted
    assert counts["control_steps"] <= 100 * 10  # largest quota (100 for object b's 2 worlds) x 10 steps
