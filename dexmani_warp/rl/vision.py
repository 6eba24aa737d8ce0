"""Per-env robot RGB from Newton's ``SensorCamera`` with the supplement's visual domain randomisation.

One camera per env, placed in the hand's *wrist frame* (default: beside and above the palm, looking at the
grasp region, as in the paper's setup), so it follows whatever pose the task gives the hand. Newton
raytraces albedo, normals and shape ids for all envs in one call; shading and the per-frame randomisation are
one fused Warp kernel (``shade_kernel``, one thread per pixel; ``CameraConfig(shading="torch")`` runs the same
maths as torch ops), with no host sync:

| randomisation (supplement table) | when | here |
|---|---|---|
| object colour | reset | object pixels take a per-env U[0,1]^3 colour |
| light direction | reset | per-env unit direction (upper hemisphere of the camera), Lambert + ambient |
| camera eye / look-at | reset | + U[-4 cm, 4 cm]^3 each |
| brightness / contrast / pixel noise | every frame | + U[-20,20]; contrast c ~ U[-8,8] with the standard
  factor 259(c+255)/(255(259-c)) about 128; + U[-5,5] per pixel |
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import warp as wp

from dexmani_warp.interop import init_warp, warp_stream
from dexmani_warp.quat import quat_mul, quat_rotate


@dataclass
class CameraConfig:
    eye: tuple[float, float, float] = (0.10, -0.28, 0.30)  # m, wrist frame
    look_at: tuple[float, float, float] = (0.08, 0.0, 0.04)  # m, wrist frame (grasp region)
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
    shading: str = "warp"  # "warp": one fused kernel per frame | "torch": the same maths as torch ops
    # Newton's raytrace thread order (same image): "pixel" = one pixel of every world, then the next (Newton's
    # default) | "view" = all pixels of one world, then the next | "tiled" = 16 x 8 pixel tiles of a world
    render_order: str = "pixel"

    def __post_init__(self) -> None:
        if self.shading not in ("warp", "torch"):
            raise ValueError(f"CameraConfig.shading: expected 'warp' or 'torch', got {self.shading!r}")
        if self.render_order not in RENDER_ORDERS:
            raise ValueError(
                f"CameraConfig.render_order: expected one of {', '.join(RENDER_ORDERS)}, "
                f"got {self.render_order!r}"
            )


# CameraConfig.render_order -> SensorCamera.RenderOrder member
RENDER_ORDERS = {"pixel": "PIXEL_PRIORITY", "view": "VIEW_PRIORITY", "tiled": "TILED"}


@wp.kernel
def shade_kernel(
    albedo: wp.array3d(dtype=wp.uint32),  # [N,S,S] packed RGBA (R in the low byte)
    normal: wp.array3d(dtype=wp.vec3f),  # [N,S,S] world normals
    shape_id: wp.array3d(dtype=wp.int32),  # [N,S,S] hit shape, < 0 or >= num_shapes: no hit
    is_object: wp.array(dtype=wp.int32),  # [num_shapes] 1 = manipulated object
    obj_color: wp.array2d(dtype=wp.float32),  # [N,3] in [0,1]
    light: wp.array2d(dtype=wp.float32),  # [N,3] unit direction
    gain: wp.array(dtype=wp.float32),  # [N] contrast factor
    offset: wp.array(dtype=wp.float32),  # [N] 128 (1 - gain) + brightness
    background: wp.vec3f,
    ambient: float,
    noise: float,  # U[-noise, noise] per pixel and channel
    seed: int,
    out: wp.array4d(dtype=wp.uint8),  # [N,3,S,S]
):
    """One thread per pixel: object colour, Lambert + ambient, contrast / brightness / noise, round, clamp."""
    n, y, x = wp.tid()
    sid = shape_id[n, y, x]
    hit = sid >= 0 and sid < is_object.shape[0]
    lam = wp.abs(wp.dot(normal[n, y, x], wp.vec3f(light[n, 0], light[n, 1], light[n, 2])))
    shade = ambient + (1.0 - ambient) * lam
    a = albedo[n, y, x]
    rng = wp.rand_init(seed, (n * out.shape[2] + y) * out.shape[3] + x)
    for c in range(3):
        v = background[c]
        if hit:
            if is_object[sid] != 0:
                v = 255.0 * obj_color[n, c] * shade
            else:
                v = float((a >> wp.uint32(8 * c)) & wp.uint32(255)) * shade
        v = gain[n] * v + offset[n] + noise * (2.0 * wp.randf(rng) - 1.0)
        out[n, c, y, x] = wp.uint8(wp.clamp(wp.round(v), 0.0, 255.0))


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
        n = self.num_envs = env.num_envs
        if int(model.world_count) != n:
            raise ValueError(f"RobotCamera: model has {model.world_count} worlds but env has {n} envs")
        self.device = wp.device_to_torch(model.device)
        self.root = torch.tensor(find_body_per_world(model, env.hand.root_body), device=self.device)
        r2w = torch.tensor(env.hand.root_to_wrist, dtype=torch.float32, device=self.device)
        self.r2w_p, self.r2w_q = r2w[:3], r2w[3:] / r2w[3:].norm()
        order = getattr(SensorCamera.RenderOrder, RENDER_ORDERS[cfg.render_order])
        self.cam = SensorCamera(model, default_render_config=SensorCamera.RenderConfig(render_order=order))
        self.rays = SensorCamera.compute_camera_rays_pinhole(
            self.S, self.S, camera_fov=cfg.fov, device=model.device
        )
        self.albedo = self.cam.allocate_image_albedo(n, self.S, self.S)
        self.normal = self.cam.allocate_image_normal(n, self.S, self.S)
        self.shape_id = self.cam.allocate_image_shape_index(n, self.S, self.S)
        self.worlds = wp.array(np.arange(n, dtype=np.int32), dtype=wp.int32, device=model.device)
        self.cam_xf = torch.zeros(n, 7, device=self.device)
        self.is_object = self._object_lut(model)
        self._is_object_t = self.is_object[:-1].to(torch.int32).contiguous()  # kept alive for the kernel
        self.is_object_i32 = wp.from_torch(self._is_object_t)
        self.shape_id_i32 = wp.array(
            ptr=self.shape_id.ptr, dtype=wp.int32, shape=self.shape_id.shape, device=self.shape_id.device
        )  # the same buffer, read as signed (no hit = 0xFFFFFFFF = -1)
        self._frame = 0
        self.gen = torch.Generator(device=self.device).manual_seed(cfg.seed)
        z3 = torch.zeros(n, 3, device=self.device)
        self.eye_off, self.look_off = z3.clone(), z3.clone()
        self.light = torch.tensor([0.3, -0.5, 0.8], device=self.device).expand(n, 3).clone()
        self.obj_color = torch.full((n, 3), 0.8, device=self.device)
        self.bg = torch.tensor(cfg.background, dtype=torch.float32, device=self.device).view(1, 3, 1, 1)
        self.eye0 = torch.tensor(cfg.eye, dtype=torch.float32, device=self.device)
        self.look0 = torch.tensor(cfg.look_at, dtype=torch.float32, device=self.device)
        self.lift = torch.tensor([0.0, 0.0, 1.2], device=self.device)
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

    def _u(self, *shape) -> torch.Tensor:
        return 2.0 * torch.rand(*shape, device=self.device, generator=self.gen) - 1.0

    def reset(self, mask: torch.Tensor) -> None:
        """Redraw camera jitter, light direction and object colour for envs where mask [N] is True."""
        if not self.cfg.randomize:
            return
        n, c, m = self.num_envs, self.cfg, mask[:, None]
        self.eye_off = torch.where(m, c.eye_jitter * self._u(n, 3), self.eye_off)
        self.look_off = torch.where(m, c.look_jitter * self._u(n, 3), self.look_off)
        light = self._u(n, 3) + self.lift  # upper hemisphere
        self.light = torch.where(m, light / light.norm(dim=-1, keepdim=True), self.light)
        self.obj_color = torch.where(
            m, torch.rand(n, 3, device=self.device, generator=self.gen), self.obj_color
        )

    def camera_transforms(self) -> torch.Tensor:
        """[N,7] world pose (p, q xyzw) of each env's camera from the hand's current wrist pose."""
        body_q = wp.to_torch(self.env.state.body_q)[self.root]  # [N,7]
        wq = quat_mul(body_q[:, 3:], self.r2w_q.expand(self.num_envs, 4))
        wp_ = body_q[:, :3] + quat_rotate(body_q[:, 3:], self.r2w_p.expand(self.num_envs, 3))
        eye_w, look_w = self.eye0 + self.eye_off, self.look0 + self.look_off
        eye, look = wp_ + quat_rotate(wq, eye_w), wp_ + quat_rotate(wq, look_w)
        return torch.cat([eye, look_at_quat(eye, look)], -1)

    def render(self) -> torch.Tensor:
        """-> [N,3,S,S] uint8 RGB with the per-frame brightness / contrast / noise randomisation."""
        self.raytrace()
        return self.shade()

    def raytrace(self) -> None:
        """Camera poses, BVH refit and Newton's raytrace into the albedo / normal / shape-id buffers."""
        env = self.env
        self.cam_xf.copy_(self.camera_transforms())
        with wp.ScopedStream(warp_stream(torch.device(self.device))):  # ordered with the torch ops around it
            env.model.bvh_refit_shapes(env.state)
            self.cam.update(
                env.state,
                wp.from_torch(self.cam_xf, dtype=wp.transformf),
                self.rays,
                albedo_image=self.albedo,
                normal_image=self.normal,
                shape_index_image=self.shape_id,
                world_indices=self.worlds,
            )

    def _frame_dr(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-env contrast gain and offset [N] of this frame (identity without randomisation)."""
        c, n = self.cfg, self.num_envs
        if not c.randomize:
            return torch.ones(n, device=self.device), torch.zeros(n, device=self.device)
        ctr = c.contrast * self._u(n)
        gain = 259.0 * (ctr + 255.0) / (255.0 * (259.0 - ctr))
        return gain, 128.0 * (1.0 - gain) + c.brightness * self._u(n)

    def shade(self) -> torch.Tensor:
        """The last raytrace's buffers -> [N,3,S,S] uint8: object colour, Lambert + ambient, per-frame DR."""
        return self._shade_warp() if self.cfg.shading == "warp" else self._shade_torch()

    def _shade_warp(self) -> torch.Tensor:
        c, n, S = self.cfg, self.num_envs, self.S
        gain, offset = self._frame_dr()
        out = torch.empty(n, 3, S, S, dtype=torch.uint8, device=self.device)
        self._frame += 1  # host counter: a new noise pattern per frame without a host sync
        seed = c.seed * 1_000_003 + self._frame
        with wp.ScopedStream(warp_stream(torch.device(self.device))):
            wp.launch(
                shade_kernel,
                dim=(n, S, S),
                inputs=[
                    self.albedo,
                    self.normal,
                    self.shape_id_i32,
                    self.is_object_i32,
                    wp.from_torch(self.obj_color),
                    wp.from_torch(self.light),
                    wp.from_torch(gain),
                    wp.from_torch(offset),
                    wp.vec3f(*c.background),
                    float(c.ambient),
                    float(c.noise) if c.randomize else 0.0,
                    int(seed % (2**31)),
                    wp.from_torch(out, dtype=wp.uint8),
                ],
                device=self.albedo.device,
            )
        return out

    def _shade_torch(self) -> torch.Tensor:
        c, n = self.cfg, self.num_envs
        alb = wp.to_torch(self.albedo).view(torch.uint8).view(n, self.S, self.S, 4)[..., :3].float()
        alb = alb.permute(0, 3, 1, 2)  # [N,3,S,S] 0..255
        sid = wp.to_torch(self.shape_id).view(torch.int32).long()
        hit = (sid >= 0) & (sid < self.is_object.numel() - 1)
        sid = torch.where(hit, sid, self.is_object.numel() - 1)
        obj = self.is_object[sid][:, None]  # [N,1,S,S]
        alb = torch.where(obj, 255.0 * self.obj_color[:, :, None, None], alb)
        nrm = wp.to_torch(self.normal).permute(0, 3, 1, 2)  # [N,3,S,S] world normals
        lam = (nrm * self.light[:, :, None, None]).sum(1, keepdim=True).abs()
        img = alb * (c.ambient + (1.0 - c.ambient) * lam)
        img = torch.where(hit[:, None], img, self.bg)
        if c.randomize:
            gain, offset = self._frame_dr()
            img = gain.view(n, 1, 1, 1) * img + offset.view(n, 1, 1, 1)
            img = img + c.noise * self._u(*img.shape)
        return img.round().clamp(0, 255).to(torch.uint8)
