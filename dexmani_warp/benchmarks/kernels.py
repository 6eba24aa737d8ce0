"""The manipulability kernels' cost (``bench/manipulability_kernels.py``): ``bench_config`` times the API
call, the bare kernel launch, its CUDA-graph replay and ``contact_manipulability`` for one (B, K, D)."""

from __future__ import annotations

import contextlib
import platform
import time

import torch
import warp as wp

from dexmani_warp.interop import normalize_device, warp_stream
from dexmani_warp.kernels.manipulability import candidate_manipulability_kernel, vec6f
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


def candidates_per_s(r: dict) -> float:
    """Candidates per second of one config: B x K over the graph replay (else the bare launch)."""
    return r["B"] * r["K"] / (r.get("graph", r["kernel"]) * 1e-3)


def figure_row(r: dict) -> dict:
    """One config's figure row, at the precision of the printed table."""
    graph = float(f"{r['graph']:.3f}") if "graph" in r else None  # no graph replay on the CPU
    return {
        "B": r["B"], "K": r["K"], "D": r["D"], "api_ms": float(f"{r['api']:.3f}"),
        "kernel_ms": float(f"{r['kernel']:.3f}"), "graph_ms": graph,
        "candidates_per_s": float(f"{candidates_per_s(r):.3e}"), "m_t_ms": float(f"{r['m_t']:.3f}"),
    }  # fmt: skip
