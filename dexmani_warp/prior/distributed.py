"""Multi-process (torch DDP) pieces of prior pretraining: process group, data sharding, rank-0 decisions.

Launch: ``torchrun --nproc_per_node=G train/pretrain.py ...``; :class:`DistInfo` (``dexmani_warp.dist_info``,
shared with the RL runner) reads RANK / LOCAL_RANK / WORLD_SIZE. Backend NCCL on CUDA (device
``cuda:LOCAL_RANK``), gloo on CPU.

Global-batch rule: ``PriorConfig.batch_size`` is the *global* batch; each rank trains on ``batch_size / G``
windows per step. Every rank draws the same epoch permutation (same seeded generator), cuts it into global
batches exactly as a single process would, and rank r keeps rows ``[r·b, (r+1)·b)`` of each (b = per-rank
batch). So the union of the G shards of a step *is* the single-process batch, and steps per epoch, the LR
schedule and checkpoint positions do not depend on G.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import torch
import torch.distributed as dist
from torch import nn
from torch.nn.parallel import DistributedDataParallel

from dexmani_warp.dist_info import DistInfo

__all__ = [
    "DistInfo",
    "LossModule",
    "barrier",
    "broadcast_flag",
    "call_on_main",
    "global_batch_size",
    "init_distributed",
    "main_first",
    "mean_over_ranks",
    "rank_seed",
    "shard_batches",
    "wrap_ddp",
]


def init_distributed(info: DistInfo, device: str) -> None:
    """Join the process group of a ``torchrun`` launch (no-op for one process or if already joined)."""
    if not info.is_distributed or dist.is_initialized():
        return
    if info.rank >= info.world_size or info.local_rank >= info.world_size:
        raise ValueError(f"RANK={info.rank} / LOCAL_RANK={info.local_rank} >= WORLD_SIZE={info.world_size}")
    on_cuda = torch.device(device).type == "cuda"
    if on_cuda:
        if device != f"cuda:{info.local_rank}":
            raise ValueError(f"device {device!r} does not match LOCAL_RANK={info.local_rank} (want cuda:N)")
        torch.cuda.set_device(info.local_rank)
    dist.init_process_group("nccl" if on_cuda else "gloo", rank=info.rank, world_size=info.world_size)


def _active(info: DistInfo) -> bool:
    if info.is_distributed and not dist.is_initialized():
        raise RuntimeError(f"WORLD_SIZE={info.world_size} but no process group: call init_distributed first")
    return info.is_distributed


def barrier(info: DistInfo) -> None:
    if _active(info):
        cuda = dist.get_backend() == "nccl"
        dist.barrier(device_ids=[torch.cuda.current_device()] if cuda else None)


@contextlib.contextmanager
def main_first(info: DistInfo):
    """Rank 0 runs the block first (e.g. writes label caches), the other ranks after it (and read them)."""
    if not info.is_main:
        barrier(info)
    yield
    if info.is_main:
        barrier(info)


def call_on_main(info: DistInfo, fn: Callable[[], object]) -> object:
    """Run ``fn`` on rank 0 only and return its result on every rank (pickled broadcast).

    An exception raised on rank 0 is re-raised on every rank, so no rank waits forever on the others.
    """
    if not _active(info):
        return fn()
    box: list = [None]
    if info.is_main:
        try:
            box[0] = (True, fn())
        except Exception as e:  # noqa: BLE001 - forwarded to every rank below
            box[0] = (False, e)
    dist.broadcast_object_list(box, src=0)
    ok, value = box[0]
    if not ok:
        raise value
    return value


def broadcast_flag(info: DistInfo, flag: bool, device) -> bool:
    """Rank 0's ``flag`` on every rank (e.g. its wall-clock budget decision, so all ranks stop together)."""
    if not _active(info):
        return flag
    t = torch.tensor([1 if flag else 0], dtype=torch.int32, device=device)
    dist.broadcast(t, src=0)
    return bool(t.item())


def mean_over_ranks(info: DistInfo, terms: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Average scalar tensors (same keys on every rank) over ranks: one all-reduce for the whole dict."""
    if not _active(info) or not terms:
        return terms
    keys = sorted(terms)
    flat = torch.stack([terms[k].detach().float().reshape(()) for k in keys])
    dist.all_reduce(flat, op=dist.ReduceOp.SUM)
    flat /= info.world_size
    return dict(zip(keys, flat.unbind(0)))


def rank_seed(seed: int, rank: int, step: int) -> int:
    """Seed of rank ``rank``'s random stream (MAE masks, negatives) after ``step`` (rank 0 keeps its own)."""
    return seed + 1_000_003 * rank + 7_919 * step


def global_batch_size(batch_size: int, n: int, world_size: int) -> int:
    """The global batch a run uses: ``min(batch_size, n)`` rounded down to a multiple of ``world_size``."""
    if batch_size < 1:
        raise ValueError(f"batch_size={batch_size}: must be >= 1")
    if batch_size % world_size:
        raise ValueError(
            f"batch_size={batch_size}: the global batch must be divisible by WORLD_SIZE={world_size} "
            f"(each rank trains on batch_size / WORLD_SIZE windows per step)"
        )
    gb = min(batch_size, n)
    gb -= gb % world_size
    if gb == 0:
        raise ValueError(f"train_data: {n} windows cannot be split over WORLD_SIZE={world_size} ranks")
    return gb


def shard_batches(
    data, global_batch: int, info: DistInfo, device, generator: torch.Generator
) -> Iterator[dict[str, torch.Tensor]]:
    """One epoch of this rank's batches, ``global_batch / world_size`` windows each (ragged tail dropped).

    ``data`` has ``batches(batch_size, device, shuffle, generator)`` (the architecture.md contract); a
    ``gather(idx [B] int64, device)`` method, as on ``HumanWindowDataset``, is used when present so each rank
    gathers only its own rows. Both paths draw the permutation ``torch.randperm(len(data), generator)`` that
    ``batches`` draws, so the shards of a step concatenate (in rank order) to the single-process batch.
    """
    world, rank = info.world_size, info.rank
    if global_batch % world:
        raise ValueError(f"global_batch={global_batch}: not divisible by WORLD_SIZE={world}")
    b = global_batch // world
    lo, hi = rank * b, (rank + 1) * b
    if world == 1:
        for batch in data.batches(global_batch, device, shuffle=True, generator=generator):
            if len(batch["d"]) == global_batch:  # drop a ragged last batch
                yield batch
        return
    if hasattr(data, "gather"):
        n = len(data)
        order = torch.randperm(n, generator=generator)
        for s in range(0, n - global_batch + 1, global_batch):
            yield data.gather(order[s + lo : s + hi], device)
        return
    for batch in data.batches(global_batch, "cpu", shuffle=True, generator=generator):
        if len(batch["d"]) == global_batch:
            yield {k: v[lo:hi].to(device) for k, v in batch.items()}


class LossModule(nn.Module):
    """``forward(batch) = model.losses(batch)``: DDP synchronises gradients only through ``forward``."""

    def __init__(self, model: nn.Module):
        super().__init__()
        self.model = model

    def forward(self, batch: dict[str, torch.Tensor]):
        return self.model.losses(batch)


def wrap_ddp(model: nn.Module, info: DistInfo, device) -> Callable:
    """The training-loss callable: ``model.losses`` for one process, else a DDP-wrapped :class:`LossModule`
    (parameters and buffers broadcast from rank 0 at construction; gradients averaged over ranks)."""
    if not _active(info):
        return model.losses
    dev = torch.device(device)
    return DistributedDataParallel(LossModule(model), device_ids=[dev.index] if dev.type == "cuda" else None)
