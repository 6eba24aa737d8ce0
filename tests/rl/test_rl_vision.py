"""RobotCamera: per-env RGB (3 envs, 32 px) on both backends and the supplement's visual randomisation."""

import pytest
import torch
import warp as wp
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


@pytest.mark.parametrize("backend", ["raycast", "sensor"])
def test_renders_the_hand_with_randomisation(env, backend):
    clean = RobotCamera(env, CameraConfig(randomize=False, backend=backend), image_size=32)
    img = clean.render().clone()  # render() returns the camera's own buffer
    assert img.shape == (env.num_envs, 3, 32, 32) and img.dtype == torch.uint8
    bg = torch.tensor(CameraConfig().background, dtype=torch.uint8).view(1, 3, 1, 1)
    hand = (img != bg).any(1)
    assert 0.02 < hand.float().mean() < 0.98, "the hand should fill part of the frame"
    assert torch.equal(img, clean.render())  # deterministic without randomisation
    torch.testing.assert_close(img[0].float(), img[1].float(), atol=1, rtol=0)  # same pose, same view

    dr = RobotCamera(env, CameraConfig(seed=1, backend=backend), image_size=32)
    a, b = dr.render().clone(), dr.render().clone()
    assert not torch.equal(a, b)  # per-frame brightness / contrast / noise
    assert (a.float() - b.float()).abs().mean() < 40  # ... of bounded size
    assert not torch.equal(dr.gain[0], dr.gain[1])  # per-env contrast draws
    eye0 = dr.eye_off.clone()
    assert eye0.abs().max() <= 0.04 and eye0.abs().max() > 0
    mask = torch.tensor([True, False, False])
    dr.reset(mask)  # only env 0 redraws its camera jitter and light
    assert not torch.equal(dr.eye_off[0], eye0[0]) and torch.equal(dr.eye_off[1:], eye0[1:])
    xf = dr.camera_transforms()
    assert xf.shape == (3, 7) and torch.allclose(xf[:, 3:].norm(dim=-1), torch.ones(3))


def test_raycast_backend_gives_sensor_camera_image(env):
    """The default backend (batched raycaster, fused shading) and SensorCamera + shading kernel: same frames,
    randomisation included (the per-frame draws are counter-based, the reset-time ones seeded)."""
    for cfg in (dict(randomize=False), dict(seed=5)):
        ray = RobotCamera(env, CameraConfig(backend="raycast", **cfg), image_size=32)
        ref = RobotCamera(env, CameraConfig(backend="sensor", **cfg), image_size=32)
        for _ in range(2):
            assert torch.equal(ray.render(), ref.render())


def test_camera_kernel_pose_equals_the_torch_pose(env):
    cam = RobotCamera(env, CameraConfig(seed=2), image_size=32)
    cam.render()
    ref = cam.camera_transforms()
    torch.testing.assert_close(cam.cam_xf[:, :3], ref[:, :3], atol=1e-6, rtol=0)
    assert ((cam.cam_xf[:, 3:] * ref[:, 3:]).sum(-1).abs() > 1 - 1e-6).all()  # same rotation (q or -q)


def test_captured_graph_replays_the_same_frames(env):
    """CameraConfig.graph: the first frame records the four launches, later frames replay them."""
    graph = RobotCamera(env, CameraConfig(seed=3), image_size=32)
    plain = RobotCamera(env, CameraConfig(seed=3, graph=False), image_size=32)
    frames = []
    for step in range(3):
        if step == 2:  # a reset between frames: buffers change in place, the graph reads them
            for cam in (graph, plain):
                cam.reset(torch.tensor([False, True, False]))
        a, b = graph.render().clone(), plain.render().clone()
        assert torch.equal(a, b)
        frames.append(a)
    assert graph._graph is not None and plain._graph is None
    assert not torch.equal(frames[0], frames[1])  # replays run: a new noise pattern each frame


def test_graph_follows_a_new_state_object(allegro_model):
    """The graph reads the poses of the state it was recorded with; another state object re-records it."""
    env = FakeRotationEnv(allegro_model)
    cam = RobotCamera(env, CameraConfig(randomize=False), image_size=32)
    first = cam.render().clone()
    moved = allegro_model.state()
    wp.copy(moved.body_q, env.state.body_q)
    roots = set(cam.root.tolist())
    fingers = [b for b in range(allegro_model.body_count) if b not in roots]
    wp.to_torch(moved.body_q)[fingers, 2] += 0.01  # the fingers 1 cm up, the wrist (and camera) stays
    env.state = moved
    fresh = RobotCamera(env, CameraConfig(randomize=False), image_size=32).render()
    again = cam.render()
    assert torch.equal(again, fresh) and not torch.equal(again, first)
    assert cam._graph_key == moved.body_q.ptr


def test_fused_shading_kernel_equals_the_torch_shading(env):
    """The Warp shading kernel (default) and the torch ops compute the same image from the same raytrace."""
    for backend in ("raycast", "sensor"):
        for cfg in (dict(randomize=False), dict(seed=3, noise=0.0)):
            fused = RobotCamera(env, CameraConfig(shading="warp", backend=backend, **cfg), image_size=32)
            plain = RobotCamera(env, CameraConfig(shading="torch", backend=backend, **cfg), image_size=32)
            a, b = fused.render(), plain.render()
            assert a.shape == b.shape and a.dtype == b.dtype == torch.uint8
            assert (a.int() - b.int()).abs().max() <= 1  # float rounding at .5 only
    noisy = RobotCamera(env, CameraConfig(seed=3, shading="torch"), image_size=32)
    a, b = noisy.render().clone(), noisy.render().clone()
    d = a.float() - b.float()
    assert not torch.equal(a, b) and d.abs().mean() < 40  # a new noise pattern every frame, bounded
    with pytest.raises(ValueError, match="CameraConfig.shading"):
        CameraConfig(shading="cuda")
    with pytest.raises(ValueError, match="CameraConfig.backend"):
        CameraConfig(backend="opengl")


@pytest.mark.parametrize("order", ["view", "tiled"])
def test_render_order_changes_only_the_thread_order(env, order):
    """Newton's raytrace traversal order is a speed setting: the same frames as the default order."""
    cfg = dict(randomize=False, backend="sensor")
    base = RobotCamera(env, CameraConfig(**cfg), image_size=32).render().clone()
    other = RobotCamera(env, CameraConfig(render_order=order, **cfg), image_size=32).render()
    assert torch.equal(base, other)
    with pytest.raises(ValueError, match="CameraConfig.render_order"):
        CameraConfig(render_order="random")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_cuda_graph_render_matches_sensor_camera():
    """CUDA: the captured raycast render gives SensorCamera's frames (up to pixels of tied shapes) and runs
    no synchronising torch op."""
    from types import SimpleNamespace

    import newton
    from dexmani_warp.tasks import task_cfg
    from dexmani_warp.tasks.unscrew_cap import UnscrewCapEnv

    cfg = task_cfg("cap", hand="leap", num_envs=4, device="cuda")
    scene = UnscrewCapEnv._build_scene(SimpleNamespace(cfg=cfg))  # the model only: no solver
    state = scene.model.state()
    newton.eval_fk(scene.model, scene.model.joint_q, scene.model.joint_qd, state)
    env = SimpleNamespace(model=scene.model, state=state, hand=scene.spec, num_envs=4, scene=scene)
    ray = RobotCamera(env, CameraConfig(seed=4), image_size=48)
    ref = RobotCamera(env, CameraConfig(seed=4, backend="sensor"), image_size=48)
    for step in range(3):
        if step == 2:
            torch.cuda.synchronize()
            torch.cuda.set_sync_debug_mode("error")
        try:
            a = ray.render()
        finally:
            torch.cuda.set_sync_debug_mode("default")
        b = ref.render()
        assert a.device.type == "cuda" and (a != b).any(1).float().mean() < 0.01
    assert ray._graph is not None
