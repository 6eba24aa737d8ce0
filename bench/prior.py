#!/usr/bin/env python
"""Benchmark the prior: pretraining step time (-> time per epoch), peak memory, and the RL-side cost of
``FrozenPrior.encode`` (B envs) + ``FrozenPrior.energy`` (B x K candidates).

    python bench/prior.py                       # default preset, GPU if present, 8192 envs x 9 candidates
    python bench/prior.py --preset paper --num-envs 2048
    python bench/prior.py --tiny                # CPU smoke run (small sizes)

Uses random dataset-shaped batches (dexmani_warp.prior.synthetic), so it needs no recordings.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import torch

from dexmani_warp.cli import add_device, add_num_envs, run_main
from dexmani_warp.prior.config import PRESETS, VARIANTS, make_config
from dexmani_warp.prior.frozen import FrozenPrior
from dexmani_warp.prior.model import PriorModel
from dexmani_warp.prior.synthetic import synthetic_batch


def sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize(device)


def timed(fn, device: str, reps: int, warmup: int = 2) -> float:
    """Median seconds of ``fn()`` over ``reps`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    sync(device)
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        sync(device)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def bench_train(cfg, device: str, steps: int) -> dict:
    torch.manual_seed(0)
    model = PriorModel(cfg).to(device)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr)
    batch = synthetic_batch(cfg, cfg.batch_size, device)
    amp = cfg.amp and device.startswith("cuda")

    def step():
        with torch.autocast("cuda", dtype=torch.bfloat16, enabled=amp):
            loss, _ = model.losses(batch)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    if device.startswith("cuda"):
        torch.cuda.reset_peak_memory_stats(device)
    t = timed(step, device, steps)
    peak = torch.cuda.max_memory_allocated(device) / 2**30 if device.startswith("cuda") else float("nan")
    params = sum(p.numel() for p in model.parameters())
    return {"step_s": t, "peak_train_gib": peak, "params_m": params / 1e6}


def bench_rl(cfg, device: str, envs: int, k: int, reps: int, compile_encoder: bool = False) -> dict:
    prior = FrozenPrior(cfg).to(device).eval()
    if compile_encoder:
        prior.compile_encoder()  # (encode runs encoder.z; CUDA replays it as a graph from the 2nd call)
    g = torch.Generator(device="cpu").manual_seed(0)
    s, h = cfg.image_size, cfg.history
    rgb = torch.randint(0, 256, (envs, h, 3, s, s), generator=g, dtype=torch.uint8).to(device)
    tactile = (torch.rand(envs, h, 5, generator=g) < 0.5).to(device)
    v = torch.nn.functional.normalize(torch.randn(envs, k, cfg.descriptor_dim, generator=g), dim=-1).to(
        device
    )
    m, d = torch.randn(envs, cfg.descriptor_dim).to(device), torch.randn(envs, 3).to(device)
    if device.startswith("cuda"):
        torch.cuda.reset_peak_memory_stats(device)
    z = prior.encode(rgb, tactile)
    out = {"encode_ms": 1e3 * timed(lambda: prior.encode(rgb, tactile), device, reps)}
    if prior.has_energy:
        out["energy_ms"] = 1e3 * timed(lambda: prior.energy(v, z, m, d), device, reps)
    out["peak_rl_gib"] = (
        torch.cuda.max_memory_allocated(device) / 2**30 if device.startswith("cuda") else float("nan")
    )
    return out


def count_flops(cfg) -> dict:
    """FLOPs per env / sample (torch.utils.flop_counter, CPU, train mode so no fused path hides matmuls)."""
    from torch.utils.flop_counter import FlopCounterMode

    model = PriorModel(cfg).train()
    b = synthetic_batch(cfg, 2)
    m = b["action"] if cfg.uses_action else b["m_t"]
    out = {}
    with torch.no_grad(), FlopCounterMode(display=False) as fc:
        z = model.encode(b["rgb"], b["tactile"])
    out["encode_gflop_per_env"] = fc.get_total_flops() / 2e9
    if cfg.has_energy:
        with torch.no_grad(), FlopCounterMode(display=False) as fc:
            model.energy(torch.randn(2, 9, cfg.descriptor_dim), z, m, b["d"])
        out["energy_gflop_per_env_x9"] = fc.get_total_flops() / 2e9
    with FlopCounterMode(display=False) as fc:
        model.losses(b)[0].backward()
    out["train_gflop_per_sample"] = fc.get_total_flops() / 2e9
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", choices=PRESETS, default="default")
    p.add_argument("--variant", choices=VARIANTS, default="dexmani")
    add_device(p, "auto")
    p.add_argument("--batch-size", type=int, default=None, help="pretraining batch (preset default)")
    p.add_argument("--windows", type=int, default=84_000, help="training windows per epoch (for time/epoch)")
    add_num_envs(p, 8192, "of the RL-side encode / energy timing", aliases=("--envs",))
    p.add_argument("--candidates", type=int, default=9)
    p.add_argument("--steps", type=int, default=10, help="timed training steps")
    p.add_argument("--reps", type=int, default=20, help="timed RL-side calls")
    p.add_argument("--tiny", action="store_true", help="small sizes for a CPU smoke run")
    p.add_argument("--flops", action="store_true", help="only count FLOPs (CPU, seconds) and exit")
    p.add_argument("--json", action="store_true", help="also print one JSON line")
    p.add_argument("--compile", action="store_true", help="torch.compile the encoder for the RL-side timing")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    device = ("cuda" if torch.cuda.is_available() else "cpu") if a.device == "auto" else a.device
    over = {"batch_size": a.batch_size} if a.batch_size else {}
    if a.tiny:
        over.update(batch_size=8, image_size=32)
        a.num_envs, a.steps, a.reps, a.windows = 16, 2, 2, 64
    cfg = make_config(a.preset, a.variant, **over)
    name = torch.cuda.get_device_name(device) if device.startswith("cuda") else "CPU"
    print(f"device: {device} ({name}), torch {torch.__version__}, compile {a.compile}")
    print(
        f"config: preset {a.preset}, variant {cfg.variant}, image {cfg.image_size}px patch {cfg.patch} "
        f"({cfg.num_tokens} tokens), dim {cfg.dim} depth {cfg.depth}, "
        f"decoder {cfg.decoder_dim}x{cfg.decoder_depth}, "
        f"batch {cfg.batch_size}, amp {cfg.amp and device.startswith('cuda')}"
    )
    if a.flops:
        f = count_flops(cfg)
        enc = f["encode_gflop_per_env"]
        print(
            f"flops: encode {enc:.3f} GFLOP/env ({enc * 8.192:.2f} "
            f"TFLOP at 8192 envs), energy x9 {f.get('energy_gflop_per_env_x9', 0) * 8192:.1f} GFLOP at 8192 "
            f"envs, train {f['train_gflop_per_sample'] * cfg.batch_size / 1e3:.2f} TFLOP per step"
        )
        return 0
    r = bench_train(cfg, device, a.steps)
    steps_per_epoch = max(1, a.windows // cfg.batch_size)
    r["epoch_s"] = r["step_s"] * steps_per_epoch
    r["epochs_in_15min"] = int(900 // r["epoch_s"])
    print(
        f"train: {r['params_m']:.2f} M params, {1e3 * r['step_s']:.1f} ms/step, {r['epoch_s']:.1f} s/epoch "
        f"({a.windows} windows), {r['epochs_in_15min']} epochs in 15 min, peak {r['peak_train_gib']:.2f} GiB"
    )
    r.update(bench_rl(cfg, device, a.num_envs, a.candidates, a.reps, a.compile))
    print(
        f"rl: encode {a.num_envs} envs {r['encode_ms']:.2f} ms"
        + (f", energy {a.num_envs}x{a.candidates} {r['energy_ms']:.2f} ms" if "energy_ms" in r else "")
        + f", peak {r['peak_rl_gib']:.2f} GiB"
    )
    if a.json:
        print(json.dumps({"device": name, "preset": a.preset, "variant": cfg.variant, **r}))
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
