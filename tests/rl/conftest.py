"""Shared fixtures for the RL tests: one thread, small Newton models built once per session."""

import pytest
import torch
from rl_assets import require_allegro

torch.set_num_threads(1)


@pytest.fixture(scope="session")
def allegro_model():
    """Allegro (16 DOF, fixed base), 3 worlds on the Warp CPU device; skips where ../shared is absent."""
    urdf = require_allegro()
    import newton
    import warp as wp

    wp.config.quiet = True
    env = newton.ModelBuilder()
    env.add_urdf(
        urdf,
        xform=wp.transform((0.0, 0.0, 0.3), wp.quat_from_axis_angle(wp.vec3(0.0, 1.0, 0.0), 0.7)),
        floating=False,
        enable_self_collisions=False,
    )
    b = newton.ModelBuilder()
    b.replicate(env, 3)
    return b.finalize(device="cpu")
