"""Pretraining loop: AdamW + warmup-cosine schedule, bf16 autocast on CUDA, TensorBoard, tqdm, atomic
checkpoints with resume (also mid-epoch), a wall-clock budget, evaluation and a frozen export per save.

Output folder: ``ckpt.pt`` (resumable training state), ``frozen.pt`` (``export.export_frozen``),
``metrics.json`` (last evaluation), ``tb/`` (TensorBoard).

Multi-process (``RunSettings.dist``, see ``distributed.py``): the model is wrapped in DDP, each rank trains on
its shard of every global batch, and only rank 0 logs, evaluates and writes files.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from torch.utils.tensorboard import SummaryWriter
from tqdm import tqdm

from dexmani_warp.atomic import atomic_write_json

from .cached_z import CachedZWindows, load_encoder
from .config import PriorConfig
from .distributed import (
    DistInfo,
    barrier,
    broadcast_flag,
    call_on_main,
    global_batch_size,
    mean_over_ranks,
    rank_seed,
    shard_batches,
    wrap_ddp,
)
from .evaluation import evaluate_prior
from .frozen import atomic_torch_save, export_frozen
from .model import PriorModel, select_targets

RESUMABLE_CHANGES = ("epochs",)  # config fields a resumed run may change


@dataclass
class RunSettings:
    """How to run (not what to learn): folder, device, budget, logging."""

    out_dir: Path
    device: str = "cpu"
    resume: bool = False
    max_minutes: float | None = None  # stop cleanly (checkpoint + export) after this much wall time
    log_every: int = 10  # steps between TensorBoard scalars
    norm_batches: int = 8  # batches used to fit the m normalisation
    eval_batches: int | None = 8  # per evaluation (None = whole validation set)
    progress: bool = True
    dist: DistInfo | None = None  # torchrun process group (None = one process); joined by the caller
    # a frozen prior whose encoder is kept fixed: only the heads train, on z computed once (cached_z.py)
    encoder_from: Path | None = None


def warmup_cosine(step: int, total: int, warmup: int) -> float:
    """LR multiplier: linear warmup to 1 over ``warmup`` steps, then cosine to 0 at ``total``."""
    if step < warmup:
        return (step + 1) / warmup
    return 0.5 * (1.0 + math.cos(math.pi * min(1.0, (step - warmup) / max(1, total - warmup))))


@torch.no_grad()
def fit_normalization(model: PriorModel, data, batch_size: int, device: str, n_batches: int) -> None:
    """Set the context encoder's m mean/std from up to ``n_batches`` training batches."""
    if model.context is None:
        return
    ms = []
    for i, batch in enumerate(data.batches(batch_size, device, shuffle=True, generator=torch.Generator())):
        if i >= n_batches:
            break
        ms.append(select_targets(model.cfg, batch).m.float())
    m = torch.cat(ms)
    model.context.set_normalization(m.mean(0), m.std(0) if m.shape[0] > 1 else torch.ones_like(m[0]))


class Trainer:
    """Train ``PriorModel(cfg)`` on ``train_data``, evaluate on ``val_data`` (held-out objects) each epoch.

    ``cfg.batch_size`` is the global batch; with ``run.dist`` of G ranks each trains on batch_size / G.
    """

    def __init__(self, cfg: PriorConfig, train_data, val_data, run: RunSettings):
        self.run, self.train_data, self.val_data = run, train_data, val_data
        self.dist = run.dist or DistInfo()
        self.main = self.dist.is_main
        self.out = Path(run.out_dir)
        if self.main:
            self.out.mkdir(parents=True, exist_ok=True)
        self.ckpt_path = self.out / "ckpt.pt"
        self.device = torch.device(run.device)
        self.amp = cfg.amp and self.device.type == "cuda"
        n = len(train_data)
        if n == 0:
            raise ValueError("train_data: no training windows")
        self.batch_size = global_batch_size(cfg.batch_size, n, self.dist.world_size)  # global
        self.rank_batch = self.batch_size // self.dist.world_size
        self.steps_per_epoch = max(1, n // self.batch_size)
        self.epoch = self.step = self.batch_in_epoch = 0
        self.metrics: dict[str, float] = {}
        start, self._ckpt = call_on_main(self.dist, lambda: self._find_checkpoint(cfg))
        self.cfg = cfg if start is None else start
        torch.manual_seed(self.cfg.seed)
        self.model = PriorModel(self.cfg).to(self.device)
        self.encoder_source = self._frozen_encoder(run.encoder_from)
        self.opt = torch.optim.AdamW(
            self.model.parameters(), lr=self.cfg.lr, weight_decay=self.cfg.weight_decay, betas=(0.9, 0.95)
        )
        self.total_steps = self.cfg.epochs * self.steps_per_epoch
        warm = int(self.cfg.warmup_epochs * self.steps_per_epoch)
        self.sched = torch.optim.lr_scheduler.LambdaLR(
            self.opt, lambda s: warmup_cosine(s, self.total_steps, max(1, warm))
        )
        if start is None:
            fit_normalization(self.model, train_data, self.batch_size, run.device, run.norm_batches)
        else:
            self._restore_state()
        if self.encoder_source is not None:  # the encoder is a constant function now: z once per window
            self.model.eval()
            with torch.autocast("cuda", dtype=torch.bfloat16, enabled=self.amp):
                self.train_data = CachedZWindows(
                    train_data, self.model.encode, self.batch_size, run.device, run.progress and self.main
                )
        if self.dist.rank > 0:  # own masks / negatives per rank; rank 0 keeps the single-process stream
            torch.manual_seed(rank_seed(self.cfg.seed, self.dist.rank, self.step))
        self.loss_fn = wrap_ddp(self.model, self.dist, self.device)  # DDP for G > 1, else model.losses

    def _frozen_encoder(self, path: Path | None) -> dict | None:
        """Load and freeze the encoder of the prior at ``path`` (None: the encoder trains)."""
        saved = (self._ckpt or {}).get("encoder_source")
        if path is None:
            if saved:
                raise ValueError(f"{self.ckpt_path}: the run keeps the encoder of {saved['path']} fixed; "
                                 f"resume it with --encoder-from")  # fmt: skip
            return None
        if not self.cfg.has_context:
            raise ValueError(f"--encoder-from: variant {self.cfg.variant!r} has no heads to train")
        if self.dist.is_distributed:
            raise ValueError("--encoder-from: runs in one process (the heads alone train in seconds)")
        source = load_encoder(self.model, path)
        if self._ckpt is not None and (saved or {}).get("sha256") != source["sha256"]:
            began = (
                f"the encoder of {saved['path']} ({saved['sha256'][:8]})" if saved else "a trained encoder"
            )
            raise ValueError(
                f"{self.ckpt_path}: resumed with --encoder-from {path} ({source['sha256'][:8]}) but the run "
                f"began with {began}"
            )
        return source

    # ------------------------------------------------------------------ checkpoints
    def _find_checkpoint(self, cfg: PriorConfig) -> tuple[PriorConfig | None, dict | None]:
        """(saved config, checkpoint) to resume from, or (None, None) for a fresh run (rank 0 decides)."""
        if not self.ckpt_path.exists():
            return None, None
        if not self.run.resume:
            raise FileExistsError(
                f"{self.ckpt_path}: a run exists here; pass --resume or choose another --out"
            )
        ckpt = torch.load(self.ckpt_path, map_location="cpu", weights_only=False)
        return self._check_config(cfg, ckpt), ckpt

    def _check_config(self, cfg: PriorConfig, ckpt: dict) -> PriorConfig:
        saved = PriorConfig.from_dict(ckpt["config"])
        diff = {k for k, v in cfg.to_dict().items() if saved.to_dict()[k] != v} - set(RESUMABLE_CHANGES)
        if diff:
            fields = ", ".join(
                f"{k}: saved {saved.to_dict()[k]!r} vs given {cfg.to_dict()[k]!r}" for k in sorted(diff)
            )
            raise ValueError(f"{self.ckpt_path}: cannot resume with a different config ({fields})")
        return saved.replace(epochs=cfg.epochs)

    def _restore_state(self) -> None:
        ck = self._ckpt
        self.model.load_state_dict(ck["model"])
        self.opt.load_state_dict(ck["optimizer"])
        self.sched.load_state_dict(ck["scheduler"])
        self.epoch, self.step, self.batch_in_epoch = ck["epoch"], ck["step"], ck["batch_in_epoch"]
        self.metrics = ck.get("metrics", {})
        torch.set_rng_state(ck["rng_cpu"])
        if self.device.type == "cuda" and ck.get("rng_cuda") is not None:
            torch.cuda.set_rng_state(ck["rng_cuda"], self.device)
        del self._ckpt

    def save(self) -> None:
        """Atomic checkpoint (unwrapped model: any G resumes it), frozen export, metrics.json; rank 0 only."""
        if not self.main:
            return
        atomic_torch_save(
            {
                "config": self.cfg.to_dict(),
                "model": self.model.state_dict(),
                "optimizer": self.opt.state_dict(),
                "scheduler": self.sched.state_dict(),
                "epoch": self.epoch,
                "step": self.step,
                "batch_in_epoch": self.batch_in_epoch,
                "metrics": self.metrics,
                "rng_cpu": torch.get_rng_state(),
                "rng_cuda": torch.cuda.get_rng_state(self.device) if self.device.type == "cuda" else None,
                "world_size": self.dist.world_size,  # informative: the position is in global batches
                "encoder_source": self.encoder_source,
            },
            self.ckpt_path,
        )
        export_frozen(
            self.model,
            self.out / "frozen.pt",
            meta={
                "epoch": self.epoch,
                "step": self.step,
                "metrics": self.metrics,
                "encoder_source": self.encoder_source,
            },  # fmt: skip
        )
        atomic_write_json(
            self.out / "metrics.json", {"epoch": self.epoch, "step": self.step, **self.metrics}, indent=2
        )

    # ------------------------------------------------------------------ loop
    def evaluate(self) -> dict[str, float]:
        if self.val_data is None:
            return {}
        with torch.autocast("cuda", dtype=torch.bfloat16, enabled=self.amp):
            return evaluate_prior(
                self.model,
                self.val_data,
                batch_size=self.batch_size,
                device=self.run.device,
                max_batches=self.run.eval_batches,
            )

    def fit(self) -> str:
        """Train until ``cfg.epochs`` or the time budget; returns ``"done"`` or ``"budget"``."""
        t0 = time.monotonic()
        budget = None if self.run.max_minutes is None else self.run.max_minutes * 60.0
        writer = SummaryWriter(str(self.out / "tb")) if self.main else None
        bar = tqdm(
            total=self.total_steps,
            initial=self.step,
            disable=not (self.run.progress and self.main),
            desc=self.cfg.variant,
            dynamic_ncols=True,
        )
        status, first_step = "done", self.step + 1
        try:
            while self.epoch < self.cfg.epochs:
                self.model.train()
                gen = torch.Generator().manual_seed(
                    self.cfg.seed * 100003 + self.epoch * 7919 + self.batch_in_epoch
                )
                # this rank's shard of each global batch; ragged last batch dropped (exact steps_per_epoch)
                batches = shard_batches(self.train_data, self.batch_size, self.dist, self.run.device, gen)
                for batch in batches:
                    if self.batch_in_epoch >= self.steps_per_epoch:
                        break
                    with torch.autocast("cuda", dtype=torch.bfloat16, enabled=self.amp):
                        loss, terms = self.loss_fn(batch)
                    self.opt.zero_grad(set_to_none=True)
                    loss.backward()
                    gnorm = torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.cfg.grad_clip)
                    self.opt.step()
                    self.sched.step()
                    self.step += 1
                    self.batch_in_epoch += 1
                    bar.update(1)
                    log_now = self.step % self.run.log_every == 0 or self.step == 1
                    if log_now:
                        terms = mean_over_ranks(self.dist, terms)  # a collective: every rank takes part
                        if self.main:
                            for k, v in terms.items():
                                writer.add_scalar(f"train/{k}", float(v), self.step)
                            writer.add_scalar("train/lr", self.sched.get_last_lr()[0], self.step)
                            writer.add_scalar("train/grad_norm", float(gnorm), self.step)
                            bar.set_postfix(loss=f"{float(terms['total']):.3f}", ep=self.epoch)
                    # budget: every step in one process; with several, rank 0 decides (a host sync) at log
                    # steps and the first step, so --max-minutes 0 still stops after one step
                    sync = log_now or self.step == first_step or not self.dist.is_distributed
                    if budget is not None and sync:
                        if broadcast_flag(self.dist, time.monotonic() - t0 > budget, self.device):
                            status = "budget"
                            break
                if status == "budget":
                    break
                self.epoch += 1
                self.batch_in_epoch = 0
                if self.main:  # the other ranks wait in their next collective
                    self.metrics = self.evaluate()
                    for k, v in self.metrics.items():
                        writer.add_scalar(f"val/{k}", v, self.step)
                self.save()
            if status == "budget":
                self.save()
            barrier(self.dist)  # every rank returns once rank 0's files are written
        finally:
            bar.close()
            if writer is not None:
                writer.close()
        return status
