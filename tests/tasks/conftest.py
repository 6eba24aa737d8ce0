"""Shared fixtures of the task-environment tests: one cached env per (task, hand) (CPU, N = 2)."""

import pytest
import torch
import warp as wp

torch.set_num_threads(1)
wp.config.quiet = True

_CACHE: dict = {}


def get_env(task: str, hand: str = "leap", **kw):
    """A cached ``make_env(task, hand, 2, "cpu", **kw)`` (building costs seconds on CPU)."""
    from dexmani_warp.tasks import make_env

    key = (task, hand, repr(sorted(kw.items())))
    if key not in _CACHE:
        _CACHE[key] = make_env(task, hand, 2, "cpu", **kw)
    return _CACHE[key]


@pytest.fixture
def env_factory():
    return get_env
