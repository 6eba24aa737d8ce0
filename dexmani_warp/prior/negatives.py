"""Structured negatives for the contrastive energy loss (paper §3.3, IBC-style).

For each positive direction v+ [B, Dd] the sampler returns K negatives [B, K, Dd] in a fixed order of kinds:
reversed (-v+), random (uniform on the unit sphere), mismatched (v+ of another valid sample of the batch) and
frame (v+ seen in a wrong coordinate frame). For manipulability (Dd = 6) the wrong frame is a uniformly
random rotation R of the wrist frame, ``vech(R V R^T)`` (norm-preserving in the Mandel basis); for human
actions (Dd = 20) it is a random non-identity permutation of the four non-thumb fingers' joint blocks.
"""

from __future__ import annotations

import math

import torch

from .config import ACTION_DIM, MANIP_DIM, NegativeMix

KIND_REVERSED, KIND_RANDOM, KIND_MISMATCHED, KIND_FRAME = 0, 1, 2, 3
KIND_NAMES = ("reversed", "random", "mismatched", "frame")
SQRT2 = math.sqrt(2.0)


def negative_kinds(mix: NegativeMix) -> torch.Tensor:
    """Kind label of each of the K negatives, [K] int64, in sampler order."""
    counts = (mix.reversed, mix.random, mix.mismatched, mix.frame)
    return torch.cat([torch.full((n,), k, dtype=torch.int64) for k, n in enumerate(counts)])


def random_unit(shape: tuple[int, ...], dim: int, device, generator=None) -> torch.Tensor:
    """Uniform unit vectors [*shape, dim]."""
    x = torch.randn(*shape, dim, device=device, generator=generator)
    return x / x.norm(dim=-1, keepdim=True).clamp_min(1e-12)


def unvech(v: torch.Tensor) -> torch.Tensor:
    """Mandel vech [..., 6] -> symmetric [..., 3, 3]."""
    a, b, c = v[..., 0], v[..., 1], v[..., 2]
    xy, xz, yz = v[..., 3] / SQRT2, v[..., 4] / SQRT2, v[..., 5] / SQRT2
    rows = [torch.stack(r, -1) for r in ((a, xy, xz), (xy, b, yz), (xz, yz, c))]
    return torch.stack(rows, -2)


def vech(m: torch.Tensor) -> torch.Tensor:
    """Symmetric [..., 3, 3] -> Mandel vech [..., 6]."""
    return torch.stack(
        [
            m[..., 0, 0],
            m[..., 1, 1],
            m[..., 2, 2],
            SQRT2 * m[..., 0, 1],
            SQRT2 * m[..., 0, 2],
            SQRT2 * m[..., 1, 2],
        ],
        -1,
    )


def random_rotations(n: int, device, generator=None) -> torch.Tensor:
    """Uniform random rotation matrices [n, 3, 3] (from normalised Gaussian quaternions)."""
    q = random_unit((n,), 4, device, generator)
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        -1,
    ).reshape(n, 3, 3)  # fmt: skip


def rotate_manipulability(v: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
    """Express Mandel directions v [n, 6] in rotated frames rot [n, 3, 3]: vech(R V R^T)."""
    return vech(rot @ unvech(v) @ rot.transpose(-1, -2))


def permute_fingers(v: torch.Tensor, generator=None) -> torch.Tensor:
    """Human-action directions v [n, 20] with the 4 non-thumb finger blocks cyclically shifted by 1..3."""
    n = v.shape[0]
    shift = torch.randint(1, 4, (n,), device=v.device, generator=generator)
    blocks = v[:, 4:].reshape(n, 4, 4)
    src = (torch.arange(4, device=v.device)[None] + shift[:, None]) % 4  # [n, 4]
    moved = torch.gather(blocks, 1, src[..., None].expand(-1, -1, 4))
    return torch.cat([v[:, :4], moved.reshape(n, 16)], dim=1)


def sample_negatives(
    v_pos: torch.Tensor,
    mix: NegativeMix,
    *,
    valid: torch.Tensor | None = None,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """v_pos [B, Dd] unit (Dd 6 or 20), valid [B] bool (rows usable as mismatched donors) -> [B, K, Dd].

    A mismatched draw that would pick the row itself (or has no valid donor) becomes a random direction.
    """
    b, dd = v_pos.shape
    if dd not in (MANIP_DIM, ACTION_DIM):
        raise ValueError(f"v_pos: descriptor dim must be {MANIP_DIM} or {ACTION_DIM}, got {dd}")
    dev = v_pos.device
    out = []
    if mix.reversed:
        out.append((-v_pos)[:, None].expand(b, mix.reversed, dd))
    if mix.random:
        out.append(random_unit((b, mix.random), dd, dev, generator))
    if mix.mismatched:
        donors = torch.arange(b, device=dev) if valid is None else torch.nonzero(valid).squeeze(1)
        rnd = random_unit((b, mix.mismatched), dd, dev, generator)
        if donors.numel() == 0:
            out.append(rnd)
        else:
            pick = torch.randint(0, donors.numel(), (b, mix.mismatched), device=dev, generator=generator)
            j = donors[pick]
            self_pick = (j == torch.arange(b, device=dev)[:, None])[..., None]
            out.append(torch.where(self_pick, rnd, v_pos[j]))
    if mix.frame:
        flat = v_pos[:, None].expand(b, mix.frame, dd).reshape(-1, dd)
        if dd == MANIP_DIM:
            moved = rotate_manipulability(flat, random_rotations(flat.shape[0], dev, generator))
        else:
            moved = permute_fingers(flat, generator)
        out.append(moved.reshape(b, mix.frame, dd))
    return torch.cat(out, dim=1)
