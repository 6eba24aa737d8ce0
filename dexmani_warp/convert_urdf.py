"""URDF -> USD (UsdPhysics articulation + dexmani hand metadata).

    python -m dexmani_warp.convert_urdf hand.urdf --out hand.usda --name myhand \\
        --fingertips thumb=th_tip,index=if_tip,middle=mf_tip,ring=rf_tip --wrist-link palm

A built-in hand (``--name leap|allegro|shadow|xhand`` on its authored URDF) takes its metadata from
`dexmani_warp.hands.registry`; flags override it. Errors name the file and element and leave no output.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings

import numpy as np
from scipy.spatial.transform import Rotation

from dexmani_warp.cli import add_out, run_main
from dexmani_warp.hands.registry import BUILTIN, HandMeta, per_joint
from dexmani_warp.hands.spec import FINGER_SLOTS
from dexmani_warp.hands.urdf_model import ConversionError, Robot, read_urdf
from dexmani_warp.hands.usd_writer import build_stage, usd_name, write_usda

SCHEMA_VERSION = 1


def _check_link(robot: Robot, link: str, flag: str) -> None:
    if link not in robot.links:
        raise ConversionError(
            f"{robot.path}: {flag} names link '{link}', which is not in the URDF "
            f"(links: {', '.join(robot.links)})"
        )


def _root_to_link(robot: Robot, link: str, flag: str) -> np.ndarray:
    """Pose [4, 4] of ``link`` in the root frame; the path must be fixed joints only (rigid with the root)."""
    cur = link
    while cur != robot.root:
        j = next(j for j in robot.joints if j.child == cur)
        if j.type != "fixed":
            raise ConversionError(
                f"{robot.path}: {flag} '{link}' moves with joint '{j.name}'; use a rigid link"
            )
        cur = j.parent
    return robot.link_poses()[link]


def newton_usd_order(robot: Robot) -> list:
    """Joints in the order Newton's ``add_usd`` creates them: depth-first from the root, siblings sorted by
    USD joint name (its importer reads joint prims in path order). This is the DOF order of the hand."""
    out = []

    def visit(link: str) -> None:
        for j in sorted((j for j in robot.joints if j.parent == link), key=lambda j: usd_name(j.name)):
            out.append(j)
            visit(j.child)

    visit(robot.root)
    return out


def hand_metadata(robot: Robot, meta: HandMeta) -> tuple[dict, dict]:
    """The ``dexmani`` customData dict and the drive table for `build_stage`."""
    for slot in list(meta.fingertips) + list(meta.tactile) + list(meta.pad_offsets):
        if slot not in FINGER_SLOTS:
            raise ConversionError(
                f"{robot.path}: unknown finger slot '{slot}' (slots: {', '.join(FINGER_SLOTS)})"
            )
    for slot, link in meta.fingertips.items():
        _check_link(robot, link, f"--fingertips {slot}")
    for slot, links in meta.tactile.items():
        for link in links:
            _check_link(robot, link, f"--tactile {slot}")
    _check_link(robot, meta.wrist_link, "--wrist-link")
    T_link = _root_to_link(robot, meta.wrist_link, "--wrist-link")
    T_w = np.eye(4)
    T_w[:3, 3] = meta.wrist_pose[:3]
    T_w[:3, :3] = Rotation.from_quat(meta.wrist_pose[3:]).as_matrix()
    T = T_link @ T_w
    qw = Rotation.from_matrix(T[:3, :3]).as_quat()
    if qw[3] < 0:
        qw = -qw
    root_to_wrist = [float(v) for v in (*T[:3, 3], *qw)]

    moving = [j for j in newton_usd_order(robot) if j.type != "fixed"]
    names = [j.name for j in moving]
    for jn in meta.default_q:
        if jn not in names:
            raise ConversionError(
                f"{robot.path}: --default-q names joint '{jn}', which is not a movable joint"
            )
    try:
        kp = per_joint(meta.kp, names, "kp")
        kd = per_joint(meta.kd, names, "kd")
        arm = per_joint(meta.armature, names, "armature")
    except ValueError as e:
        raise ConversionError(f"{robot.path}: {e}") from e
    default_q, lower, upper, effort, drives = [], [], [], [], {}
    for k, j in enumerate(moving):
        lo, hi = (j.lower, j.upper) if math.isfinite(j.lower) else (-math.pi, math.pi)
        q0 = float(np.clip(meta.default_q.get(j.name, 0.0), lo, hi))
        eff = float(meta.effort) if meta.effort is not None else j.effort
        default_q.append(q0)
        lower.append(lo)
        upper.append(hi)
        effort.append(eff if math.isfinite(eff) else 1e6)
        if j.mimic is None:
            drives[j.name] = {"kp": kp[k], "kd": kd[k], "armature": arm[k], "effort": eff, "target": q0}
        else:
            kp[k] = kd[k] = 0.0
    tips = [usd_name(meta.fingertips[s]) if s in meta.fingertips else "" for s in FINGER_SLOTS]
    offsets = [tuple(meta.pad_offsets.get(s, (0.0, 0.0, 0.0))) for s in FINGER_SLOTS]
    tactile = {
        s: [usd_name(x) for x in meta.tactile.get(s, (meta.fingertips[s],) if s in meta.fingertips else ())]
        for s in FINGER_SLOTS
    }
    md = {
        "schema_version": SCHEMA_VERSION,
        "name": meta.name,
        "source_urdf": os.path.basename(robot.path),
        "root_body": usd_name(robot.root),
        "joint_names": [usd_name(n) for n in names],
        "default_q": default_q,
        "stiffness": kp,
        "damping": kd,
        "effort_limit": effort,
        "armature": arm,
        "limit_ke": [float(meta.limit_ke)] * len(names),
        "limit_kd": [float(meta.limit_kd)] * len(names),
        "fingertip_bodies": tips,
        "fingertip_offsets": offsets,
        "tactile_bodies": tactile,
        "root_to_wrist": root_to_wrist,
        "action_scaling": "joint_limits",
    }
    if meta.description:
        md["description"] = meta.description
    return md, drives


def convert(
    urdf: str,
    out: str,
    meta: HandMeta,
    *,
    mesh_mode: str = "coacd",
    package_dirs: dict[str, str] | None = None,
    skip_missing_meshes: bool = False,
) -> str:
    """Convert ``urdf`` to ``out`` (.usda) with hand metadata ``meta``; returns ``out``.

    Raises `ConversionError` (naming the file and element) and writes nothing on bad input. With
    ``skip_missing_meshes`` colliders whose mesh file is missing are dropped with a warning.
    """
    if not out.endswith(".usda"):
        raise ConversionError(f"{out}: output must be a .usda file")
    robot = read_urdf(urdf, package_dirs, skip_missing_meshes=skip_missing_meshes)
    for msg in robot.skipped:
        warnings.warn(f"{urdf}: {msg}; collider dropped", stacklevel=2)
    md, drives = hand_metadata(robot, meta)
    stage = build_stage(robot, md, drives=drives, mesh_mode=mesh_mode)
    write_usda(stage, out)
    return out


def _slot_map(text: str | None, flag: str) -> dict[str, str]:
    out = {}
    for item in (text or "").split(",") if text else []:
        if "=" not in item:
            raise SystemExit(f"{flag}: expected SLOT=VALUE, got '{item}'")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _parse_floats(text: str, n: int, flag: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise SystemExit(f"{flag}: expected {n} comma-separated numbers, got '{text}'") from None
    if len(vals) != n:
        raise SystemExit(f"{flag}: expected {n} comma-separated numbers, got '{text}'")
    return vals


def meta_from_args(args: argparse.Namespace) -> HandMeta:
    """Hand metadata from the registry (built-in name) updated by the command-line flags."""
    name = args.name or os.path.splitext(os.path.basename(args.urdf))[0]
    base = BUILTIN.get(name)
    tips = _slot_map(args.fingertips, "--fingertips") or (dict(base.fingertips) if base else {})
    offsets = dict(base.pad_offsets) if base else {}
    for item in args.fingertip_offset or []:
        slot, _, v = item.partition("=")
        offsets[slot] = _parse_floats(v, 3, "--fingertip-offset")
    tactile = dict(base.tactile) if base else {}
    for item in args.tactile or []:
        slot, _, v = item.partition("=")
        tactile[slot] = tuple(x for x in v.split("+") if x)
    default_q = dict(base.default_q) if base else {}
    for item in args.default_q or []:
        j, _, v = item.partition("=")
        default_q[j] = _parse_floats(v, 1, "--default-q")[0]
    wrist_link = args.wrist_link or (base.wrist_link if base else None)
    if args.wrist_pose is not None:
        px, py, pz, r, p, y = args.wrist_pose
        wrist_pose = (px, py, pz, *Rotation.from_euler("xyz", (r, p, y)).as_quat())
    else:
        wrist_pose = base.wrist_pose if base and wrist_link == base.wrist_link else (0, 0, 0, 0, 0, 0, 1)
    if wrist_link is None:
        wrist_link = read_urdf(args.urdf, None, skip_missing_meshes=True).root
    return HandMeta(
        name=name,
        urdf=args.urdf,
        fingertips=tips,
        pad_offsets=offsets,
        wrist_link=wrist_link,
        wrist_pose=tuple(float(v) for v in wrist_pose),
        kp=args.kp if args.kp is not None else (base.kp if base else 3.0),
        kd=args.kd if args.kd is not None else (base.kd if base else 0.1),
        armature=args.armature if args.armature is not None else (base.armature if base else 1e-3),
        limit_ke=args.limit_ke if args.limit_ke is not None else (base.limit_ke if base else 1e4),
        limit_kd=args.limit_kd if args.limit_kd is not None else (base.limit_kd if base else 10.0),
        effort=args.effort if args.effort is not None else (base.effort if base else None),
        tactile=tactile,
        default_q=default_q,
        description=base.description if base else "",
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m dexmani_warp.convert_urdf",
        description="Convert a hand URDF to a UsdPhysics .usda with dexmani hand metadata (docs/hands.md).",
    )
    p.add_argument("urdf", help="input URDF file")
    add_out(p, ".usda path (written atomically)", required=True)
    p.add_argument(
        "--name", help="hand name (default: URDF file stem); a built-in name loads its registry metadata"
    )
    p.add_argument(
        "--fingertips", help="slot=link list: thumb=L,index=L,middle=L,ring=L,little=L (omit empty slots)"
    )
    p.add_argument(
        "--fingertip-offset",
        action="append",
        metavar="SLOT=X,Y,Z",
        help="pad contact point in the fingertip link frame [m]; repeat per slot (default 0,0,0)",
    )
    p.add_argument(
        "--tactile",
        action="append",
        metavar="SLOT=LINK+LINK",
        help="tactile links of a finger (default: its fingertip link); repeat per slot",
    )
    p.add_argument("--wrist-link", help="link the wrist frame is attached to (default: the root link)")
    p.add_argument(
        "--wrist-pose",
        nargs=6,
        type=float,
        metavar=("X", "Y", "Z", "R", "P", "Y"),
        help="wrist frame in --wrist-link's frame: position [m] and xyz Euler angles [rad]",
    )
    p.add_argument("--kp", type=float, help="drive stiffness for all joints [N·m/rad] (default 3)")
    p.add_argument("--kd", type=float, help="drive damping for all joints [N·m·s/rad] (default 0.1)")
    p.add_argument("--armature", type=float, help="joint armature [kg·m²] (default 1e-3)")
    p.add_argument(
        "--limit-ke", type=float, help="joint-limit stiffness for all joints [N·m/rad] (default 1e4)"
    )
    p.add_argument(
        "--limit-kd", type=float, help="joint-limit damping for all joints [N·m·s/rad] (default 10)"
    )
    p.add_argument(
        "--effort", type=float, help="effort limit for all joints [N·m] (default: URDF <limit effort>)"
    )
    p.add_argument(
        "--default-q", action="append", metavar="JOINT=RAD", help="default pose of a joint; repeat"
    )
    p.add_argument(
        "--collision-mesh",
        choices=("coacd", "convex_hull"),
        default="coacd",
        help="non-convex collision meshes: coacd decomposition (cached) or a single convex hull",
    )
    p.add_argument(
        "--skip-missing-meshes",
        action="store_true",
        help="drop colliders whose mesh file is missing (warn) instead of failing",
    )
    p.add_argument(
        "--package", action="append", metavar="PKG=DIR", help="where package://PKG/ resolves; repeat"
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    packages = dict(item.split("=", 1) for item in args.package or [])
    try:
        meta = meta_from_args(args)
        convert(
            args.urdf,
            args.out,
            meta,
            mesh_mode=args.collision_mesh,
            package_dirs=packages,
            skip_missing_meshes=args.skip_missing_meshes,
        )
    except ConversionError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
