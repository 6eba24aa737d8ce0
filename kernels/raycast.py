"""Batched primary-ray tracing for many small worlds (one hand, one object, a table each) as Warp kernels.

Each world's shapes form one contiguous range of *entries* (``RaycastScene.world_start``), the global shapes
(world -1, e.g. the ground plane) one more range tested by every world's rays. Per frame,
``update_poses_kernel`` (one thread per world) composes every entry's world pose from the Newton state
(``body_q`` x ``shape_transform``), its bounding sphere, and the world's bounding sphere. A ray then tests
the world sphere once, each entry's sphere, and only for the entries it may hit Newton's own intersection
routine (``newton._src.geometry.raycast``: plane, sphere, capsule, cylinder, cone, ellipsoid, box, and
``wp.mesh_query_ray`` for triangle and convex meshes), keeping the closest hit. No allocation, no host sync:
every launch is capturable in a CUDA graph.

An 8-vertex convex mesh that is an axis-aligned box in its own frame (``SimCfg.box_hulls``) can be traced
as that box (``ray_intersect_box``): the same surface, without the mesh BVH walk.
"""

from __future__ import annotations

import warp as wp
from newton import GeoType
from newton._src.geometry import raycast as nrc

wp.set_module_options({"enable_backward": False})  # forward only: no adjoint code to compile

NO_HIT = wp.constant(-1)  # shape index of a ray that hits nothing


@wp.struct
class RaycastScene:
    """Device tables of a batched scene (E entries: the worlds' shapes, then the global ones)."""

    world_start: wp.array(dtype=wp.int32)  # [N+1] entries of world w: world_start[w] .. world_start[w+1]
    global_start: wp.int32  # global entries: global_start .. global_end (tested by every world)
    global_end: wp.int32
    shape: wp.array(dtype=wp.int32)  # [E] model shape index
    kind: wp.array(dtype=wp.int32)  # [E] GeoType as traced (box hulls may be BOX)
    size: wp.array(dtype=wp.vec3f)  # [E] Newton shape scale (BOX: half extents, m)
    mesh: wp.array(dtype=wp.uint64)  # [E] wp.Mesh id of MESH / CONVEX_MESH entries, else 0
    normal_start: wp.array(dtype=wp.int32)  # [E] first vertex normal in vertex_normals; -1: face normals
    vertex_normals: wp.array(dtype=wp.vec3f)  # smooth-shading normals of the triangle meshes that have them
    local_center: wp.array(dtype=wp.vec3f)  # [E] bounding-sphere centre, shape frame, m
    radius: wp.array(dtype=wp.float32)  # [E] bounding-sphere radius, m (padded); < 0: unbounded
    xform: wp.array(dtype=wp.transformf)  # [E] world pose of the entry, written per frame
    sphere: wp.array(dtype=wp.vec4f)  # [E] world bounding sphere (centre, radius), written per frame
    world_sphere: wp.array(dtype=wp.vec4f)  # [N] sphere around the world's bounded entries, per frame
    backface_culling: wp.bool  # as Newton's RenderConfig.enable_backface_culling (meshes, planes)
    max_distance: wp.float32  # m, rays end here


@wp.func
def ray_meets_sphere(s: wp.vec4f, origin: wp.vec3f, direction: wp.vec3f, t_max: float) -> bool:
    """Does the ray (unit ``direction``) pass through sphere ``s`` = (centre, radius) within [0, t_max]?"""
    oc = wp.vec3f(s[0], s[1], s[2]) - origin
    tca = wp.dot(oc, direction)
    d2 = wp.dot(oc, oc) - tca * tca
    r2 = s[3] * s[3]
    if d2 > r2:
        return False
    thc = wp.sqrt(r2 - d2)
    return tca + thc >= 0.0 and tca - thc <= t_max


@wp.func
def intersect_entry(
    scene: RaycastScene, e: int, origin: wp.vec3f, direction: wp.vec3f, t_max: float
) -> tuple[float, wp.vec3f]:
    """Newton's intersection routine of entry ``e`` (pose from ``update_poses_kernel``) -> (t or -1, world
    normal)."""
    kind = scene.kind[e]
    xf = scene.xform[e]
    size = scene.size[e]
    if kind == GeoType.MESH or kind == GeoType.CONVEX_MESH:
        # as newton's SensorCamera (_ray_intersect_mesh_smooth): local ray, mesh BVH, vertex normals if any
        o_l, d_l = nrc.map_ray_to_local(xf, origin, direction, size)
        mesh = scene.mesh[e]
        t, n_l, u, v, face = nrc.ray_intersect_mesh(o_l, d_l, size, mesh, scene.backface_culling, t_max)
        if t < 0.0:
            return -1.0, wp.vec3f(0.0)
        ns = scene.normal_start[e]
        if ns >= 0:
            i0 = wp.mesh_get_index(mesh, face * 3 + 0)
            i1 = wp.mesh_get_index(mesh, face * 3 + 1)
            i2 = wp.mesh_get_index(mesh, face * 3 + 2)
            vn = (
                scene.vertex_normals[ns + i0] * u
                + scene.vertex_normals[ns + i1] * v
                + scene.vertex_normals[ns + i2] * (1.0 - u - v)
            )
            n_l = nrc.safe_div_vec3(vn, size)
        return t, wp.normalize(wp.transform_vector(xf, n_l))
    t, n = nrc.ray_intersect_shape(xf, size, kind, origin, direction, scene.backface_culling)
    return t, n


@wp.func
def closest_hit(
    scene: RaycastScene, world: int, origin: wp.vec3f, direction: wp.vec3f
) -> tuple[float, wp.vec3f, int]:
    """Closest hit of a ray (unit ``direction``, world frame) in ``world``: (distance m, unit world normal,
    model shape index); (max_distance, 0, NO_HIT) when it hits nothing."""
    best_t = scene.max_distance
    best_n = wp.vec3f(0.0)
    best_s = wp.int32(NO_HIT)
    in_world = ray_meets_sphere(scene.world_sphere[world], origin, direction, best_t)
    for e in range(scene.world_start[world], scene.world_start[world + 1]):
        s = scene.sphere[e]
        if s[3] >= 0.0:  # bounded: cull by the world's sphere, then by the entry's own
            if not in_world:
                continue
            if not ray_meets_sphere(s, origin, direction, best_t):
                continue
        t, n = intersect_entry(scene, e, origin, direction, best_t)
        if t >= 0.0 and t < best_t:
            best_t = t
            best_n = n
            best_s = scene.shape[e]
    for e in range(scene.global_start, scene.global_end):
        s = scene.sphere[e]
        if s[3] >= 0.0:
            if not ray_meets_sphere(s, origin, direction, best_t):
                continue
        t, n = intersect_entry(scene, e, origin, direction, best_t)
        if t >= 0.0 and t < best_t:
            best_t = t
            best_n = n
            best_s = scene.shape[e]
    return best_t, best_n, best_s


@wp.func
def camera_ray(
    camera: wp.transformf, rays: wp.array4d(dtype=wp.vec3f), y: int, x: int
) -> tuple[wp.vec3f, wp.vec3f]:
    """World origin and direction of pixel (y, x) from a camera-space ray bundle [S, S, 1, 2] (origin, dir),
    as Newton's SensorCamera reads it."""
    return wp.transform_point(camera, rays[y, x, 0, 0]), wp.transform_vector(camera, rays[y, x, 0, 1])


@wp.func
def _entry_pose(
    scene: RaycastScene,
    e: int,
    body_q: wp.array(dtype=wp.transformf),
    shape_body: wp.array(dtype=wp.int32),
    shape_transform: wp.array(dtype=wp.transformf),
) -> wp.vec4f:
    s = scene.shape[e]
    xf = shape_transform[s]
    b = shape_body[s]
    if b >= 0:
        xf = wp.transform_multiply(body_q[b], xf)
    scene.xform[e] = xf
    c = wp.transform_point(xf, scene.local_center[e])
    sph = wp.vec4f(c[0], c[1], c[2], scene.radius[e])
    scene.sphere[e] = sph
    return sph


@wp.kernel
def update_poses_kernel(
    scene: RaycastScene,
    body_q: wp.array(dtype=wp.transformf),  # [bodies] Newton state
    shape_body: wp.array(dtype=wp.int32),  # [shapes] Newton model
    shape_transform: wp.array(dtype=wp.transformf),  # [shapes] shape -> body
):
    """Thread w < N: world w's entry poses and spheres and its world sphere; thread N: the global entries."""
    w = wp.tid()
    n_worlds = scene.world_sphere.shape[0]
    if w == n_worlds:
        for e in range(scene.global_start, scene.global_end):
            _entry_pose(scene, e, body_q, shape_body, shape_transform)
        return
    lo = scene.world_start[w]
    hi = scene.world_start[w + 1]
    centre = wp.vec3f(0.0)
    count = wp.float32(0.0)  # a typed variable: Warp treats a bare literal as a constant
    for e in range(lo, hi):
        sph = _entry_pose(scene, e, body_q, shape_body, shape_transform)
        if sph[3] >= 0.0:
            centre += wp.vec3f(sph[0], sph[1], sph[2])
            count += 1.0
    centre = centre / wp.max(count, 1.0)
    radius = wp.float32(-1.0)  # no bounded entry: every ray misses the world sphere
    for e in range(lo, hi):
        sph = scene.sphere[e]
        if sph[3] >= 0.0:
            radius = wp.max(radius, wp.length(wp.vec3f(sph[0], sph[1], sph[2]) - centre) + sph[3])
    if radius >= 0.0:
        radius = radius * 1.0001 + 1.0e-5
    scene.world_sphere[w] = wp.vec4f(centre[0], centre[1], centre[2], radius)


@wp.kernel
def raycast_kernel(
    scene: RaycastScene,
    rays: wp.array4d(dtype=wp.vec3f),  # [S, S, 1, 2] camera-space origin, unit direction
    cameras: wp.array(dtype=wp.transformf),  # [N] camera pose of world n (looks along local -Z)
    shape_albedo: wp.array(dtype=wp.uint32),  # [shapes] packed RGBA of each shape
    out_shape: wp.array3d(dtype=wp.int32),  # [N, S, S] model shape index, NO_HIT = -1
    out_normal: wp.array3d(dtype=wp.vec3f),  # [N, S, S] unit world normal, 0 without a hit
    out_depth: wp.array3d(dtype=wp.float32),  # [N, S, S] m along the ray, 0 without a hit
    out_albedo: wp.array3d(dtype=wp.uint32),  # [N, S, S] packed RGBA, 0 without a hit
):
    """One thread per (world, pixel): the G-buffer of every world's camera in one launch."""
    n, y, x = wp.tid()
    origin, direction = camera_ray(cameras[n], rays, y, x)
    t, normal, s = closest_hit(scene, n, origin, direction)
    hit = s != NO_HIT
    out_shape[n, y, x] = s
    out_normal[n, y, x] = normal
    out_depth[n, y, x] = wp.where(hit, t, 0.0)
    albedo = wp.uint32(0)
    if hit:
        albedo = shape_albedo[s]
    out_albedo[n, y, x] = albedo
