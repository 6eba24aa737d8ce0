"""Write an :class:`ObjectSpec` as a UsdPhysics stage that ``newton.ModelBuilder.add_usd`` loads.

Layout of every file (``/object`` is the default prim)::

    /object                 Xform (+ ArticulationRootAPI when jointed)
    /object/material        UsdShade material with UsdPhysics.MaterialAPI (friction mu)
    /object/base            RigidBody + MassAPI, FixedJoint to the world  (jointed objects only)
    /object/body            RigidBody + MassAPI (cap, handle or free object), its colliders below
    /object/fixed, /object/joint   FixedJoint world->base, RevoluteJoint base->body

USD semantics that bite (verified on newton 1.8): revolute limits are in degrees and ``newton:damping``
is per degree (N m s/deg) -- written here from SI values; ``newton:friction`` (N m) and
``newton:armature`` (kg m^2) are not scaled. A revolute joint straight to the world is not parsed as an
articulation, hence the fixed base body.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdPhysics, UsdShade
from scipy.spatial.transform import Rotation

from dexmani_warp.atomic import atomic_write_text

from .shapes import Part, mass_properties
from .spec import ObjectSpec

ROOT = "/object"
COM_OFFSET = 1e-4  # m, see authored_com


def _quatf(q) -> Gf.Quatf:
    x, y, z, w = q
    return Gf.Quatf(float(w), float(x), float(y), float(z))


def _principal(inertia: np.ndarray) -> tuple[Gf.Vec3f, Gf.Quatf]:
    """Diagonal inertia and principal-axes rotation (USD MassAPI) of a symmetric [3, 3] tensor."""
    scale = float(np.abs(inertia).max())
    inertia = np.round(inertia / scale, 6) * scale  # drop float noise: keeps the files machine-independent
    if not np.any(inertia - np.diag(np.diag(inertia))):
        return Gf.Vec3f(*[float(f"{e:.6g}") for e in np.diag(inertia)]), Gf.Quatf(1.0, 0.0, 0.0, 0.0)
    evals, evecs = np.linalg.eigh(inertia)
    for i in range(3):  # deterministic sign: largest component of each axis positive
        if evecs[np.argmax(np.abs(evecs[:, i])), i] < 0:
            evecs[:, i] *= -1
    if np.linalg.det(evecs) < 0:
        evecs[:, 2] *= -1
    q = Rotation.from_matrix(evecs).as_quat()  # columns = principal axes -> (x, y, z, w)
    if q[3] < 0:
        q = -q
    diag = Gf.Vec3f(*[float(f"{max(e, 1e-12):.6g}") for e in evals])
    return diag, _quatf(np.round(q, 7))


def _place(xf: UsdGeom.Xformable, pos, quat) -> None:
    if any(abs(p) > 0 for p in pos):
        xf.AddTranslateOp().Set(Gf.Vec3d(*pos))
    if tuple(quat) != (0.0, 0.0, 0.0, 1.0):
        xf.AddOrientOp().Set(_quatf(quat))


def _collider(stage: Usd.Stage, path: str, part: Part, material: UsdShade.Material) -> None:
    if part.kind == "box":
        g = UsdGeom.Cube.Define(stage, path)
        g.CreateSizeAttr(1.0)
        _place(g, part.pos, part.quat)
        g.AddScaleOp().Set(Gf.Vec3f(*[2.0 * s for s in part.size]))
    elif part.kind in ("cylinder", "capsule"):
        g = (UsdGeom.Cylinder if part.kind == "cylinder" else UsdGeom.Capsule).Define(stage, path)
        g.CreateRadiusAttr(part.size[0])
        g.CreateHeightAttr(2.0 * part.size[1])
        g.CreateAxisAttr(UsdGeom.Tokens.z)
        _place(g, part.pos, part.quat)
    elif part.kind == "sphere":
        g = UsdGeom.Sphere.Define(stage, path)
        g.CreateRadiusAttr(part.size[0])
        _place(g, part.pos, part.quat)
    else:
        import trimesh

        h = trimesh.convex.convex_hull(np.asarray(part.vertices))
        g = UsdGeom.Mesh.Define(stage, path)
        g.CreatePointsAttr([Gf.Vec3f(*v) for v in np.asarray(h.vertices, dtype=np.float64)])
        g.CreateFaceVertexCountsAttr([3] * len(h.faces))
        g.CreateFaceVertexIndicesAttr(np.asarray(h.faces).reshape(-1).tolist())
        g.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        _place(g, part.pos, part.quat)
        UsdPhysics.MeshCollisionAPI.Apply(g.GetPrim()).CreateApproximationAttr(UsdPhysics.Tokens.convexHull)
    g.CreateDisplayColorAttr([Gf.Vec3f(*part.color)])
    UsdPhysics.CollisionAPI.Apply(g.GetPrim())
    UsdShade.MaterialBindingAPI.Apply(g.GetPrim()).Bind(
        material, UsdShade.Tokens.weakerThanDescendants, "physics"
    )


def authored_com(spec: ObjectSpec, parts: tuple[Part, ...], mass: float, hinged: bool) -> np.ndarray:
    """Centre of mass [3] m written for a body: the geometric one, moved COM_OFFSET off a hinge axis.

    MuJoCo estimates a body's translational inverse weight (``body_invweight0``, which scales every
    contact's softness R) from its COM Jacobian at qpos0. A hinged body whose COM lies on the axis has a
    zero COM Jacobian, and MuJoCo then falls back to the *rotational* inverse weight (~1e4 for a cap),
    which makes its contacts so soft that a fingertip passes through it. 0.1 mm off the axis is
    physically negligible (m e^2 ~ 1e-10 kg m^2) and gives a sane estimate.
    """
    com = mass_properties(parts, mass).com
    if hinged:
        ax = np.asarray(spec.joint.axis, dtype=np.float64)
        radial = com - (com @ ax) * ax
        if np.linalg.norm(radial) < COM_OFFSET:
            perp = np.cross(ax, [0.0, 1.0, 0.0] if abs(ax[0]) < 0.9 else [0.0, 0.0, 1.0])
            com = com - radial + COM_OFFSET * perp / np.linalg.norm(perp)
    return np.round(com, 6)


def _rigid_body(stage, path: str, spec, parts, mass: float, pos, material, hinged=False) -> UsdGeom.Xform:
    xf = UsdGeom.Xform.Define(stage, path)
    _place(xf, pos, (0.0, 0.0, 0.0, 1.0))
    UsdPhysics.RigidBodyAPI.Apply(xf.GetPrim())
    mp = mass_properties(parts, mass)
    diag, axes = _principal(mp.inertia)
    m = UsdPhysics.MassAPI.Apply(xf.GetPrim())
    m.CreateMassAttr(float(mass))
    m.CreateCenterOfMassAttr(Gf.Vec3f(*[float(c) for c in authored_com(spec, parts, mass, hinged)]))
    m.CreateDiagonalInertiaAttr(diag)
    m.CreatePrincipalAxesAttr(axes)
    for i, part in enumerate(parts):
        _collider(stage, f"{path}/{part.kind}_{i:02d}", part, material)
    return xf


def build_stage(spec: ObjectSpec) -> Usd.Stage:
    """In-memory stage for ``spec`` (see the module docstring for the layout)."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    root = UsdGeom.Xform.Define(stage, ROOT)
    stage.SetDefaultPrim(root.GetPrim())
    root.GetPrim().SetCustomDataByKey("dexmani:task", spec.task)
    root.GetPrim().SetCustomDataByKey("dexmani:name", spec.name)

    mat = UsdShade.Material.Define(stage, f"{ROOT}/material")
    mapi = UsdPhysics.MaterialAPI.Apply(mat.GetPrim())
    mapi.CreateStaticFrictionAttr(float(spec.mu))
    mapi.CreateDynamicFrictionAttr(float(spec.mu))
    mapi.CreateRestitutionAttr(0.0)

    hinged = spec.joint is not None
    body = _rigid_body(
        stage, f"{ROOT}/body", spec, spec.body_parts, spec.body_mass, spec.body_pos, mat, hinged
    )
    if spec.joint is None:
        return stage

    UsdPhysics.ArticulationRootAPI.Apply(root.GetPrim())
    base = _rigid_body(stage, f"{ROOT}/base", spec, spec.base_parts, spec.base_mass, (0.0, 0.0, 0.0), mat)
    fixed = UsdPhysics.FixedJoint.Define(stage, f"{ROOT}/fixed")
    fixed.CreateBody1Rel().SetTargets([base.GetPath()])  # body0 empty: the world

    js = spec.joint
    ax = np.asarray(js.axis, dtype=np.float64)
    # USD joint axes are X/Y/Z of the joint frame; rotate the joint frame so that its +Z is js.axis.
    z = np.array([0.0, 0.0, 1.0])
    if np.allclose(ax, z):
        rot = (0.0, 0.0, 0.0, 1.0)
    elif np.allclose(ax, -z):
        rot = (1.0, 0.0, 0.0, 0.0)  # 180 deg about x
    else:
        c = np.cross(z, ax)
        ang = math.acos(float(np.clip(ax @ z, -1.0, 1.0)))
        c = c / np.linalg.norm(c) * math.sin(0.5 * ang)
        rot = (float(c[0]), float(c[1]), float(c[2]), math.cos(0.5 * ang))
    rev = UsdPhysics.RevoluteJoint.Define(stage, f"{ROOT}/joint")
    rev.CreateBody0Rel().SetTargets([base.GetPath()])
    rev.CreateBody1Rel().SetTargets([body.GetPath()])
    rev.CreateAxisAttr(UsdPhysics.Tokens.z)
    rev.CreateLocalPos0Attr(Gf.Vec3f(*spec.body_pos))
    rev.CreateLocalRot0Attr(_quatf(rot))
    rev.CreateLocalPos1Attr(Gf.Vec3f(0.0, 0.0, 0.0))
    rev.CreateLocalRot1Attr(_quatf(rot))
    if js.limit_deg is not None:
        rev.CreateLowerLimitAttr(float(js.limit_deg[0]))
        rev.CreateUpperLimitAttr(float(js.limit_deg[1]))
    prim = rev.GetPrim()
    deg = math.pi / 180.0
    prim.CreateAttribute("newton:damping", Sdf.ValueTypeNames.Float).Set(float(js.damping * deg))
    prim.CreateAttribute("newton:friction", Sdf.ValueTypeNames.Float).Set(float(js.friction))
    prim.CreateAttribute("newton:armature", Sdf.ValueTypeNames.Float).Set(float(js.armature))
    return stage


def write_object_usd(spec: ObjectSpec, path: str | os.PathLike) -> Path:
    """Write ``spec`` to ``path`` (.usda) atomically (temp file + os.replace); returns the path."""
    path = Path(path)
    if path.suffix != ".usda":
        raise ValueError(f"write_object_usd: {path} must end in .usda")
    stage = build_stage(spec)  # keep the stage alive while its layer is exported
    atomic_write_text(path, stage.GetRootLayer().ExportToString())
    return path
