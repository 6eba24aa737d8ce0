"""FrameHistory: ring buffers written in place, resets, and the encoder reading the ring via time_index."""

import pytest
import torch
from rl_priors import tiny_frozen_prior

from dexmani_warp.rl.frame_history import FrameHistory


@pytest.mark.parametrize("size", [8, 7])  # 7: 3*7*7 bytes is no whole number of words (torch path)
def test_ring_holds_the_last_frames_oldest_first(size):
    n, h = 3, 4
    hist = FrameHistory(n, h, size, "cpu")
    g = torch.Generator().manual_seed(0)
    ref = None  # the old shift-and-append history [N, H, ...]
    for step in range(9):
        rgb = torch.randint(0, 256, (n, 3, size, size), dtype=torch.uint8, generator=g)
        tac = torch.rand(n, 5, generator=g) > 0.5
        reset = torch.tensor([step == 5, False, step % 4 == 3])
        hist.push(rgb, tac, reset)
        if ref is None:
            ref = [rgb[:, None].repeat(1, h, 1, 1, 1), tac.float()[:, None].repeat(1, h, 1)]
        else:
            ref = [torch.cat([r[:, 1:], x[:, None]], 1) for r, x in zip(ref, (rgb, tac.float()))]
            ref = [torch.where(reset.view(-1, *[1] * (r.dim() - 1)), x[:, None].expand_as(r), r)
                   for r, x in zip(ref, (rgb, tac.float()))]  # fmt: skip
        rgb_o, tac_o = hist.ordered()
        assert torch.equal(rgb_o, ref[0]) and torch.equal(tac_o, ref[1]), step
        # time_index names each slot's time step: scattering the ring by it gives the history too
        back = torch.empty_like(hist.rgb)
        back[:, hist.time_index] = hist.rgb
        assert torch.equal(back, ref[0])


def test_encoder_reads_the_ring_in_place():
    """z of the ring + time_index equals z of the history oldest first (the shipped priors' input)."""
    prior = tiny_frozen_prior("dexmani")
    c = prior.config
    n = 4
    hist = FrameHistory(n, c.history, c.image_size, "cpu")
    g = torch.Generator().manual_seed(1)
    for step in range(3):
        rgb = torch.randint(0, 256, (n, 3, c.image_size, c.image_size), dtype=torch.uint8, generator=g)
        hist.push(rgb, torch.rand(n, 5, generator=g) > 0.5, torch.tensor([False, step == 2, False, False]))
        z_ring = prior.encode(hist.rgb, hist.tactile, time_index=hist.time_index)
        z_ref = prior.encode(*hist.ordered())
        torch.testing.assert_close(z_ring, z_ref, atol=1e-5, rtol=1e-5)
    assert not torch.equal(hist.time_index, torch.arange(c.history))  # the ring has wrapped: a real test
    with pytest.raises(ValueError, match="time_index"):
        prior.encode(hist.rgb, hist.tactile, time_index=hist.time_index[:1])
