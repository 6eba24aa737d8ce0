"""Where the GPU time of a control step goes, from a Chrome trace of ``bench/sim_profile.py --trace``.

    python bench/trace_summary.py trace.json.gz     # written by python bench/sim_profile.py --trace
    python bench/trace_summary.py trace.json --steps 3 --top 12

Sums the GPU kernels, memsets and copies of the trace (``--steps`` env.steps, 3 in ``sim_profile``) into
parts — Newton's narrow phase, broad phase and AABBs, MuJoCo-Warp's solver passes (gradient / Hessian,
line search, constraint update), the rest (smooth dynamics, FK, sensing, torch) — and prints ms per step
and the top kernels. Kernels inside a CUDA-graph conditional node (MuJoCo-Warp's solver loop with
``solver_loop=conditional``) are not in the trace; profile with ``--env sim.solver_loop=unrolled`` to see
them.
"""

from __future__ import annotations

import argparse
import sys

from dexmani_warp.benchmarks.trace_summary import load, summarize
from dexmani_warp.cli import run_main


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("trace", help="Chrome trace (.json or .json.gz) of sim_profile.py --trace")
    p.add_argument("--steps", type=int, default=3, help="env.steps in the trace (sim_profile: 3)")
    p.add_argument("--top", type=int, default=10, help="kernels to list")
    a = p.parse_args(argv)
    s = summarize(load(a.trace), a.steps)
    print(
        f"{a.trace}: {s['kernels']:.0f} GPU kernels / copies and {s['busy_ms']:.2f} ms of GPU time per step"
    )
    print("| part | ms per step | share |\n|---|---|---|")
    for part, ms in s["parts"].items():
        print(f"| {part} | {ms:.2f} | {ms / max(s['busy_ms'], 1e-9):.0%} |")
    print("| kernel | ms per step | launches per step |\n|---|---|---|")
    for name, ms, calls in s["top"][: a.top]:
        print(f"| `{name}` | {ms:.2f} | {calls:.0f} |")


if __name__ == "__main__":
    sys.exit(run_main(main))
