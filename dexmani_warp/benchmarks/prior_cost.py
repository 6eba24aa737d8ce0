"""The prior's cost (``bench/prior.py``): pretraining step time (-> time per epoch), peak memory, and the
RL-side cost of ``FrozenPrior.encode`` (B envs) + ``FrozenPrior.energy`` (B x K candidates), on random
dataset-shaped batches (``dexmani_warp.prior.synthetic``)."""

from __future__ import annotations

import statistics
import time

import torch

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


def measure(cfg, device: str, steps: int, windows: int, envs: int, candidates: int, reps: int,
            compile_encoder: bool = False, on_train=None) -> dict:  # fmt: skip
    """Pretraining step and epoch time, then the RL-side encode / energy cost; ``on_train(figures)`` once
    the pretraining figures are known."""
    r = bench_train(cfg, device, steps)
    steps_per_epoch = max(1, windows // cfg.batch_size)
    r["epoch_s"] = r["step_s"] * steps_per_epoch
    r["epochs_in_15min"] = int(900 // r["epoch_s"])
    if on_train:
        on_train(r)
    r.update(bench_rl(cfg, device, envs, candidates, reps, compile_encoder))
    return r


def figure_row(r: dict, preset: str, variant: str, compiled: bool, envs: int) -> dict:
    """The prior-cost figure row of ``measure``'s figures."""
    return {
        "preset": preset, "variant": variant, "compile": compiled, "params_m": r["params_m"],
        "step_ms": 1e3 * r["step_s"], "epoch_s": r["epoch_s"], "epochs_in_15min": r["epochs_in_15min"],
        "peak_train_gib": r["peak_train_gib"], "envs": envs, "encode_ms": r["encode_ms"],
        "energy_ms": r.get("energy_ms"), "peak_rl_gib": r["peak_rl_gib"],
    }  # fmt: skip
