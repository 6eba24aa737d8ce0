"""The encoder's input history: the last H camera frames and contact states of every env, as ring buffers.

A new frame overwrites the oldest slot in place (one Warp launch over the frame's 32-bit words); an env that
was reset gets the new frame in all H slots in the same launch. Nothing else of the history is read or
copied per step (shifting an [N, H, 3, S, S] history costs two passes over it: 1.6 GB at 8192 envs, 64 px,
H = 8). ``time_index`` [H] (device) gives the time step (0 = oldest) of each slot, which is what the encoder
needs to read the ring in place (``FrozenPrior.encode(rgb, tactile, time_index=...)``).
"""

from __future__ import annotations

import torch
import warp as wp

from dexmani_warp.interop import init_warp, normalize_device, warp_stream


@wp.kernel
def push_frame_kernel(
    frame: wp.array2d(dtype=wp.int32),  # [N, W] the new frame as W words
    reset: wp.array(dtype=wp.uint8),  # [N] 1: fill every slot
    slot: int,  # the slot the new frame replaces
    ring: wp.array3d(dtype=wp.int32),  # [N, H, W]
):
    n, i = wp.tid()
    v = frame[n, i]
    if reset[n] != wp.uint8(0):
        for h in range(ring.shape[1]):
            ring[n, h, i] = v
    else:
        ring[n, slot, i] = v


class FrameHistory:
    """``rgb`` [N, H, 3, S, S] uint8 and ``tactile`` [N, H, 5] float32 rings plus their ``time_index``.

    Args:
        num_envs: N. history: H frames. image_size: S px. device: torch device of the frames.
    """

    def __init__(self, num_envs: int, history: int, image_size: int, device, tactile_dim: int = 5):
        init_warp()
        n, h, s = int(num_envs), int(history), int(image_size)
        self.num_envs, self.history, self.device = n, h, normalize_device(device)
        self.rgb = torch.zeros(n, h, 3, s, s, dtype=torch.uint8, device=self.device)
        self.tactile = torch.zeros(n, h, tactile_dim, dtype=torch.float32, device=self.device)
        self.words = 3 * s * s // 4 if (3 * s * s) % 4 == 0 else 0  # 0 (odd S): push with torch ops
        # time_index row after writing slot k: slot j holds time step (j - k - 1) mod H (k is the newest)
        j = torch.arange(h, device=self.device)
        self._rows = (j[None] - j[:, None] - 1) % h  # [H (newest slot), H]
        self.time_index = self._rows[h - 1].clone()  # as if slot H-1 were the newest: slot 0 oldest
        self._orders = (j[None] + j[:, None] + 1) % h  # [H (newest slot), H]: slots oldest -> newest
        self._slot = h - 1  # last written slot
        self._filled = False
        ring = self.rgb.view(n, h, -1)
        self._ring_wp = wp.from_torch(ring.view(torch.int32)) if self.words else None

    def push(self, rgb: torch.Tensor, tactile: torch.Tensor, reset: torch.Tensor) -> None:
        """Add this step's frame rgb [N, 3, S, S] uint8 and contacts tactile [N, 5] (bool or float); envs with
        ``reset`` [N] bool (and every env at the first push) restart with H copies of them."""
        n, h = self.num_envs, self.history
        want = (n, *self.rgb.shape[2:])
        if tuple(rgb.shape) != want or rgb.dtype != torch.uint8:
            raise ValueError(
                f"FrameHistory.push: rgb must be uint8 {list(want)}, got {rgb.dtype} {list(rgb.shape)}"
            )
        if not self._filled:
            reset = torch.ones(n, dtype=torch.bool, device=self.device)
            self._filled = True
        slot = (self._slot + 1) % h
        reset_u8 = reset.to(torch.uint8).contiguous()
        if self.words:
            frame = rgb.contiguous().view(n, -1).view(torch.int32)
            with wp.ScopedStream(warp_stream(self.device)):
                wp.launch(
                    push_frame_kernel,
                    dim=(n, self.words),
                    inputs=[wp.from_torch(frame), wp.from_torch(reset_u8, dtype=wp.uint8), slot],
                    outputs=[self._ring_wp],
                    device=wp.device_from_torch(self.device),
                )
        else:  # odd image size: the same update as torch ops
            self.rgb[:, slot] = rgb
            self.rgb.copy_(torch.where(reset[:, None, None, None, None], rgb[:, None], self.rgb))
        tac = tactile.to(torch.float32)
        self.tactile[:, slot] = tac
        self.tactile.copy_(torch.where(reset[:, None, None], tac[:, None], self.tactile))
        self._slot = slot
        self.time_index.copy_(self._rows[slot])  # device -> device, no host transfer

    def ordered(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Copies of the history oldest first: rgb [N, H, 3, S, S], tactile [N, H, 5] (for encoders that
        cannot read the ring in place)."""
        order = self._orders[self._slot]
        return self.rgb[:, order], self.tactile[:, order]
