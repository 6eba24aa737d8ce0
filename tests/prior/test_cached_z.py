"""prior/cached_z.py: the heads trained over a fixed encoder (train/pretrain.py --encoder-from)."""

import pytest
import torch

from dexmani_warp.prior.cached_z import CachedZWindows, load_encoder
from dexmani_warp.prior.frozen import file_sha256, load_frozen_prior
from dexmani_warp.prior.model import PriorModel
from dexmani_warp.prior.synthetic import SyntheticWindows
from dexmani_warp.prior.trainer import RunSettings, Trainer


@pytest.fixture(scope="module")
def source(tiny, tmp_path_factory):
    """A frozen prior to take the encoder from (one epoch of a tiny model)."""
    cfg = tiny("dexmani", epochs=1)
    out = tmp_path_factory.mktemp("src")
    Trainer(cfg, SyntheticWindows(cfg, 64), None, RunSettings(out, progress=False)).fit()
    return cfg, out / "frozen.pt"


def test_heads_train_over_the_fixed_encoder_and_the_export_keeps_it(source, tmp_path):
    cfg, src = source
    train, val = SyntheticWindows(cfg, 96, seed=2), SyntheticWindows(cfg, 32, seed=3)
    run = RunSettings(tmp_path / "heads", progress=False, encoder_from=src)
    t = Trainer(cfg.replace(epochs=2, seed=1), train, val, run)
    assert isinstance(t.train_data, CachedZWindows) and t.train_data.data["z"].shape == (96, cfg.dim)
    assert "rgb" not in t.train_data.data
    heads0 = {k: v.clone() for k, v in t.model.energy_head.state_dict().items()}
    assert t.fit() == "done"
    frozen = torch.load(src, weights_only=True)["state_dict"]
    out = load_frozen_prior(tmp_path / "heads" / "frozen.pt", expect_variant="dexmani")
    for k, v in out.state_dict().items():
        if k.startswith("encoder."):
            assert torch.equal(v, frozen[k]), k  # the encoder is the source's, bit for bit
    assert any(not torch.equal(v, heads0[k]) for k, v in t.model.energy_head.state_dict().items())
    meta = torch.load(tmp_path / "heads" / "frozen.pt", weights_only=True)["meta"]
    assert meta["encoder_source"]["sha256"] == file_sha256(src)
    assert 0.0 <= t.metrics["rank_acc"] <= 1.0
    # z cached once equals the encoder's z of the same windows
    batch = next(val.batches(8, shuffle=False))
    cached = CachedZWindows(val, t.model.encode, 8, "cpu", progress=False)
    assert torch.allclose(
        cached.gather(torch.arange(8))["z"], t.model.encode(batch["rgb"], batch["tactile"].float())
    )
    # a resume must name the same encoder (or none at all, if it never had one)
    with pytest.raises(ValueError, match="resume it with --encoder-from"):
        Trainer(cfg.replace(epochs=3, seed=1), train, val, RunSettings(tmp_path / "heads", resume=True))


def test_a_batch_with_z_trains_no_encoder_weight(source):
    cfg, src = source
    model = PriorModel(cfg)
    load_encoder(model, src)
    batch = next(SyntheticWindows(cfg, 16).batches(16, shuffle=False))
    batch["z"] = model.encode(batch.pop("rgb"), batch.pop("tactile").float())
    loss, terms = model.losses(batch)
    loss.backward()
    assert "rec_image" not in terms and "energy" in terms
    assert all(p.grad is None for p in model.encoder.parameters())
    assert any(p.grad is not None for p in model.energy_head.parameters())


def test_an_encoder_of_another_shape_is_refused_by_field(source, tiny, tmp_path):
    _, src = source
    with pytest.raises(ValueError, match="dim=32, this config 16"):
        load_encoder(PriorModel(tiny("dexmani", dim=16)), src)
    with pytest.raises(FileNotFoundError, match="no such frozen prior"):
        load_encoder(PriorModel(tiny("dexmani")), tmp_path / "none.pt")
