"""Torch / numpy <-> Warp interop shared by every kernel wrapper.

Tensors cross zero-copy through ``wp.from_torch`` / ``wp.to_torch``; numpy inputs are accepted and
turned into torch CPU tensors first. Errors name the argument so a user sees *which* input is wrong.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import warp as wp

_initialised = False


def init_warp(quiet: bool = True) -> None:
    """Initialise Warp once (idempotent)."""
    global _initialised
    if not _initialised:
        if quiet:  # Warp 1.19 has no config.quiet; its greeting and module-load lines are INFO logs
            wp.config.log_level = max(wp.config.log_level, wp.LOG_WARNING)
        wp.init()
        _initialised = True


def default_device() -> str:
    """``"cuda"`` when torch sees a GPU, else ``"cpu"``."""
    return "cuda" if torch.cuda.is_available() else "cpu"


def normalize_device(device) -> torch.device:
    """``torch.device`` with an explicit index for CUDA (``"cuda"`` -> ``cuda:<current>``)."""
    dev = torch.device(device)
    if dev.type == "cuda" and dev.index is None:
        dev = torch.device("cuda", torch.cuda.current_device())
    return dev


def warp_device(t: torch.Tensor) -> str:
    """Warp device string for a torch tensor's device (``"cpu"`` or ``"cuda:N"``)."""
    init_warp()
    return wp.device_from_torch(t.device).alias


def as_tensor(x, name: str, *, dtype: torch.dtype | None = None, device=None) -> torch.Tensor:
    """Return ``x`` as a contiguous torch tensor (numpy accepted); raise naming ``name`` otherwise."""
    if isinstance(x, np.ndarray):
        x = torch.from_numpy(np.ascontiguousarray(x))
    elif not isinstance(x, torch.Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor or numpy.ndarray, got {type(x).__name__}")
    if device is not None and x.device != normalize_device(device):
        raise ValueError(f"{name}: is on {x.device} but the other inputs are on {device}")
    if dtype is not None and x.dtype != dtype:
        x = x.to(dtype)
    return x.contiguous()


def check_shape(x: torch.Tensor, name: str, shape: Sequence[int | None | str]) -> None:
    """Check ``x.shape`` against ``shape`` (``None`` or a str label = any size); the error names ``name``."""
    if x.dim() != len(shape) or any(
        isinstance(s, int) and s != d for s, d in zip(shape, x.shape, strict=True)
    ):
        want = "[" + ",".join(str(s) if s is not None else "*" for s in shape) + "]"
        raise ValueError(f"{name}: expected shape {want}, got {list(x.shape)}")


def check_finite(x: torch.Tensor, name: str) -> None:
    """Raise if ``x`` holds NaN or Inf (one host sync: use on API boundaries, not in the hot loop)."""
    if x.is_floating_point() and not bool(torch.isfinite(x).all()):
        raise ValueError(f"{name}: contains NaN or Inf")


def same_device(named: dict[str, torch.Tensor]) -> torch.device:
    """Return the common device of the tensors; raise naming the first one that differs."""
    items = list(named.items())
    dev = items[0][1].device
    for n, t in items[1:]:
        if t.device != dev:
            raise ValueError(f"{n}: is on {t.device} but {items[0][0]} is on {dev} (mixed devices)")
    return dev


_TORCH_STREAMS: dict[tuple[int, int], wp.Stream] = {}


def warp_stream(device: torch.device):
    """Warp stream aliasing torch's current CUDA stream on ``device`` (``None`` on CPU).

    Launching on it keeps Warp kernels ordered with surrounding torch work without any host sync. One wrapper
    per torch stream is created and kept: every ``wp.stream_from_torch`` registers the handle with Warp and a
    garbage-collected wrapper unregisters it again, which broke graph capture on the H200 ("unknown stream").
    """
    if device.type != "cuda":
        return None
    init_warp()
    ts = torch.cuda.current_stream(device)
    key = (ts.device.index, ts.cuda_stream)
    stream = _TORCH_STREAMS.get(key)
    if stream is None:
        stream = _TORCH_STREAMS[key] = wp.stream_from_torch(ts)
    return stream


def as_bool_mask(x, name: str, *, device=None) -> torch.Tensor:
    """Return ``x`` as a contiguous torch bool tensor (bool or integer 0/1 input); raise naming ``name``."""
    x = as_tensor(x, name, device=device)
    if x.dtype != torch.bool:
        if x.is_floating_point() or x.is_complex():
            raise TypeError(f"{name}: expected a bool (or integer 0/1) mask, got dtype {x.dtype}")
        x = x != 0
    return x.contiguous()


def check_positive(value: float, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float; raise naming ``name`` unless it is finite and > 0 (>= 0 if allowed)."""
    v = float(value)
    if not np.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name}: must be finite and {bound}, got {value}")
    return v
