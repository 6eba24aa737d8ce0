"""Where the GPU time of a control step goes, from a Chrome trace of ``bench/sim_profile.py --trace``.

    python bench/trace_summary.py trace.json.gz     # written by python bench/sim_profile.py --trace
    python bench/trace_summary.py trace.json --steps 3 --top 12

Sums the GPU kernels, memsets and copies of the trace (``--steps`` env.steps, 3 in ``sim_profile``) into
parts — Newton's narrow phase, broad phase and AABBs, MuJoCo-Warp's solver passes (gradient / Hessian,
line search, constraint update), the rest (smooth dynamics, FK, sensing, torch) — and prints ms per step
and the top kernels. Kernels inside a CUDA-graph conditional node (MuJoCo-Warp's solver loop with
``solver_loop=conditional``) are not in the trace; profile with ``--sim solver_loop=unrolled`` to see them.
"""

from __future__ import annotations

import argparse
import collections
import gzip
import json
import sys

from dexmani_warp.cli import run_main

GPU_CATS = ("kernel", "gpu_memset", "gpu_memcpy")
# (part, substrings of the kernel name), first match wins
PARTS = (
    ("narrow phase (Newton)", ("narrow_phase",)),
    ("broad phase + AABBs (Newton)", ("broadphase", "aabb")),
    ("solver passes (MuJoCo-Warp)", ("_update_gradient", "linesearch", "_update_constraint", "_solve_")),
)


def part_of(name: str) -> str:
    for part, keys in PARTS:
        if any(k in name for k in keys):
            return part
    return "rest (smooth dynamics, FK, sensing, torch)"


def short(name: str) -> str:
    """Kernel name without Warp's generated prefixes and suffixes."""
    for junk in ("create_narrow_phase_kernels_gjk_mpr_split__locals__", "_cuda_kernel_forward", "__locals__"):
        name = name.replace(junk, "." if junk == "__locals__" else "")
    return name


def summarize(events: list[dict], steps: int) -> dict:
    """{"kernels", "busy_ms": per step, "parts": {part: ms per step}, "top": [(name, ms, calls per step)]}."""
    gpu = [e for e in events if e.get("cat") in GPU_CATS and "dur" in e]
    by_name: dict[str, list[float]] = collections.defaultdict(lambda: [0.0, 0])
    for e in gpu:
        by_name[e["name"]][0] += e["dur"] / 1e3 / steps  # µs -> ms per step
        by_name[e["name"]][1] += 1 / steps
    parts: dict[str, float] = collections.defaultdict(float)
    for name, (ms, _) in by_name.items():
        parts[part_of(name)] += ms
    top = sorted(((short(n), ms, calls) for n, (ms, calls) in by_name.items()), key=lambda r: -r[1])
    return {
        "kernels": len(gpu) / steps,
        "busy_ms": sum(ms for ms, _ in by_name.values()),
        "parts": dict(sorted(parts.items(), key=lambda kv: -kv[1])),
        "top": top,
    }


def load(path: str) -> list[dict]:
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        data = json.load(f)
    if "traceEvents" not in data:
        raise ValueError(f"{path}: not a Chrome trace (no 'traceEvents')")
    return data["traceEvents"]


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
