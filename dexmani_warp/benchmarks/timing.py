"""Timers of the benchmarks: median milliseconds of a callable (CUDA events on GPU), host syncs, parts."""

from __future__ import annotations

import statistics
import time
import warnings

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


def host_syncs(fn, device: torch.device) -> list[str] | None:
    """Run ``fn()`` once; on CUDA return torch's host synchronisations inside it (first line of each
    warning), elsewhere None.

    Uses ``torch.cuda.set_sync_debug_mode("warn")``: it sees torch ops (``.item()``, ``nonzero``, boolean
    indexing, copies to the host), not Warp's (``array.numpy()``).
    """
    if device.type != "cuda":
        fn()
        return None
    torch.cuda.synchronize()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        torch.cuda.set_sync_debug_mode("warn")
        try:
            fn()
        finally:
            torch.cuda.set_sync_debug_mode("default")
    return [
        str(c.message).splitlines()[0]
        for c in caught
        if "synchroniz" in str(c.message).lower() and "prototype" not in str(c.message)
    ]


class PartTimer:
    """Total time spent in wrapped methods, per label [ms], without host syncs.

    CUDA: a pair of events on the current stream around each call; summed after one ``synchronize`` in
    ``totals``. As all the work runs on that stream, a part's span is its GPU time (work queued by the
    host ahead of it is not counted, unlike a wall-clock timer). CPU: wall time of each call.
    """

    def __init__(self, device: torch.device):
        self.cuda = device.type == "cuda"
        self.spans: dict[str, list] = {}
        self._wrapped: list[tuple[object, str, bool, object]] = []  # (obj, name, had own attr, old value)

    def wrap(self, obj, name: str, label: str) -> None:
        """Replace ``obj.name`` (a callable attribute) by a timed call under ``label``."""
        fn = getattr(obj, name)
        own = name in getattr(obj, "__dict__", {})
        self._wrapped.append((obj, name, own, obj.__dict__[name] if own else None))

        def timed(*args, **kw):
            if self.cuda:
                a, b = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
                a.record()
                out = fn(*args, **kw)
                b.record()
                self.spans.setdefault(label, []).append((a, b))
            else:
                t = time.perf_counter()
                out = fn(*args, **kw)
                self.spans.setdefault(label, []).append(1e3 * (time.perf_counter() - t))
            return out

        setattr(obj, name, timed)

    def reset(self) -> None:
        self.spans.clear()

    def unwrap(self) -> None:
        """Put the original methods back (last wrapped first)."""
        for obj, name, own, old in reversed(self._wrapped):
            if own:
                setattr(obj, name, old)
            else:
                delattr(obj, name)
        self._wrapped.clear()

    def totals(self) -> dict[str, tuple[float, int]]:
        """label -> (total ms, calls) since the last reset."""
        if self.cuda:
            torch.cuda.synchronize()
            return {k: (sum(a.elapsed_time(b) for a, b in v), len(v)) for k, v in self.spans.items()}
        return {k: (sum(v), len(v)) for k, v in self.spans.items()}
