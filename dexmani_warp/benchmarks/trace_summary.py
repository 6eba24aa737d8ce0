"""Sums of a Chrome trace of ``bench/sim_profile.py --trace``: GPU time per step by part and the top kernels.

Parts: Newton's narrow phase, broad phase and AABBs, MuJoCo-Warp's solver passes (gradient / Hessian, line
search, constraint update) and the rest (smooth dynamics, FK, sensing, torch). Kernels inside a CUDA-graph
conditional node (MuJoCo-Warp's solver loop with ``solver_loop=conditional``) are not in the trace.
"""

from __future__ import annotations

import collections
import gzip
import json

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


def figures(path: str, steps: int = 3) -> dict:
    """The trace's figures as the profile step records them: parts, busy time and the top 10 kernels."""
    s = summarize(load(str(path)), steps=steps)
    return {
        "trace_parts_ms": {k: round(v, 3) for k, v in s["parts"].items()},
        "trace_busy_ms": round(s["busy_ms"], 3),
        "trace_top_kernels": [
            {"kernel": n, "ms_per_step": round(ms, 3), "launches_per_step": round(c, 1)}
            for n, ms, c in s["top"][:10]
        ],
    }
