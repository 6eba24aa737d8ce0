import pytest

from dexmani_warp.prior.config import PriorConfig, make_config


def test_paper_preset_matches_supplement():
    c = make_config("paper", "dexmani")
    assert (c.image_size, c.patch, c.dim, c.decoder_dim, c.history) == (224, 16, 384, 192, 8)
    assert c.num_patches == 196
    assert (c.epochs, c.batch_size, c.lr, c.tau, c.num_negatives) == (400, 1024, 1.5e-4, 0.1, 8)
    assert (c.mask_image, c.mask_tactile) == (0.75, 0.5)
    assert (c.weights.image, c.weights.tactile, c.weights.energy, c.weights.magnitude) == (1, 10, 0.1, 0.1)


@pytest.mark.parametrize(
    "variant, pred, direction, magnitude, energy, dd",
    [
        ("vt", 0, 0, 0, 0, 6),
        ("vtm", 1.0, 0.2, 0.1, 0.0, 6),
        ("vta", 1.0, 0.2, 0.1, 0.0, 20),
        ("dexmani", 1.0, 0.0, 0.1, 0.1, 6),
        ("vta-e", 1.0, 0.0, 0.1, 0.1, 20),
    ],
)
def test_variant_weights(variant, pred, direction, magnitude, energy, dd):
    c = make_config("default", variant)
    w = c.weights
    assert (w.pred, w.direction, w.magnitude, w.energy) == (pred, direction, magnitude, energy)
    assert c.descriptor_dim == dd
    assert c.has_energy == (energy > 0)


def test_default_preset_is_rl_sized():
    c = make_config("default")
    assert c.image_size == 64 and c.num_tokens == 8 * (16 + 5)


def test_roundtrip_and_errors():
    c = make_config("default", "vta-e", epochs=3)
    assert PriorConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="variant"):
        make_config("default", "nope")
    with pytest.raises(ValueError, match="image_size"):
        make_config("default", image_size=60)
    with pytest.raises(ValueError, match="unknown field"):
        PriorConfig.from_dict({"bogus": 1})
    with pytest.raises(ValueError, match="preset"):
        make_config("huge")
