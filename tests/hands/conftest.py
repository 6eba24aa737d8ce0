"""Fixtures of the hand tests (helpers live in hand_helpers.py, a unique module name)."""

import pathlib

import pytest
import torch
import warp as wp
from hand_helpers import SHARED_HANDS

torch.set_num_threads(1)
wp.config.quiet = True


@pytest.fixture
def vendor_dir() -> pathlib.Path:
    """The vendor hand folder ``<repo>/../shared/assets/hands``; skips the test when it is absent."""
    if not SHARED_HANDS.is_dir():
        pytest.skip(f"{SHARED_HANDS} not present")
    return SHARED_HANDS
