"""Add task objects made from meshes to an objects folder.

    python -m dexmani_warp.objects.add mug.obj --task rotate --split unseen --objects-root mine --size 0.09
    python -m dexmani_warp.objects.add knob.stl --task faucet --split seen --objects-root mine --scale 0.001
    python -m dexmani_warp.objects.add lid.glb --task cap --split seen --objects-root mine --axis 0 1 0

Each MESH (anything trimesh reads: OBJ, STL, PLY, GLB, ...) becomes ``<root>/<task>/<split>/<name>.usda`` and
an entry of that split's ``manifest.json``, in the layout ``python -m dexmani_warp.objects.build`` writes, so
``train/run.py --objects-root <root>`` loads it like a generated object. Entries already in the manifest stay;
a name already there is an error unless ``--replace``.

- Units: the mesh is read in metres; ``--size M`` scales its largest extent to M m, ``--scale S`` multiplies.
- Orientation: ``--up`` names the mesh axis that points up (default: +y for glTF/GLB, +z otherwise;
  ``stable``: trimesh's most probable resting pose). Rotate Object puts the object with its bounding-box
  centre over the body origin, resting on the table. For Unscrew Cap and Turn Faucet the mesh is the moving
  part (cap, handle) on the task's generated base (bottle, riser); it turns about ``--axis`` (mesh frame,
  pointing away from the base; default: a principal axis of inertia signed along ``--up``, for a cap its axis
  of symmetry, else the axis of largest inertia; printed with the scale) through
  ``--origin`` (a point on the axis, mesh units; default: the bounding-box centre across the axis), and sits
  on the base with its lowest point along the axis.
- Colliders: a convex mesh is one hull; any other is split by coacd into at most ``--max-hulls`` convex
  pieces of <= 48 vertices, cached by content hash in ``--cache`` (default ``~/.cache/dexmani_warp/coacd``).
- Mass: ``--mass`` kg or ``--density`` kg/m^3 times the mesh volume (a watertight mesh; else the pieces'); the
  centre of mass and inertia come from the watertight mesh itself, else from the pieces.
- Reach: the part's radius about its axis and its height must be in reach of at least one of ``--hand``
  (default: every built-in hand; ``python -m dexmani_warp.objects.reach`` prints the ranges).

Bad input (a file trimesh cannot read, an empty mesh, non-finite vertices, zero volume, a size out of reach,
a name clash) stops with a one-line error naming the file before anything is written; the USD files and
the manifest are written atomically (temp file + os.replace) only after every mesh passed.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import re
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from dexmani_warp.cli import add_debug_flag, add_verbose_flag, quiet_startup, run_main
from dexmani_warp.registry import object_keys

from . import caps, faucets
from . import shapes as S
from .manifest import ManifestEntry, entry_from_spec, manifest_path, read_manifest, write_manifest
from .spec import SPLITS, JointSpec, ObjectSpec

MAX_PIECE_VERTICES = 48  # coacd decimates each piece to this (Newton's hull limit is 64)
NAME_RE = re.compile(r"^[a-z0-9][a-z0-9_\-]*$")


@dataclass(frozen=True)
class TaskDefaults:
    """Per-task defaults, taken from the procedural generators so a mesh object behaves like theirs.

    ``density`` kg/m^3: rotate = middle of the generator's 250-500; cap / faucet = median of the generated
    caps (399) / handles (1923). ``mu``: contact friction. Joint (cap / faucet only): ``damping`` N m s/rad,
    ``friction`` N m (dry), ``armature`` kg m^2, ``limit_deg`` or None, as the middle of the generator's
    ranges. ``base_mass`` kg of the fixed base.
    """

    density: float
    mu: float
    color: tuple[float, float, float]
    damping: float = 0.0
    friction: float = 0.0
    armature: float = 0.0
    limit_deg: tuple[float, float] | None = None
    base_mass: float = 0.5


DEFAULTS = {
    "rotate": TaskDefaults(density=375.0, mu=0.8, color=(0.85, 0.45, 0.2)),
    "cap": TaskDefaults(density=400.0, mu=0.8, color=caps.CAP_COLOR, damping=0.075, friction=0.003,
                        armature=1e-5, base_mass=0.3),
    "faucet": TaskDefaults(density=1900.0, mu=0.9, color=faucets.HANDLE_COLOR, damping=0.1, friction=0.05,
                           armature=1e-4, limit_deg=(-30.0, 390.0), base_mass=1.0),
}  # fmt: skip
# the generated bases a mesh part sits on: the middle of the generators' ranges (m)
BOTTLE = dict(r_body=0.0375, h_body=0.085, h_shoulder=0.0225, h_neck=0.0115)
RISER = dict(r_riser=0.021, h_riser=0.075)


class AddError(ValueError):
    """Bad input for ``objects.add``; the message is one line and names the file or flag."""


@dataclass(frozen=True)
class AddOptions:
    """What ``main`` parses; see the module docstring. Lengths in metres, mass kg, angles degrees."""

    task: str
    split: str
    root: Path
    size: float | None = None  # largest extent after scaling, m
    scale: float = 1.0  # used when size is None
    mass: float | None = None  # kg; else density x volume
    density: float | None = None  # kg/m^3; None = the task's default
    friction: float | None = None  # contact mu; None = the task's default
    name: str | None = None  # only with one mesh
    category: str = "mesh"
    replace: bool = False
    up: str = "auto"  # auto | stable | +x | -x | +y | -y | +z | -z
    axis: tuple[float, float, float] | None = None  # cap / faucet: mesh-frame axis; None = principal
    origin: tuple[float, float, float] | None = None  # cap / faucet: point on the axis, mesh units
    damping: float | None = None
    joint_friction: float | None = None
    armature: float | None = None
    limit_deg: tuple[float, float] | None | str = "default"  # "default" = the task's, None = unlimited
    hands: tuple[str, ...] = ()  # () = every built-in hand
    cache: Path = field(
        default_factory=lambda: (
            Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "dexmani_warp" / "coacd"
        )
    )
    max_hulls: int = 8  # coacd pieces at most: more fit tighter and cost more contacts
    threshold: float = 0.04  # coacd concavity threshold (the generator's)
    progress: bool = True


@dataclass
class Prepared:
    """One mesh that passed every check: ``mesh`` in the body frame (m), what goes into the manifest."""

    path: Path
    name: str
    mesh: trimesh.Trimesh
    radius: float
    height: float
    params: dict
    reach_note: str


_UP = {f"{s}{a}": (1.0 if s == "+" else -1.0) * np.eye(3)[i] for i, a in enumerate("xyz") for s in "+-"}


def read_mesh(path: Path) -> trimesh.Trimesh:
    """The mesh of ``path`` (a scene is merged with its transforms), checked: readable, faces, finite."""
    if not path.is_file():
        raise AddError(f"{path}: no such file")
    try:
        m = trimesh.load(str(path), force="mesh", process=False)
    except Exception as e:  # trimesh raises many kinds for files it cannot parse
        raise AddError(f"{path}: trimesh cannot read it as a mesh ({type(e).__name__}: {e})") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.vertices) == 0 or len(m.faces) == 0:
        raise AddError(f"{path}: empty mesh (no vertices or faces)")
    v = np.asarray(m.vertices, dtype=np.float64)
    if not np.isfinite(v).all():
        bad = int((~np.isfinite(v)).any(axis=1).sum())
        raise AddError(f"{path}: {bad} vertices have non-finite coordinates (NaN or inf)")
    m = trimesh.Trimesh(v, np.asarray(m.faces), process=True)
    m.update_faces(m.nondegenerate_faces())
    if len(m.faces) == 0:
        raise AddError(f"{path}: empty mesh (every face is degenerate)")
    return m


def _hull(m: trimesh.Trimesh, path: Path) -> trimesh.Trimesh:
    """Convex hull of ``m``; zero volume (flat, a line, a point) is an error naming ``path``."""
    ext = float(np.ptp(m.vertices, axis=0).max())
    try:
        with warnings.catch_warnings():  # a flat hull divides by its zero volume
            warnings.simplefilter("ignore", RuntimeWarning)
            h = m.convex_hull
            vol = float(h.volume)
    except Exception:  # qhull refuses flat input
        vol = 0.0
    if not ext > 0 or not vol > 1e-9 * ext**3:
        raise AddError(f"{path}: zero volume (the mesh is flat or degenerate; extent {ext:.3g})")
    return h


def rotation_to_z(v: np.ndarray) -> np.ndarray:
    """[3, 3] smallest rotation taking unit ``v`` to +z."""
    v = np.asarray(v, dtype=np.float64) / np.linalg.norm(v)
    z = np.array([0.0, 0.0, 1.0])
    c = float(v @ z)
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # 180 deg about x
    return trimesh.geometry.align_vectors(v, z)[:3, :3]


def _up_vector(opts: AddOptions, path: Path) -> np.ndarray | None:
    """Mesh-frame up direction [3], or None for ``stable``."""
    if opts.up == "stable":
        return None
    if opts.up == "auto":
        return _UP["+y"] if path.suffix.lower() in (".glb", ".gltf") else _UP["+z"]
    return _UP[opts.up]


def principal_axis(hull: trimesh.Trimesh, up: np.ndarray, symmetric: bool = False) -> np.ndarray:
    """Unit principal axis of ``hull``'s inertia, signed along ``up``: with ``symmetric`` (a cap, which turns
    about its axis of symmetry) the axis whose moment differs from two equal others (within 5 % of the
    largest), whether it is the largest (a flat lid) or the smallest (a tall can); otherwise, or without
    such a pair, the axis of largest inertia (a lever turns about the normal of its plane). Ties within 5 %:
    the one nearest ``up``."""
    evals, evecs = np.linalg.eigh(hull.moment_inertia)  # ascending
    tie = 0.05 * float(evals.max())
    if symmetric and evals[2] - evals[1] <= tie < evals[1] - evals[0]:
        cand = [0]  # two equal large moments: the body is tall along the remaining axis
    else:
        cand = [i for i in range(3) if evals[i] >= evals.max() - tie]
    i = max(cand, key=lambda k: abs(float(evecs[:, k] @ up)))
    a = evecs[:, i]
    if float(a @ up) < 0 or (abs(float(a @ up)) < 1e-9 and a[np.argmax(np.abs(a))] < 0):
        a = -a
    return a / np.linalg.norm(a)


def body_frame(m: trimesh.Trimesh, hull, opts: AddOptions, path: Path) -> tuple[trimesh.Trimesh, dict]:
    """``m`` rotated, scaled and moved into the task's body frame (see the module docstring), + params."""
    up = _up_vector(opts, path)
    params: dict = {}
    if opts.task == "rotate":
        if up is None:
            tfs, probs = hull.compute_stable_poses()
            R = np.asarray(tfs[int(np.argmax(probs))])[:3, :3]
            params["up"] = "stable"
        else:
            R = rotation_to_z(up)
            params["up"] = opts.up if opts.up != "auto" else ("+y" if up[1] else "+z")
        origin = None
    else:
        up = _UP["+z"] if up is None else up
        if opts.axis is not None:
            a = np.asarray(opts.axis, dtype=np.float64)
            if not np.isfinite(a).all() or np.linalg.norm(a) < 1e-9:
                raise AddError(f"--axis {opts.axis}: need a non-zero direction")
            a = a / np.linalg.norm(a)
        else:
            a = principal_axis(hull, up, symmetric=opts.task == "cap")
        R = rotation_to_z(a)
        params["axis_mesh"] = [round(float(x), 6) for x in a]
        origin = None if opts.origin is None else np.asarray(opts.origin, dtype=np.float64)
    v = np.asarray(m.vertices) @ R.T
    ext = np.ptp(v, axis=0)
    s = opts.size / float(ext.max()) if opts.size is not None else opts.scale
    v = v * s
    if origin is None:
        cxy = 0.5 * (v[:, :2].min(0) + v[:, :2].max(0))
    else:
        cxy = (s * (R @ origin))[:2]
    v = v - np.array([cxy[0], cxy[1], v[:, 2].min()])
    params["scale"] = round(float(s), 9)
    out = trimesh.Trimesh(v, np.asarray(m.faces), process=False)
    if out.is_watertight and out.volume < 0:
        out.invert()  # inward-facing winding: fix the sign of volume and inertia
    return out, params


def check_reach(
    opts: AddOptions, path: Path, radius: float, height: float, mu: float, extent: float | None = None
) -> str:
    """A note on the hands that reach the part; AddError naming ``path`` when none of ``opts.hands`` does
    (``extent``: the part's largest extent [m], named in the hint to ``--size``). Says on stderr which hand's
    workspace it samples (a few seconds each, the first time)."""
    from . import reach

    hands = opts.hands or _builtin_hands()
    ok, ranges = [], []
    for k, h in enumerate(hands):
        print(f"[add] {path.name}: reach of {h} ({k + 1}/{len(hands)})", file=sys.stderr, flush=True)
        ws = reach.workspace(h)
        if reach.reachable(opts.task, ws, radius, height, mu):
            ok.append(ws.hand)
        rng = reach.push_range(ws, height) if opts.task == "faucet" else reach.grasp_range(ws, height, mu=mu)
        ranges.append(f"{ws.hand} {reach._cm(rng)}")
    if ok:
        missed = [h for h in hands if h not in ok]
        return f"in reach of {', '.join(ok)}" + (f"; out of reach of {', '.join(missed)}" if missed else "")
    units = " in mm or cm?" if radius > 1.0 or radius < 0.002 else ""
    now = f" (now {extent:.4g} m)" if extent is not None else ""
    hint = f";{units} pass --size M to scale its largest extent{now} to M metres, or --scale S"
    kind = "faucet handle" if opts.task == "faucet" else f"{opts.task} part"
    raise AddError(
        f"{path}: a {kind} of radius {100 * radius:.2f} cm, height {100 * height:.2f} cm is out of reach of "
        f"every hand checked (radius ranges in cm at that height: {'; '.join(ranges)}){hint}"
    )


def _builtin_hands() -> tuple[str, ...]:
    from dexmani_warp.hands import BUILTIN

    return tuple(sorted(BUILTIN))


def default_name(path: Path) -> str:
    """Object name from a file stem: lower case, runs of other characters as ``_``."""
    return re.sub(r"[^a-z0-9]+", "_", path.stem.lower()).strip("_") or "mesh"


def prepare(path: Path, name: str, opts: AddOptions) -> Prepared:
    """Read and check one mesh and put it into the body frame; raises AddError, writes nothing."""
    m = read_mesh(path)
    hull = _hull(m, path)
    body, params = body_frame(m, hull, opts, path)
    v = np.asarray(body.vertices)
    radius = float(np.linalg.norm(v[:, :2], axis=1).max())
    height = float(np.ptp(v[:, 2]))
    mu = opts.friction if opts.friction is not None else DEFAULTS[opts.task].mu
    note = check_reach(opts, path, radius, height, mu, extent=float(np.ptp(v, axis=0).max()))
    params.update(source=path.name, sha256=hashlib.sha256(path.read_bytes()).hexdigest()[:16])
    return Prepared(path, name, body, radius, height, params, note)


def collider_parts(mesh: trimesh.Trimesh, opts: AddOptions, color) -> tuple[S.Part, ...]:
    """Convex colliders of a body-frame mesh: its hull when it is convex (<= 64 hull vertices), else coacd."""
    hull = mesh.convex_hull
    if mesh.is_watertight and mesh.is_convex and len(hull.vertices) <= S.MAX_HULL_VERTICES:
        return (S.hull(hull.vertices, color=color),)
    pieces = S.convex_decomposition(
        mesh,
        opts.cache,
        threshold=opts.threshold,
        max_hulls=opts.max_hulls,
        max_hull_vertices=MAX_PIECE_VERTICES,
    )
    parts = []
    for p in pieces:
        try:
            parts.append(S.hull(p, color=color))
        except Exception:  # a flat sliver piece (qhull): no volume, no collider needed
            continue
    if not parts:
        raise AddError("coacd returned no piece with volume")
    return tuple(parts)


def mass_properties(
    mesh: trimesh.Trimesh, parts, opts: AddOptions
) -> tuple[float, np.ndarray, np.ndarray, float]:
    """(mass kg, centre of mass [3] m, inertia [3, 3] kg m^2 about it, volume m^3), body frame.

    A watertight mesh gives its own volume, COM and inertia; otherwise the convex pieces do (their union).
    """
    d = DEFAULTS[opts.task]
    if mesh.is_watertight and mesh.volume > 0:
        vol = float(mesh.volume)
        mass = opts.mass if opts.mass is not None else (opts.density or d.density) * vol
        m = mesh.copy()
        m.density = mass / vol
        return float(mass), np.asarray(m.center_mass), np.asarray(m.moment_inertia), vol
    vol = float(sum(S.part_mesh(p).volume for p in parts))
    mass = opts.mass if opts.mass is not None else (opts.density or d.density) * vol
    mp = S.mass_properties(parts, mass)
    return float(mass), mp.com, mp.inertia, vol


def _azimuth_profile(pts: np.ndarray, bins: int = 36) -> np.ndarray:
    """[bins] largest radial distance [m] of ``pts`` per azimuth bin (0 where there is none)."""
    az = np.arctan2(pts[:, 1], pts[:, 0])
    k = ((az + math.pi) / (2 * math.pi) * bins).astype(int) % bins
    out = np.zeros(bins)
    np.maximum.at(out, k, np.linalg.norm(pts[:, :2], axis=1))
    return out


def faucet_targets(mesh: trimesh.Trimesh) -> tuple[tuple[float, float, float], list]:
    """(ref_point, 5 fingertip targets) of a handle mesh in its body frame, as the generator places them.

    Lever-like (its reach differs by > 40 % between azimuths): fingers 1-4 at 0.85 / 0.65 / 0.45 / 0.30 of
    the longest arm on its trailing side, the thumb on the opposite arm or the hub; knob-like: around the
    rim, thumb opposite. Heights: the longest arm's, or the knob's mid-height.
    """
    pts, _ = trimesh.sample.sample_surface(mesh, 4000, seed=0)
    pts = np.concatenate([pts, mesh.vertices])
    prof = _azimuth_profile(pts)
    rho = np.linalg.norm(pts[:, :2], axis=1)
    R = float(rho.max())
    bins = len(prof)
    if prof.min() < 0.6 * R:  # lever-like
        far = rho >= 0.9 * R
        z = float(pts[far, 2].mean())
        k_far = int(np.argmax(prof))  # the longest arm's direction: mean direction of its far points
        az = np.arctan2(pts[:, 1], pts[:, 0])
        centre = -math.pi + (k_far + 0.5) * 2 * math.pi / bins
        near = far & (np.abs(np.angle(np.exp(1j * (az - centre)))) < 0.5)  # within 0.5 rad of that bin
        d = (pts[near, :2] / rho[near, None]).mean(0)
        u_ang = float(np.arctan2(d[1], d[0]))
        u = np.array([math.cos(u_ang), math.sin(u_ang), 0.0])
        t = -np.cross([0.0, 0.0, 1.0], u)  # velocity direction of a positive turn about -z
        s, w = pts @ u, pts @ t
        arm = (s >= 0.25 * R) & (np.abs(w) <= 0.25 * R)
        half_w = float(np.abs(w[arm]).max()) if arm.any() else 0.005
        tg = [None] + [r * R * u - (half_w + faucets.TIP) * t for r in (0.85, 0.65, 0.45, 0.30)]
        k_opp = int((u_ang + 2 * math.pi) / (2 * math.pi) * bins) % bins  # bin of -u
        r_opp = float(prof[k_opp])
        if r_opp >= 0.6 * R:  # an opposite arm: the thumb pushes it the same way
            v = -u
            tg[0] = 0.8 * r_opp * v - (half_w + faucets.TIP) * (-np.cross([0.0, 0.0, 1.0], v))
        else:
            tg[0] = -(r_opp + faucets.TIP) * u
        targets = [(float(p[0]), float(p[1]), z) for p in tg]
    else:  # knob-like: rim points at the thumb-opposite spread of the generator
        z = 0.5 * float(pts[:, 2].max())
        targets = []
        for a in (math.pi, -0.7, -0.2, 0.3, 0.8):
            k = int((a + math.pi) / (2 * math.pi) * bins) % bins
            r = float(prof[k]) + faucets.TIP
            targets.append((r * math.cos(a), r * math.sin(a), z))
    r7 = lambda p: tuple(round(float(c), 7) for c in p)  # noqa: E731
    return r7((0.0, 0.0, z)), [r7(p) for p in targets]


def make_spec(prep: Prepared, opts: AddOptions) -> tuple[ObjectSpec, np.ndarray, np.ndarray]:
    """(ObjectSpec, centre of mass [3] m, inertia [3, 3] kg m^2) of one prepared mesh."""
    d = DEFAULTS[opts.task]
    parts = collider_parts(prep.mesh, opts, d.color)
    mass, com, inertia, vol = mass_properties(prep.mesh, parts, opts)
    h = prep.height
    mu = opts.friction if opts.friction is not None else d.mu
    params = dict(prep.params, volume=round(vol, 12), hulls=len(parts), radius=prep.radius, height=h)
    params["density"] = round(mass / vol, 3)
    common = dict(task=opts.task, split=opts.split, name=prep.name, category=opts.category, body_parts=parts,
                  body_mass=round(mass, 6), mu=mu, params=params)  # fmt: skip
    if opts.task == "rotate":
        ref = (0.0, 0.0, round(0.5 * h, 7))
        spec = ObjectSpec(body_pos=(0.0, 0.0, 0.0005), ref_point=ref, fingertip_targets=(ref,) * 5, **common)
        return spec, com, inertia
    limit = d.limit_deg if opts.limit_deg == "default" else opts.limit_deg
    joint = JointSpec(
        axis=(0.0, 0.0, 1.0) if opts.task == "cap" else (0.0, 0.0, -1.0),
        damping=d.damping if opts.damping is None else opts.damping,
        friction=d.friction if opts.joint_friction is None else opts.joint_friction,
        armature=d.armature if opts.armature is None else opts.armature,
        limit_deg=None if limit is None else (float(limit[0]), float(limit[1])),
    )
    if opts.task == "cap":
        inner = float(_azimuth_profile(np.asarray(prep.mesh.vertices)).min()) or prep.radius
        b = BOTTLE
        base, z_neck = caps.bottle_parts(
            max(prep.radius + 0.006, b["r_body"]), b["h_body"], 0.85 * inner, b["h_shoulder"], b["h_neck"]
        )
        ref = (0.0, 0.0, round(h - 0.02, 7))  # 2 cm below the cap top, on the axis (the paper's target)
        spec = ObjectSpec(body_pos=(0.0, 0.0, round(z_neck + 0.0005, 7)), ref_point=ref,
                          fingertip_targets=(ref,) * 5, base_parts=base, base_mass=d.base_mass, joint=joint,
                          **common)  # fmt: skip
        return spec, com, inertia
    ref, targets = faucet_targets(prep.mesh)
    r = RISER
    spec = ObjectSpec(body_pos=(0.0, 0.0, round(r["h_riser"] + 0.0005, 7)), ref_point=ref,
                      fingertip_targets=tuple(targets), base_parts=faucets.base_parts(**r),
                      base_mass=d.base_mass, joint=joint, **common)  # fmt: skip
    return spec, com, inertia


def stage_text(spec: ObjectSpec, com: np.ndarray, inertia: np.ndarray) -> str:
    """The USD text of ``spec`` with the moving body's mass properties taken from the mesh."""
    from pxr import Gf, UsdPhysics

    from .usd import COM_OFFSET, ROOT, _principal, build_stage

    stage = build_stage(spec)
    com = np.asarray(com, dtype=np.float64).copy()
    if spec.joint is not None:  # the hinge COM offset of usd.authored_com (MuJoCo's invweight0 estimate)
        ax = np.asarray(spec.joint.axis, dtype=np.float64)
        radial = com - (com @ ax) * ax
        if np.linalg.norm(radial) < COM_OFFSET:
            perp = np.cross(ax, [0.0, 1.0, 0.0])
            com = com - radial + COM_OFFSET * perp / np.linalg.norm(perp)
    mapi = UsdPhysics.MassAPI(stage.GetPrimAtPath(f"{ROOT}/body"))
    diag, axes = _principal(0.5 * (inertia + inertia.T))
    mapi.GetCenterOfMassAttr().Set(Gf.Vec3f(*[float(c) for c in np.round(com, 6)]))
    mapi.GetDiagonalInertiaAttr().Set(diag)
    mapi.GetPrincipalAxesAttr().Set(axes)
    return stage.GetRootLayer().ExportToString()


def _existing(opts: AddOptions) -> dict[str, list[ManifestEntry]]:
    """The task's current manifests per split ([] where there is none); a broken one is an AddError."""
    out = {}
    for split in SPLITS:
        path = manifest_path(opts.task, split, opts.root)
        try:
            out[split] = read_manifest(path) if path.exists() else []
        except (ValueError, KeyError, TypeError) as e:
            raise AddError(str(e).splitlines()[0]) from None
    return out


def _names(paths: list[Path], opts: AddOptions, existing: dict) -> list[str]:
    if opts.name is not None and len(paths) != 1:
        raise AddError(f"--name {opts.name}: names one object, got {len(paths)} meshes")
    names = [opts.name] if opts.name is not None else [default_name(p) for p in paths]
    for p, n in zip(paths, names):
        if not NAME_RE.match(n):
            raise AddError(f"{p}: object name {n!r} must be lower-case letters, digits, '_' or '-' (--name)")
    seen: dict[str, Path] = {}
    for p, n in zip(paths, names):
        if n in seen:
            raise AddError(
                f"{p}: gives the object name {n!r} like {seen[n]}; add them one at a time with --name"
            )
        seen[n] = p
        other = [s for s in SPLITS if s != opts.split and any(e.name == n for e in existing[s])]
        if other:
            raise AddError(
                f"{p}: {opts.task}/{other[0]} already has an object named {n!r}; pick another --name"
            )
        if any(e.name == n for e in existing[opts.split]) and not opts.replace:
            raise AddError(
                f"{p}: {manifest_path(opts.task, opts.split, opts.root)} already has {n!r} "
                "(--replace overwrites it)"
            )
    return names


def add_objects(paths: list[str | Path], opts: AddOptions) -> list[tuple[ManifestEntry, str]]:
    """Check every mesh, build every object in memory, then write the USD files and the manifest.

    Returns (entry, reach note) per mesh; raises AddError (nothing written) on bad input."""
    from tqdm import tqdm

    from dexmani_warp.atomic import atomic_write_text

    keys = object_keys()
    if opts.task not in keys or opts.split not in SPLITS:
        raise AddError(f"--task {opts.task} --split {opts.split}: expected one of {keys} and {SPLITS}")
    _check_numbers(opts)
    paths = [Path(p) for p in paths]
    existing = _existing(opts)
    names = _names(paths, opts, existing)
    prepared = [prepare(p, n, opts) for p, n in zip(paths, names)]  # every check before any write
    built = []
    for prep in tqdm(prepared, desc="objects", disable=not opts.progress or len(prepared) < 2):
        try:
            spec, com, inertia = make_spec(prep, opts)
        except AddError as e:
            raise AddError(f"{prep.path}: {e}") from None
        rel = f"{opts.task}/{opts.split}/{prep.name}.usda"
        built.append((prep, entry_from_spec(spec, rel), stage_text(spec, com, inertia)))
    for _, entry, text in built:
        atomic_write_text(Path(opts.root) / entry.usd, text)
    new = {e.name for _, e, _ in built}
    entries = [e for e in existing[opts.split] if e.name not in new] + [e for _, e, _ in built]
    write_manifest(manifest_path(opts.task, opts.split, opts.root), entries)
    return [(e, prep.reach_note) for prep, e, _ in built]


def _check_numbers(opts: AddOptions) -> None:
    checks = [("--size", opts.size), ("--scale", opts.scale), ("--mass", opts.mass),
              ("--density", opts.density), ("--friction", opts.friction), ("--max-hulls", opts.max_hulls),
              ("--threshold", opts.threshold)]  # fmt: skip
    for flag, v in checks:
        if v is not None and not (math.isfinite(v) and v > 0):
            raise AddError(f"{flag} {v}: must be a positive number")
    for flag, v in (("--damping", opts.damping), ("--joint-friction", opts.joint_friction),
                    ("--armature", opts.armature)):  # fmt: skip
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise AddError(f"{flag} {v}: must be >= 0")
    for flag, vec in (("--axis", opts.axis), ("--origin", opts.origin)):
        if vec is not None and not all(math.isfinite(c) for c in vec):
            raise AddError(f"{flag} {' '.join(map(str, vec))}: needs three finite numbers")
    lim = opts.limit_deg
    if isinstance(lim, tuple) and not (all(math.isfinite(c) for c in lim) and lim[0] < lim[1]):
        raise AddError(f"--limit {lim[0]} {lim[1]}: need lower < upper (degrees)")
    if opts.task == "rotate":
        jointed = [("--axis", opts.axis), ("--origin", opts.origin), ("--damping", opts.damping),
                   ("--joint-friction", opts.joint_friction), ("--armature", opts.armature)]  # fmt: skip
        given = [f for f, v in jointed if v is not None] + (["--limit"] if lim != "default" else [])
        if given:
            raise AddError(
                f"{', '.join(given)}: only for the jointed tasks (cap, faucet); rotate objects are free"
            )
    elif opts.up == "stable":
        raise AddError("--up stable: only for --task rotate (cap and faucet parts turn about --axis)")


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog="python -m dexmani_warp.objects.add",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("meshes", nargs="+", metavar="MESH", help="mesh files (OBJ, STL, PLY, GLB, ...)")
    ap.add_argument("--task", required=True, choices=object_keys())
    ap.add_argument("--split", required=True, choices=SPLITS)
    ap.add_argument("--objects-root", required=True, type=Path, help="objects folder (made if missing)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--size", type=float, help="largest extent after scaling, m")
    g.add_argument("--scale", type=float, default=1.0, help="scale factor mesh units -> m (default 1)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--mass", type=float, help="mass of the moving part, kg")
    g.add_argument(
        "--density", type=float, help="kg/m^3 (default per task: rotate 375, cap 400, faucet 1900)"
    )
    ap.add_argument("--friction", type=float, help="contact mu (default per task: 0.8, 0.8, 0.9)")
    ap.add_argument("--name", help="object name (default: the file stem); one mesh only")
    ap.add_argument("--category", default="mesh", help="category column of the catalogue (default mesh)")
    ap.add_argument("--replace", action="store_true", help="overwrite an object of the same name")
    ap.add_argument(
        "--up",
        default="auto",
        choices=["auto", "stable", *_UP],
        help="mesh axis that points up (auto: +y for glTF/GLB, else +z; stable: rotate only)",
    )
    ap.add_argument(
        "--axis",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="cap/faucet: rotation axis in the mesh frame, away from the base (default: principal)",
    )
    ap.add_argument(
        "--origin",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="cap/faucet: a point on the axis, mesh units (default: bounding-box centre)",
    )
    ap.add_argument("--damping", type=float, help="cap/faucet joint damping, N m s/rad (0.075 / 0.1)")
    ap.add_argument("--joint-friction", type=float, help="cap/faucet dry joint friction, N m (0.003 / 0.05)")
    ap.add_argument("--armature", type=float, help="cap/faucet joint armature, kg m^2 (1e-5 / 1e-4)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument(
        "--limit",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        help="cap/faucet joint range, degrees (default: cap unlimited, faucet -30 390)",
    )
    g.add_argument("--unlimited", action="store_true", help="cap/faucet: no joint range")
    ap.add_argument(
        "--hand", nargs="+", default=[], help="hands whose reach is checked (default: all built-in)"
    )
    ap.add_argument(
        "--cache",
        type=Path,
        default=AddOptions.__dataclass_fields__["cache"].default_factory(),
        help="coacd cache folder (default: %(default)s)",
    )
    ap.add_argument("--max-hulls", type=int, default=8, help="coacd pieces at most (default 8)")
    ap.add_argument("--threshold", type=float, default=0.04, help="coacd concavity threshold (default 0.04)")
    add_verbose_flag(ap)
    add_debug_flag(ap)
    return ap.parse_args(argv)  # fmt: skip


def options(args: argparse.Namespace) -> AddOptions:
    limit = None if args.unlimited else (tuple(args.limit) if args.limit else "default")
    return AddOptions(
        task=args.task, split=args.split, root=args.objects_root, size=args.size, scale=args.scale,
        mass=args.mass, density=args.density, friction=args.friction, name=args.name, category=args.category,
        replace=args.replace, up=args.up, axis=tuple(args.axis) if args.axis else None,
        origin=tuple(args.origin) if args.origin else None, damping=args.damping,
        joint_friction=args.joint_friction, armature=args.armature, limit_deg=limit, hands=tuple(args.hand),
        cache=args.cache, max_hulls=args.max_hulls, threshold=args.threshold,
    )  # fmt: skip


def frame_note(params: dict) -> str:
    """How the mesh was put into the body frame: its scale, and the mesh axis it turns about (cap, faucet)
    or the side it stands on (rotate)."""
    scale = f"scale {params['scale']:.6g}"
    if "axis_mesh" in params:
        axis = " ".join(f"{round(x, 3) + 0.0:.3g}" for x in params["axis_mesh"])  # no "-0"
        return f"{scale}, axis ({axis}) in the mesh frame (--axis to choose another)"
    return f"{scale}, up {params.get('up', '+z')} (--up to choose another)"


def main(argv=None) -> int:
    args = parse_args(argv)
    quiet_startup(args.verbose)
    opts = options(args)
    try:
        added = add_objects(args.meshes, opts)
    except AddError as e:
        raise SystemExit(f"error: {e}") from None
    for e, note in added:
        print(
            f"{e.task}/{e.split}/{e.name}: {frame_note(e.params)}, radius {100 * e.radius:.2f} cm, height "
            f"{100 * e.height:.2f} cm, mass {1000 * e.body_mass:.1f} g, {e.params['hulls']} hull(s), {note} "
            f"-> {Path(opts.root) / e.usd}"
        )
    n = len(read_manifest(manifest_path(opts.task, opts.split, opts.root)))
    print(f"{manifest_path(opts.task, opts.split, opts.root)}: {n} object(s)")
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
