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
import sys

import torch

from dexmani_warp.benchmarks.prior_cost import count_flops, figure_row, measure
from dexmani_warp.benchmarks.record import command_line, write_result
from dexmani_warp.cli import add_device, add_num_envs, run_main
from dexmani_warp.prior.config import PRESETS, VARIANTS, make_config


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
    p.add_argument("--result", default=None, metavar="DIR", help="also write DIR/result.json (the figures)")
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
    def on_train(r: dict) -> None:
        print(
            f"train: {r['params_m']:.2f} M params, {1e3 * r['step_s']:.1f} ms/step, "
            f"{r['epoch_s']:.1f} s/epoch ({a.windows} windows), {r['epochs_in_15min']} epochs in 15 min, "
            f"peak {r['peak_train_gib']:.2f} GiB"
        )

    r = measure(cfg, device, a.steps, a.windows, a.num_envs, a.candidates, a.reps, a.compile, on_train)
    print(
        f"rl: encode {a.num_envs} envs {r['encode_ms']:.2f} ms"
        + (f", energy {a.num_envs}x{a.candidates} {r['energy_ms']:.2f} ms" if "energy_ms" in r else "")
        + f", peak {r['peak_rl_gib']:.2f} GiB"
    )
    if a.json:
        print(json.dumps({"device": name, "preset": a.preset, "variant": cfg.variant, **r}))
    if a.result:
        cmd = [command_line("bench/prior.py", argv)]
        row = figure_row(r, a.preset, cfg.variant, a.compile, a.num_envs)
        enc = "compiled" if a.compile else "eager"
        topic = f"prior pretraining step and encoder cost, {enc} encoder"
        write_result(a.result, "prior_cost", topic, [row], device, cmd)
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
