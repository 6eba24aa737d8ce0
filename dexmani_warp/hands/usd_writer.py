"""Write a `Robot` as a UsdPhysics articulation (.usda) with the ``dexmani`` hand metadata.

Layout: ``/<name>`` (ArticulationRootAPI, customData ``dexmani``) holds one Xform per link at its pose for
q = 0 (RigidBodyAPI + MassAPI, collider prims below it with CollisionAPI) and ``/<name>/joints/<joint>``.
Joint frames follow the URDF joint frame, rotated so the joint axis is the USD joint's X axis.
UsdPhysics angular quantities are in degrees: limits [deg], drive stiffness [N·m/deg], damping
[N·m·s/deg], targets [deg]; velocity limits [deg/s]. The output is deterministic (stable prim order, no
timestamps) and written atomically (temp file + os.replace).
"""

from __future__ import annotations

import math
import re

import numpy as np
from scipy.spatial.transform import Rotation

from dexmani_warp.atomic import atomic_write_text

from .meshes import convex_parts
from .urdf_model import ConversionError, Robot

DEG = 180.0 / math.pi


def usd_name(name: str) -> str:
    """A valid USD prim name for a URDF link/joint name (``link_3.0`` -> ``link_3_0``, ``0`` -> ``_0``)."""
    out = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return "_" + out if not out or out[0].isdigit() else out


def _quat_wxyz(R: np.ndarray) -> tuple[float, float, float, float]:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    if w < 0:  # canonical sign so the output is stable
        x, y, z, w = -x, -y, -z, -w
    return tuple(0.0 if abs(v) < 1e-9 else float(v) for v in (w, x, y, z))


def _align_x_to(axis: np.ndarray) -> np.ndarray:
    """Rotation [3, 3] that maps +X onto ``axis`` (unit); identity for +X, 180° about Z for -X."""
    x = np.array([1.0, 0.0, 0.0])
    if np.allclose(axis, x, atol=1e-12):
        return np.eye(3)
    if np.allclose(axis, -x, atol=1e-12):
        return np.diag([-1.0, -1.0, 1.0])
    v = np.cross(x, axis)
    angle = math.atan2(np.linalg.norm(v), float(np.dot(x, axis)))
    return Rotation.from_rotvec(v / np.linalg.norm(v) * angle).as_matrix()


def _principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments [3] and right-handed axes [3, 3] (columns), signs chosen machine-independently."""
    inertia = 0.5 * (inertia + inertia.T)
    off = np.abs(inertia - np.diag(np.diag(inertia))).max()
    if off <= 1e-12 * max(np.abs(np.diag(inertia)).max(), 1e-30):
        return np.diag(inertia).copy(), np.eye(3)
    w, V = np.linalg.eigh(inertia)
    for k in range(3):  # largest component of each axis positive: LAPACK builds differ in eigenvector signs
        if V[np.argmax(np.abs(V[:, k])), k] < 0:
            V[:, k] = -V[:, k]
    if np.linalg.det(V) < 0:
        V[:, 2] = -V[:, 2]
    return w, V


def _set_pose(xformable, T: np.ndarray) -> None:
    from pxr import Gf, UsdGeom

    xformable.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, T[:3, 3])))
    xformable.AddOrientOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Quatd(*_quat_wxyz(T[:3, :3])))


def _metadata_dict(meta: dict):
    """Python metadata -> a VtDictionary-compatible dict with typed arrays."""
    from pxr import Gf, Vt

    out = {}
    for k, v in meta.items():
        if isinstance(v, dict):
            out[k] = _metadata_dict(v)
        elif isinstance(v, str | int | float | bool):
            out[k] = v
        elif len(v) and all(isinstance(s, str) for s in v):
            out[k] = Vt.StringArray(list(v))
        elif len(v) and all(isinstance(s, tuple | list | np.ndarray) for s in v):
            out[k] = Vt.Vec3dArray([Gf.Vec3d(*map(float, s)) for s in v])
        else:
            out[k] = Vt.DoubleArray([float(s) for s in v])
    return out


def build_stage(robot: Robot, meta: dict, *, drives: dict[str, dict], mesh_mode: str = "coacd"):
    """Author the hand in an in-memory stage.

    ``meta``: the ``dexmani`` customData (see docs/hands.md). ``drives``: joint name -> dict with ``kp``
    [N·m/rad or N/m], ``kd``, ``armature``, ``effort``, ``target`` [rad or m] for driven joints; joints not
    in it get no DriveAPI (passive or mimic followers).
    """
    import newton_usd_schemas  # noqa: F401  (registers NewtonJointAPI / NewtonMimicAPI)
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdPhysics

    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    root_name = usd_name(meta["name"])
    root = UsdGeom.Xform.Define(stage, f"/{root_name}")
    stage.SetDefaultPrim(root.GetPrim())
    UsdPhysics.ArticulationRootAPI.Apply(root.GetPrim())
    root.GetPrim().SetCustomDataByKey("dexmani", _metadata_dict(meta))

    names: dict[str, str] = {}
    for n in list(robot.links) + [j.name for j in robot.joints]:
        u = usd_name(n)
        if u in ("joints", root_name) or (u in names.values() and names.get(n) != u):
            raise ConversionError(f"{robot.path}: name '{n}' maps to USD name '{u}', which is already used")
        names[n] = u
    poses = robot.link_poses()
    body_order = [robot.root] + [j.child for j in robot.joints]
    for ln in body_order:
        link = robot.links[ln]
        x = UsdGeom.Xform.Define(stage, f"/{root_name}/{names[ln]}")
        _set_pose(x, poses[ln])
        prim = x.GetPrim()
        if names[ln] != ln:
            prim.SetCustomDataByKey("dexmani:urdf_name", ln)
        UsdPhysics.RigidBodyAPI.Apply(prim)
        mass = UsdPhysics.MassAPI.Apply(prim)
        if link.inertial is not None and link.inertial.mass > 0:
            w, V = _principal_axes(link.inertial.inertia)
            mass.CreateMassAttr(float(link.inertial.mass))
            mass.CreateCenterOfMassAttr(Gf.Vec3f(*map(float, link.inertial.com)))
            mass.CreateDiagonalInertiaAttr(Gf.Vec3f(*map(float, np.maximum(w, 0.0))))
            mass.CreatePrincipalAxesAttr(Gf.Quatf(*_quat_wxyz(V)))
        for i, c in enumerate(link.colliders):
            path = f"/{root_name}/{names[ln]}/collision_{i}"
            if c.kind == "box":
                g = UsdGeom.Cube.Define(stage, path)
                g.CreateSizeAttr(1.0)
                _set_pose(g, c.origin)
                g.AddScaleOp().Set(Gf.Vec3f(*c.size))
            elif c.kind == "sphere":
                g = UsdGeom.Sphere.Define(stage, path)
                g.CreateRadiusAttr(c.size[0])
                _set_pose(g, c.origin)
            elif c.kind in ("cylinder", "capsule"):
                g = (UsdGeom.Cylinder if c.kind == "cylinder" else UsdGeom.Capsule).Define(stage, path)
                g.CreateAxisAttr("Z")
                g.CreateRadiusAttr(c.size[0])
                g.CreateHeightAttr(c.size[1])
                _set_pose(g, c.origin)
            else:
                try:
                    parts = convex_parts(c.mesh_path, c.size, mode=mesh_mode)
                except ConversionError as e:
                    raise ConversionError(f"{robot.path}: link '{ln}' collision {i}: {e}") from e
                group = UsdGeom.Xform.Define(stage, path)
                _set_pose(group, c.origin)
                for k, (v, f) in enumerate(parts):
                    g = UsdGeom.Mesh.Define(stage, f"{path}/hull_{k}")
                    g.CreatePointsAttr([Gf.Vec3f(*map(float, p)) for p in v])
                    g.CreateFaceVertexCountsAttr([3] * len(f))
                    g.CreateFaceVertexIndicesAttr([int(t) for t in f.reshape(-1)])
                    UsdPhysics.CollisionAPI.Apply(g.GetPrim())
                    UsdPhysics.MeshCollisionAPI.Apply(g.GetPrim()).CreateApproximationAttr("convexHull")
                continue
            UsdPhysics.CollisionAPI.Apply(g.GetPrim())

    UsdGeom.Scope.Define(stage, f"/{root_name}/joints")
    jpaths = {j.name: Sdf.Path(f"/{root_name}/joints/{names[j.name]}") for j in robot.joints}
    for j in robot.joints:
        path = jpaths[j.name]
        R_align = _align_x_to(j.axis) if j.type != "fixed" else np.eye(3)
        if j.type in ("revolute", "continuous"):
            uj = UsdPhysics.RevoluteJoint.Define(stage, path)
        elif j.type == "prismatic":
            uj = UsdPhysics.PrismaticJoint.Define(stage, path)
        else:
            uj = UsdPhysics.FixedJoint.Define(stage, path)
        uj.CreateBody0Rel().SetTargets([Sdf.Path(f"/{root_name}/{names[j.parent]}")])
        uj.CreateBody1Rel().SetTargets([Sdf.Path(f"/{root_name}/{names[j.child]}")])
        uj.CreateLocalPos0Attr(Gf.Vec3f(*map(float, j.origin[:3, 3])))
        uj.CreateLocalRot0Attr(Gf.Quatf(*_quat_wxyz(j.origin[:3, :3] @ R_align)))
        uj.CreateLocalPos1Attr(Gf.Vec3f(0.0, 0.0, 0.0))
        uj.CreateLocalRot1Attr(Gf.Quatf(*_quat_wxyz(R_align)))
        prim = uj.GetPrim()
        if names[j.name] != j.name:
            prim.SetCustomDataByKey("dexmani:urdf_name", j.name)
        if j.type == "fixed":
            continue
        angular = j.type != "prismatic"
        unit = DEG if angular else 1.0
        uj.CreateAxisAttr("X")
        if math.isfinite(j.lower):
            uj.CreateLowerLimitAttr(j.lower * unit)
            uj.CreateUpperLimitAttr(j.upper * unit)
        prim.ApplyAPI("NewtonJointAPI")
        d = drives.get(j.name)
        if d is not None:
            prim.CreateAttribute("newton:armature", Sdf.ValueTypeNames.Float).Set(float(d["armature"]))
        if math.isfinite(j.velocity):
            prim.CreateAttribute("newton:velocityLimit", Sdf.ValueTypeNames.Float).Set(j.velocity * unit)
        if j.mimic is not None:
            leader, mult, offset = j.mimic
            prim.ApplyAPI("NewtonMimicAPI")
            prim.CreateRelationship("newton:mimicJoint").SetTargets([jpaths[leader]])
            prim.CreateAttribute("newton:mimicCoef0", Sdf.ValueTypeNames.Float).Set(offset * unit)
            prim.CreateAttribute("newton:mimicCoef1", Sdf.ValueTypeNames.Float).Set(mult)
        if d is None:
            continue
        drive = UsdPhysics.DriveAPI.Apply(prim, "angular" if angular else "linear")
        drive.CreateTypeAttr("force")
        drive.CreateStiffnessAttr(float(d["kp"]) / unit)  # per degree for angular drives
        drive.CreateDampingAttr(float(d["kd"]) / unit)
        drive.CreateTargetPositionAttr(float(d["target"]) * unit)
        if math.isfinite(d["effort"]):
            drive.CreateMaxForceAttr(float(d["effort"]))
    return stage


def write_usda(stage, out_path: str) -> None:
    """Write ``stage`` as text to ``out_path`` atomically (temp file in the same folder, then os.replace)."""
    atomic_write_text(out_path, stage.GetRootLayer().ExportToString())
