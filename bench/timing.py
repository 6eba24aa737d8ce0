"""Shared timer of the benchmark scripts: median milliseconds of a callable (CUDA events on GPU)."""

from __future__ import annotations

import statistics
import time

import torch


def median_ms(fn, device: torch.device, steps: int) -> float:
    """Median wall time of ``fn()`` over ``steps`` calls [ms] (CUDA: events on the current stream)."""
    out = []
    for _ in range(steps):
        if device.type == "cuda":
            a, b = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
            a.record()
            fn()
            b.record()
            torch.cuda.synchronize()
            out.append(a.elapsed_time(b))
        else:
            t = time.perf_counter()
            fn()
            out.append(1e3 * (time.perf_counter() - t))
    return statistics.median(out)
