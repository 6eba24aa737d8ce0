"""Benchmark the manipulability kernels: candidates/s and ms per call for B envs x K candidates x D joints.

    python bench/manipulability_kernels.py          # GPU if present: B in {1024, 8192}, K = 9, D in {16, 24}
    python bench/manipulability_kernels.py --quick  # small CPU-sized run
    python bench/manipulability_kernels.py --device cpu --B 1024 --D 16 --iters 5

For each config it times (after warm-up, with CUDA events on GPU, wp.synchronize on CPU):
  api    candidate_manipulability_change(..., m_t=m_t, validate=False), the torch call incl. Python overhead
  kernel the bare wp.launch of the candidate kernel on prebuilt arrays
  graph  (CUDA only) that launch replayed from a captured CUDA graph, as inside a graph-captured env step
  m_t    contact_manipulability(p, J, active, validate=False) for the B current configurations
"""

from __future__ import annotations

import argparse
import contextlib
import platform
import sys
import time

import torch
import warp as wp
from dexmani_warp.kernels.manipulability import candidate_manipulability_kernel, vec6f
from tqdm import tqdm

from dexmani_warp.cli import add_device, run_main
from dexmani_warp.interop import default_device, init_warp, normalize_device, warp_stream
from dexmani_warp.manipulability import candidate_manipulability_change, contact_manipulability


def device_name(device: torch.device) -> str:
    if device.type == "cuda":
        return torch.cuda.get_device_name(device)
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        model = platform.processor() or "unknown CPU"
    return f"CPU {model} ({torch.get_num_threads()} torch threads)"


@contextlib.contextmanager
def on_side_stream(device: torch.device):
    """Run torch and Warp work on one non-default CUDA stream (events time it; graphs can capture it)."""
    if device.type != "cuda":
        yield
        return
    stream = torch.cuda.Stream(device)
    with torch.cuda.stream(stream), wp.ScopedStream(warp_stream(device)):
        yield


def time_ms(fn, device: torch.device, iters: int, warmup: int) -> float:
    """Mean wall time of ``fn()`` in ms, measured on the device's stream."""
    for _ in range(warmup):
        fn()
    if device.type == "cuda":
        start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
        torch.cuda.synchronize(device)
        start.record()
        for _ in range(iters):
            fn()
        end.record()
        end.synchronize()
        return start.elapsed_time(end) / iters
    wp.synchronize_device("cpu")
    t0 = time.perf_counter()
    for _ in range(iters):
        fn()
    wp.synchronize_device("cpu")
    return (time.perf_counter() - t0) * 1e3 / iters


def make_inputs(B: int, K: int, D: int, device: torch.device, seed: int = 0):
    """Random grasps with fingertips spread ~3 cm, |J| ~ 0.05 m/rad, ~75 % of contacts active."""
    g = torch.Generator().manual_seed(seed)
    p = 0.03 * torch.randn(B, 5, 3, generator=g) + torch.tensor([0.09, 0.0, 0.04])
    J = 0.05 * torch.randn(B, 5, 3, D, generator=g)
    J_cand = J[:, None] + 0.01 * torch.randn(B, K, 5, 3, D, generator=g)
    u = 0.05 * torch.randn(B, K, D, generator=g)
    active = torch.rand(B, 5, generator=g) < 0.75
    return [x.to(device).contiguous() for x in (p, J, J_cand, u, active)]


def bench_config(B: int, K: int, D: int, device: torch.device, iters: int, warmup: int) -> dict:
    p, J, J_cand, u, active = make_inputs(B, K, D, device)
    m_t = contact_manipulability(p, J, active)[1]
    res = {"B": B, "K": K, "D": D}
    res["api"] = time_ms(
        lambda: candidate_manipulability_change(p, J, J_cand, u, active, m_t=m_t, validate=False),
        device,
        iters,
        warmup,
    )
    wdev = wp.device_from_torch(normalize_device(device))
    outs = [
        torch.empty(B, K, 6, device=device),
        torch.empty(B, K, 6, device=device),
        torch.empty(B, K, dtype=torch.bool, device=device),
    ]
    inputs = [
        wp.from_torch(p, dtype=wp.vec3),
        wp.from_torch(J),
        wp.from_torch(J_cand.view(B * K, 5, 3, D)),
        wp.from_torch(u),
        wp.from_torch(active, dtype=wp.bool),
        wp.from_torch(torch.ones(1, D, device=device)),
        wp.from_torch(m_t, dtype=vec6f),
        1e-3,
        1e-4,
        1e-4,
        1e-8,
    ]
    outputs = [
        wp.from_torch(outs[0], dtype=vec6f),
        wp.from_torch(outs[1], dtype=vec6f),
        wp.from_torch(outs[2], dtype=wp.bool),
    ]
    cmd = wp.launch(
        candidate_manipulability_kernel,
        dim=(B, K),
        inputs=inputs,
        outputs=outputs,
        device=wdev,
        record_cmd=True,
    )
    res["kernel"] = time_ms(cmd.launch, device, iters, warmup)
    if device.type == "cuda":
        side = wp.Stream(wdev)  # capture on a Warp-owned stream (launches follow the scoped stream)
        with (
            wp.ScopedStream(side),
            wp.ScopedCapture(device=wdev, stream=side, force_module_load=False) as cap,
        ):
            cmd.launch()
        res["graph"] = time_ms(lambda: wp.capture_launch(cap.graph), device, iters, warmup)
    res["m_t"] = time_ms(lambda: contact_manipulability(p, J, active, validate=False), device, iters, warmup)
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_device(ap)
    ap.add_argument("--B", type=int, nargs="+", default=None, help="env counts (default 1024 8192)")
    ap.add_argument("--K", type=int, default=9, help="candidates per env (nominal + 8), default 9")
    ap.add_argument("--D", type=int, nargs="+", default=None, help="joint counts (default 16 24)")
    ap.add_argument("--iters", type=int, default=None, help="timed calls per config (default 200 GPU, 3 CPU)")
    ap.add_argument("--warmup", type=int, default=3, help="untimed calls first (default 3)")
    ap.add_argument("--quick", action="store_true", help="small CPU run: B 256, D 16, 3 iterations")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    args = ap.parse_args(argv)
    if min(args.B or [1]) < 1 or args.K < 1 or min(args.D or [1]) < 1:
        ap.error("--B, --K and --D must be >= 1")
    torch.set_num_threads(args.threads)
    device = torch.device(args.device or ("cpu" if args.quick else default_device()))
    Bs = args.B or ([256] if args.quick else [1024, 8192])
    Ds = args.D or ([16] if args.quick else [16, 24])
    iters = args.iters or (3 if args.quick or device.type == "cpu" else 200)
    init_warp()
    print(f"device: {device_name(device)} [{device}] | warp {wp.__version__} | torch {torch.__version__}")
    print(f"config: B={Bs} K={args.K} D={Ds} iters={iters} warmup={args.warmup}")
    with on_side_stream(device):
        rows = [
            bench_config(B, args.K, D, device, iters, args.warmup)
            for B, D in tqdm([(B, D) for D in Ds for B in Bs], desc="configs", leave=False)
        ]
    print(
        f"{'B':>6} {'K':>3} {'D':>3} | {'api ms':>8} {'kernel ms':>9} {'graph ms':>8} | "
        f"{'candidates/s (kernel)':>22} | {'m_t ms':>7}"
    )
    for r in rows:
        graph = f"{r['graph']:8.3f}" if "graph" in r else f"{'-':>8}"
        rate = r["B"] * r["K"] / (r.get("graph", r["kernel"]) * 1e-3)
        print(
            f"{r['B']:>6} {r['K']:>3} {r['D']:>3} | {r['api']:8.3f} {r['kernel']:9.3f} {graph} | "
            f"{rate:22.3e} | {r['m_t']:7.3f}"
        )
    target = [r for r in rows if r["B"] == 8192 and r["K"] == 9 and "graph" in r]  # the target is a GPU one
    for r in target:
        best = r.get("graph", r["kernel"])
        verdict = "met" if best <= 1.0 else "missed"
        print(f"target 8192 x 9 candidates <= 1 ms (D={r['D']}): {best:.3f} ms -> {verdict}")


if __name__ == "__main__":
    sys.exit(run_main(main))
