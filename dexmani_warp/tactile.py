"""Finger-level binary contact states for robot and human tactile data (torch/numpy API, kernels/tactile.py).

Robot: summed normal force per finger [B, 5] N -> contact when force (+ optional seeded sensor noise
N(0, (sigma_0 + sigma_rel f)^2)) exceeds 0.01 N. Human: glove taxels [T, 256] -> finger pressure f = sum |u|
over each finger's taxels -> contact when f > tau_r = 0.15 * P95(f over the whole recording).
See docs/kernels.md.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import warp as wp

from dexmani_warp.interop import (
    as_tensor,
    check_finite,
    check_positive,
    check_shape,
    init_warp,
    warp_device,
    warp_stream,
)
from dexmani_warp.kernels.tactile import finger_pressure_kernel, robot_tactile_kernel

__all__ = ["robot_tactile_binary", "human_tactile_binary", "finger_taxel_csr"]

_INT32 = np.iinfo(np.int32)


def _step_tensor(step, device: torch.device) -> torch.Tensor:
    """``step`` as an int32 tensor [1] on ``device``; a device tensor is used as-is (graph capture)."""
    if isinstance(step, torch.Tensor):
        if step.device != device:
            raise ValueError(f"step: is on {step.device} but normal_force is on {device}")
        if step.dtype != torch.int32 or step.numel() != 1:
            raise ValueError(
                f"step: expected a one-element int32 tensor, got {step.dtype} {list(step.shape)}"
            )
        return step.reshape(1)
    if isinstance(step, bool) or not isinstance(step, int | np.integer) or step < 0:
        raise ValueError(f"step: expected a non-negative int or an int32 tensor, got {step!r}")
    return torch.tensor([int(step) % (_INT32.max + 1)], dtype=torch.int32, device=device)


def robot_tactile_binary(
    normal_force,
    *,
    threshold: float = 0.01,
    noise_std: float = 0.0,
    noise_rel: float = 0.0,
    seed: int = 0,
    step=0,
    out: torch.Tensor | None = None,
    validate: bool = True,
) -> torch.Tensor:
    """Binary finger contacts from summed normal forces.

    Args:
        normal_force: [B, 5] summed normal force per finger slot, N (empty slots: 0).
        threshold: contact when the (noisy) force exceeds this, N (>= 0).
        noise_std: noise floor sigma_0, N: the part of the noise std that does not depend on the force
            (0 = off; ``ObsCfg`` gives 0.002 N, or 0.1 N for the supplement's literal reading).
        noise_rel: sigma_rel, the part of the noise std proportional to the force (0.1 = 10 % of the reading).
        seed: noise seed (int32); the same (seed, step) always gives the same noise.
        step: control-step counter: an int, or a one-element int32 tensor on the force's device (graphs).
        out: optional preallocated [B, 5] bool tensor to write into (graph capture).
        validate: check for NaN/Inf (one host sync); pass False in hot loops and graph capture.

    Returns:
        [B, 5] bool on the force's device.
    """
    f = as_tensor(normal_force, "normal_force", dtype=torch.float32)
    check_shape(f, "normal_force", ("B", 5))
    threshold = check_positive(threshold, "threshold", allow_zero=True)
    noise_std = check_positive(noise_std, "noise_std", allow_zero=True)
    noise_rel = check_positive(noise_rel, "noise_rel", allow_zero=True)
    if (
        isinstance(seed, bool)
        or not isinstance(seed, int | np.integer)
        or not _INT32.min <= seed <= _INT32.max
    ):
        raise ValueError(f"seed: expected an int32 integer, got {seed!r}")
    if validate:
        check_finite(f, "normal_force")
    step_t = _step_tensor(step, f.device)
    if out is None:
        out = torch.empty(f.shape, dtype=torch.bool, device=f.device)
    elif out.dtype != torch.bool or out.shape != f.shape or out.device != f.device or not out.is_contiguous():
        raise ValueError(f"out: expected a contiguous bool tensor {list(f.shape)} on {f.device}")
    if f.shape[0] == 0:
        return out
    init_warp()
    wp.launch(
        robot_tactile_kernel,
        dim=tuple(f.shape),
        inputs=[wp.from_torch(f), threshold, noise_std, noise_rel, int(seed), wp.from_torch(step_t)],
        outputs=[wp.from_torch(out, dtype=wp.bool)],
        device=warp_device(f),
        stream=warp_stream(f.device),
    )
    return out


def finger_taxel_csr(
    finger_taxels: Sequence[Sequence[int]], num_taxels: int
) -> tuple[np.ndarray, np.ndarray]:
    """Check a finger -> taxel-index map (5 index lists); pack it as CSR (offsets [6], indices [nnz])."""
    is_seq = hasattr(finger_taxels, "__len__") and not isinstance(finger_taxels, str | bytes)
    if not is_seq or len(finger_taxels) != 5:
        raise ValueError("finger_taxels: expected 5 index lists (thumb, index, middle, ring, little)")
    lists = []
    for i, ix in enumerate(finger_taxels):
        a = np.asarray(ix)
        if a.size and (a.ndim != 1 or not np.issubdtype(a.dtype, np.integer)):
            raise ValueError(f"finger_taxels[{i}]: expected a flat list of integer taxel indices")
        a = a.astype(np.int64).reshape(-1)
        if a.size and (a.min() < 0 or a.max() >= num_taxels):
            raise ValueError(
                f"finger_taxels[{i}]: indices must lie in [0, {num_taxels}), got {a.min()}..{a.max()}"
            )
        lists.append(a)
    offsets = np.concatenate([[0], np.cumsum([len(a) for a in lists])]).astype(np.int32)
    return offsets, np.concatenate(lists).astype(np.int32)


def human_tactile_binary(
    taxels,
    finger_taxels: Sequence[Sequence[int]],
    *,
    ratio: float = 0.15,
    percentile: float = 95.0,
) -> tuple[torch.Tensor, torch.Tensor, float]:
    """Per-recording binarisation of glove taxels.

    Args:
        taxels: [T, N_taxel] uint8 pressure frames of one recording (N_taxel = 256 for the glove).
        finger_taxels: 5 lists of taxel indices (thumb..little fingertip regions; a list may be empty).
        ratio: tau_r = ratio * P_percentile (>= 0).
        percentile: percentile over all fingers and frames, in (0, 100].

    Returns:
        binary [T, 5] bool (f > tau_r), force f [T, 5] float32 (sum of taxel values) and tau_r (float).
    """
    x = as_tensor(taxels, "taxels")
    if x.dtype != torch.uint8:
        raise TypeError(f"taxels: expected dtype uint8, got {x.dtype}")
    check_shape(x, "taxels", ("T", "N_taxel"))
    if x.shape[0] == 0:
        raise ValueError("taxels: the recording has no frames (T = 0); the percentile is undefined")
    ratio = check_positive(ratio, "ratio", allow_zero=True)
    if not 0.0 < float(percentile) <= 100.0:
        raise ValueError(f"percentile: must lie in (0, 100], got {percentile}")
    offsets, indices = finger_taxel_csr(finger_taxels, x.shape[1])
    dev = x.device
    off_t = torch.from_numpy(offsets).to(dev)
    idx_t = torch.from_numpy(indices if indices.size else np.zeros(1, np.int32)).to(dev)
    force = torch.empty(x.shape[0], 5, dtype=torch.float32, device=dev)
    init_warp()
    wp.launch(
        finger_pressure_kernel,
        dim=(x.shape[0], 5),
        inputs=[wp.from_torch(x, dtype=wp.uint8), wp.from_torch(off_t), wp.from_torch(idx_t)],
        outputs=[wp.from_torch(force)],
        device=warp_device(x),
        stream=warp_stream(dev),
    )
    tau = ratio * float(np.percentile(force.cpu().numpy().astype(np.float64), float(percentile)))
    return force > tau, force, tau
