import pytest
import torch

from dexmani_warp.prior.frozen import export_frozen, load_frozen_prior
from dexmani_warp.prior.model import PriorModel
from dexmani_warp.prior.synthetic import synthetic_batch


@pytest.mark.parametrize("variant", ["dexmani", "vta-e"])
def test_export_load_identical_outputs(tiny, tmp_path, variant):
    cfg = tiny(variant)
    torch.manual_seed(0)
    model = PriorModel(cfg).eval()
    model.context.set_normalization(
        torch.full((cfg.descriptor_dim,), -2.0), torch.full((cfg.descriptor_dim,), 0.5)
    )
    path = export_frozen(model, tmp_path / "p.pt")
    prior = load_frozen_prior(path, expect_variant=variant, expect_image_size=cfg.image_size)
    b = synthetic_batch(cfg, 5)
    m = b["action"] if cfg.uses_action else b["m_t"]
    v = torch.nn.functional.normalize(torch.randn(5, 9, cfg.descriptor_dim), dim=-1)
    with torch.no_grad():
        z_ref = model.encode(b["rgb"], b["tactile"])
        e_ref = model.energy(v, z_ref, m, b["d"])
    z = prior.encode(b["rgb"], b["tactile"].bool())  # bool tactile from the env is accepted
    assert torch.equal(z, z_ref)
    assert torch.equal(prior.energy(v, z, m, b["d"]), e_ref)
    assert prior.energy(v, z, m, b["d"]).shape == (5, 9)
    assert torch.equal(prior.context.m_mean, model.context.m_mean)
    assert prior.config == cfg and prior.z_dim == cfg.dim and prior.descriptor_dim == cfg.descriptor_dim
    assert not any(p.requires_grad for p in prior.parameters())
    assert not any(k.startswith("decoder.") for k in prior.state_dict())


def test_mismatch_is_refused(tiny, tmp_path):
    cfg = tiny("dexmani")
    path = export_frozen(PriorModel(cfg), tmp_path / "p.pt")
    with pytest.raises(ValueError, match=r"variant='dexmani' but the caller expects variant='vta-e'"):
        load_frozen_prior(path, expect_variant="vta-e")
    with pytest.raises(ValueError, match="image_size=16 but the caller expects image_size=64"):
        load_frozen_prior(path, expect_image_size=64)
    with pytest.raises(ValueError, match="history"):
        load_frozen_prior(path, expect_history=8)
    with pytest.raises(ValueError, match="descriptor_dim"):
        load_frozen_prior(path, expect_descriptor_dim=20)
    with pytest.raises(FileNotFoundError, match="no frozen prior"):
        load_frozen_prior(tmp_path / "missing.pt")
    torch.save({"x": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a frozen prior"):
        load_frozen_prior(tmp_path / "other.pt")


def test_variants_without_energy(tiny, tmp_path):
    prior = load_frozen_prior(export_frozen(PriorModel(tiny("vtm")), tmp_path / "p.pt"))
    assert not prior.has_energy
    b = synthetic_batch(tiny("vtm"), 2)
    z = prior.encode(b["rgb"], b["tactile"])
    with pytest.raises(RuntimeError, match="no energy model"):
        prior.energy(torch.zeros(2, 9, 6), z, b["m_t"], b["d"])
    assert prior.magnitude_of(z, b["m_t"], b["d"]).shape == (2,)
    with pytest.raises(ValueError, match="m: expected shape"):
        prior.magnitude_of(z, b["m_t"][:, :5], b["d"])


def test_vt_exports_encoder_only(tiny, tmp_path):
    cfg = tiny("vt")
    prior = load_frozen_prior(export_frozen(PriorModel(cfg), tmp_path / "vt.pt"), expect_variant="vt")
    assert prior.context is None and not prior.has_energy
    assert set(k.split(".")[0] for k in prior.state_dict()) == {"encoder"}
    b = synthetic_batch(cfg, 3)
    assert prior.encode(b["rgb"], b["tactile"]).shape == (3, cfg.dim)
    with pytest.raises(RuntimeError, match="no magnitude head"):
        prior.magnitude_of(torch.zeros(3, cfg.dim), b["m_t"], b["d"])


def test_compiled_encoder_equals_eager_and_falls_back(tiny, tmp_path, monkeypatch):
    """``FrozenPrior.compile_encoder``: same z as eager; a compiler failure warns and encodes eagerly."""
    cfg = tiny("dexmani")
    torch.manual_seed(0)
    prior = load_frozen_prior(export_frozen(PriorModel(cfg).eval(), tmp_path / "p.pt"))
    b = synthetic_batch(cfg, 3)
    z = prior.encode(b["rgb"], b["tactile"])
    assert torch.allclose(prior.compile_encoder().encode(b["rgb"], b["tactile"]), z, atol=1e-5)
    assert not any(k.startswith("_compiled") for k in prior.state_dict())  # checkpoints stay the same

    def broken(module, **kw):
        def fail(*a, **k):
            raise RuntimeError("no compiler here")

        return fail

    monkeypatch.setattr(torch, "compile", broken)
    with pytest.warns(RuntimeWarning, match="no compiler here"):
        assert torch.equal(prior.compile_encoder().encode(b["rgb"], b["tactile"]), z)
    assert torch.equal(prior.encode(b["rgb"], b["tactile"]), z)  # eager from then on
    with pytest.raises(ValueError, match="rgb: expected"):
        prior.compile_encoder().encode(b["rgb"][:, :1], b["tactile"])


def test_cpu_chunks_give_the_whole_batch_z(tiny, tmp_path):
    """``FrozenPrior.cpu_chunk``: a CPU batch encoded in chunks (a last partial one too) gives the z of one
    pass, frames oldest first and in a ring (``time_index``)."""
    cfg = tiny("dexmani")
    torch.manual_seed(0)
    prior = load_frozen_prior(export_frozen(PriorModel(cfg).eval(), tmp_path / "p.pt"))
    b = synthetic_batch(cfg, 7)
    for ti in (None, torch.roll(torch.arange(cfg.history), 1)):
        prior.cpu_chunk = None
        z = prior.encode(b["rgb"], b["tactile"], time_index=ti)
        prior.cpu_chunk = 3
        zc = prior.encode(b["rgb"], b["tactile"], time_index=ti)
        assert zc.shape == z.shape and torch.allclose(zc, z, atol=1e-6)
