"""Per-env robot RGB with the supplement's visual domain randomisation.

One camera per env, placed in the hand's *wrist frame* (default: beside and above the palm, looking at the
grasp region, as in the paper's setup), so it follows whatever pose the task gives the hand. The default
backend (``CameraConfig.backend="raycast"``, ``dexmani_warp.raycast``) traces every world's rays against that
world's own shapes in one launch, reading the poses straight from the Newton state, and shades in the same
kernel; ``backend="sensor"`` renders with Newton's ``SensorCamera`` (albedo, normals and shape ids for all
envs) and shades in a second kernel. Per frame the raycast path is four launches (poses, camera + frame
randomisation, trace + shade, frame counter) that allocate nothing and never wait on the host: from the
second frame on they replay as one captured graph (CUDA graph on GPU). Both backends give the same image
(tests/kernels/test_raycast.py); ``CameraConfig(shading="torch")`` runs the shading maths as torch ops.

| randomisation (supplement table) | when | here |
|---|---|---|
| object colour | reset | object pixels take a per-env U[0,1]^3 colour |
| light direction | reset | per-env unit direction (upper hemisphere of the camera), Lambert + ambient |
| camera eye / look-at | reset | + U[-4 cm, 4 cm]^3 each |
| brightness / contrast / pixel noise | every frame | + U[-20,20]; contrast c ~ U[-8,8] with the standard
  factor 259(c+255)/(255(259-c)) about 128; + U[-5,5] per pixel |

Reset-time draws come from the camera's torch generator and are written in place into buffers the kernels
read; the per-frame draws are counter-based Warp random numbers of (seed, frame, env / pixel), the frame
counter living on the device.
"""

from __future__ import annotations

import contextlib
import warnings
from dataclasses import dataclass

import numpy as np
import torch
import warp as wp

from dexmani_warp.interop import init_warp, warp_stream
from dexmani_warp.kernels.raycast import NO_HIT, RaycastScene, camera_ray, closest_hit
from dexmani_warp.quat import quat_mul, quat_rotate

BACKENDS = ("raycast", "sensor")


@dataclass
class CameraConfig:
    # the side view of the palm and the object that the human recordings' camera 0 has
    # (human.render.camera_pose), so the frozen encoder sees the robot as it saw the demonstrations; wrist +z
    # points from the palm to the object
    eye: tuple[float, float, float] = (0.06, -0.21, 0.10)  # m, wrist frame
    look_at: tuple[float, float, float] = (0.07, 0.0, 0.05)  # m, wrist frame (grasp region)
    fov: float = 1.0  # rad, vertical field of view
    ambient: float = 0.35  # ambient share of the shading
    background: tuple[int, int, int] = (90, 90, 90)  # RGB of rays that hit nothing
    randomize: bool = True
    eye_jitter: float = 0.04  # m, U[-x, x] per axis at reset
    look_jitter: float = 0.04  # m
    brightness: float = 20.0  # pixel units, U[-x, x] per frame
    contrast: float = 8.0  # U[-x, x] per frame
    noise: float = 5.0  # pixel units, U[-x, x] per pixel per frame
    object_labels: tuple[str, ...] = ("cap", "object", "faucet", "handle", "bottle")  # shape/body label keys
    seed: int = 0
    shading: str = "warp"  # "warp": fused Warp kernel | "torch": the same maths as torch ops (a reference)
    # "raycast": the batched raycaster (one launch over (world, pixel) against each world's own ~20-60 shapes,
    # shading fused): the default, since Newton's SensorCamera walks one BVH over every world's shapes and
    # spent 35 ms per control step at 8192 envs on an H100 | "sensor": SensorCamera, kept as the reference
    # the raycaster's image test compares against and for scenes it does not trace (particles, deformables,
    # Gaussians, height fields, textures)
    backend: str = "raycast"
    # backend "sensor" only: Newton's raytrace thread order (same image): "pixel" = one pixel of every world,
    # then the next (Newton's default) | "view" = all pixels of one world, then the next | "tiled" = 16 x 8
    # pixel tiles of a world
    render_order: str = "pixel"
    # backend "raycast" with shading "warp": record the render as one graph on the first frame and replay it
    # (CUDA graph on GPU: one launch instead of four); off, or if the capture fails (with a warning): launch
    graph: bool = True

    def __post_init__(self) -> None:
        if self.shading not in ("warp", "torch"):
            raise ValueError(f"CameraConfig.shading: expected 'warp' or 'torch', got {self.shading!r}")
        if self.backend not in BACKENDS:
            raise ValueError(
                f"CameraConfig.backend: expected one of {', '.join(BACKENDS)}, got {self.backend!r}"
            )
        if self.render_order not in RENDER_ORDERS:
            raise ValueError(
                f"CameraConfig.render_order: expected one of {', '.join(RENDER_ORDERS)}, "
                f"got {self.render_order!r}"
            )


# CameraConfig.render_order -> SensorCamera.RenderOrder member
RENDER_ORDERS = {"pixel": "PIXEL_PRIORITY", "view": "VIEW_PRIORITY", "tiled": "TILED"}


@wp.func
def _uniform(rng: wp.uint32) -> float:
    return 2.0 * wp.randf(rng) - 1.0


@wp.kernel
def camera_kernel(
    body_q: wp.array(dtype=wp.transformf),  # [bodies] Newton state
    root: wp.array(dtype=wp.int32),  # [N] hand root body of each world
    root_to_wrist: wp.transformf,
    eye0: wp.vec3f,  # m, wrist frame
    look0: wp.vec3f,
    eye_off: wp.array(dtype=wp.vec3f),  # [N] m, reset-time jitter
    look_off: wp.array(dtype=wp.vec3f),  # [N]
    frame: wp.array(dtype=wp.int32),  # [1] frame counter
    seed: int,
    randomize: int,
    brightness: float,
    contrast: float,
    cameras: wp.array(dtype=wp.transformf),  # [N] out: camera pose (looks along -Z, +Y up)
    gain: wp.array(dtype=wp.float32),  # [N] out: this frame's contrast factor
    offset: wp.array(dtype=wp.float32),  # [N] out: 128 (1 - gain) + brightness
):
    """Per env: the camera pose from the wrist pose (look-at with world +Z as up hint, as ``look_at_quat``)
    and this frame's contrast / brightness draw."""
    n = wp.tid()
    wrist = wp.transform_multiply(body_q[root[n]], root_to_wrist)
    eye = wp.transform_point(wrist, eye0 + eye_off[n])
    look = wp.transform_point(wrist, look0 + look_off[n])
    f = look - eye
    f = f / wp.max(wp.length(f), 1.0e-9)
    up = wp.vec3f(0.0, 0.0, 1.0)
    if wp.abs(f[2]) > 0.99:
        up = wp.vec3f(1.0, 0.0, 0.0)
    r = wp.normalize(wp.cross(f, up))
    u = wp.cross(r, f)
    rot = wp.mat33f(r[0], u[0], -f[0], r[1], u[1], -f[1], r[2], u[2], -f[2])  # columns r, u, -f
    cameras[n] = wp.transformf(eye, wp.normalize(wp.quat_from_matrix(rot)))
    g = wp.float32(1.0)
    o = wp.float32(0.0)
    if randomize != 0:
        rng = wp.rand_init(wp.int32(wp.rand_init(seed, frame[0])), n)
        c = contrast * _uniform(rng)
        g = 259.0 * (c + 255.0) / (255.0 * (259.0 - c))
        o = 128.0 * (1.0 - g) + brightness * _uniform(rng)
    gain[n] = g
    offset[n] = o


@wp.kernel
def advance_frame_kernel(frame: wp.array(dtype=wp.int32)):
    frame[0] = frame[0] + 1


@wp.func
def shade_pixel(
    sid: int,
    albedo: wp.uint32,
    normal: wp.vec3f,
    is_object: wp.array(dtype=wp.int32),
    obj_color: wp.vec3f,
    light: wp.vec3f,
    gain: float,
    offset: float,
    background: wp.vec3f,
    ambient: float,
    noise: float,
    rng: wp.uint32,
) -> wp.vec3f:
    """RGB 0..255 of one pixel: object colour or albedo, Lambert + ambient, contrast / brightness / noise,
    rounded and clamped."""
    hit = sid >= 0 and sid < is_object.shape[0]
    shade = ambient + (1.0 - ambient) * wp.abs(wp.dot(normal, light))
    obj = False
    if hit:
        obj = is_object[sid] != 0
    out = wp.vec3f(0.0)
    for c in range(3):
        v = background[c]
        if hit:
            if obj:
                v = 255.0 * obj_color[c] * shade
            else:
                v = float((albedo >> wp.uint32(8 * c)) & wp.uint32(255)) * shade
        v = gain * v + offset + noise * _uniform(rng)
        out[c] = wp.clamp(wp.round(v), 0.0, 255.0)
    return out


@wp.kernel
def shade_kernel(
    albedo: wp.array3d(dtype=wp.uint32),  # [N,S,S] packed RGBA (R in the low byte)
    normal: wp.array3d(dtype=wp.vec3f),  # [N,S,S] world normals
    shape_id: wp.array3d(dtype=wp.int32),  # [N,S,S] hit shape, < 0 or >= num_shapes: no hit
    is_object: wp.array(dtype=wp.int32),  # [num_shapes] 1 = manipulated object
    obj_color: wp.array(dtype=wp.vec3f),  # [N] in [0,1]
    light: wp.array(dtype=wp.vec3f),  # [N] unit direction
    gain: wp.array(dtype=wp.float32),  # [N] contrast factor
    offset: wp.array(dtype=wp.float32),  # [N] 128 (1 - gain) + brightness
    frame: wp.array(dtype=wp.int32),  # [1] frame counter (noise pattern)
    background: wp.vec3f,
    ambient: float,
    noise: float,  # U[-noise, noise] per pixel and channel
    seed: int,
    out: wp.array4d(dtype=wp.uint8),  # [N,3,S,S]
):
    """One thread per pixel of a G-buffer (``SensorCamera`` or ``BatchedRaycaster.trace``) -> RGB."""
    n, y, x = wp.tid()
    rng = wp.rand_init(wp.int32(wp.rand_init(seed, frame[0])), (n * out.shape[2] + y) * out.shape[3] + x)
    rgb = shade_pixel(
        shape_id[n, y, x], albedo[n, y, x], normal[n, y, x], is_object, obj_color[n], light[n], gain[n],
        offset[n], background, ambient, noise, rng,
    )  # fmt: skip
    for c in range(3):
        out[n, c, y, x] = wp.uint8(rgb[c])


@wp.kernel
def raycast_shade_kernel(
    scene: RaycastScene,
    rays: wp.array4d(dtype=wp.vec3f),  # [S,S,1,2] camera-space rays
    cameras: wp.array(dtype=wp.transformf),  # [N]
    shape_albedo: wp.array(dtype=wp.uint32),  # [num_shapes] packed RGBA
    is_object: wp.array(dtype=wp.int32),
    obj_color: wp.array(dtype=wp.vec3f),
    light: wp.array(dtype=wp.vec3f),
    gain: wp.array(dtype=wp.float32),
    offset: wp.array(dtype=wp.float32),
    frame: wp.array(dtype=wp.int32),
    background: wp.vec3f,
    ambient: float,
    noise: float,
    seed: int,
    out: wp.array4d(dtype=wp.uint8),  # [N,3,S,S]
):
    """One thread per (world, pixel): closest hit (kernels/raycast.py) and shading, no G-buffer in memory."""
    n, y, x = wp.tid()
    origin, direction = camera_ray(cameras[n], rays, y, x)
    t, nrm, sid = closest_hit(scene, n, origin, direction)
    albedo = wp.uint32(0)
    if sid != NO_HIT:
        albedo = shape_albedo[sid]
    rng = wp.rand_init(wp.int32(wp.rand_init(seed, frame[0])), (n * out.shape[2] + y) * out.shape[3] + x)
    rgb = shade_pixel(
        sid, albedo, nrm, is_object, obj_color[n], light[n], gain[n], offset[n], background, ambient, noise,
        rng,
    )  # fmt: skip
    for c in range(3):
        out[n, c, y, x] = wp.uint8(rgb[c])


def matrix_to_quat(R: torch.Tensor) -> torch.Tensor:
    """Rotation matrices [...,3,3] -> xyzw quaternions (Shepperd's method, branch-free via torch.where)."""
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    cands = torch.stack(
        [
            torch.stack(
                [
                    R[..., 2, 1] - R[..., 1, 2],
                    R[..., 0, 2] - R[..., 2, 0],
                    R[..., 1, 0] - R[..., 0, 1],
                    1 + m00 + m11 + m22,
                ],
                -1,
            ),
            torch.stack(
                [
                    1 + m00 - m11 - m22,
                    R[..., 0, 1] + R[..., 1, 0],
                    R[..., 0, 2] + R[..., 2, 0],
                    R[..., 2, 1] - R[..., 1, 2],
                ],
                -1,
            ),
            torch.stack(
                [
                    R[..., 0, 1] + R[..., 1, 0],
                    1 - m00 + m11 - m22,
                    R[..., 1, 2] + R[..., 2, 1],
                    R[..., 0, 2] - R[..., 2, 0],
                ],
                -1,
            ),
            torch.stack(
                [
                    R[..., 0, 2] + R[..., 2, 0],
                    R[..., 1, 2] + R[..., 2, 1],
                    1 - m00 - m11 + m22,
                    R[..., 1, 0] - R[..., 0, 1],
                ],
                -1,
            ),
        ],
        -2,
    )
    best = torch.stack([m00 + m11 + m22, m00, m11, m22], -1).argmax(-1)
    q = cands.gather(-2, best[..., None, None].expand(*best.shape, 1, 4))[..., 0, :]
    return q / q.norm(dim=-1, keepdim=True)


def look_at_quat(eye: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Camera orientation (looks along local -Z, +Y up, world +Z as up hint) for eye/target [N,3]."""
    f = target - eye
    f = f / f.norm(dim=-1, keepdim=True).clamp_min(1e-9)
    up, alt = (
        torch.zeros_like(f),
        torch.zeros_like(f),
    )  # device-side constants: no host->device copy per frame
    up[..., 2], alt[..., 0] = 1.0, 1.0
    up = torch.where((f * up).sum(-1, keepdim=True).abs() > 0.99, alt, up)
    r = torch.cross(f, up, dim=-1)
    r = r / r.norm(dim=-1, keepdim=True)
    u = torch.cross(r, f, dim=-1)
    return matrix_to_quat(torch.stack([r, u, -f], -1))  # columns: camera x, y, z in world


class RobotCamera:
    """``render() -> [N,3,S,S] uint8`` for all envs; ``reset(mask [N] bool)`` redraws the reset-time DR.

    ``render`` returns the camera's own image buffer (what a captured graph writes): it holds this frame
    until the next ``render``; clone it to keep it.

    Args:
        env: task env with ``model``, ``state`` (current Newton state), ``hand`` (HandSpec); a world per env.
        cfg: CameraConfig.
        image_size: S (the prior's ``config.image_size``).
    """

    def __init__(self, env, cfg: CameraConfig, image_size: int):
        init_warp()
        from newton.sensors import SensorCamera

        from .candidate_kinematics import find_body_per_world

        self.env, self.cfg, self.S = env, cfg, int(image_size)
        model = env.model
        n, S = env.num_envs, self.S
        self.num_envs = n
        if int(model.world_count) != n:
            raise ValueError(f"RobotCamera: model has {model.world_count} worlds but env has {n} envs")
        self.device = torch.device(wp.device_to_torch(model.device))
        self.wp_device = model.device
        root = np.asarray(find_body_per_world(model, env.hand.root_body), dtype=np.int32)
        self.root = torch.tensor(root, dtype=torch.long, device=self.device)
        self._root_wp = wp.array(root, dtype=wp.int32, device=model.device)
        r2w = torch.tensor(env.hand.root_to_wrist, dtype=torch.float32, device=self.device)
        self.r2w_p, self.r2w_q = r2w[:3], r2w[3:] / r2w[3:].norm()
        q = np.asarray(env.hand.root_to_wrist[3:], dtype=np.float64)
        self._r2w = wp.transformf(wp.vec3f(*env.hand.root_to_wrist[:3]), wp.quatf(*(q / np.linalg.norm(q))))
        self.rays = SensorCamera.compute_camera_rays_pinhole(S, S, camera_fov=cfg.fov, device=model.device)
        self.is_object = self._object_lut(model)
        self._is_object_t = self.is_object[:-1].to(torch.int32).contiguous()  # kept alive for the kernels
        self.is_object_i32 = wp.from_torch(self._is_object_t)
        # buffers the kernels read or write (fixed storage: a captured graph keeps their addresses)
        f32 = {"dtype": torch.float32, "device": self.device}
        self.cam_xf = torch.zeros(n, 7, **f32)
        self.gain, self.offset = torch.ones(n, **f32), torch.zeros(n, **f32)
        self.eye_off, self.look_off = torch.zeros(n, 3, **f32), torch.zeros(n, 3, **f32)
        self.light = torch.tensor([0.3, -0.5, 0.8], **f32).expand(n, 3).contiguous()
        self.obj_color = torch.full((n, 3), 0.8, **f32)
        self.image = torch.zeros(n, 3, S, S, dtype=torch.uint8, device=self.device)
        self._frame = wp.zeros(1, dtype=wp.int32, device=model.device)
        v3 = {"dtype": wp.vec3f}
        self._wp = {
            "cam": wp.from_torch(self.cam_xf, dtype=wp.transformf),
            "gain": wp.from_torch(self.gain),
            "offset": wp.from_torch(self.offset),
            "eye_off": wp.from_torch(self.eye_off, **v3),
            "look_off": wp.from_torch(self.look_off, **v3),
            "light": wp.from_torch(self.light, **v3),
            "obj_color": wp.from_torch(self.obj_color, **v3),
            "image": wp.from_torch(self.image, dtype=wp.uint8),
        }
        self.gen = torch.Generator(device=self.device).manual_seed(cfg.seed)
        self.bg = torch.tensor(cfg.background, **f32).view(1, 3, 1, 1)
        self.eye0 = torch.tensor(cfg.eye, **f32)
        self.look0 = torch.tensor(cfg.look_at, **f32)
        self.lift = torch.tensor([0.0, 0.0, 1.2], device=self.device)
        self.albedo = self.normal = self.depth = self.shape_id_i32 = None  # G-buffer (allocated when used)
        if cfg.backend == "raycast":
            from dexmani_warp.raycast import BatchedRaycaster

            self.raycaster = BatchedRaycaster(model)
        else:
            order = getattr(SensorCamera.RenderOrder, RENDER_ORDERS[cfg.render_order])
            rcfg = SensorCamera.RenderConfig(render_order=order)
            self.cam = SensorCamera(model, default_render_config=rcfg)
            self.worlds = wp.array(np.arange(n, dtype=np.int32), dtype=wp.int32, device=model.device)
            self._gbuffer()
        self._graph, self._graph_key = None, None
        self._use_graph = cfg.graph and cfg.backend == "raycast" and cfg.shading == "warp"
        self.reset(torch.ones(n, dtype=torch.bool, device=self.device))

    def _object_lut(self, model) -> torch.Tensor:
        """[num_shapes + 1] bool: shape belongs to the manipulated object (last entry: no hit)."""
        ids = getattr(self.env, "object_shape_ids", None)
        obj_bodies = getattr(getattr(self.env, "scene", None), "object_body", None)
        lut = torch.zeros(model.shape_count + 1, dtype=torch.bool)
        if ids is not None:
            lut[torch.as_tensor(ids, dtype=torch.long).flatten().cpu()] = True
        elif obj_bodies is not None:  # tasks.Scene: object body index per world
            body = torch.as_tensor(model.shape_body.numpy()).long()
            lut[:-1] = torch.isin(body, torch.as_tensor(np.asarray(obj_bodies)).long().flatten())
        else:
            body = model.shape_body.numpy()
            for s, lab in enumerate(model.shape_label):
                blab = model.body_label[body[s]] if body[s] >= 0 else ""
                if any(k in lab.lower() or k in blab.lower() for k in self.cfg.object_labels):
                    lut[s] = True
        return lut.to(self.device)

    def _gbuffer(self) -> None:
        """Albedo / normal / shape id (/ depth) images [N,S,S] of the last ``raytrace``."""
        if self.albedo is not None:
            return
        n, S, dev = self.num_envs, self.S, self.wp_device
        self.albedo = wp.zeros((n, S, S), dtype=wp.uint32, device=dev)
        self.normal = wp.zeros((n, S, S), dtype=wp.vec3f, device=dev)
        self.depth = wp.zeros((n, S, S), dtype=wp.float32, device=dev)
        if self.cfg.backend == "raycast":
            self.shape_id = self.shape_id_i32 = wp.zeros((n, S, S), dtype=wp.int32, device=dev)
        else:  # SensorCamera writes uint32 (no hit = 0xFFFFFFFF); the shading reads it as int32 (-1)
            self.shape_id = wp.zeros((n, S, S), dtype=wp.uint32, device=dev)
            self.shape_id_i32 = wp.array(ptr=self.shape_id.ptr, dtype=wp.int32, shape=(n, S, S), device=dev)

    def _u(self, *shape) -> torch.Tensor:
        return 2.0 * torch.rand(*shape, device=self.device, generator=self.gen) - 1.0

    def reset(self, mask: torch.Tensor) -> None:
        """Redraw camera jitter, light direction and object colour (in place) where mask [N] is True."""
        if not self.cfg.randomize:
            return
        n, c, m = self.num_envs, self.cfg, mask[:, None]
        self.eye_off.copy_(torch.where(m, c.eye_jitter * self._u(n, 3), self.eye_off))
        self.look_off.copy_(torch.where(m, c.look_jitter * self._u(n, 3), self.look_off))
        light = self._u(n, 3) + self.lift  # upper hemisphere
        self.light.copy_(torch.where(m, light / light.norm(dim=-1, keepdim=True), self.light))
        color = torch.rand(n, 3, device=self.device, generator=self.gen)
        self.obj_color.copy_(torch.where(m, color, self.obj_color))

    def camera_transforms(self) -> torch.Tensor:
        """[N,7] world pose (p, q xyzw) of each env's camera from the hand's current wrist pose (torch ops;
        ``render`` computes the same pose in its camera kernel)."""
        body_q = wp.to_torch(self.env.state.body_q)[self.root]  # [N,7]
        wq = quat_mul(body_q[:, 3:], self.r2w_q.expand(self.num_envs, 4))
        wp_ = body_q[:, :3] + quat_rotate(body_q[:, 3:], self.r2w_p.expand(self.num_envs, 3))
        eye_w, look_w = self.eye0 + self.eye_off, self.look0 + self.look_off
        eye, look = wp_ + quat_rotate(wq, eye_w), wp_ + quat_rotate(wq, look_w)
        return torch.cat([eye, look_at_quat(eye, look)], -1)

    # ---- per-frame launches (all on torch's current stream) ------------------------------------------------
    def _launch_camera(self) -> None:
        c, w = self.cfg, self._wp
        wp.launch(
            camera_kernel,
            dim=self.num_envs,
            inputs=[
                self.env.state.body_q, self._root_wp, self._r2w, wp.vec3f(*c.eye), wp.vec3f(*c.look_at),
                w["eye_off"], w["look_off"], self._frame, int(c.seed) * 2 + 1, int(c.randomize),
                float(c.brightness), float(c.contrast),
            ],
            outputs=[w["cam"], w["gain"], w["offset"]],
            device=self.wp_device,
        )  # fmt: skip

    def _shade_inputs(self) -> list:
        c, w = self.cfg, self._wp
        return [
            self.is_object_i32, w["obj_color"], w["light"], w["gain"], w["offset"], self._frame,
            wp.vec3f(*c.background), float(c.ambient), float(c.noise) if c.randomize else 0.0,
            int(c.seed) * 2,
        ]  # fmt: skip

    def _launch_fused(self) -> None:
        """Poses, camera + frame DR, trace + shade, frame counter: the four launches of one frame."""
        rc = self.raycaster
        rc.update(self.env.state)
        self._launch_camera()
        S = self.S
        wp.launch(
            raycast_shade_kernel,
            dim=(self.num_envs, S, S),
            inputs=[rc.scene, self.rays, self._wp["cam"], rc.shape_albedo, *self._shade_inputs()],
            outputs=[self._wp["image"]],
            device=self.wp_device,
        )
        wp.launch(advance_frame_kernel, dim=1, inputs=[self._frame], device=self.wp_device)

    def _render_fused(self) -> None:
        dev = self.wp_device
        key = self.env.state.body_q.ptr  # the graph reads this state's poses
        replay_stream = wp.get_stream(dev) if dev.is_cuda else None
        if self._graph is not None and self._graph_key == key:
            wp.capture_launch(self._graph, stream=replay_stream)
            return
        self._launch_fused()  # eager: this frame (and, the first time, loads the kernel modules)
        if not self._use_graph:
            return
        # CUDA: capture on a side stream (torch's legacy default stream cannot capture), as the task env does
        side = wp.Stream(dev) if dev.is_cuda else None
        scope = wp.ScopedStream(side, sync_enter=True) if side is not None else contextlib.nullcontext()
        try:
            with scope, wp.ScopedCapture(device=dev, stream=side) as cap:
                self._launch_fused()  # recorded, not executed
            self._graph, self._graph_key = cap.graph, key
        except Exception as err:  # a failed capture must not end a training run: keep launching, loudly
            self._use_graph, self._graph = False, None
            warnings.warn(
                f"graph capture of the camera render failed on {dev} ({type(err).__name__}: {err}); "
                "launching its kernels every frame",
                RuntimeWarning,
                stacklevel=3,
            )

    def render(self) -> torch.Tensor:
        """-> [N,3,S,S] uint8 RGB (``self.image``) with the per-frame brightness / contrast / noise."""
        with wp.ScopedStream(warp_stream(self.device)):  # ordered with the torch ops around it
            if self.cfg.backend == "raycast" and self.cfg.shading == "warp":
                self._render_fused()
                return self.image
        self.raytrace()
        return self.shade()

    def raytrace(self) -> None:
        """Camera poses and this frame's DR draws, then the backend's G-buffer (``albedo``, ``normal``,
        ``shape_id``; ``depth`` too for the raycaster) of every env."""
        self._gbuffer()
        env = self.env
        with wp.ScopedStream(warp_stream(self.device)):
            if self.cfg.backend == "raycast":
                self.raycaster.update(env.state)
                self._launch_camera()
                rc = self.raycaster
                rc.trace(self._wp["cam"], self.rays, self.shape_id, self.normal, self.depth, self.albedo)
                return
            self._launch_camera()
            env.model.bvh_refit_shapes(env.state)
            self.cam.update(
                env.state,
                self._wp["cam"],
                self.rays,
                albedo_image=self.albedo,
                normal_image=self.normal,
                shape_index_image=self.shape_id,
                depth_image=self.depth,
                world_indices=self.worlds,
            )

    def shade(self) -> torch.Tensor:
        """The last raytrace's G-buffer -> ``self.image`` [N,3,S,S] uint8: object colour, Lambert + ambient,
        per-frame DR (then the frame counter advances)."""
        with wp.ScopedStream(warp_stream(self.device)):
            if self.cfg.shading == "warp":
                S = self.S
                wp.launch(
                    shade_kernel,
                    dim=(self.num_envs, S, S),
                    inputs=[self.albedo, self.normal, self.shape_id_i32, *self._shade_inputs()],
                    outputs=[self._wp["image"]],
                    device=self.wp_device,
                )
            else:
                self.image.copy_(self._shade_torch())
            wp.launch(advance_frame_kernel, dim=1, inputs=[self._frame], device=self.wp_device)
        return self.image

    def _shade_torch(self) -> torch.Tensor:
        c, n = self.cfg, self.num_envs
        alb = wp.to_torch(self.albedo).view(torch.uint8).view(n, self.S, self.S, 4)[..., :3].float()
        alb = alb.permute(0, 3, 1, 2)  # [N,3,S,S] 0..255
        sid = wp.to_torch(self.shape_id_i32).long()
        hit = (sid >= 0) & (sid < self.is_object.numel() - 1)
        sid = torch.where(hit, sid, self.is_object.numel() - 1)
        obj = self.is_object[sid][:, None]  # [N,1,S,S]
        alb = torch.where(obj, 255.0 * self.obj_color[:, :, None, None], alb)
        nrm = wp.to_torch(self.normal).permute(0, 3, 1, 2)  # [N,3,S,S] world normals
        lam = (nrm * self.light[:, :, None, None]).sum(1, keepdim=True).abs()
        img = alb * (c.ambient + (1.0 - c.ambient) * lam)
        img = torch.where(hit[:, None], img, self.bg)
        if c.randomize:  # the camera kernel's draws of this frame
            img = self.gain.view(n, 1, 1, 1) * img + self.offset.view(n, 1, 1, 1)
            img = img + c.noise * self._u(*img.shape)
        return img.round().clamp(0, 255).to(torch.uint8)
