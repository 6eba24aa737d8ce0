import pytest
import torch

from dexmani_warp.prior.model import PriorModel
from dexmani_warp.prior.synthetic import SyntheticWindows, synthetic_batch
from dexmani_warp.prior.trainer import fit_normalization


@pytest.mark.parametrize("variant", ["dexmani", "vt", "vtm", "vta", "vta-e"])
def test_loss_falls_on_tiny_dataset(tiny, variant):
    cfg = tiny(variant)
    torch.manual_seed(0)
    model = PriorModel(cfg)
    data = SyntheticWindows(cfg, 64)
    fit_normalization(model, data, 64, "cpu", 1)
    batch = next(data.batches(64, shuffle=False))
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(15):
        loss, terms = model.losses(batch, generator=torch.Generator().manual_seed(0))
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.7 * losses[0], losses
    expected = {
        "vt": {"rec_image", "rec_tactile"},
        "vtm": {"pred", "direction", "magnitude"},
        "vta": {"pred", "direction", "magnitude"},
        "dexmani": {"pred", "magnitude", "energy"},
        "vta-e": {"pred", "magnitude", "energy"},
    }[variant]
    assert expected <= set(terms)
    assert ("energy" in terms) == cfg.has_energy


def test_energy_learns_to_rank(tiny):
    cfg = tiny("vta-e")
    torch.manual_seed(0)
    model = PriorModel(cfg)
    batch = synthetic_batch(cfg, 64)
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    for _ in range(40):
        loss, terms = model.losses(batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(terms["rank_acc"]) > 0.5  # chance is 1/9


def test_invalid_frames_leave_the_directional_loss(tiny):
    cfg = tiny("dexmani")
    model = PriorModel(cfg)
    b = synthetic_batch(cfg, 16)
    b["stationary"][:] = False
    b["degenerate"][:] = False
    b["stationary"][:8] = True
    b2 = dict(b)
    b2["v_pos"] = b["v_pos"].clone()
    b2["v_pos"][:8] = -b["v_pos"][:8]  # change only excluded rows
    e1 = model.losses(b, generator=torch.Generator().manual_seed(5))[1]["energy"]
    e2 = model.losses(b2, generator=torch.Generator().manual_seed(5))[1]["energy"]
    b3 = dict(b2)
    b3["stationary"] = torch.zeros(16, dtype=torch.bool)
    e3 = model.losses(b3, generator=torch.Generator().manual_seed(5))[1]["energy"]
    # donors for "mismatched" negatives are valid rows only, so e1 == e2 exactly
    assert torch.allclose(e1, e2) and not torch.allclose(e2, e3)


def test_missing_key_is_named(tiny):
    cfg = tiny("vta")
    b = synthetic_batch(cfg, 4)
    del b["a_dir"]
    with pytest.raises(KeyError, match="a_dir"):
        PriorModel(cfg).losses(b)


@pytest.mark.parametrize("variant", ["dexmani", "vta"])
def test_bf16_autocast_path(tiny, variant):
    """The mixed-precision path used on CUDA, exercised with CPU bf16 autocast: dtypes line up and the
    context / energy heads stay float32."""
    cfg = tiny(variant)
    model = PriorModel(cfg)
    b = synthetic_batch(cfg, 8)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        loss, terms = model.losses(b)
        z = model.encode(b["rgb"], b["tactile"])
        m = b["action"] if cfg.uses_action else b["m_t"]
        h = model.context(z, m, b["d"])
    assert h.dtype == torch.float32
    assert model.magnitude(h).dtype == torch.float32
    loss.backward()
    assert torch.isfinite(loss) and all(torch.isfinite(v) for v in terms.values())
    assert model.encoder.patch_embed.weight.grad is not None
