"""``BatchedRaycaster``: every world's camera rays against that world's shapes in one launch.

Built once from a Newton model (the tables of ``kernels/raycast.py``): the shapes Newton's ``SensorCamera``
renders (``ShapeFlags.VISIBLE``, opacity > 0) of each world, plus the global ones (world -1: the table). Per
frame, ``update(state)`` reads the poses straight from ``state.body_q`` (one launch) and ``trace`` writes the
G-buffer (shape index, normal, depth, albedo) of all worlds (one launch); both allocate nothing and never
wait on the host, so they can be recorded in a CUDA graph. The kernels also expose ``closest_hit`` as a
``wp.func`` (rl/vision.py fuses it with the shading).

Same image as ``SensorCamera`` (tests/kernels/test_raycast.py): the intersection routines are Newton's, the
albedo is Newton's sRGB round trip of ``Model.shape_color``, and a triangle mesh with vertex normals is shaded
smoothly as Newton does. What it does not render (``SensorCamera`` does): particles, deformable surfaces,
Gaussians, height fields, textures, body-variant rows; building a raycaster for a model with any of them
raises ``ValueError``.
"""

from __future__ import annotations

import newton
import numpy as np
import warp as wp
from newton._src.sensors.sensor_camera_render.tiling import pack_rgba_to_uint32
from newton._src.utils.color import linear_to_srgb_wp, srgb_to_linear_wp

from dexmani_warp.interop import init_warp
from dexmani_warp.kernels.raycast import RaycastScene, raycast_kernel, update_poses_kernel

G = newton.GeoType
SUPPORTED = (G.PLANE, G.SPHERE, G.CAPSULE, G.ELLIPSOID, G.CYLINDER, G.BOX, G.CONE, G.MESH, G.CONVEX_MESH)
SPHERE_PAD = (1.001, 1.0e-5)  # bounding radii x 1.001 + 10 um: float32 slack of the sphere test


@wp.kernel
def _albedo_kernel(colors: wp.array(dtype=wp.vec3f), out: wp.array(dtype=wp.uint32)):
    """Packed RGBA albedo as SensorCamera writes it: sRGB -> linear -> sRGB, x255 truncated, alpha 255."""
    s = wp.tid()
    out[s] = pack_rgba_to_uint32(linear_to_srgb_wp(srgb_to_linear_wp(colors[s])), 1.0)


def box_half_extents(vertices: np.ndarray, tol: float = 1e-6) -> np.ndarray | None:
    """Half extents [3] m of an axis-aligned box centred at the origin given as its 8 corners, else None."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    if v.shape[0] != 8:
        return None
    h = np.abs(v).max(0)
    if np.any(h <= 0) or not np.allclose(np.abs(v), h, atol=tol * max(1.0, h.max())):
        return None
    corners = {tuple(np.sign(p).astype(int)) for p in v}
    return h.astype(np.float32) if len(corners) == 8 else None


def _local_bound(kind: int, size: np.ndarray, mesh_bounds: np.ndarray | None) -> tuple[np.ndarray, float]:
    """Bounding sphere (centre in the shape frame, radius) of one shape; radius -1 = unbounded."""
    c = np.zeros(3, np.float32)
    r0, r1, r2 = (float(x) for x in size)
    if kind == G.SPHERE:
        r = r0
    elif kind == G.CAPSULE:
        r = r0 + r1
    elif kind == G.CYLINDER:  # r2 > 0: barrel radius (newton.geometry.bvh.compute_cylinder_bounds)
        radial = r0 + (r1 * r1 / (r2 + np.sqrt(max(r2 * r2 - r1 * r1, 0.0))) if r2 > 0.0 else 0.0)
        r = float(np.hypot(radial, r1))
    elif kind == G.CONE:
        r = float(np.hypot(r0, r1))
    elif kind == G.ELLIPSOID:
        r = float(np.abs(size).max())
    elif kind == G.BOX:
        r = float(np.linalg.norm(size))
    elif kind == G.PLANE:  # (width, length): full extents, 0 = infinite
        r = -1.0 if r0 <= 0.0 or r1 <= 0.0 else 0.5 * float(np.hypot(r0, r1))
    else:  # meshes: the local AABB of the traced points (Model.bvh_shape_bounds), scaled
        lo, hi = mesh_bounds[0] * size, mesh_bounds[1] * size
        c = (0.5 * (lo + hi)).astype(np.float32)
        r = 0.5 * float(np.linalg.norm(hi - lo))
    if r >= 0.0:
        r = r * SPHERE_PAD[0] + SPHERE_PAD[1]
    return c, r


class BatchedRaycaster:
    """Closest-hit raycaster over the worlds of one Newton model.

    Args:
        model: finalized ``newton.Model`` (its shape BVH bounds give the meshes' local extents).
        boxes_from_hulls: trace 8-vertex convex meshes that are axis-aligned boxes as boxes (same surface).
        backface_culling: as ``SensorCamera.RenderConfig.enable_backface_culling`` (its default: True).
        max_distance: m, rays end here (SensorCamera's default 1000 m).
    """

    def __init__(
        self,
        model: newton.Model,
        *,
        boxes_from_hulls: bool = True,
        backface_culling: bool = True,
        max_distance: float = 1000.0,
    ):
        init_warp()
        self.model, self.device = model, model.device
        n = self.num_worlds = int(model.world_count)
        types = model.shape_type.numpy()
        flags = model.shape_flags.numpy()
        world = model.shape_world.numpy()
        opacity = model.shape_opacity.numpy() if getattr(model, "shape_opacity", None) is not None else None
        if getattr(model, "_has_variant_rows", False):
            raise ValueError(
                "BatchedRaycaster: the model has body-variant rows; use CameraConfig(backend='sensor')"
            )
        if model.particle_count and model.particle_q is not None:
            raise ValueError("BatchedRaycaster: the model has particles; use CameraConfig(backend='sensor')")
        visible = (flags & int(newton.ShapeFlags.VISIBLE)) != 0
        if opacity is not None and len(opacity):
            visible &= opacity > 0.0
        bad = np.flatnonzero(visible & ~np.isin(types, np.asarray(SUPPORTED, dtype=types.dtype)))
        if len(bad):
            s = int(bad[0])
            label = model.shape_label[s] if model.shape_label else str(s)
            raise ValueError(
                f"BatchedRaycaster: shape {s} ({label}) has type {G(types[s]).name}, which it does not "
                "trace; use CameraConfig(backend='sensor')"
            )
        vis = np.flatnonzero(visible)
        w = world[vis]
        local, w_local = vis[w >= 0], w[w >= 0]
        counts = np.bincount(w_local, minlength=n)[:n]
        shapes = np.concatenate([local[np.argsort(w_local, kind="stable")], vis[w < 0]]).astype(np.int32)
        start = np.concatenate([[0], np.cumsum(counts), [len(shapes)]]).astype(np.int32)
        self.entry_shape = shapes
        scale = model.shape_scale.numpy()
        ptr = model.shape_source_ptr.numpy()
        bounds = model.bvh_shape_bounds.numpy() if model.bvh_shape_bounds is not None else None
        E = len(shapes)
        normals, normal_of, memo, rows = [], {}, {}, []
        n_normals = 0
        self.box_hulls = 0
        sources, types_l, scale_l, ptr_l = model.shape_source, types.tolist(), scale.tolist(), ptr.tolist()
        for s in shapes.tolist():  # replicated worlds share shape sources: one row for all of them
            src, t = sources[s], types_l[s]
            key = (t, *scale_l[s], id(src), ptr_l[s])
            row = memo.get(key)
            if row is None:
                k, sz, m, ns = t, scale[s].astype(np.float32), 0, -1
                if t in (G.MESH, G.CONVEX_MESH):
                    half = box_half_extents(src.vertices) if boxes_from_hulls and t == G.CONVEX_MESH else None
                    if half is not None:  # the box's own routine, the same surface as its 12 triangles
                        k, sz = int(G.BOX), half * sz
                    else:
                        m = int(ptr[s])
                        # vertex normals for triangle meshes only, as SensorCamera (hulls dedup vertices)
                        if t == G.MESH and src.normals is not None and len(src.normals):
                            if id(src) not in normal_of:
                                normal_of[id(src)] = n_normals
                                normals.append(np.asarray(src.normals, np.float32).reshape(-1, 3))
                                n_normals += len(normals[-1])
                            ns = normal_of[id(src)]
                mb = None
                if k in (G.MESH, G.CONVEX_MESH):
                    v = np.asarray(src.vertices)
                    mb = bounds[s] if bounds is not None else np.stack([v.min(0), v.max(0)])
                row = memo[key] = (k, sz, m, ns, *_local_bound(k, sz, mb))
            rows.append(row)
            self.box_hulls += int(row[0] == G.BOX and t == G.CONVEX_MESH)
        cols = list(zip(*rows)) if rows else [()] * 6
        kind = np.asarray(cols[0], np.int32)
        size = np.asarray(cols[1], np.float32).reshape(-1, 3)
        mesh = np.asarray(cols[2], np.uint64)
        normal_start = np.asarray(cols[3], np.int32)
        centre = np.asarray(cols[4], np.float32).reshape(-1, 3)
        radius = np.asarray(cols[5], np.float32)
        dev = self.device
        sc = self.scene = RaycastScene()
        sc.world_start = wp.array(start[: n + 1], dtype=wp.int32, device=dev)
        sc.global_start, sc.global_end = int(start[n]), int(start[n + 1])
        sc.shape = wp.array(shapes, dtype=wp.int32, device=dev)
        sc.kind = wp.array(kind, dtype=wp.int32, device=dev)
        sc.size = wp.array(size, dtype=wp.vec3f, device=dev)
        sc.mesh = wp.array(mesh, dtype=wp.uint64, device=dev)
        sc.normal_start = wp.array(normal_start, dtype=wp.int32, device=dev)
        vn = np.concatenate(normals) if normals else np.zeros((1, 3), np.float32)
        sc.vertex_normals = wp.array(vn, dtype=wp.vec3f, device=dev)
        sc.local_center = wp.array(centre, dtype=wp.vec3f, device=dev)
        sc.radius = wp.array(radius, dtype=wp.float32, device=dev)
        sc.xform = wp.zeros(max(E, 1), dtype=wp.transformf, device=dev)
        sc.sphere = wp.zeros(max(E, 1), dtype=wp.vec4f, device=dev)
        sc.world_sphere = wp.zeros(n, dtype=wp.vec4f, device=dev)
        sc.backface_culling = bool(backface_culling)
        sc.max_distance = float(max_distance)
        self.entry_kind = kind
        self.shape_albedo = wp.zeros(max(model.shape_count, 1), dtype=wp.uint32, device=dev)
        if model.shape_count:
            wp.launch(
                _albedo_kernel,
                dim=model.shape_count,
                inputs=[model.shape_color],
                outputs=[self.shape_albedo],
                device=dev,
            )

    @property
    def entries_per_world(self) -> np.ndarray:
        """[N] shapes each world's rays may test (without the global ones)."""
        return np.diff(self.scene.world_start.numpy())

    def update(self, state: newton.State) -> None:
        """World poses and bounding spheres of every entry from ``state.body_q`` (one launch)."""
        wp.launch(
            update_poses_kernel,
            dim=self.num_worlds + 1,
            inputs=[self.scene, state.body_q, self.model.shape_body, self.model.shape_transform],
            device=self.device,
        )

    def trace(
        self,
        cameras: wp.array,
        rays: wp.array,
        shape_index: wp.array,
        normal: wp.array,
        depth: wp.array,
        albedo: wp.array,
    ) -> None:
        """G-buffer of every world's camera (one launch; ``update`` first).

        Args:
            cameras: [N] wp.transformf camera pose of world n (looks along its local -Z, +Y up).
            rays: [S, S, 1, 2] wp.vec3f camera-space origins and unit directions
                (``SensorCamera.compute_camera_rays_pinhole``).
            shape_index: [N, S, S] int32 out, model shape index or -1.
            normal: [N, S, S] vec3f out, unit world normal (0: no hit).
            depth: [N, S, S] float32 out, m along the ray (0: no hit).
            albedo: [N, S, S] uint32 out, packed RGBA (0: no hit).
        """
        n, h, w = shape_index.shape
        if n != self.num_worlds or tuple(rays.shape[:2]) != (h, w):
            raise ValueError(
                f"BatchedRaycaster.trace: images {list(shape_index.shape)} and rays {list(rays.shape)} "
                f"do not match {self.num_worlds} worlds"
            )
        wp.launch(
            raycast_kernel,
            dim=(n, h, w),
            inputs=[self.scene, rays, cameras, self.shape_albedo],
            outputs=[shape_index, normal, depth, albedo],
            device=self.device,
        )
