"""Multi-process training through rsl_rl's torch.distributed path, on CPU with gloo (two processes).

With the same seed every rank collects the same rollout, so the all-reduced gradient equals the single-process
gradient and the trained parameters must match a one-process run exactly (up to float rounding). With
different seeds per rank the ranks still end with identical parameters (gradients are averaged, not local).
"""

from __future__ import annotations

import os
import socket

import pytest
import torch
import torch.multiprocessing as mp
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from dexmani_warp.rl.runner import DexOnPolicyRunner, DistInfo, latest_checkpoint


class _ToyEnv(VecEnv):
    """Drive a 1-DoF angular speed toward a per-env target (a few lines of physics)."""

    def __init__(self, num_envs: int = 16, num_actions: int = 2):
        self.num_envs, self.num_actions, self.max_episode_length = num_envs, num_actions, 20
        self.device, self.cfg = "cpu", {"name": "toy"}
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.omega = torch.zeros(num_envs)
        self.target = torch.rand(num_envs) * 2 - 1

    def get_observations(self) -> TensorDict:
        pol = torch.stack([self.omega, self.target], -1)
        return TensorDict({"policy": pol, "critic": pol}, batch_size=[self.num_envs])

    def step(self, actions):
        self.omega = 0.8 * self.omega + 0.5 * actions.clamp(-1, 1).mean(-1)
        rew = torch.exp(-4 * (self.omega - self.target).abs())
        self.episode_length_buf += 1
        dones = self.episode_length_buf >= self.max_episode_length
        self.episode_length_buf[dones] = 0
        self.omega[dones] = 0
        return self.get_observations(), rew, dones.long(), {"time_outs": dones}


def _cfg() -> dict:
    return {
        "num_steps_per_env": 8,
        "save_interval": 1,
        "logger": "tensorboard",
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "algorithm": {
            "class_name": "PPO",
            "learning_rate": 1e-3,
            "num_learning_epochs": 2,
            "num_mini_batches": 1,
            "schedule": "fixed",
            "entropy_coef": 0.0,
        },
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": [16],
            "obs_normalization": True,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.5},
        },
        "critic": {"class_name": "MLPModel", "hidden_dims": [16], "obs_normalization": True},
    }


def _train(seed: int, log_dir: str | None) -> dict[str, torch.Tensor]:
    torch.manual_seed(seed)
    env = _ToyEnv()
    runner = DexOnPolicyRunner(env, _cfg(), log_dir=log_dir, device="cpu")
    runner.learn(num_learning_iterations=3)
    return {k: v.clone() for k, v in runner.alg.actor.state_dict().items()}


def _worker(rank: int, world: int, port: int, same_seed: bool, log_dir: str, out: str) -> None:
    os.environ.update(
        MASTER_ADDR="127.0.0.1",
        MASTER_PORT=str(port),
        RANK=str(rank),
        LOCAL_RANK=str(rank),
        WORLD_SIZE=str(world),
    )
    torch.set_num_threads(1)
    params = _train(seed=0 if same_seed else rank, log_dir=log_dir)
    torch.save(params, f"{out}/rank{rank}.pt")
    torch.distributed.destroy_process_group()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _spawn(tmp_path, same_seed: bool) -> list[dict]:
    log_dir = str(tmp_path / "logs")
    mp.start_processes(
        _worker,
        args=(2, _free_port(), same_seed, log_dir, str(tmp_path)),
        nprocs=2,
        start_method="spawn",
        join=True,
    )
    return [torch.load(tmp_path / f"rank{r}.pt") for r in range(2)]


@pytest.fixture(autouse=True)
def _clean_env(monkeypatch):
    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)


def test_two_processes_match_one_process_on_identical_data(tmp_path):
    torch.set_num_threads(1)
    single = _train(seed=0, log_dir=None)
    ranks = _spawn(tmp_path, same_seed=True)
    for k, v in single.items():
        if k.endswith("count"):  # the normaliser counts the samples of all ranks: twice the single run's
            assert ranks[0][k] == ranks[1][k] == 2 * v, k
            continue
        torch.testing.assert_close(ranks[0][k], v, rtol=1e-5, atol=1e-6, msg=f"rank 0 vs single: {k}")
        torch.testing.assert_close(ranks[1][k], v, rtol=1e-5, atol=1e-6, msg=f"rank 1 vs single: {k}")
    # Only rank 0 writes checkpoints (both ranks share log_dir here, so any rank-1 write would show up).
    assert latest_checkpoint(tmp_path / "logs") is not None
    assert not list((tmp_path / "logs").glob("*.tmp"))


def test_ranks_stay_synchronised_on_different_data(tmp_path):
    ranks = _spawn(tmp_path, same_seed=False)
    for k in ranks[0]:
        torch.testing.assert_close(ranks[0][k], ranks[1][k], msg=f"ranks diverged on {k}")


def test_dist_info_reads_torchrun_environment(monkeypatch):
    monkeypatch.setenv("RANK", "3")
    monkeypatch.setenv("LOCAL_RANK", "1")
    monkeypatch.setenv("WORLD_SIZE", "4")
    info = DistInfo.from_env()
    assert (info.rank, info.local_rank, info.world_size, info.is_main) == (3, 1, 4, False)
    assert info.device("cpu") == "cpu"


def test_latest_checkpoint_ignores_partial_files(tmp_path):
    for it in (2, 10):
        (tmp_path / f"model_{it}.pt").write_bytes(b"x")
    (tmp_path / "model_99.pt.tmp").write_bytes(b"partial")
    assert latest_checkpoint(tmp_path).name == "model_10.pt"
    assert latest_checkpoint(tmp_path / "missing") is None
