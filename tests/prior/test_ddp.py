"""Multi-process (DDP) pretraining on CPU: two gloo processes (spawned once), compared with one process.

Scenarios run by the two ranks (results saved to files, checked by the tests below):
  same    same data on both ranks, per-rank batch = the single run's batch -> the single run's parameters
  shard   sharded data, global batch = the single run's batch, plain-mean losses -> parameters equal
  resume  dexmani (masking, negatives): resume a 1-process checkpoint, one step, checkpoint (rank 0 only)
  exists  a run exists and --resume is not given -> every rank raises (rank 0 decides)
  cli     train/pretrain.py under the torchrun environment
Ranks get their own --out in same / shard / resume, so any file written by rank 1 would show up.
"""

from __future__ import annotations

import importlib.util
import os
import socket
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp

from dexmani_warp.prior.distributed import (
    DistInfo,
    broadcast_flag,
    global_batch_size,
    init_distributed,
    shard_batches,
)
from dexmani_warp.prior.synthetic import SyntheticWindows
from dexmani_warp.prior.trainer import RunSettings, Trainer


def _load_tiny_config():
    """``tiny_config`` of this folder's conftest.py, imported by path (the spawned ranks import this file)."""
    spec = importlib.util.spec_from_file_location(
        "prior_tests_conftest", Path(__file__).with_name("conftest.py")
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.tiny_config


tiny_config = _load_tiny_config()
WORLD = 2
B = 8  # per-rank batch in "same", global batch / 2 in "shard"


class Windows(SyntheticWindows):
    """Synthetic windows with ``HumanWindowDataset.gather``; ``all_valid`` clears stationary / degenerate."""

    def __init__(self, cfg, n: int, seed: int = 0, all_valid: bool = False):
        super().__init__(cfg, n, seed)
        if all_valid:
            self.data["stationary"][:] = False
            self.data["degenerate"][:] = False

    def gather(self, idx: torch.Tensor, device="cpu") -> dict[str, torch.Tensor]:
        return {k: v[idx].to(device) for k, v in self.data.items()}


class SameOnEveryRank:
    """Global batches ``[b, b]`` of the wrapped data's batches b: with 2 ranks every rank's shard is b."""

    def __init__(self, data):
        self.data = data

    def __len__(self) -> int:
        return 2 * len(self.data)

    def batches(self, batch_size: int, device="cpu", shuffle: bool = True, generator=None):
        for b in self.data.batches(batch_size // 2, device, shuffle, generator):
            yield {k: torch.cat([v, v]) for k, v in b.items()}


def det_config(batch_size: int):
    """vtm without masking: every loss term is a plain per-window mean and nothing is random."""
    return tiny_config("vtm", mask_image=0.0, mask_tactile=0.0, batch_size=batch_size, epochs=1)


def dex_config():
    return tiny_config("dexmani", batch_size=16, epochs=2)


def fixed_norm(trainer: Trainer) -> None:
    """Same m statistics in both runs (duplicated rows would change the fitted unbiased std)."""
    trainer.model.context.set_normalization(torch.full((6,), -3.0), torch.full((6,), 0.5))


def params(trainer: Trainer) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in trainer.model.state_dict().items()}


def run_settings(out: Path, **kw) -> RunSettings:
    return RunSettings(out, progress=False, norm_batches=2, **kw)


def _worker(rank: int, tmp: str) -> None:
    tmp = Path(tmp)
    os.environ.update(RANK=str(rank), LOCAL_RANK=str(rank), WORLD_SIZE=str(WORLD))
    torch.set_num_threads(1)
    info = DistInfo.from_env()
    init_distributed(info, "cpu")
    res: dict = {}

    t = Trainer(
        det_config(2 * B),
        SameOnEveryRank(Windows(det_config(B), 32)),
        None,
        run_settings(tmp / f"same_rank{rank}", dist=info),
    )
    fixed_norm(t)
    t.fit()
    res["same"], res["same_step"] = params(t), t.step

    t = Trainer(
        det_config(2 * B),
        Windows(det_config(B), 48, all_valid=True),
        None,
        run_settings(tmp / f"shard_rank{rank}", dist=info),
    )
    t.fit()
    res["shard"], res["shard_step"] = params(t), t.step

    cfg = dex_config()
    t = Trainer(
        cfg,
        Windows(cfg, 48),
        Windows(cfg, 16, seed=1),
        run_settings(tmp / f"resume_rank{rank}", dist=info, resume=True, max_minutes=0.0),
    )
    res["resume_status"], res["resume_step"] = t.fit(), t.step
    res["resume"] = params(t)

    try:
        Trainer(cfg, Windows(cfg, 48), None, run_settings(tmp / "resume_rank0", dist=info))
    except FileExistsError as e:
        res["exists"] = str(e)

    spec = importlib.util.spec_from_file_location(
        "pretrain", Path(__file__).parents[2] / "train" / "pretrain.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    res["cli_rc"] = mod.main(
        [
            "--variant",
            "vt",
            "--synthetic",
            "64",
            "--out",
            str(tmp / "cli"),
            "--epochs",
            "1",
            "--batch-size",
            "32",
            "--image-size",
            "16",
            "--no-progress",
        ]
    )
    torch.save(res, tmp / f"result_rank{rank}.pt")
    torch.distributed.destroy_process_group()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ddp(tmp_path_factory):
    """Single-process references + one 2-process spawn; returns (tmp, [rank results], references)."""
    torch.set_num_threads(1)
    tmp = tmp_path_factory.mktemp("ddp")
    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        assert k not in os.environ, f"{k} is set: the single-process references would be distributed"
    ref = {}
    t = Trainer(det_config(B), Windows(det_config(B), 32), None, run_settings(tmp / "ref_same"))
    fixed_norm(t)
    t.fit()
    ref["same"], ref["same_step"] = params(t), t.step
    t = Trainer(
        det_config(2 * B), Windows(det_config(B), 48, all_valid=True), None, run_settings(tmp / "ref_shard")
    )
    ref["shard_init"] = params(t)
    t.fit()
    ref["shard"], ref["shard_step"] = params(t), t.step
    cfg = dex_config()  # 1-process run stopped after step 1; the 2 ranks resume it
    t = Trainer(
        cfg, Windows(cfg, 48), Windows(cfg, 16, seed=1), run_settings(tmp / "resume_rank0", max_minutes=0.0)
    )
    assert t.fit() == "budget" and t.step == 1
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(_free_port()))
    try:
        mp.start_processes(_worker, args=(str(tmp),), nprocs=WORLD, start_method="spawn", join=True)
    finally:
        for k in ("MASTER_ADDR", "MASTER_PORT"):
            os.environ.pop(k)
    return tmp, [torch.load(tmp / f"result_rank{r}.pt") for r in range(WORLD)], ref


def _assert_params(got: dict, want: dict, what: str, **tol) -> None:
    assert got.keys() == want.keys()
    for k in want:
        torch.testing.assert_close(got[k], want[k], msg=lambda m, k=k: f"{what}: {k}: {m}", **tol)


def test_same_data_on_both_ranks_equals_single_process(ddp):
    _, ranks, ref = ddp
    assert ranks[0]["same_step"] == ranks[1]["same_step"] == ref["same_step"] == 4
    for r in range(WORLD):  # the average of two equal gradients is that gradient
        _assert_params(ranks[r]["same"], ref["same"], f"rank {r} vs 1 process", rtol=0, atol=1e-7)


def test_sharded_step_equals_single_process_on_union_batch(ddp):
    _, ranks, ref = ddp
    assert ranks[0]["shard_step"] == ref["shard_step"] == 3  # 48 windows / global batch 16, any G
    moved = max((ref["shard"][k] - ref["shard_init"][k]).abs().max().item() for k in ref["shard"])
    assert moved > 1e-4  # training moved the parameters far beyond the tolerance below
    # Mean of equal-sized shard means = mean over the union, up to float rounding; Adam turns the rounding
    # noise of gradients that are 0 in exact arithmetic (attention key biases) into steps of ~4e-6, while a
    # wrong shard (every rank on rows 0..7) moves parameters by ~7e-4.
    for r in range(WORLD):
        _assert_params(ranks[r]["shard"], ref["shard"], f"rank {r} vs 1 process", rtol=1e-4, atol=2e-5)


def test_only_rank_zero_writes_files(ddp):
    tmp, ranks, _ = ddp
    for name in ("same", "shard", "resume"):
        assert not (tmp / f"{name}_rank1").exists(), f"rank 1 wrote {name}_rank1"
    assert (tmp / "shard_rank0" / "ckpt.pt").exists() and (tmp / "shard_rank0" / "tb").is_dir()
    assert ranks[0]["cli_rc"] == ranks[1]["cli_rc"] == 0 and (tmp / "cli" / "frozen.pt").exists()
    assert not list(tmp.rglob("*.tmp"))
    for r in range(WORLD):  # rank 0 decided, every rank raised
        assert "pass --resume" in ranks[r]["exists"]


def test_checkpoint_resumes_across_world_sizes(ddp):
    tmp, ranks, _ = ddp
    out = tmp / "resume_rank0"
    assert [r["resume_status"] for r in ranks] == ["budget", "budget"]
    assert ranks[0]["resume_step"] == ranks[1]["resume_step"] == 2  # 1 process -> 2 processes: one more step
    _assert_params(ranks[1]["resume"], ranks[0]["resume"], "rank 1 vs rank 0", rtol=0, atol=0)
    ck = torch.load(out / "ckpt.pt", weights_only=False)
    assert ck["world_size"] == WORLD and ck["step"] == 2
    assert not any(k.startswith("module.") for k in ck["model"])
    _assert_params(ck["model"], ranks[0]["resume"], "checkpoint vs rank 0", rtol=0, atol=0)
    cfg = dex_config()  # 2 processes -> 1 process, to the end
    t = Trainer(cfg, Windows(cfg, 48), Windows(cfg, 16, seed=1), run_settings(out, resume=True))
    _assert_params(params(t), ranks[0]["resume"], "resumed vs rank 0", rtol=0, atol=0)
    assert t.fit() == "done" and (t.epoch, t.step) == (2, 6)
    assert torch.load(out / "ckpt.pt", weights_only=False)["world_size"] == 1


@pytest.mark.parametrize("world", [2, 3])
@pytest.mark.parametrize("gather", [True, False])
def test_rank_shards_concatenate_to_the_single_process_batch(world, gather):
    cfg = tiny_config(batch_size=12)
    data = Windows(cfg, 40) if gather else SyntheticWindows(cfg, 40)
    single = list(shard_batches(data, 12, DistInfo(), "cpu", torch.Generator().manual_seed(5)))
    assert len(single) == 3 and all(b["t"].shape[0] == 12 for b in single)  # ragged tail dropped
    shards = [
        list(shard_batches(data, 12, DistInfo(r, r, world), "cpu", torch.Generator().manual_seed(5)))
        for r in range(world)
    ]
    for step, want in enumerate(single):
        for k in want:
            torch.testing.assert_close(torch.cat([s[step][k] for s in shards]), want[k], rtol=0, atol=0)
    other = next(shard_batches(data, 12, DistInfo(0, 0, world), "cpu", torch.Generator().manual_seed(6)))
    assert not torch.equal(other["rgb"], shards[0][0]["rgb"])  # the permutation follows the epoch seed


def test_global_batch_rule():
    assert global_batch_size(1024, 10_000, 4) == 1024
    assert global_batch_size(1024, 1001, 4) == 1000  # small data: rounded down to a multiple of G
    with pytest.raises(ValueError, match="batch_size=1022.*WORLD_SIZE=4"):
        global_batch_size(1022, 10_000, 4)
    with pytest.raises(ValueError, match="3 windows"):
        global_batch_size(8, 3, 4)
    with pytest.raises(RuntimeError, match="init_distributed"):  # WORLD_SIZE 2 but no process group
        broadcast_flag(DistInfo(0, 0, 2), True, "cpu")


def test_shards_of_the_real_dataset_match_its_batches(tmp_path):
    from dexmani_warp.human.synth import SynthConfig, generate_dataset
    from dexmani_warp.prior.data import window_dataset

    generate_dataset(
        SynthConfig(recordings=2, frames_min=40, frames_max=40, image_size=16), tmp_path, progress=False
    )
    data = window_dataset(tmp_path, tiny_config(), None)
    single = list(data.batches(8, shuffle=True, generator=torch.Generator().manual_seed(3), drop_last=True))
    shards = [
        list(shard_batches(data, 8, DistInfo(r, r, 2), "cpu", torch.Generator().manual_seed(3)))
        for r in (0, 1)
    ]
    assert len(single) == len(shards[0]) == len(data) // 8 > 1
    for step, want in enumerate(single):
        for k in want:
            torch.testing.assert_close(torch.cat([s[step][k] for s in shards]), want[k], rtol=0, atol=0)
