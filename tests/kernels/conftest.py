"""Shared fixtures of the kernel tests: the float64 reference module and a seeded generator."""

import importlib.util
import pathlib

import numpy as np
import pytest
import torch

torch.set_num_threads(1)

_spec = importlib.util.spec_from_file_location(
    "dexmani_kernels_reference", pathlib.Path(__file__).with_name("reference.py")
)
_reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_reference)


@pytest.fixture(scope="session")
def ref():
    """The float64 numpy reference (tests/kernels/reference.py)."""
    return _reference


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
