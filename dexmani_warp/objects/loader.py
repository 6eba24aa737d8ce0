"""Load split manifests and add objects to a Newton ``ModelBuilder``.

Each USD file is parsed once into a template builder (cached per file, contact gap and solver attributes)
and copied with ``ModelBuilder.add_builder``, so thousands of heterogeneous worlds build quickly::

    b = newton.ModelBuilder(); newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    b.default_shape_cfg.gap = 0.01
    entries = load_manifest("cap", "seen")
    for w in range(N):
        b.begin_world(); add_hand(b, spec, xform=...)
        obj = add_object(b, entries[w % len(entries)], wp.transform((0, 0, table_z), wp.quat_identity()))
        b.end_world()
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import warp as wp

from .manifest import ManifestEntry, manifest_path, read_manifest

_TEMPLATES: dict[tuple, object] = {}


@dataclass(frozen=True)
class ObjectInstance:
    """Where an added object lives inside the builder it was added to (global builder indices).

    ``body``: moving body (cap, handle, free object); ``base_body``: fixed base or -1. ``joint``: the revolute
    joint (jointed objects) or the FREE joint (rotate objects); ``joint_coord`` / ``joint_dof``: its first
    index into ``joint_q`` / ``joint_qd`` (a revolute angle in rad is ``joint_q[joint_coord]``).
    ``axis`` [3]: rotation axis in the object frame (positive = task turn sense); ``axis_world`` [3] the same
    in the world at rest. ``xform`` [7] (px, py, pz, qx, qy, qz, qw): object frame in the world.
    ``ref_point`` [3] and ``fingertip_targets`` [5, 3]: body frame, m. ``radius``, ``height``, ``top_z`` m as
    in :class:`ManifestEntry`. ``shapes``: range of the object's shape indices; ``body_shapes`` the moving
    body's colliders among them.
    """

    entry: ManifestEntry
    body: int
    base_body: int
    joint: int
    joint_coord: int
    joint_dof: int
    is_free: bool
    axis: np.ndarray
    axis_world: np.ndarray
    xform: np.ndarray
    ref_point: np.ndarray
    fingertip_targets: np.ndarray
    radius: float
    height: float
    top_z: float
    shapes: range
    body_shapes: tuple[int, ...]
    body_label: str


def load_manifest(task: str, split: str, root: str | Path | None = None) -> list[ManifestEntry]:
    """Entries of ``assets_usd/objects/<task>/<split>/manifest.json`` (``root`` overrides the objects dir)."""
    path = manifest_path(task, split, Path(root) if root else None)
    entries = read_manifest(path)
    for e in entries:
        if not e.usd_path.exists():
            raise FileNotFoundError(f"{path}: object {e.name!r} refers to missing {e.usd_path}")
    return entries


def _template(builder, usd_path: Path):
    import newton

    cfg = builder.default_shape_cfg
    mujoco = any(k.startswith("mujoco:") for k in builder.custom_attributes)
    cfg_key = tuple(
        sorted((k, v) for k, v in vars(cfg).items() if isinstance(v, (int, float, str, type(None))))
    )
    key = (str(usd_path), usd_path.stat().st_mtime_ns, cfg_key, builder.rigid_gap, mujoco, builder.up_axis)
    tmpl = _TEMPLATES.get(key)
    if tmpl is None:
        tmpl = newton.ModelBuilder(up_axis=builder.up_axis)
        if mujoco:
            newton.solvers.SolverMuJoCo.register_custom_attributes(tmpl)
        tmpl.default_shape_cfg = copy.copy(cfg)  # contact gap, margin, stiffness: the caller's
        tmpl.rigid_gap = builder.rigid_gap
        tmpl.add_usd(str(usd_path))
        if tmpl.body_count == 0:
            raise ValueError(f"{usd_path}: no rigid body was loaded")
        _TEMPLATES[key] = tmpl
    return tmpl


def add_object(
    builder, entry: ManifestEntry, xform=None, *, label_prefix: str | None = None
) -> ObjectInstance:
    """Add ``entry``'s object to ``builder`` (in its current world) with its object frame at ``xform``.

    ``xform``: ``wp.transform`` or 7 floats (px, py, pz, qx, qy, qz, qw), world frame; default identity.
    Jointed objects come with their base fixed to the world; rotate objects get a FREE joint.
    """
    xf = wp.transform_identity() if xform is None else wp.transform(*xform)
    tmpl = _template(builder, Path(entry.usd_path))
    body0, joint0, shape0 = builder.body_count, builder.joint_count, builder.shape_count
    cw = builder.current_world
    tmpl.gravity = builder.world_gravity[cw] if 0 <= cw < len(builder.world_gravity) else builder.gravity
    builder.add_builder(tmpl, xform=xf, label_prefix=label_prefix)

    labels = [lbl.rsplit("/", 2)[-2:] for lbl in builder.body_label[body0:]]
    names = ["/".join(p) for p in labels]
    body = body0 + names.index("object/body")
    base = body0 + names.index("object/base") if "object/base" in names else -1
    joint = next(j for j in range(joint0, builder.joint_count) if builder.joint_child[j] == body)
    is_free = builder.joint_type[joint] == int(_joint_type("FREE"))
    if not is_free and builder.joint_type[joint] != int(_joint_type("REVOLUTE")):
        raise ValueError(f"{entry.usd_path}: moving body joint has type {builder.joint_type[joint]}")

    axis = np.asarray(entry.axis, dtype=np.float64)
    q = np.asarray(xf.q, dtype=np.float64)
    axis_world = _rotate(q, axis)
    shapes = range(shape0, builder.shape_count)
    return ObjectInstance(
        entry=entry,
        body=body,
        base_body=base,
        joint=joint,
        joint_coord=int(builder.joint_q_start[joint]),
        joint_dof=int(builder.joint_qd_start[joint]),
        is_free=bool(is_free),
        axis=axis,
        axis_world=axis_world,
        xform=np.asarray([*xf.p, *xf.q], dtype=np.float64),
        ref_point=np.asarray(entry.ref_point, dtype=np.float64),
        fingertip_targets=np.asarray(entry.fingertip_targets, dtype=np.float64),
        radius=entry.radius,
        height=entry.height,
        top_z=entry.top_z,
        shapes=shapes,
        body_shapes=tuple(s for s in shapes if builder.shape_body[s] == body),
        body_label=builder.body_label[body],
    )


def _joint_type(name: str):
    import newton

    return getattr(newton.JointType, name)


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate ``v`` [3] by the (x, y, z, w) quaternion ``q``."""
    u, w = q[:3], q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)
