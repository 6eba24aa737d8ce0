"""Build the batched Newton model of a task: N worlds, each one hand above one object of the split.

Worlds are grouped by object (contiguous blocks) and each group is one ``ModelBuilder.replicate`` of a
template builder (object first, then the hand), so objects differ across worlds while every world has the
same bodies/joints (what SolverMuJoCo's separate worlds need). The table is the global ground plane (z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import newton
import numpy as np
import warp as wp

from .cfg import TaskCfg

PALM_DOWN = wp.quat_from_axis_angle(
    wp.vec3(1.0, 0.0, 0.0), np.pi
)  # wrist +z -> world -z, wrist +x -> world +x


@dataclass
class Scene:
    """The finalized model plus the per-world index tables the environment needs (numpy, global indices)."""

    model: newton.Model
    hands: list  # HandInstance of world 0 of each group (template indices)
    spec: object  # HandSpec
    object_names: list[str]  # one per group
    world_object: np.ndarray  # [N] index into object_names
    tip_body: np.ndarray  # [N,5] body index, -1 = empty slot
    tactile_body: list[list[list[int]]]  # [N][5] body indices
    object_body: np.ndarray  # [N]
    hand_art: np.ndarray  # [N] articulation index of the hand
    wrist_pose: np.ndarray  # [N,7] world pose of the wrist frame
    objects: list  # ObjectInstance of each group (template indices)
    ref_point: np.ndarray  # [N,3] m, object body frame (reward distance target)
    tip_target: np.ndarray  # [N,5,3] m, object body frame (per-fingertip targets)
    object_radius: np.ndarray  # [N] m
    object_top: np.ndarray  # [N] m above the table
    is_free: bool  # Rotate Object: FREE joint (7 coords) instead of a revolute angle
    hand_coord: int  # first hand coordinate inside a world
    hand_dof: int  # first hand DOF inside a world
    obj_coord: int  # first object coordinate inside a world
    obj_dof: int  # first object DOF inside a world
    coords_per_world: int
    dofs_per_world: int


def meshify_primitives(builder: newton.ModelBuilder, shapes) -> None:
    """Turn primitive colliders into convex meshes in place (same geometry, mass untouched).

    SolverMuJoCo pads worlds with differing *mesh* counts but needs primitives to match one-to-one across
    worlds, so heterogeneous objects (a knurled cap here, a smooth one there) must be meshes.
    """
    import trimesh

    G = newton.GeoType
    for i in shapes:
        t, sc = builder.shape_type[i], builder.shape_scale[i]
        if t == G.BOX:
            m = trimesh.creation.box(extents=[2 * sc[0], 2 * sc[1], 2 * sc[2]])
        elif t == G.CYLINDER:
            m = trimesh.creation.cylinder(radius=sc[0], height=2 * sc[1], sections=24)
        elif t == G.CAPSULE:
            m = trimesh.creation.capsule(height=2 * sc[1], radius=sc[0], count=[6, 6])
        elif t in (G.SPHERE, G.ELLIPSOID):
            m = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
            m.apply_scale([sc[0]] * 3 if t == G.SPHERE else list(sc))
        else:
            continue
        _set_convex_mesh(builder, i, m)


def _set_convex_mesh(builder: newton.ModelBuilder, i: int, m) -> None:
    """Make shape ``i`` the convex mesh ``m`` (a trimesh in the shape frame); pose, mass, contact kept."""
    from newton._src.geometry.utils import compute_shape_radius

    G = newton.GeoType
    mesh = newton.Mesh(np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int32).reshape(-1))
    builder.shape_type[i] = G.CONVEX_MESH
    builder.shape_source[i] = mesh
    builder.shape_scale[i] = (1.0, 1.0, 1.0)
    builder.shape_collision_radius[i] = compute_shape_radius(G.CONVEX_MESH, (1.0, 1.0, 1.0), mesh)


def capsule_hull_points(radius: float, half_height: float, around: int = 12) -> np.ndarray:
    """[74, 3] m: vertices of a convex hull that approximates a z-axis capsule (``radius``, ``half_height``).

    Rings of ``around`` points at latitudes 0, 0.5 and 1.0 rad on both hemispheres plus the two poles, all
    pushed out by 3 % of the radius so the facets straddle the true surface: for the LEAP pad (r 1.05 cm) the
    hull lies within -0.36 / +0.32 mm of the capsule (tests/tasks/test_scene.py).
    """
    k = 1.03 * radius
    a = 2.0 * np.pi * np.arange(around) / around
    pts = [(0.0, 0.0, -half_height - k), (0.0, 0.0, half_height + k)]
    for lat in (0.0, 0.5, 1.0):
        for side in (-1.0, 1.0):
            z = side * (half_height + k * np.sin(lat))
            pts += [(k * np.cos(lat) * np.cos(t), k * np.cos(lat) * np.sin(t), z) for t in a]
    return np.asarray(pts, dtype=np.float32)


def meshify_capsules(builder: newton.ModelBuilder, shapes) -> int:
    """Turn the capsule colliders among ``shapes`` into convex hulls in place (``SimCfg.lean_colliders``).

    Pose, mass and contact settings are kept; returns how many were converted.
    """
    import trimesh

    done = 0
    for i in shapes:
        if builder.shape_type[i] != newton.GeoType.CAPSULE:
            continue
        sc = builder.shape_scale[i]  # (radius, half height, -)
        hull = trimesh.convex.convex_hull(capsule_hull_points(float(sc[0]), float(sc[1])))
        _set_convex_mesh(builder, i, hull)
        done += 1
    return done


def meshify_boxes(builder: newton.ModelBuilder, shapes) -> int:
    """Turn the box colliders among ``shapes`` into 8-vertex convex meshes in place (``SimCfg.box_hulls``).

    Same geometry, pose, mass and contact settings; returns how many were converted.
    """
    boxes = [i for i in shapes if builder.shape_type[i] == newton.GeoType.BOX]
    meshify_primitives(builder, boxes)
    return len(boxes)


def apply_hand_collider_options(builder: newton.ModelBuilder, shapes, sim) -> None:
    """The hand's colliders (``shapes``) as ``sim`` (a ``SimCfg``) asks: capsules as hulls with
    ``lean_colliders``, boxes as hulls with ``box_hulls``. Shared by the task scenes and the static load."""
    if sim.lean_colliders:
        meshify_capsules(builder, shapes)
    if sim.box_hulls:
        meshify_boxes(builder, shapes)


def _mean_tip_in_wrist(spec, q=None) -> np.ndarray:
    """Mean active fingertip point [3] m, wrist frame, at joints ``q`` (default mid-range = action 0); FK of
    the hand."""
    from dexmani_warp.hands.loader import posed_hand

    q_mid = 0.5 * (np.asarray(spec.joint_lower) + np.asarray(spec.joint_upper)) if q is None else q
    _, inst, bq = posed_hand(spec, q_mid)
    r2w = wp.transform(wp.vec3(*spec.root_to_wrist[:3]), wp.quat(*spec.root_to_wrist[3:]))
    root = wp.transform(wp.vec3(*bq[inst.root_body, :3]), wp.quat(*bq[inst.root_body, 3:]))
    w_inv = wp.transform_inverse(wp.transform_multiply(root, r2w))
    pts = []
    for s_, body in enumerate(inst.fingertip_body):
        if body < 0:
            continue
        xb = wp.transform(wp.vec3(*bq[body, :3]), wp.quat(*bq[body, 3:]))
        p = wp.transform_point(xb, wp.vec3(*(spec.fingertip_offsets[s_] or (0.0, 0.0, 0.0))))
        pts.append(np.array(wp.transform_point(w_inv, p)))
    return np.mean(pts, axis=0)


def _filter_fixed_bases_from_ground(builder, ground: int, base_bodies: np.ndarray) -> None:
    """No collision pairs between the table and the objects' fixed bases (bottle, faucet base).

    Both are immovable: SolverMuJoCo drops their contacts anyway, but Newton's narrow phase would still
    compute them every pass (≈ 4 per world on Unscrew Cap). ``base_bodies`` [N]: global body index per world
    (a negative entry, a free object, has none).
    """
    wanted = set((base_bodies[base_bodies >= 0]).tolist())
    if not wanted:
        return
    for s, body in enumerate(builder.shape_body):
        if body in wanted:
            builder.add_shape_collision_filter_pair(s, ground)


def _apply_hand_options(builder: newton.ModelBuilder, inst, drive: dict | None, gravity: bool) -> None:
    """The hand's drive (``drive``: per-joint stiffness, damping, effort_limit, armature, as
    ``hands.drive.vtdexmanip_drive`` gives; None = the USD's) and, with ``gravity`` off, MuJoCo's gravity
    compensation on every hand body (gravcomp 1: VTDexManip's hand has gravity disabled)."""
    if drive is not None:
        for k in range(inst.spec.num_dofs):
            d = inst.dof_offset + k
            builder.joint_target_ke[d] = drive["stiffness"][k]
            builder.joint_target_kd[d] = drive["damping"][k]
            builder.joint_effort_limit[d] = drive["effort_limit"][k]
            builder.joint_armature[d] = drive["armature"][k]
    if not gravity:
        values = builder.custom_attributes["mujoco:gravcomp"].values
        for b in range(inst.body_offset, inst.body_offset + inst.body_count):
            values[b] = 1.0


def build_scene(cfg: TaskCfg, entries: list) -> Scene:
    """Build the model: ``cfg.num_envs`` worlds, manifest entry ``entries[k]`` in one block of worlds."""
    from dexmani_warp.hands import add_hand, load_hand
    from dexmani_warp.objects.loader import add_object

    spec = load_hand(cfg.hand)
    tip_c = _mean_tip_in_wrist(spec)
    # TaskCfg.hand_placement "vtdexmanip" on cap and faucet: the flat hand (every joint 0) above the object
    above = cfg.hand_placement == "vtdexmanip" and cfg.task in ("cap", "faucet")
    if above:
        tip_c = _mean_tip_in_wrist(spec, np.clip(0.0, spec.joint_lower, spec.joint_upper))
    drive = None
    if cfg.hand_drive == "vtdexmanip":
        from dexmani_warp.hands.drive import vtdexmanip_drive

        drive = vtdexmanip_drive(spec)
    n, k = cfg.num_envs, len(entries)
    if k == 0:
        raise ValueError(f"task {cfg.task!r}: no objects in split {cfg.split!r}")
    counts = np.bincount(np.arange(n) * k // n, minlength=k)
    r2w = wp.transform(wp.vec3(*spec.root_to_wrist[:3]), wp.quat(*spec.root_to_wrist[3:]))
    main = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(main)
    main.default_shape_cfg.gap = cfg.sim.contact_gap
    main.default_shape_cfg.mu = cfg.sim.friction
    hands, placed, wrists, layouts = [], [], [], set()
    for entry, count in zip(entries, counts):
        if count == 0:
            continue
        t = newton.ModelBuilder()
        newton.solvers.SolverMuJoCo.register_custom_attributes(t)
        t.default_shape_cfg.gap = cfg.sim.contact_gap
        t.default_shape_cfg.mu = cfg.sim.friction
        obj = add_object(t, entry, wp.transform_identity())
        meshify_primitives(t, obj.shapes)
        # wrist palm down (wrist +x -> world +x, +y -> -y, +z -> -z). "pregrasp": at action 0 (mid-range
        # joints) the mean fingertip sits on the object's axis at mid-height of the moving part, and the palm
        # plane stays >= palm_clearance above the object's top. "vtdexmanip": the flat hand's mean fingertip
        # placement_height above the top and placement_overhang past the rim, on the axis across the fingers
        wy = entry.body_pos[1] + tip_c[1]
        if above:
            wx = entry.body_pos[0] + entry.radius + cfg.placement_overhang - tip_c[0]
            wz = entry.top_z + cfg.placement_height + tip_c[2]
        else:
            wx = entry.body_pos[0] - tip_c[0]
            wz = max(entry.top_z + cfg.palm_clearance, entry.top_z - 0.5 * entry.height + tip_c[2])
        wrist = wp.transform(wp.vec3(wx, wy, wz), PALM_DOWN)
        root = wp.transform_multiply(wrist, wp.transform_inverse(r2w))
        first_hand_shape = t.shape_count
        hands.append(add_hand(t, spec, xform=root))
        _apply_hand_options(t, hands[-1], drive, cfg.hand_gravity)
        apply_hand_collider_options(t, range(first_hand_shape, t.shape_count), cfg.sim)
        placed.append(obj)
        main.replicate(t, int(count))
        wrists += [np.array(wrist, dtype=np.float32)] * int(count)
        layouts.add(
            (t.body_count, t.joint_coord_count, t.joint_dof_count, obj.joint_coord, hands[-1].coord_offset)
        )
        tmpl = t
    if len(layouts) != 1:  # index tables below assume one world layout (also what SolverMuJoCo requires)
        raise ValueError(
            f"{cfg.task}/{cfg.split}: objects give different world layouts "
            f"(bodies, coords, dofs, object coord, hand coord): {sorted(layouts)}"
        )
    ground = main.add_ground_plane()
    bodies_pw = tmpl.body_count
    base = np.arange(n) * bodies_pw
    obj_of_world = np.repeat(np.arange(len(placed)), counts[counts > 0])
    if cfg.sim.filter_fixed_bases:
        fixed = np.array([placed[i].base_body for i in obj_of_world])
        _filter_fixed_bases_from_ground(main, ground, np.where(fixed >= 0, base + fixed, -1))
    model = main.finalize(device=cfg.device)

    grp = [hands[i] for i in obj_of_world]
    tip_body = np.array(
        [[b + base[w] if b >= 0 else -1 for b in h.fingertip_body] for w, h in enumerate(grp)]
    )
    tactile = [[[b + base[w] for b in bodies] for bodies in h.tactile_body] for w, h in enumerate(grp)]
    obj_body = np.array([o.body for o in placed])
    arts_pw = model.articulation_count // n
    h0 = hands[0]
    return Scene(
        model=model,
        hands=hands,
        spec=spec,
        object_names=[e.name for e, c in zip(entries, counts) if c > 0],
        world_object=obj_of_world,
        tip_body=tip_body,
        tactile_body=tactile,
        object_body=obj_body[obj_of_world] + base,
        hand_art=np.arange(n) * arts_pw + h0.articulation,
        wrist_pose=np.stack(wrists),
        objects=placed,
        ref_point=np.array([placed[i].ref_point for i in obj_of_world], dtype=np.float32),
        tip_target=np.array([placed[i].fingertip_targets for i in obj_of_world], dtype=np.float32),
        object_radius=np.array([placed[i].radius for i in obj_of_world], dtype=np.float32),
        object_top=np.array([placed[i].top_z for i in obj_of_world], dtype=np.float32),
        is_free=placed[0].is_free,
        hand_coord=h0.coord_offset,
        hand_dof=h0.dof_offset,
        obj_coord=placed[0].joint_coord,
        obj_dof=placed[0].joint_dof,
        coords_per_world=model.joint_coord_count // n,
        dofs_per_world=model.joint_dof_count // n,
    )
