"""RobotCamera: per-env RGB from SensorCamera (2-3 envs, 32 px) and the supplement's visual randomisation."""

import pytest
import torch
from rl_fake_env import FakeRotationEnv

from dexmani_warp.quat import quat_rotate as quat_apply
from dexmani_warp.rl.vision import CameraConfig, RobotCamera, look_at_quat, matrix_to_quat


@pytest.fixture(scope="module")
def env(allegro_model):
    return FakeRotationEnv(allegro_model)


def test_look_at_points_minus_z_at_the_target():
    eye = torch.tensor([[0.3, -0.2, 0.4], [0.0, 0.0, 1.0]])
    tgt = torch.tensor([[0.0, 0.1, 0.0], [0.0, 0.0, 0.0]])  # second: straight down (up-hint fallback)
    q = look_at_quat(eye, tgt)
    fwd = quat_apply(q, torch.tensor([0.0, 0.0, -1.0]).expand(2, 3))
    torch.testing.assert_close(fwd, (tgt - eye) / (tgt - eye).norm(dim=-1, keepdim=True))
    R = torch.linalg.matrix_exp(torch.tensor([[[0.0, -0.3, 0.2], [0.3, 0.0, -2.9], [-0.2, 2.9, 0.0]]]))
    v = torch.randn(1, 3)
    torch.testing.assert_close(
        quat_apply(matrix_to_quat(R), v), (R @ v[..., None])[..., 0], atol=1e-5, rtol=0
    )


def test_renders_the_hand_with_randomisation(env):
    clean = RobotCamera(env, CameraConfig(randomize=False), image_size=32)
    img = clean.render()
    assert img.shape == (env.num_envs, 3, 32, 32) and img.dtype == torch.uint8
    bg = torch.tensor(CameraConfig().background, dtype=torch.uint8).view(1, 3, 1, 1)
    hand = (img != bg).any(1)
    assert 0.02 < hand.float().mean() < 0.98, "the hand should fill part of the frame"
    assert torch.equal(img, clean.render())  # deterministic without randomisation
    torch.testing.assert_close(img[0].float(), img[1].float(), atol=1, rtol=0)  # same pose, same view

    dr = RobotCamera(env, CameraConfig(seed=1), image_size=32)
    a, b = dr.render(), dr.render()
    assert not torch.equal(a, b)  # per-frame brightness / contrast / noise
    assert (a.float() - b.float()).abs().mean() < 40  # ... of bounded size
    eye0 = dr.eye_off.clone()
    assert eye0.abs().max() <= 0.04 and eye0.abs().max() > 0
    mask = torch.tensor([True, False, False])
    dr.reset(mask)  # only env 0 redraws its camera jitter and light
    assert not torch.equal(dr.eye_off[0], eye0[0]) and torch.equal(dr.eye_off[1:], eye0[1:])
    xf = dr.camera_transforms()
    assert xf.shape == (3, 7) and torch.allclose(xf[:, 3:].norm(dim=-1), torch.ones(3))


def test_fused_shading_kernel_equals_the_torch_shading(env):
    """The Warp shading kernel (default) and the torch ops compute the same image from the same raytrace."""
    for cfg in (dict(randomize=False), dict(seed=3, noise=0.0)):
        fused = RobotCamera(env, CameraConfig(shading="warp", **cfg), image_size=32)
        plain = RobotCamera(env, CameraConfig(shading="torch", **cfg), image_size=32)
        a, b = fused.render(), plain.render()
        assert a.shape == b.shape and a.dtype == b.dtype == torch.uint8
        assert (a.int() - b.int()).abs().max() <= 1  # float rounding at .5 only
    noisy = RobotCamera(env, CameraConfig(seed=3), image_size=32)
    a, b = noisy.render(), noisy.render()
    d = a.float() - b.float()
    assert not torch.equal(a, b) and d.abs().mean() < 40  # a new noise pattern every frame, bounded
    with pytest.raises(ValueError, match="CameraConfig.shading"):
        CameraConfig(shading="cuda")


@pytest.mark.parametrize("order", ["view", "tiled"])
def test_render_order_changes_only_the_thread_order(env, order):
    """Newton's raytrace traversal order is a speed setting: the same frames as the default order."""
    base = RobotCamera(env, CameraConfig(randomize=False), image_size=32).render()
    other = RobotCamera(env, CameraConfig(randomize=False, render_order=order), image_size=32).render()
    assert torch.equal(base, other)
    with pytest.raises(ValueError, match="CameraConfig.render_order"):
        CameraConfig(render_order="random")
