"""The 27 demonstration objects of the synthetic generator: geometry, signed distance, grip surface.

Object frame: z = rotation axis (aligned with the wrist z axis during a demonstration), z = 0 the face nearest
the palm, the object extends to +z. An object is a union of parts, each one of:

- ``("extrude", shape2d, z0, z1)``: a convex 2-D cross-section swept from z0 to z1 (m); shape2d is
  ``("circle", r)``, ``("ellipse", a, b)`` or ``("polygon", [[x, y], ...])`` (counter-clockwise vertices).
- ``("ellipsoid", (a, b, c), zc)``: centred on the axis at height zc.
- ``("capsule", (x0, y0, z0), (x1, y1, z1), r)``: mug handles.

``grip`` names the part the fingers touch and the height band ``(z_lo, z_hi)`` of the contacts; ``static``
parts (a bottle body under its cap) are rendered and collision-checked but do not rotate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ObjectSpec:
    """One object: id, name, task, parts (see module doc), grip part index and contact height band (m)."""

    object_id: int
    name: str
    task: str
    parts: tuple
    grip_part: int
    grip_z: tuple[float, float]
    static: tuple = field(default=())
    color: tuple[float, float, float] = (0.8, 0.3, 0.2)

    def to_json(self) -> dict:
        return {
            "object_id": self.object_id,
            "name": self.name,
            "task": self.task,
            "parts": _listify(self.parts),
            "grip_part": self.grip_part,
            "grip_z": list(self.grip_z),
            "static": _listify(self.static),
            "color": list(self.color),
        }

    @staticmethod
    def from_json(d: dict) -> ObjectSpec:
        return ObjectSpec(
            int(d["object_id"]),
            d["name"],
            d["task"],
            _tuplify(d["parts"]),
            int(d["grip_part"]),
            tuple(d["grip_z"]),
            _tuplify(d["static"]),
            tuple(d["color"]),
        )

    @property
    def grip_shape(self):
        part = self.parts[self.grip_part]
        if part[0] == "extrude":
            return part[1]
        if part[0] == "ellipsoid":
            (a, b, _), _zc = part[1], part[2]
            return ("ellipse", a, b)
        raise ValueError(f"object {self.name}: grip part must be extrude or ellipsoid, got {part[0]}")


def _listify(x):
    return [_listify(v) for v in x] if isinstance(x, list | tuple) else x


def _tuplify(x):
    return tuple(_tuplify(v) for v in x) if isinstance(x, list | tuple) else x


def _ngon(n: int, r: float, phase: float = 0.0) -> list:
    a = phase + 2 * np.pi * np.arange(n) / n
    return np.stack([r * np.cos(a), r * np.sin(a)], 1).round(5).tolist()


def _box(hx: float, hy: float) -> list:
    return [[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]]


def _rounded(poly: list, r: float, arc: int = 6) -> list:
    """Convex polygon grown by a corner radius r (Minkowski sum with a disc), as CCW vertices."""
    v = np.asarray(poly, np.float64)
    e = np.roll(v, -1, 0) - v
    n = np.stack([e[:, 1], -e[:, 0]], 1) / np.linalg.norm(e, axis=1, keepdims=True)
    out = []
    for i in range(len(v)):
        a0, a1 = np.arctan2(*n[i - 1][::-1]), np.arctan2(*n[i][::-1])
        a1 = a0 + np.mod(a1 - a0, 2 * np.pi)
        for a in np.linspace(a0, a1, arc):
            out.append(v[i] + r * np.array([np.cos(a), np.sin(a)]))
    return np.round(out, 5).tolist()


def _catalog() -> list[ObjectSpec]:
    objs: list[ObjectSpec] = []

    def add(name, task, parts, grip_part, grip_z, static=(), color=(0.8, 0.3, 0.2)):
        objs.append(ObjectSpec(len(objs), name, task, tuple(parts), grip_part, grip_z, tuple(static), color))

    cap_colors = [(0.85, 0.2, 0.2), (0.2, 0.5, 0.85), (0.2, 0.7, 0.3), (0.9, 0.7, 0.1)]
    for i, r in enumerate((0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05)):
        h = 0.018 + 0.1 * r
        add(
            f"cap_r{round(r * 1000)}",
            "unscrew_cap",
            [("extrude", ("circle", r), 0.0, h)],
            0,
            (0.006, h - 0.004),
            static=[("extrude", ("circle", r * 0.9), h, h + 0.06)],
            color=cap_colors[i % 4],
        )
    for name, rc, rb in (
        ("bottle_small", 0.014, 0.03),
        ("bottle_medium", 0.017, 0.038),
        ("bottle_large", 0.02, 0.045),
    ):
        add(
            name,
            "unscrew_cap",
            [("extrude", ("circle", rc), 0.0, 0.02)],
            0,
            (0.005, 0.016),
            static=[("extrude", ("circle", rc * 0.95), 0.02, 0.04), ("extrude", ("circle", rb), 0.04, 0.2)],
            color=(0.95, 0.95, 0.95),
        )
    add(
        "jar_lid",
        "unscrew_cap",
        [("extrude", ("polygon", _ngon(24, 0.045)), 0.0, 0.022)],
        0,
        (0.006, 0.018),
        static=[("extrude", ("circle", 0.043), 0.022, 0.12)],
        color=(0.6, 0.4, 0.2),
    )
    for r in (0.02, 0.03, 0.04):
        add(
            f"cylinder_r{round(r * 1000)}",
            "rotate_object",
            [("extrude", ("circle", r), 0.0, 0.08)],
            0,
            (0.01, 0.04),
            color=(0.3, 0.6, 0.9),
        )
    for hx, hy in ((0.018, 0.018), (0.021, 0.016), (0.024, 0.017)):
        add(
            f"box_{round(hx * 2000)}x{round(hy * 2000)}",
            "rotate_object",
            [("extrude", ("polygon", _rounded(_box(hx - 0.006, hy - 0.006), 0.006)), 0.0, 0.06)],
            0,
            (0.01, 0.035),
            color=(0.9, 0.6, 0.2),
        )
    for n, r in ((3, 0.026), (6, 0.028), (8, 0.03)):
        add(
            f"prism_{n}",
            "rotate_object",
            [("extrude", ("polygon", _rounded(_ngon(n, r - 0.01), 0.01)), 0.0, 0.07)],
            0,
            (0.01, 0.035),
            color=(0.5, 0.3, 0.8),
        )
    for a, b, c in ((0.03, 0.03, 0.035), (0.035, 0.025, 0.03), (0.028, 0.022, 0.04)):
        add(
            f"ellipsoid_{round(a * 1000)}_{round(b * 1000)}",
            "rotate_object",
            [("ellipsoid", (a, b, c), c)],
            0,
            (c - 0.004, c + 0.004),
            color=(0.2, 0.8, 0.7),
        )
    for name, r in (("mug_small", 0.03), ("mug_large", 0.038)):
        handle = [
            ("capsule", (r, 0.0, 0.05), (r + 0.022, 0.0, 0.06), 0.006),
            ("capsule", (r + 0.022, 0.0, 0.06), (r + 0.022, 0.0, 0.085), 0.006),
            ("capsule", (r + 0.022, 0.0, 0.085), (r, 0.0, 0.095), 0.006),
        ]
        add(
            name,
            "rotate_object",
            [("extrude", ("circle", r), 0.0, 0.1)] + handle,
            0,
            (0.006, 0.03),
            color=(0.95, 0.9, 0.8),
        )
    add(
        "bottle_spin",
        "rotate_object",
        [("extrude", ("circle", 0.032), 0.0, 0.16)],
        0,
        (0.01, 0.04),
        color=(0.4, 0.8, 0.3),
    )
    return objs


OBJECTS: tuple[ObjectSpec, ...] = tuple(_catalog())
OBJECTS_BY_NAME = {o.name: o for o in OBJECTS}


def get_object(key) -> ObjectSpec:
    """Object by id (int) or name (str); the error lists what exists."""
    if isinstance(key, int | np.integer):
        if not 0 <= int(key) < len(OBJECTS):
            raise KeyError(f"object id {key}: expected 0..{len(OBJECTS) - 1}")
        return OBJECTS[int(key)]
    if key not in OBJECTS_BY_NAME:
        raise KeyError(f"object {key!r}: unknown; known: {sorted(OBJECTS_BY_NAME)}")
    return OBJECTS_BY_NAME[key]


# ---- 2-D cross-sections ------------------------------------------------------------------------------------


def sdf2d(shape, xy: np.ndarray) -> np.ndarray:
    """Signed distance [...] m of points xy [...,2] to a convex cross-section (negative inside)."""
    kind = shape[0]
    if kind == "circle":
        return np.linalg.norm(xy, axis=-1) - shape[1]
    if kind == "ellipse":
        a, b = shape[1], shape[2]
        k = np.linalg.norm(xy / np.array([a, b]), axis=-1)
        return (k - 1.0) * min(a, b)  # exact on the boundary, a bound elsewhere
    v = np.asarray(shape[1], np.float64)
    e = np.roll(v, -1, axis=0) - v
    n = np.stack([e[:, 1], -e[:, 0]], 1) / np.linalg.norm(e, axis=1, keepdims=True)  # outward (CCW)
    d = xy[..., None, :] - v
    return np.max(np.sum(d * n, -1), axis=-1)


def surface_point(shape, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boundary point [...,2] in direction psi [...] rad from the axis, and its outward normal [...,2]."""
    psi = np.asarray(psi, np.float64)
    e = np.stack([np.cos(psi), np.sin(psi)], -1)
    lo, hi = np.zeros(psi.shape), np.full(psi.shape, 0.3)
    for _ in range(40):  # bisection on the ray (convex, origin inside)
        mid = 0.5 * (lo + hi)
        inside = sdf2d(shape, e * mid[..., None]) < 0
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    p = e * lo[..., None]
    h = 1e-5
    g = np.stack(
        [
            sdf2d(shape, p + [h, 0]) - sdf2d(shape, p - [h, 0]),
            sdf2d(shape, p + [0, h]) - sdf2d(shape, p - [0, h]),
        ],
        -1,
    )
    gn = np.linalg.norm(g, axis=-1, keepdims=True)
    n = np.where(gn > 1e-12, g / np.maximum(gn, 1e-12), e)
    return p, n


def max_radius(shape) -> float:
    """Largest distance of the cross-section boundary from the axis (m)."""
    if shape[0] == "circle":
        return float(shape[1])
    if shape[0] == "ellipse":
        return float(max(shape[1], shape[2]))
    return float(np.linalg.norm(np.asarray(shape[1]), axis=1).max())


# ---- 3-D signed distance -----------------------------------------------------------------------------------


def _sdf_part(part, p: np.ndarray) -> np.ndarray:
    kind = part[0]
    if kind == "extrude":
        d2 = sdf2d(part[1], p[..., :2])
        dz = np.maximum(part[2] - p[..., 2], p[..., 2] - part[3])
        outside = np.linalg.norm(np.stack([np.maximum(d2, 0), np.maximum(dz, 0)], -1), axis=-1)
        return outside + np.minimum(np.maximum(d2, dz), 0.0)
    if kind == "ellipsoid":
        abc = np.asarray(part[1])
        q = p - np.array([0.0, 0.0, part[2]])
        return (np.linalg.norm(q / abc, axis=-1) - 1.0) * abc.min()
    if kind == "capsule":
        a, b, r = np.asarray(part[1]), np.asarray(part[2]), part[3]
        ab = b - a
        t = np.clip(np.sum((p - a) * ab, -1) / ab.dot(ab), 0.0, 1.0)
        return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1) - r
    raise ValueError(f"unknown object part kind {kind!r}")


def object_sdf(spec: ObjectSpec, p_obj: np.ndarray, *, static_p: np.ndarray | None = None) -> np.ndarray:
    """Signed distance [...] m of points to the object; ``p_obj`` in the rotating object frame, ``static_p``
    the
    same points in the non-rotating frame of the static parts (defaults to ``p_obj``)."""
    d = np.min(np.stack([_sdf_part(pt, p_obj) for pt in spec.parts], 0), axis=0)
    if spec.static:
        sp = p_obj if static_p is None else static_p
        d = np.minimum(d, np.min(np.stack([_sdf_part(pt, sp) for pt in spec.static], 0), axis=0))
    return d
