"""BatchedRaycaster (kernels/raycast.py, dexmani_warp/raycast.py): the same G-buffer as Newton's SensorCamera.

Every hand on every task (2 worlds, 40 px): world 0 looks from the robot camera's default wrist-frame pose,
world 1 from above the object (the table plane in view). Shape masks (IoU >= 0.99 per shape), normals, depth
and albedo are compared; pixels where two shapes are hit at the same distance (coincident faces of touching
colliders, within 10 um) may go to either shape.
"""

from types import SimpleNamespace

import newton
import numpy as np
import pytest
import torch
import warp as wp
from dexmani_warp.tasks import SimCfg, task_cfg, task_names

from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.interop import init_warp
from dexmani_warp.raycast import BatchedRaycaster, box_half_extents
from dexmani_warp.rl.candidate_kinematics import find_body_per_world
from dexmani_warp.rl.vision import CameraConfig, look_at_quat

HANDS = tuple(BUILTIN)
S = 40
TIE = 1e-5  # m: two shapes hit at the same distance


def _scene(task: str, hand: str, sim: SimCfg | None = None, device: str = "cpu"):
    """The task's Newton model (2 worlds, no solver) and its state at the initial joint positions."""
    from dexmani_warp.registry import load, task_spec

    init_warp()
    cls = load(task_spec(task).env)
    cfg = task_cfg(task, hand=hand, num_envs=2, device=device, **({"sim": sim} if sim else {}))
    scene = cls._build_scene(SimpleNamespace(cfg=cfg))  # the scene builder needs only the config
    model = scene.model
    state = model.state()
    newton.eval_fk(model, model.joint_q, model.joint_qd, state)
    return scene, model, state


def _cameras(scene, model, state) -> wp.array:
    """World 0: CameraConfig's wrist-frame view; world 1: 40 cm above the object, looking down at it."""
    c = CameraConfig()
    root = torch.as_tensor(find_body_per_world(model, scene.spec.root_body), dtype=torch.long)
    bq = wp.to_torch(state.body_q)
    r2w = wp.transform(
        wp.vec3(*scene.spec.root_to_wrist[:3]), wp.normalize(wp.quat(*scene.spec.root_to_wrist[3:]))
    )
    eye, look = [], []
    for w in range(2):
        body = wp.transform(wp.vec3(*bq[root[w], :3].tolist()), wp.quat(*bq[root[w], 3:].tolist()))
        wrist = wp.transform_multiply(body, r2w)
        obj = np.asarray(bq[int(scene.object_body[w]), :3].tolist())
        if w == 0:
            eye.append(np.array(wp.transform_point(wrist, wp.vec3(*c.eye))))
            look.append(np.array(wp.transform_point(wrist, wp.vec3(*c.look_at))))
        else:
            eye.append(obj + np.array([0.12, -0.18, 0.40]))
            look.append(obj)
    eye, look = (
        torch.tensor(np.array(eye), dtype=torch.float32),
        torch.tensor(np.array(look), dtype=torch.float32),
    )
    xf = torch.cat([eye, look_at_quat(eye, look)], -1).contiguous()
    return wp.array(xf.numpy(), dtype=wp.transformf, device=model.device)


def _sensor_gbuffer(model, state, cams, rays) -> dict:
    from newton.sensors import SensorCamera

    model.bvh_refit_shapes(state)
    cam = SensorCamera(model)
    out = {
        k: getattr(cam, f"allocate_image_{k}")(2, S, S) for k in ("shape_index", "normal", "depth", "albedo")
    }
    cam.update(
        state, cams, rays, world_indices=wp.array([0, 1], dtype=wp.int32, device=model.device),
        **{f"{k}_image": v for k, v in out.items()},
    )  # fmt: skip
    return {
        "shape": out["shape_index"].numpy().view(np.int32),
        **{k: out[k].numpy() for k in ("normal", "depth", "albedo")},
    }


def _raycast_gbuffer(model, state, cams, rays, **kw) -> tuple[dict, BatchedRaycaster]:
    rc = BatchedRaycaster(model, **kw)
    dev = model.device
    out = {
        "shape": wp.zeros((2, S, S), dtype=wp.int32, device=dev),
        "normal": wp.zeros((2, S, S), dtype=wp.vec3f, device=dev),
        "depth": wp.zeros((2, S, S), dtype=wp.float32, device=dev),
        "albedo": wp.zeros((2, S, S), dtype=wp.uint32, device=dev),
    }
    rc.update(state)
    rc.trace(cams, rays, out["shape"], out["normal"], out["depth"], out["albedo"])
    return {k: v.numpy() for k, v in out.items()}, rc


def _assert_same_image(ref: dict, got: dict, label: str) -> None:
    a, b = ref["shape"], got["shape"]
    hits = a >= 0
    assert hits.mean() > 0.05, f"{label}: the view should show the scene"
    tie = (a != b) & hits & (b >= 0) & (np.abs(ref["depth"] - got["depth"]) < TIE)
    assert tie.sum() <= 0.01 * hits.sum(), f"{label}: {tie.sum()} tied pixels of {hits.sum()}"
    for s in np.unique(np.concatenate([a[a >= 0], b[b >= 0]])):
        A, B = (a == s) & ~tie, (b == s) & ~tie
        union = (A | B).sum()
        if union:
            iou = (A & B).sum() / union
            assert iou >= 0.99, (
                f"{label}: shape {s} IoU {iou:.3f} ({A.sum()} px SensorCamera, {B.sum()} here)"
            )
    same = (a == b) & hits
    np.testing.assert_allclose(got["normal"][same], ref["normal"][same], atol=1e-4, err_msg=label)
    np.testing.assert_allclose(got["depth"][same], ref["depth"][same], atol=1e-5, err_msg=label)
    assert np.array_equal(got["albedo"][same], ref["albedo"][same]), f"{label}: albedo differs"


@pytest.mark.parametrize("hand", HANDS)
@pytest.mark.parametrize("task", task_names())
def test_same_image_as_sensor_camera(task, hand):
    scene, model, state = _scene(task, hand)
    cams = _cameras(scene, model, state)
    rays = newton.sensors.SensorCamera.compute_camera_rays_pinhole(S, S, camera_fov=1.0, device="cpu")
    ref = _sensor_gbuffer(model, state, cams, rays)
    got, rc = _raycast_gbuffer(model, state, cams, rays)
    _assert_same_image(ref, got, f"{task}/{hand}")
    ground = [s for s in range(model.shape_count) if model.shape_type.numpy()[s] == newton.GeoType.PLANE]
    assert np.isin(got["shape"][1], ground).any(), "the view from above shows the table"
    if hand == "leap":  # SimCfg.box_hulls: the hand's boxes are 8-vertex hulls, traced as boxes
        assert rc.box_hulls > 0


@pytest.mark.parametrize(
    "label,sim,kw",
    [
        ("hulls as meshes", None, {"boxes_from_hulls": False}),
        ("box primitives, capsule hulls", SimCfg(box_hulls=False, lean_colliders=True), {}),
    ],
)
def test_other_collider_forms_give_the_same_image(label, sim, kw):
    """The mesh BVH path for box hulls; BOX primitives and 74-vertex capsule hulls (SimCfg options)."""
    scene, model, state = _scene("cap", "leap", sim)
    kinds = set(model.shape_type.numpy().tolist())
    cams = _cameras(scene, model, state)
    rays = newton.sensors.SensorCamera.compute_camera_rays_pinhole(S, S, camera_fov=1.0, device="cpu")
    got, rc = _raycast_gbuffer(model, state, cams, rays, **kw)
    _assert_same_image(_sensor_gbuffer(model, state, cams, rays), got, label)
    assert rc.box_hulls == 0
    if sim is not None:
        assert newton.GeoType.BOX in kinds and newton.GeoType.CAPSULE not in set(rc.entry_kind.tolist())


def test_poses_follow_the_state():
    """update() reads body_q: moving the bodies moves the image, as in SensorCamera."""
    scene, model, state = _scene("rotate", "xhand")
    cams = _cameras(scene, model, state)
    rays = newton.sensors.SensorCamera.compute_camera_rays_pinhole(S, S, camera_fov=1.0, device="cpu")
    before, _ = _raycast_gbuffer(model, state, cams, rays)
    bq = wp.to_torch(state.body_q)
    bq[:, 0] += 0.02  # every body 2 cm along +x
    after, _ = _raycast_gbuffer(model, state, cams, rays)
    assert (before["shape"] != after["shape"]).mean() > 0.01
    _assert_same_image(_sensor_gbuffer(model, state, cams, rays), after, "moved")


def test_box_half_extents_detects_only_centred_boxes():
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-2, 2) for z in (-3, 3)], np.float32) * 0.01
    np.testing.assert_allclose(box_half_extents(corners), [0.01, 0.02, 0.03])
    assert box_half_extents(corners + 0.001) is None  # off-centre
    assert box_half_extents(corners[:7]) is None
    skew = corners.copy()
    skew[0, 0] *= 0.5
    assert box_half_extents(skew) is None


def test_unsupported_geometry_is_a_clear_error():
    b = newton.ModelBuilder()
    b.add_particle((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 1.0)
    model = b.finalize(device="cpu")
    with pytest.raises(ValueError, match="particles; use CameraConfig\\(backend='sensor'\\)"):
        BatchedRaycaster(model)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
@pytest.mark.parametrize("task,hand", [("cap", "leap"), ("faucet", "shadow")])
def test_cuda_same_image_as_sensor_camera(task, hand):
    scene, model, state = _scene(task, hand, device="cuda")
    cams = _cameras(scene, model, state)
    rays = newton.sensors.SensorCamera.compute_camera_rays_pinhole(S, S, camera_fov=1.0, device=model.device)
    got, _ = _raycast_gbuffer(model, state, cams, rays)
    _assert_same_image(_sensor_gbuffer(model, state, cams, rays), got, f"cuda {task}/{hand}")
