"""Rotate Object objects: 30 seen + 10 unseen free rigid bodies of YCB-like size (6-9 cm) for the table.

Families: cylinders, boxes, regular prisms, oblate ellipsoids, bottle-, can- and mug-like shapes, all
upright-stable (height / width <= ~1.4). The body frame has its origin at the bottom centre; mass comes
from a density of 250-500 kg/m^3. Unseen objects are new draws from the same families plus variants
absent from training: 7- and 9-sided prisms and a mug with a square handle. The round mug handle is not
convex: it is decomposed once by coacd (canonical shape, cached) and scaled per mug.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import trimesh

from . import shapes as S
from .spec import ObjectSpec

SEED = 5002
COLORS = {
    "cylinder": (0.9, 0.6, 0.2),
    "box": (0.3, 0.7, 0.3),
    "prism": (0.6, 0.3, 0.7),
    "ellipsoid": (0.9, 0.8, 0.2),
    "bottle": (0.2, 0.6, 0.8),
    "can": (0.8, 0.2, 0.3),
    "mug": (0.95, 0.95, 0.9),
}
# family -> (seen count, unseen count)
COUNTS = {"cylinder": (5, 1), "box": (5, 2), "prism": (4, 2), "ellipsoid": (4, 1), "bottle": (4, 1),
          "can": (4, 1), "mug": (4, 2)}  # fmt: skip
PRISM_SIDES = {"seen": (3, 5, 6, 8), "unseen": (7, 9)}


def canonical_handle() -> trimesh.Trimesh:
    """Half torus in the x-z plane (major radius 1, minor 0.22), x >= 0: the mug-handle outline."""
    tor = trimesh.creation.torus(major_radius=1.0, minor_radius=0.22, major_sections=24, minor_sections=10)
    tor.apply_transform(trimesh.transformations.rotation_matrix(0.5 * math.pi, [1, 0, 0]))
    half = tor.slice_plane([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], cap=True)
    return half


def _mug(rng, square_handle: bool, cache_dir: Path, color):
    r = float(rng.uniform(0.03, 0.038))
    h = float(rng.uniform(0.065, 0.09))
    parts = [S.cylinder(r, 0.5 * h, pos=(0, 0, 0.5 * h), color=color)]
    R = 0.3 * h  # handle half-span (vertical), m
    x0 = r - 0.003  # handle roots slightly inside the wall
    if square_handle:
        t = 0.005
        parts += [
            S.box(0.5 * R, t, t, pos=(x0 + 0.5 * R, 0, 0.5 * h + R - t), color=color),
            S.box(0.5 * R, t, t, pos=(x0 + 0.5 * R, 0, 0.5 * h - R + t), color=color),
            S.box(t, t, R, pos=(x0 + R - t, 0, 0.5 * h), color=color),
        ]
    else:
        pieces = S.convex_decomposition(canonical_handle(), cache_dir)
        scale = np.array([0.8 * R, 0.6 * R, R])  # a convex piece stays convex under any scaling
        for p in pieces:
            parts.append(S.hull(p * scale + [x0, 0.0, 0.5 * h], color=color))
    return parts, 2 * r, h, dict(radius=r, height=h, handle="square" if square_handle else "round")


def family_parts(family: str, rng: np.random.Generator, split: str, index: int, cache_dir: Path):
    """(parts, width m, height m, params) of one object of ``family`` (body frame: bottom centre)."""
    c = COLORS[family]
    if family == "cylinder":
        r, h = float(rng.uniform(0.03, 0.04)), float(rng.uniform(0.06, 0.09))
        return [S.cylinder(r, 0.5 * h, pos=(0, 0, 0.5 * h), color=c)], 2 * r, h, dict(radius=r, height=h)
    if family == "box":
        hx, hy, hz = (float(v) for v in rng.uniform([0.025, 0.025, 0.03], [0.04, 0.04, 0.045]))
        return [S.box(hx, hy, hz, pos=(0, 0, hz), color=c)], 2 * max(hx, hy), 2 * hz, dict(size=(hx, hy, hz))
    if family == "prism":
        n = PRISM_SIDES[split][index]
        r, h = float(rng.uniform(0.032, 0.045)), float(rng.uniform(0.05, 0.08))
        return (
            [S.prism(n, r, 0.5 * h, pos=(0, 0, 0.5 * h), color=c)],
            2 * r,
            h,
            dict(sides=n, radius=r, height=h),
        )
    if family == "ellipsoid":
        a, b = float(rng.uniform(0.032, 0.045)), float(rng.uniform(0.03, 0.04))
        cz = float(rng.uniform(0.022, 0.028))  # oblate: rests stably on its short axis
        return [S.ellipsoid(a, b, cz, pos=(0, 0, cz), color=c)], 2 * a, 2 * cz, dict(semi_axes=(a, b, cz))
    if family == "bottle":
        r, h = float(rng.uniform(0.028, 0.034)), float(rng.uniform(0.075, 0.09))
        hb, hs, rn = 0.6 * h, 0.22 * h, 0.45 * r
        parts = [
            S.cylinder(r, 0.5 * hb, pos=(0, 0, 0.5 * hb), color=c),
            S.frustum(r, rn, hs, z0=hb, color=c),
            S.cylinder(rn, 0.5 * (h - hb - hs), pos=(0, 0, 0.5 * (h + hb + hs)), color=c),
        ]
        return parts, 2 * r, h, dict(radius=r, height=h)
    if family == "can":
        r, h = float(rng.uniform(0.03, 0.038)), float(rng.uniform(0.065, 0.09))
        rim = 0.006
        parts = [
            S.frustum(0.85 * r, r, rim, z0=0.0, color=c),
            S.cylinder(r, 0.5 * (h - 2 * rim), pos=(0, 0, 0.5 * h), color=c),
            S.frustum(r, 0.85 * r, rim, z0=h - rim, color=c),
        ]
        return parts, 2 * r, h, dict(radius=r, height=h)
    if family == "mug":
        square = split == "unseen" and index == 1
        return _mug(rng, square, cache_dir, c)
    raise ValueError(f"rotate family: unknown {family!r}; expected one of {tuple(COUNTS)}")


def make_object(name, split, family, index, rng, cache_dir) -> ObjectSpec:
    parts, width, h, params = family_parts(family, rng, split, index, cache_dir)
    zmin = S.extents(tuple(parts))[1]  # rest exactly on the body origin (hulls may differ from nominal)
    parts = [replace(p, pos=(p.pos[0], p.pos[1], round(p.pos[2] - zmin, 7))) for p in parts]
    h = S.extents(tuple(parts))[2]
    vol = sum(S.part_mesh(p).volume for p in parts)
    density = float(rng.uniform(250.0, 500.0))
    ref = (0.0, 0.0, round(0.5 * h, 7))
    return ObjectSpec(
        task="rotate",
        split=split,
        name=name,
        category=family,
        body_parts=S.hulls(parts),
        body_pos=(0.0, 0.0, 0.0005),  # 0.5 mm above the table: no initial penetration
        body_mass=round(density * vol, 4),
        ref_point=ref,
        fingertip_targets=(ref,) * 5,
        mu=0.8,
        params=dict(params, width=width, density=density),
    )


def generate(cache_dir: Path) -> list[ObjectSpec]:
    """30 seen + 10 unseen objects, deterministic (coacd results read from ``cache_dir`` when present)."""
    rng = np.random.default_rng(SEED)
    out = []
    for family, (n_seen, n_unseen) in COUNTS.items():
        for split, n in (("seen", n_seen), ("unseen", n_unseen)):
            for i in range(n):
                tag = "" if split == "seen" else "u"
                out.append(make_object(f"{family}_{tag}{i:02d}", split, family, i, rng, cache_dir))
    return out
