"""Load a hand USD as a `HandSpec` and add it to a Newton `ModelBuilder` with drives from its metadata.

    spec = load_hand("leap")                      # or a path to any converted .usda
    inst = add_hand(builder, spec, xform=wp.transform((0, 0, 0.3), wp.quat_identity()))

Built-in hands resolve to ``assets_usd/hands/<name>.usda`` next to the package (``$DEXMANI_ASSETS`` overrides
the ``assets_usd`` folder).
"""

from __future__ import annotations

import math
import os

import numpy as np

from .registry import BUILTIN
from .spec import FINGER_SLOTS, HandInstance, HandSpec

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def assets_dir() -> str:
    """The ``assets_usd`` folder (``$DEXMANI_ASSETS`` or ``<repo>/assets_usd``)."""
    return os.environ.get("DEXMANI_ASSETS", os.path.join(REPO_ROOT, "assets_usd"))


def builtin_usd_path(name: str) -> str:
    return os.path.join(assets_dir(), "hands", f"{name}.usda")


def _field(md: dict, key: str, path: str):
    if key not in md:
        raise ValueError(f"{path}: dexmani metadata has no field '{key}'")
    return md[key]


def _floats(md: dict, key: str, path: str, n: int | None = None) -> tuple[float, ...]:
    vals = tuple(float(v) for v in _field(md, key, path))
    if n is not None and len(vals) != n:
        raise ValueError(f"{path}: dexmani field '{key}' has {len(vals)} values, expected {n}")
    return vals


def load_hand(name_or_path: str) -> HandSpec:
    """`HandSpec` of a built-in hand name or of a converted hand ``.usda`` path (joint limits in rad)."""
    from pxr import Usd, UsdPhysics

    path = builtin_usd_path(name_or_path) if name_or_path in BUILTIN else name_or_path
    if not os.path.isfile(path):
        hint = " (run `python -m dexmani_warp.hands.build_assets`)" if name_or_path in BUILTIN else ""
        known = ", ".join(sorted(BUILTIN))
        raise FileNotFoundError(f"hand {name_or_path!r}: no file {path}{hint}; built-in hands: {known}")
    stage = Usd.Stage.Open(path)
    if stage is None:
        raise ValueError(f"{path}: cannot open as USD")
    root = stage.GetDefaultPrim()
    if not root or "dexmani" not in root.GetCustomData():
        raise ValueError(
            f"{path}: default prim has no 'dexmani' customData (convert with dexmani_warp.convert_urdf)"
        )
    md = dict(root.GetCustomData()["dexmani"])
    names = tuple(str(n) for n in _field(md, "joint_names", path))
    d = len(names)
    lower, upper, mimic = [], [], {}
    for n in names:
        prim = stage.GetPrimAtPath(root.GetPath().AppendChild("joints").AppendChild(n))
        if not prim:
            raise ValueError(f"{path}: dexmani joint_names lists '{n}', but there is no joint prim {n}")
        is_rev = prim.IsA(UsdPhysics.RevoluteJoint)
        if not (is_rev or prim.IsA(UsdPhysics.PrismaticJoint)):
            raise ValueError(
                f"{path}: joint '{n}' is a {prim.GetTypeName()}, expected a revolute/prismatic joint"
            )
        scale = math.pi / 180.0 if is_rev else 1.0
        lo = prim.GetAttribute("physics:lowerLimit").Get()
        hi = prim.GetAttribute("physics:upperLimit").Get()
        finite = lo is not None and hi is not None and math.isfinite(lo) and math.isfinite(hi)
        lower.append(lo * scale if finite else -math.pi)
        upper.append(hi * scale if finite else math.pi)
        rel = prim.GetRelationship("newton:mimicJoint")
        if rel and rel.GetTargets():
            c0 = prim.GetAttribute("newton:mimicCoef0").Get() or 0.0
            c1 = prim.GetAttribute("newton:mimicCoef1").Get()
            mimic[n] = (rel.GetTargets()[0].name, float(c0) * scale, float(1.0 if c1 is None else c1))

    tips = tuple(str(t) or None for t in _field(md, "fingertip_bodies", path))
    offs_raw = list(_field(md, "fingertip_offsets", path))
    tactile_md = dict(_field(md, "tactile_bodies", path))
    if len(tips) != 5 or len(offs_raw) != 5:
        raise ValueError(
            f"{path}: fingertip_bodies/fingertip_offsets need 5 slots ({', '.join(FINGER_SLOTS)})"
        )
    for t in [t for t in tips if t] + [str(_field(md, "root_body", path))]:
        if not stage.GetPrimAtPath(root.GetPath().AppendChild(t)):
            raise ValueError(f"{path}: dexmani metadata names body '{t}', which is not a link prim")
    offsets = tuple(
        (float(o[0]), float(o[1]), float(o[2])) if t is not None else None for t, o in zip(tips, offs_raw)
    )
    return HandSpec(
        name=str(_field(md, "name", path)),
        usd_path=os.path.abspath(path),
        root_body=str(md["root_body"]),
        joint_names=names,
        joint_lower=tuple(lower),
        joint_upper=tuple(upper),
        default_q=_floats(md, "default_q", path, d),
        stiffness=_floats(md, "stiffness", path, d),
        damping=_floats(md, "damping", path, d),
        effort_limit=_floats(md, "effort_limit", path, d),
        armature=_floats(md, "armature", path, d),
        fingertip_bodies=tips,
        fingertip_offsets=offsets,
        tactile_bodies=tuple(tuple(str(b) for b in tactile_md.get(s, ())) for s in FINGER_SLOTS),
        root_to_wrist=_floats(md, "root_to_wrist", path, 7),
        mimic=mimic,
        limit_ke=_floats(md, "limit_ke", path, d) if "limit_ke" in md else None,
        limit_kd=_floats(md, "limit_kd", path, d) if "limit_kd" in md else None,
    )


def _index_by_name(labels: list[str], start: int, stop: int) -> dict[str, int]:
    """Map the last path element of the builder labels in [start, stop) to their index."""
    return {labels[i].rsplit("/", 1)[-1]: i for i in range(start, stop)}


def add_hand(
    builder,
    spec: HandSpec,
    xform=None,
    label: str | None = None,
    *,
    floating: bool = False,
    self_collisions: bool = False,
) -> HandInstance:
    """Add ``spec``'s USD to a `newton.ModelBuilder` (fixed base unless ``floating``), with PD position
    drives, armature, effort limits and joint-limit gains from the metadata, and joint_q = target =
    ``default_q``.

    Shapes take the builder's ``default_shape_cfg`` (set its ``gap`` to ~0.01 m). ``label`` replaces the
    USD root path in the labels of the new bodies, joints and shapes. Returns the builder indices.
    """
    import newton

    b0, j0, d0, c0 = (
        builder.body_count,
        builder.joint_count,
        builder.joint_dof_count,
        builder.joint_coord_count,
    )
    a0, s0 = builder.articulation_count, builder.shape_count
    builder.add_usd(
        spec.usd_path,
        xform=xform,
        floating=floating,
        enable_self_collisions=self_collisions,
        load_visual_shapes=False,
    )
    bodies = _index_by_name(builder.body_label, b0, builder.body_count)
    joints = _index_by_name(builder.joint_label, j0, builder.joint_count)
    dof_extra = 6 if floating else 0
    for k, n in enumerate(spec.joint_names):
        if n not in joints:
            raise ValueError(f"{spec.usd_path}: joint '{n}' was not created by add_usd")
        j = joints[n]
        d = builder.joint_qd_start[j]
        if d != d0 + dof_extra + k:
            raise ValueError(
                f"{spec.usd_path}: joint '{n}' got DOF {d - d0}, metadata order expects {dof_extra + k}"
            )
        c = builder.joint_q_start[j]
        builder.joint_target_ke[d] = spec.stiffness[k]
        builder.joint_target_kd[d] = spec.damping[k]
        builder.joint_armature[d] = spec.armature[k]
        if spec.limit_ke is not None:
            builder.joint_limit_ke[d] = spec.limit_ke[k]
        if spec.limit_kd is not None:
            builder.joint_limit_kd[d] = spec.limit_kd[k]
        builder.joint_effort_limit[d] = spec.effort_limit[k]
        builder.joint_target_mode[d] = int(
            newton.JointTargetMode.POSITION if spec.stiffness[k] > 0 else newton.JointTargetMode.NONE
        )
        builder.joint_q[c] = spec.default_q[k]
        builder.joint_target_q[c] = spec.default_q[k]
    if label is not None:
        root_prefix = builder.body_label[bodies[spec.root_body]].rsplit("/", 1)[0]
        for labels, start, stop in (
            (builder.body_label, b0, builder.body_count),
            (builder.joint_label, j0, builder.joint_count),
            (builder.shape_label, s0, builder.shape_count),
        ):
            for i in range(start, stop):
                if labels[i].startswith(root_prefix):
                    labels[i] = label + labels[i][len(root_prefix) :]

    def body(n: str) -> int:
        if n not in bodies:
            raise ValueError(f"{spec.usd_path}: body '{n}' was not created by add_usd")
        return bodies[n]

    return HandInstance(
        spec=spec,
        body_offset=b0,
        body_count=builder.body_count - b0,
        joint_offset=j0,
        joint_count=builder.joint_count - j0,
        dof_offset=d0 + dof_extra,
        coord_offset=c0 + (7 if floating else 0),
        root_body=body(spec.root_body),
        fingertip_body=tuple(body(t) if t is not None else -1 for t in spec.fingertip_bodies),
        tactile_body=tuple(tuple(body(t) for t in ts) for ts in spec.tactile_bodies),
        articulation=a0,
    )


def posed_hand(spec: HandSpec, q) -> tuple:
    """The hand alone at the origin with joints ``q`` [D] rad -> (model, HandInstance, body_q [bodies, 7]):
    forward kinematics on the CPU, for placement and measurement of a pose."""
    import newton
    import warp as wp

    b = newton.ModelBuilder()
    inst = add_hand(b, spec, xform=wp.transform_identity())
    for k, v in enumerate(q):
        b.joint_q[inst.coord_offset + k] = float(v)
    m = b.finalize(device="cpu")
    s = m.state()
    newton.eval_fk(m, m.joint_q, m.joint_qd, s)
    return m, inst, s.body_q.numpy()


def wrist_transform(spec: HandSpec) -> np.ndarray:
    """[4, 4] pose of the wrist frame in the root-link frame (from ``root_to_wrist``)."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, 3] = spec.root_to_wrist[:3]
    T[:3, :3] = Rotation.from_quat(spec.root_to_wrist[3:]).as_matrix()
    return T
