"""rsl_rl's OnPolicyRunner with the three things this project needs on top.

- **No host sync per step in the logger**: rsl_rl's ``Logger.process_env_step`` finds the finished episodes
  with ``nonzero`` and copies their returns to the host on every control step, which stalls the GPU queue once
  per step. :class:`SyncFreeLogger` sums finished episodes on the device and reads them once per iteration.
- **Atomic checkpoints**: ``save`` writes a temp file then ``os.replace``, so an interrupted run never leaves
  a half-written ``model_*.pt`` (resume picks the newest complete one, see :func:`latest_checkpoint`). With
  ``shard_bytes`` set, the checkpoint's tensors go into shard files of at most that size beside it
  (:mod:`dexmani_warp.checkpoint_shards`); ``load`` and :func:`read_checkpoint` read either form.
- **One TensorBoard file and one count for a run learned in chunks**: rsl_rl opens a new writer (a new
  event file, and a new git-diff dump) at every ``learn`` call and counts its iterations, ETA and total steps
  per call. Here the writer is opened once and kept until :meth:`DexOnPolicyRunner.close_logging`, and
  :meth:`DexOnPolicyRunner.set_span` gives the printout the whole run's iterations and env-steps.
- **Quiet construction**: rsl_rl prints both networks when it builds them; ``quiet_init`` (default True)
  keeps that off stdout (``train/run.py --verbose`` shows it).
- **Multi-process training on any backend**: rsl_rl's own multi-GPU path (``WORLD_SIZE``/``RANK``/
  ``LOCAL_RANK`` from ``torchrun``; parameters broadcast, gradients all-reduced, logs and checkpoints on
  rank 0) hard-codes NCCL and ``cuda:LOCAL_RANK``. Here the backend follows the device — NCCL on CUDA,
  gloo on CPU — so the very same code path is tested on a CPU machine with two processes.
"""

from __future__ import annotations

import os
import pathlib
import re

import torch
import torch.distributed as dist
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger

from dexmani_warp.checkpoint_shards import load_checkpoint, save_checkpoint
from dexmani_warp.dist_info import DistInfo

__all__ = ["DexOnPolicyRunner", "DistInfo", "SyncFreeLogger", "latest_checkpoint", "read_checkpoint"]


def _stdout_unless(show: bool):
    """A context that drops stdout unless ``show``."""
    import contextlib
    import io

    return contextlib.nullcontext() if show else contextlib.redirect_stdout(io.StringIO())


class SyncFreeLogger(Logger):
    """rsl_rl's Logger (same state and output) with the per-step bookkeeping kept on the device.

    Finished episodes are counted and their returns and lengths summed on the device; ``log`` reads the three
    sums once per iteration. "Mean reward" and "Mean episode length" are then the means over every episode
    that ended in the iteration (rsl_rl's own: over the last 100 episodes, a small sample at thousands of
    envs). In an iteration in which none ended they are missing: no TensorBoard point (a gap in the curve)
    and "no episode ended" in the printout, instead of rsl_rl's repeat of older values. RND's intrinsic
    rewards take rsl_rl's path.
    """

    def process_env_step(self, rewards, dones, extras, intrinsic_rewards=None) -> None:
        if self.writer is None or intrinsic_rewards is not None:
            return super().process_env_step(rewards, dones, extras, intrinsic_rewards)
        if "episode" in extras:
            self.ep_extras.append(extras["episode"])
        elif "log" in extras:
            self.ep_extras.append(extras["log"])
        self.cur_reward_sum += rewards
        self.cur_episode_length += 1
        done = dones > 0
        ended = torch.stack(
            [done.sum(), (self.cur_reward_sum * done).sum(), (self.cur_episode_length * done).sum()]
        ).float()
        if getattr(self, "_ended", None) is None:
            self._ended = torch.zeros(3, device=ended.device)  # episodes, return sum, length sum
        self._ended += ended
        self.cur_reward_sum.masked_fill_(done, 0.0)
        self.cur_episode_length.masked_fill_(done, 0.0)

    def flush_episode_sums(self) -> None:
        """Move the device sums of the episodes ended since the last call into rsl_rl's two buffers."""
        if getattr(self, "_ended", None) is None:
            return
        n, ret, length = self._ended.tolist()  # the one host read per iteration
        self._ended = None  # made anew by the next step (under the rollout's inference mode)
        self.rewbuffer.clear()  # empty = missing: rsl_rl's log then writes no mean reward / length
        self.lenbuffer.clear()
        if n > 0:
            self.rewbuffer.append(ret / n)
            self.lenbuffer.append(length / n)

    def init_logging_writer(self) -> None:
        """rsl_rl's writer and code-state dump, once: a later call (the next chunk) keeps the open writer."""
        if getattr(self, "_writer_open", False):
            return
        self._writer_open = True
        with _stdout_unless(getattr(self, "verbose", False)):  # "Storing git diff ..."
            super().init_logging_writer()

    def close_writer(self) -> None:
        """Flush and close the writer that ``init_logging_writer`` opened (the run's end)."""
        if self.writer is not None and hasattr(self.writer, "close"):
            self.writer.close()
        self._writer_open = False

    def log(self, *args, **kwargs) -> None:
        self.flush_episode_sums()
        span = getattr(self, "span", None)
        if span is not None:  # the whole run's first and end iteration, not the chunk's
            kwargs["start_it"], kwargs["total_it"] = span
        super().log(*args, **kwargs)
        if self.writer is not None and not self.rewbuffer:
            print("no episode ended in this iteration: mean reward and episode length are missing")


class DexOnPolicyRunner(OnPolicyRunner):
    """OnPolicyRunner with a sync-free logger, atomic ``save`` and a device-matched process-group backend."""

    quiet_init = True  # rsl_rl's print of the actor and critic networks off stdout
    #: tensor bytes per checkpoint file (None: one file); for copying runs where files have a size limit
    shard_bytes: int | None = None

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu") -> None:
        with _stdout_unless(not self.quiet_init):
            super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self.logger.__class__ = SyncFreeLogger  # same object; its extra attributes are made lazily
        self.logger.verbose = not self.quiet_init

    def set_span(self, start_it: int, end_it: int, env_steps: int) -> None:
        """The printout's iteration count and ETA run over ``[start_it, end_it)`` (all the chunks of this
        command) and its total steps continue from ``env_steps`` (all ranks; a resumed run's so far)."""
        self.logger.span = (start_it, end_it)
        self.logger.tot_timesteps = env_steps

    def close_logging(self) -> None:
        """Close the run's TensorBoard writer (after its last chunk)."""
        self.logger.close_writer()

    def _configure_multi_gpu(self) -> None:
        info = DistInfo.from_env()
        self.gpu_world_size = info.world_size
        self.is_distributed = info.is_distributed
        self.gpu_local_rank = info.local_rank
        self.gpu_global_rank = info.rank
        if not info.is_distributed:
            self.cfg["multi_gpu"] = None
            return
        if info.local_rank >= info.world_size or info.rank >= info.world_size:
            raise ValueError(
                f"rank {info.rank} / local rank {info.local_rank} >= world size {info.world_size}"
            )
        self.cfg["multi_gpu"] = {
            "global_rank": info.rank,
            "local_rank": info.local_rank,
            "world_size": info.world_size,
        }
        on_cuda = str(self.device).startswith("cuda")
        if on_cuda and self.device != f"cuda:{info.local_rank}":
            raise ValueError(
                f"device '{self.device}' does not match local rank {info.local_rank} (want cuda:N)"
            )
        if not dist.is_initialized():
            dist.init_process_group(
                backend="nccl" if on_cuda else "gloo", rank=info.rank, world_size=info.world_size
            )
        if on_cuda:
            torch.cuda.set_device(info.local_rank)

    def save(self, path: str, infos: dict | None = None) -> None:
        """Write the checkpoint atomically (temp file, then rename); rank 0 only."""
        if self.gpu_global_rank != 0:
            return
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = infos
        save_checkpoint(path, saved, self.shard_bytes)
        self.logger.save_model(str(path), self.current_learning_iteration)

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location=None) -> dict:
        """rsl_rl's ``load``, reading a checkpoint of one file or of shards (:func:`read_checkpoint`)."""
        loaded = read_checkpoint(path, map_location=map_location or "cpu")
        if self.alg.load(loaded, load_cfg, strict):
            self.current_learning_iteration = loaded["iter"]
        return loaded["infos"]


def read_checkpoint(path: str | os.PathLike, map_location: str = "cpu") -> dict:
    """The dict of an rsl_rl checkpoint; a one-line ValueError naming the file when it is not one.

    Missing file, truncated or corrupted data, or a file of another kind (no ``actor_state_dict``) are told
    apart in the message.
    """
    p = pathlib.Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such checkpoint")
    try:
        ckpt = load_checkpoint(p, map_location=map_location)
    except FileNotFoundError:
        raise
    except Exception as e:  # noqa: BLE001 - pickle / zip / EOF errors of a damaged file all mean the same
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ValueError(f"{p}: not a readable checkpoint (truncated or corrupted: {first})") from e
    if not isinstance(ckpt, dict) or "actor_state_dict" not in ckpt:
        raise ValueError(f"{p}: not an rsl_rl checkpoint (no 'actor_state_dict')")
    return ckpt


_CKPT = re.compile(r"model_(\d+)\.pt$")


def latest_checkpoint(run_dir: str | os.PathLike) -> pathlib.Path | None:
    """Newest complete ``model_<iter>.pt`` in ``run_dir`` (``.tmp`` leftovers are ignored), or None."""
    best, best_it = None, -1
    for p in pathlib.Path(run_dir).glob("model_*.pt"):
        m = _CKPT.search(p.name)
        if m and int(m.group(1)) > best_it:
            best, best_it = p, int(m.group(1))
    return best
