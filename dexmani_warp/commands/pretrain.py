"""Pretrain the visual-tactile encoder and energy prior (one variant) on human recordings.

    python train/pretrain.py --variant dexmani --data data/human --out runs/prior/dexmani
    python train/pretrain.py --variant dexmani --data data/human --out runs/prior/dexmani \\
        --resume --max-minutes 9

Several GPUs (one process each; --batch-size is the global batch, split over the G ranks; docs/prior.md):

    torchrun --nproc_per_node=4 train/pretrain.py --variant dexmani --data data/human --out runs/prior/dexmani

The heads alone, over the fixed encoder of an earlier prior (z computed once per window; CPU-sized):

    python train/pretrain.py --variant dexmani --data data/human --out runs/prior/dexmani-heads \\
        --encoder-from dexmani_warp/prior/pretrained/dexmani.pt

Held-out objects (``--val-objects``, default: the highest ~20% of object ids) are used for evaluation only.
Writes ``ckpt.pt``, ``frozen.pt`` (what RL loads), ``metrics.json`` and ``tb/`` under ``--out``. An --out
holding an earlier run is refused unless --resume (continue it) or --overwrite (replace it); one that never
got a checkpoint is removed again. Every recording is checked as it is read (shapes, dtypes, NaN, ranges):
a bad one stops the run with its file, field and frame, or with --skip-bad is left out and listed.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

import torch
import torch.distributed as dist

from dexmani_warp.cli import add_debug_flag, add_device, add_out, add_seed
from dexmani_warp.prior.config import PRESETS, VARIANTS, make_config
from dexmani_warp.prior.data import object_ids, parse_ids, split_objects, window_dataset
from dexmani_warp.prior.distributed import DistInfo, init_distributed, main_first
from dexmani_warp.prior.frozen import default_prior_path
from dexmani_warp.prior.trainer import RunSettings, Trainer
from dexmani_warp.runs import OutputError, check_writable, claim_output

PRODUCT = ("ckpt.pt", "*/ckpt.pt")  # one variant in --out, or several in --out/<variant>
MARKERS = ("frozen.pt", "metrics.json", "tb", "*/frozen.pt")


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--variant",
        default="dexmani",
        help=f"one of {', '.join(VARIANTS)}, or a comma-separated list (each runs in --out/<variant>)",
    )
    p.add_argument(
        "--preset", choices=PRESETS, default="default", help="model/optimiser size (docs/prior.md)"
    )
    p.add_argument("--data", type=Path, help="folder of human recordings (*.h5)")
    p.add_argument(
        "--synthetic",
        type=int,
        default=0,
        metavar="N",
        help="train on N random dataset-shaped windows instead of --data (smoke tests, benchmarks)",
    )
    add_out(p, "run folder (checkpoints, export, TensorBoard)", required=True, type=Path)
    p.add_argument(
        "--resume", action="store_true", help="continue the run in --out (a fresh start if it has none)"
    )
    p.add_argument("--overwrite", action="store_true", help="replace an earlier run in --out")
    p.add_argument(
        "--skip-bad",
        action="store_true",
        help="leave out recordings that fail their checks (listed) instead of stopping at the first",
    )
    p.add_argument("--max-minutes", type=float, default=None, help="stop cleanly after this wall time")
    p.add_argument("--epochs", type=int, default=None)
    p.add_argument("--batch-size", type=int, default=None, help="global batch (split over torchrun ranks)")
    p.add_argument("--lr", type=float, default=None)
    p.add_argument("--image-size", type=int, default=None)
    add_seed(p)
    p.add_argument("--val-objects", type=str, default=None, help="comma-separated held-out object ids")
    add_device(p, "auto", help_extra="torchrun: cuda:LOCAL_RANK")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--eval-batches", type=int, default=8, help="validation batches per epoch (0 = all)")
    p.add_argument(
        "--install-default",
        action="store_true",
        help="copy frozen.pt to dexmani_warp/prior/pretrained/<variant>.pt (the prior RL uses by default)",
    )
    p.add_argument(
        "--encoder-from",
        type=Path,
        default=None,
        metavar="FROZEN",
        help="keep the encoder of this frozen prior fixed and train only the heads, on z computed once per "
        "window (one process; docs/prior.md)",
    )
    p.add_argument("--no-progress", action="store_true")
    add_debug_flag(p)
    return p.parse_args(argv)


def build_data(args, cfg, say=print):
    """(train, held-out) datasets: recordings split by object, or synthetic windows."""
    if args.synthetic:
        from dexmani_warp.prior.synthetic import SyntheticWindows

        return SyntheticWindows(cfg, args.synthetic, seed=args.seed), SyntheticWindows(
            cfg, max(64, args.synthetic // 5), seed=args.seed + 1
        )
    if args.data is None:
        raise SystemExit("--data: required (or pass --synthetic N)")
    skipped = [] if args.skip_bad else None
    try:
        held = parse_ids(args.val_objects) if args.val_objects else None
        train_ids, val_ids = split_objects(object_ids(args.data, skipped), held)
    except (ValueError, FileNotFoundError) as e:
        raise SystemExit(f"--data {args.data}: {e}") from None
    say(f"objects: train {train_ids}, held-out {val_ids or 'none'}")
    train = window_dataset(args.data, cfg, train_ids, skip_bad=args.skip_bad)
    val = window_dataset(args.data, cfg, val_ids, skip_bad=args.skip_bad) if val_ids else None
    if args.skip_bad:
        found = skipped + train.skipped + (val.skipped if val is not None else [])
        skipped = dict(reversed(found))  # one line per recording (the first reason found)
        say(f"--skip-bad: {len(skipped)} bad recording(s) left out" + (":" if skipped else ""))
        for path, why in skipped.items():
            say(f"  skipped {path}: {why.removeprefix(str(path) + ': ')}")
    return train, val


def install_default(run_dir: Path, variant: str) -> Path:
    """Copy ``run_dir/frozen.pt`` to the packaged default prior path of ``variant`` (atomic)."""
    dst = default_prior_path(variant)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_suffix(".tmp")
    shutil.copyfile(run_dir / "frozen.pt", tmp)
    tmp.replace(dst)
    return dst


def main(argv=None) -> int:
    args = parse_args(argv)
    variants = [v.strip() for v in args.variant.split(",") if v.strip()]
    bad = [v for v in variants if v not in VARIANTS]
    if bad or not variants:
        raise SystemExit(f"--variant: {bad or args.variant!r} not in {VARIANTS}")
    torch.set_num_threads(args.threads)
    info = DistInfo.from_env()  # torchrun's RANK / LOCAL_RANK / WORLD_SIZE (one process: 0 / 0 / 1)
    if args.data is not None and not args.synthetic and not args.data.is_dir():
        raise SystemExit(f"--data {args.data}: no such folder of recordings")
    # --resume on a folder without a checkpoint starts fresh (a budgeted loop may pass it from the start)
    args.resume = args.resume and any(next(args.out.glob(p), None) for p in PRODUCT)
    if info.is_main:
        try:
            check_writable(args.out)
        except OutputError as e:
            raise SystemExit(f"--out: {e}") from None
    device = info.device(args.device)
    joined = info.is_distributed and not dist.is_initialized()
    claim = claim_output(
        args.out,
        resume=args.resume,
        overwrite=args.overwrite,
        product=PRODUCT,
        markers=MARKERS,
        what="pretraining run",
        active=info.is_main,
    )
    try:
        with claim:  # refused (rank 0) before the process group and any data loading
            init_distributed(info, device)
            return _pretrain(args, variants, info, device)
    except OutputError as e:
        raise SystemExit(f"--out: {e}") from None
    finally:
        if joined and dist.is_initialized():
            dist.destroy_process_group()


def _pretrain(args, variants: list[str], info: DistInfo, device: str) -> int:
    say = print if info.is_main else (lambda *a, **k: None)
    overrides = {
        k: v
        for k, v in (
            ("epochs", args.epochs),
            ("batch_size", args.batch_size),
            ("lr", args.lr),
            ("image_size", args.image_size),
        )
        if v is not None
    }
    cfgs = [make_config(args.preset, v, seed=args.seed, **overrides) for v in variants]
    if cfgs[0].batch_size % info.world_size:
        raise SystemExit(
            f"--batch-size {cfgs[0].batch_size}: the global batch must be divisible by the "
            f"{info.world_size} processes (WORLD_SIZE); each trains on batch / WORLD_SIZE windows"
        )
    with main_first(info):  # rank 0 writes the label caches, the other ranks then read them
        train, val = build_data(args, cfgs[0], say)  # the windows depend on image size / history only
    name = torch.cuda.get_device_name(device) if device.startswith("cuda") else "CPU"
    g = info.world_size
    launcher = f"torchrun --nproc_per_node={g}" if info.is_distributed else "python"
    for cfg in cfgs:
        out = args.out / cfg.variant if len(cfgs) > 1 else args.out
        ranks = f" x {g} ranks (batch {cfg.batch_size} = {g} x {cfg.batch_size / g:g})" if g > 1 else ""
        say(
            f"device {device} ({name}){ranks}; variant {cfg.variant}, preset {args.preset}, "
            f"{cfg.image_size}px/{cfg.patch}, dim {cfg.dim}x{cfg.depth}, "
            f"{len(train)} train windows, {len(val) if val is not None else 0} held-out -> {out}"
        )
        run = RunSettings(
            out,
            device=device,
            resume=args.resume,
            max_minutes=args.max_minutes,
            eval_batches=args.eval_batches or None,
            progress=not args.no_progress,
            dist=info,
            encoder_from=args.encoder_from,
        )
        t0 = time.monotonic()
        trainer = Trainer(cfg, train, val, run)
        step0 = trainer.step
        status = trainer.fit()
        wall = time.monotonic() - t0
        rate = (trainer.step - step0) * trainer.batch_size / max(wall, 1e-9)
        say(
            f"{status}: epoch {trainer.epoch}/{trainer.cfg.epochs}, step {trainer.step}, wall {wall:.1f} s "
            f"({rate:.0f} windows/s incl. setup and evaluation)"
        )
        say("held-out: " + ", ".join(f"{k} {v:.4g}" for k, v in trainer.metrics.items()))
        if status == "budget":
            cmd = [a for a in sys.argv if a != "--overwrite"]
            cmd += [] if "--resume" in cmd else ["--resume"]
            say(f"budget reached; continue with: {launcher} {' '.join(cmd)}")
        if args.install_default and info.is_main:
            print(f"installed {install_default(out, cfg.variant)}")
    return 0
