"""Shared fixtures of the human-data tests: tiny synthetic recordings generated once per session."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dexmani_warp.human.synth import SynthConfig, generate_dataset

torch.set_num_threads(1)

#: small but complete: 2 recordings x ~200 frames, 16 px RGB (the renderer runs on the Warp CPU device)
TINY = SynthConfig(
    recordings=2, seed=3, frames_min=180, frames_max=220, image_size=16, objects=("cap_r30", "box_42x32")
)


@pytest.fixture(scope="session")
def tiny_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("human")
    generate_dataset(TINY, root, workers=1, progress=False)
    return root


@pytest.fixture
def rng():
    return np.random.default_rng(7)
