"""Collision parts shared by the object generators, their trimesh meshes and mass properties.

A rigid body is a tuple of :class:`Part` (primitives or convex hulls), each placed in the body frame.
Primitives become USD ``Cube``/``Cylinder``/``Capsule``/``Sphere`` colliders; hulls become ``Mesh``
colliders with ``physics:approximation = convexHull`` (never triangle meshes, which are ~40x slower).
Non-convex outlines go through :func:`convex_decomposition` (coacd), whose result is cached on disk.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from dexmani_warp.atomic import atomic_write_json

MAX_HULL_VERTICES = 64  # Newton's Mesh.MAX_HULL_VERTICES: larger hulls are decimated on import
KINDS = ("box", "cylinder", "capsule", "sphere", "hull")


@dataclass(frozen=True)
class Part:
    """One collider of a rigid body.

    ``size``: box (hx, hy, hz) half extents; cylinder/capsule (radius, half_height) along local z (capsule:
    half length of the straight segment); sphere (radius,); hull: unused. ``vertices`` [V, 3] m (hull only).
    ``pos`` m and ``quat`` (x, y, z, w) place the part in the body frame. ``color`` is RGB in [0, 1].
    """

    kind: str
    size: tuple[float, ...] = ()
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    vertices: tuple[tuple[float, float, float], ...] = field(default=(), repr=False)
    color: tuple[float, float, float] = (0.6, 0.6, 0.6)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"Part.kind: expected one of {KINDS}, got {self.kind!r}")
        want = {"box": 3, "cylinder": 2, "capsule": 2, "sphere": 1, "hull": 0}[self.kind]
        if len(self.size) != want or any(s <= 0 for s in self.size):
            raise ValueError(f"Part.size for {self.kind}: expected {want} positive values, got {self.size}")
        if self.kind == "hull" and not 4 <= len(self.vertices) <= MAX_HULL_VERTICES:
            raise ValueError(
                f"Part.vertices: a hull needs 4..{MAX_HULL_VERTICES} points, got {len(self.vertices)}"
            )


def _r(x) -> tuple[float, ...]:
    """Round to 0.1 micrometre so generated files do not depend on float noise."""
    return tuple(round(float(v), 7) for v in np.asarray(x).reshape(-1))


def box(hx, hy, hz, pos=(0, 0, 0), quat=(0, 0, 0, 1), color=(0.6, 0.6, 0.6)) -> Part:
    return Part("box", _r((hx, hy, hz)), _r(pos), _r(quat), color=color)


def cylinder(radius, half_height, pos=(0, 0, 0), quat=(0, 0, 0, 1), color=(0.6, 0.6, 0.6)) -> Part:
    return Part("cylinder", _r((radius, half_height)), _r(pos), _r(quat), color=color)


def capsule(radius, half_height, pos=(0, 0, 0), quat=(0, 0, 0, 1), color=(0.6, 0.6, 0.6)) -> Part:
    return Part("capsule", _r((radius, half_height)), _r(pos), _r(quat), color=color)


def sphere(radius, pos=(0, 0, 0), color=(0.6, 0.6, 0.6)) -> Part:
    return Part("sphere", _r((radius,)), _r(pos), color=color)


def hull(points, pos=(0, 0, 0), color=(0.6, 0.6, 0.6)) -> Part:
    """Convex hull of ``points`` [P, 3] m (body frame after ``pos``); keeps only the hull vertices."""
    h = trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64))
    if len(h.vertices) > MAX_HULL_VERTICES:
        raise ValueError(f"hull: {len(h.vertices)} vertices > {MAX_HULL_VERTICES}; use fewer sections")
    verts = np.round(np.asarray(h.vertices), 7)
    verts = verts[np.lexsort(verts.T[::-1])]  # canonical order -> deterministic files
    return Part("hull", (), _r(pos), vertices=tuple(tuple(float(c) for c in v) for v in verts), color=color)


def ring(radius: float, z: float, n: int, phase: float = 0.0) -> np.ndarray:
    """[n, 3] points on a horizontal circle of ``radius`` m at height ``z`` m."""
    a = phase + 2.0 * math.pi * np.arange(n) / n
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)], axis=1)


def prism(n: int, radius: float, half_height: float, pos=(0, 0, 0), phase=0.0, color=(0.6, 0.6, 0.6)) -> Part:
    """Regular ``n``-gon prism (circumradius ``radius``) along z, as a hull."""
    pts = np.concatenate([ring(radius, -half_height, n, phase), ring(radius, half_height, n, phase)])
    return hull(pts, pos, color)


def frustum(
    r_bottom: float, r_top: float, height: float, z0: float = 0.0, n: int = 24, color=(0.6, 0.6, 0.6)
):
    """Truncated cone from z0 (radius ``r_bottom``) to z0 + height (radius ``r_top``), as a hull."""
    return hull(np.concatenate([ring(r_bottom, z0, n), ring(r_top, z0 + height, n)]), color=color)


def ellipsoid(a: float, b: float, c: float, pos=(0, 0, 0), color=(0.6, 0.6, 0.6)) -> Part:
    """Ellipsoid with semi-axes (a, b, c) m, as a 62-vertex hull (6 rings of 10 + 2 poles).

    The polyhedron is scaled up (~3 %) so that its volume, hence mass and inertia, equals the ellipsoid's.
    """
    pts = [(0.0, 0.0, -1.0), (0.0, 0.0, 1.0)]
    for i in range(1, 7):
        th = math.pi * i / 7
        pts.extend(ring(math.sin(th), math.cos(th), 10, phase=0.5 * (i % 2) * 2 * math.pi / 10))
    pts = np.asarray(pts)
    k = (4.0 / 3.0 * math.pi / trimesh.convex.convex_hull(pts).volume) ** (1.0 / 3.0)
    return hull(k * pts * np.array([a, b, c]), pos, color)


def as_hull(part: Part, sections: int = 32) -> Part:
    """``part`` as a convex-hull Part (same pose and colour); cylinders become ``sections``-gon prisms.

    SolverMuJoCo with separate worlds lets only mesh colliders differ in number and kind between worlds,
    so the moving parts of a task, which differ per object, are authored as hulls.
    """
    if part.kind == "hull":
        return part
    if part.kind == "box":
        hx, hy, hz = part.size
        pts = np.array([(sx * hx, sy * hy, sz * hz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    elif part.kind == "cylinder":
        r, hh = part.size
        pts = np.concatenate([ring(r, -hh, sections), ring(r, hh, sections)])
    elif part.kind == "capsule":
        r, hh = part.size
        rings = [ring(r * math.cos(a), s * (hh + r * math.sin(a)), 12) for a in (0.0, 0.8) for s in (-1, 1)]
        pts = np.concatenate(rings + [np.array([[0, 0, -hh - r], [0, 0, hh + r]])])
    else:
        return ellipsoid(*(part.size * 3), pos=part.pos, color=part.color)
    x, y, z, w = part.quat
    rot = trimesh.transformations.quaternion_matrix([w, x, y, z])[:3, :3]
    return hull(pts @ rot.T, pos=part.pos, color=part.color)


def hulls(parts) -> tuple[Part, ...]:
    """Every part of ``parts`` as a hull (see :func:`as_hull`)."""
    return tuple(as_hull(p) for p in parts)


def quat_z(angle: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) rotation by ``angle`` rad about +z."""
    return (0.0, 0.0, math.sin(0.5 * angle), math.cos(0.5 * angle))


def quat_y(angle: float) -> tuple[float, float, float, float]:
    return (0.0, math.sin(0.5 * angle), 0.0, math.cos(0.5 * angle))


def quat_x(angle: float) -> tuple[float, float, float, float]:
    return (math.sin(0.5 * angle), 0.0, 0.0, math.cos(0.5 * angle))


def quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a * b of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def part_mesh(part: Part) -> trimesh.Trimesh:
    """Closed trimesh of ``part`` in the body frame (for mass properties, extents and previews)."""
    if part.kind == "box":
        m = trimesh.creation.box(extents=[2 * s for s in part.size])
    elif part.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=part.size[0], height=2 * part.size[1], sections=48)
    elif part.kind == "capsule":
        m = trimesh.creation.capsule(height=2 * part.size[1], radius=part.size[0], count=[24, 24])
    elif part.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=3, radius=part.size[0])
    else:
        m = trimesh.convex.convex_hull(np.asarray(part.vertices))
    x, y, z, w = part.quat
    tf = trimesh.transformations.quaternion_matrix([w, x, y, z])
    tf[:3, 3] = part.pos
    m.apply_transform(tf)
    return m


@dataclass(frozen=True)
class MassProperties:
    """Mass kg, centre of mass [3] m and inertia [3, 3] kg m^2 about the COM, body frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def mass_properties(parts: tuple[Part, ...], mass: float) -> MassProperties:
    """Uniform-density mass properties of the union of ``parts`` (overlaps counted twice; kept small)."""
    if mass <= 0:
        raise ValueError(f"mass_properties: mass must be > 0 kg, got {mass}")
    meshes = [part_mesh(p) for p in parts]
    vols = np.array([m.volume for m in meshes])
    rho = mass / vols.sum()
    coms = np.array([m.center_mass for m in meshes])
    com = (vols[:, None] * coms).sum(0) / vols.sum()
    inertia = np.zeros((3, 3))
    for m, v, c in zip(meshes, vols, coms):
        m.density = rho
        d = c - com
        inertia += m.moment_inertia + rho * v * (d @ d * np.eye(3) - np.outer(d, d))
    return MassProperties(float(mass), com, 0.5 * (inertia + inertia.T))


def extents(parts: tuple[Part, ...]) -> tuple[float, float, float]:
    """(radius about the z axis through the origin, z_min, z_max) of ``parts``, m."""
    v = np.concatenate([part_mesh(p).vertices for p in parts])
    return float(np.linalg.norm(v[:, :2], axis=1).max()), float(v[:, 2].min()), float(v[:, 2].max())


def convex_decomposition(
    mesh: trimesh.Trimesh,
    cache_dir: Path,
    *,
    threshold: float = 0.04,
    max_hulls: int = 8,
    resolution: int = 2000,
    mcts_iterations: int = 150,
    max_hull_vertices: int | None = None,
):
    """coacd pieces of ``mesh`` as a list of [V, 3] vertex arrays, cached in ``cache_dir`` by content hash.

    The cache file (JSON) is keyed by the mesh bytes and the coacd settings, so a cached result is reused
    byte for byte and regenerating the assets does not depend on coacd's run-to-run behaviour.
    ``max_hull_vertices``: let coacd decimate every piece to at most that many vertices (None: no
    decimation, coacd's pieces as they come; the procedural handle's pieces are small anyway).
    """
    v = np.round(np.asarray(mesh.vertices, dtype=np.float64), 7)
    f = np.asarray(mesh.faces, dtype=np.int64)
    settings = f"{threshold},{max_hulls},{resolution},{mcts_iterations}"
    if max_hull_vertices is not None:
        settings += f",decimate{max_hull_vertices}"
    key = hashlib.sha256(v.tobytes() + f.tobytes() + settings.encode()).hexdigest()[:16]
    path = Path(cache_dir) / f"coacd_{key}.json"
    if path.exists():
        pieces = json.loads(path.read_text())["pieces"]
        return [np.asarray(p, dtype=np.float64) for p in pieces]
    import coacd  # heavy; only needed on a cache miss

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(v, f),
        threshold=threshold,
        max_convex_hull=max_hulls,
        max_ch_vertex=48 if max_hull_vertices is None else max_hull_vertices,
        decimate=max_hull_vertices is not None,
        resolution=resolution,
        mcts_iterations=mcts_iterations,
        seed=0,
    )
    pieces = [np.round(np.asarray(pv, dtype=np.float64), 7).tolist() for pv, _ in parts]
    atomic_write_json(path, {"settings": settings, "pieces": pieces})
    return [np.asarray(p, dtype=np.float64) for p in pieces]
