"""Shared tiny configs for the prior tests (CPU, seconds)."""

import pytest
import torch

from dexmani_warp.prior.config import make_config

torch.set_num_threads(1)

TINY = dict(
    image_size=16,
    patch=8,
    history=2,
    dim=32,
    heads=2,
    depth=1,
    decoder_dim=16,
    decoder_heads=2,
    decoder_depth=1,
    context_hidden=32,
    energy_hidden=32,
    batch_size=32,
    epochs=2,
    warmup_epochs=0.5,
)


def tiny_config(variant="dexmani", **over):
    return make_config("default", variant, **{**TINY, **over})


@pytest.fixture(scope="session")
def tiny():
    return tiny_config
