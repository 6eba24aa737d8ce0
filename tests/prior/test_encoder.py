import pytest
import torch
from torch import nn

from dexmani_warp.prior.encoder import (
    VisualTactileEncoder,
    normalize_rgb,
    patchify,
    random_masking,
    transformer,
)
from dexmani_warp.prior.frozen import FrozenPrior, default_prior_path, load_frozen_prior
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


def _encoder_before(enc: VisualTactileEncoder, rgb: torch.Tensor, tactile: torch.Tensor) -> torch.Tensor:
    """The encoder as it was computed before the fused path (the shipped priors' reference): float
    normalisation, Conv2d patch embedding, ``nn.TransformerEncoder``'s own forward (MultiheadAttention)."""
    b, h = rgb.shape[:2]
    x = enc.patch_embed(normalize_rgb(rgb).flatten(0, 1))  # [B*H, d, g, g]
    x = x.flatten(2).transpose(1, 2).reshape(b, h, -1, enc.cfg.dim)
    x = x + enc.spatial_embed + enc.time_embed[:, None] + enc.modality_embed[0]
    c = tactile.float()[..., None] * enc.tactile_weight + enc.finger_embed
    c = c + enc.time_embed[:, None] + enc.modality_embed[1]
    y = nn.TransformerEncoder.forward(enc.blocks, torch.cat([x.flatten(1, 2), c.flatten(1, 2)], 1))
    return enc.norm(y).mean(1)


def test_sdpa_layers_compute_torch_layers():
    """``Transformer`` (explicit ops + SDPA) is ``nn.TransformerEncoder``'s function, with gradients."""
    torch.manual_seed(0)
    blocks = transformer(32, 2, 4, 4.0, 0.0)
    x = torch.randn(3, 11, 32, requires_grad=True)
    y = blocks(x)
    y_ref = nn.TransformerEncoder.forward(blocks, x)
    torch.testing.assert_close(y, y_ref, atol=1e-5, rtol=1e-5)
    (g,) = torch.autograd.grad(y.square().sum(), x)
    (g_ref,) = torch.autograd.grad(y_ref.square().sum(), x)
    torch.testing.assert_close(g, g_ref, atol=1e-4, rtol=1e-4)
    assert isinstance(blocks, nn.TransformerEncoder)  # same modules, so the same state_dict keys


def test_folded_normalisation_equals_conv_on_normalised_pixels(tiny):
    cfg = tiny()
    enc = VisualTactileEncoder(cfg)
    rgb = synthetic_batch(cfg, 3)["rgb"]
    w, b = enc.patch_weights()
    got = patchify(rgb, cfg.patch).float() @ w.T + b
    ref = enc.patch_embed(normalize_rgb(rgb).flatten(0, 1)).flatten(2).transpose(1, 2).reshape(got.shape)
    torch.testing.assert_close(got, ref, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("source", ["tiny", "shipped"])
def test_frozen_prior_encodes_as_before(tiny, source):
    """The fused path gives the previous encoder's z (fp32, CPU): the shipped priors keep working."""
    if source == "shipped":
        path = default_prior_path("dexmani")
        if not path.is_file():
            pytest.skip(f"no shipped prior at {path}")
        prior = load_frozen_prior(path)
    else:
        torch.manual_seed(0)
        prior = FrozenPrior(tiny()).eval()
    cfg = prior.config
    batch = synthetic_batch(cfg, 2)
    with torch.no_grad():
        ref = _encoder_before(prior.encoder, batch["rgb"], batch["tactile"])
    z = prior.encode(batch["rgb"], batch["tactile"])
    torch.testing.assert_close(z, ref, atol=2e-5, rtol=1e-4)
    perm = torch.randperm(cfg.history)  # the same frames stored in another order, with their time steps
    z_perm = prior.encode(batch["rgb"][:, perm], batch["tactile"][:, perm], time_index=perm)
    torch.testing.assert_close(z_perm, ref, atol=2e-5, rtol=1e-4)


def test_training_gradients_as_before(tiny):
    """The MAE loss trains through the folded patch embedding with the previous gradients."""
    cfg = tiny()
    torch.manual_seed(0)
    enc = VisualTactileEncoder(cfg)
    b = synthetic_batch(cfg, 3)
    (g,) = torch.autograd.grad(enc(b["rgb"], b["tactile"]).z.square().sum(), enc.patch_embed.weight)
    (g_ref,) = torch.autograd.grad(
        _encoder_before(enc, b["rgb"], b["tactile"]).square().sum(), enc.patch_embed.weight
    )
    torch.testing.assert_close(g, g_ref, atol=1e-5, rtol=1e-4)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
@pytest.mark.parametrize("compiled", [False, True])
def test_cuda_graph_encoder_equals_plain_calls(compiled):
    """CUDA: the second call on the same buffers records a graph; replays follow the buffers' contents,
    equal the plain (bf16 autocast) calls and never synchronise with the host."""
    from dexmani_warp.prior.config import make_config

    torch.manual_seed(0)
    prior = FrozenPrior(make_config(image_size=32, history=4, dim=64, heads=2, depth=2)).cuda().eval()
    plain = FrozenPrior(prior.config).cuda().eval().capture_encoder(False)
    plain.load_state_dict(prior.state_dict())
    if compiled:
        prior.compile_encoder()
    batch = synthetic_batch(prior.config, 64, device="cuda")
    rgb, tac = batch["rgb"].cuda(), batch["tactile"].cuda()
    t_idx = torch.arange(prior.config.history, device="cuda").flip(0)
    for step in range(4):
        rgb[:, step % 4] = (rgb[:, step % 4].int() + 37).remainder(256).to(torch.uint8)  # new frame, in place
        if step == 3:
            torch.cuda.synchronize()
            torch.cuda.set_sync_debug_mode("error")
        try:
            z = prior.encode(rgb, tac, time_index=t_idx)
        finally:
            torch.cuda.set_sync_debug_mode("default")
        torch.testing.assert_close(z, plain.encode(rgb, tac, time_index=t_idx), atol=3e-2, rtol=3e-2)
    assert len(prior._graphs) == 1
