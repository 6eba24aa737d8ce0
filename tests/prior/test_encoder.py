import pytest
import torch

from dexmani_warp.prior.encoder import VisualTactileEncoder, patchify, random_masking
from dexmani_warp.prior.synthetic import synthetic_batch


def test_masking_ratios_exact():
    for n, ratio in ((8 * 196, 0.75), (8 * 5, 0.5), (16, 0.75)):
        keep, masked = random_masking(7, n, ratio, "cpu", torch.Generator().manual_seed(0))
        n_mask = round(ratio * n)
        assert keep.shape == (7, n - n_mask)
        assert (masked.sum(1) == n_mask).all()
        assert (keep.diff(dim=1) > 0).all()  # sorted, unique
        assert not masked.gather(1, keep).any()
    _, m1 = random_masking(64, 40, 0.5, "cpu", torch.Generator().manual_seed(1))
    assert 0.3 < m1.float().mean(0).min() and m1.float().mean(0).max() < 0.7  # positions vary per sample


def test_patchify_layout():
    img = torch.zeros(1, 2, 3, 16, 16)
    img[0, 1, 2, 8:16, 0:8] = 1.0  # frame 1, channel 2, bottom-left patch
    p = patchify(img, 8)
    assert p.shape == (1, 2 * 4, 3 * 64)
    hot = (p.abs().sum(-1) > 0).nonzero()[:, 1].tolist()
    assert hot == [4 + 2]  # frame-major, row-major: frame 1, row 1, col 0
    assert torch.all(p[0, 6].reshape(64, 3)[:, 2] == 1) and p[0, 6].reshape(64, 3)[:, :2].abs().sum() == 0


def test_encoder_outputs_and_mask_counts(tiny):
    cfg = tiny()
    enc = VisualTactileEncoder(cfg)
    b = synthetic_batch(cfg, 4)
    out = enc(b["rgb"], b["tactile"])
    assert out.z.shape == (4, cfg.dim)
    assert out.h_v.shape == (4, cfg.history * cfg.num_patches, cfg.dim)
    assert out.h_c.shape == (4, cfg.history * 5, cfg.dim)
    m = enc(b["rgb"], b["tactile"], mask=True, generator=torch.Generator().manual_seed(0))
    n_v, n_c = cfg.history * cfg.num_patches, cfg.history * 5
    assert m.h_v.shape[1] == n_v - round(0.75 * n_v) and m.h_c.shape[1] == n_c - round(0.5 * n_c)
    # tactile content reaches z
    t2 = b["tactile"].clone()
    t2[:, -1] = 1 - t2[:, -1]
    assert not torch.allclose(enc(b["rgb"], t2).z, out.z)


def test_encoder_input_errors(tiny):
    cfg = tiny()
    enc = VisualTactileEncoder(cfg)
    b = synthetic_batch(cfg, 2)
    with pytest.raises(ValueError, match="rgb: expected shape"):
        enc(b["rgb"][:, :1], b["tactile"])
    with pytest.raises(ValueError, match="dtype uint8"):
        enc(b["rgb"].float(), b["tactile"])
    with pytest.raises(ValueError, match="tactile"):
        enc(b["rgb"], b["tactile"][..., :4])
