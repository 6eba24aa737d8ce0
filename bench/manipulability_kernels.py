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
import sys

import torch
import warp as wp
from tqdm import tqdm

from dexmani_warp.benchmarks.kernels import (
    bench_config,
    candidates_per_s,
    device_name,
    figure_row,
    on_side_stream,
)
from dexmani_warp.benchmarks.record import command_line, write_result
from dexmani_warp.cli import add_device, run_main
from dexmani_warp.interop import default_device, init_warp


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
    ap.add_argument("--result", default=None, metavar="DIR", help="also write DIR/result.json (the figures)")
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
        rate = candidates_per_s(r)
        print(
            f"{r['B']:>6} {r['K']:>3} {r['D']:>3} | {r['api']:8.3f} {r['kernel']:9.3f} {graph} | "
            f"{rate:22.3e} | {r['m_t']:7.3f}"
        )
    target = [r for r in rows if r["B"] == 8192 and r["K"] == 9 and "graph" in r]  # the target is a GPU one
    for r in target:
        best = r.get("graph", r["kernel"])
        verdict = "met" if best <= 1.0 else "missed"
        print(f"target 8192 x 9 candidates <= 1 ms (D={r['D']}): {best:.3f} ms -> {verdict}")
    if args.result:
        cmd = [command_line("bench/manipulability_kernels.py", argv)]
        figures = [figure_row(r) for r in rows]
        write_result(args.result, "kernels", "manipulability kernels", figures, str(device), cmd)


if __name__ == "__main__":
    sys.exit(run_main(main))
