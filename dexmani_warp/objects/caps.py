"""Unscrew Cap objects: a bottle fixed to the table and a cap on a revolute z joint.

Bottle = body cylinder + shoulder frustum + neck cylinder (all convex); cap = cylinder, optionally knurled
with box ribs, or a regular prism. Cap radius 1.5-3.7 cm (seen; unseen 1.2-4.1 cm), height 1.5-2.5 cm,
mass 10-30 g, joint damping 0.05-0.1 N m s/rad, small dry friction. Positive joint angle =
counter-clockwise seen from above.
"""

from __future__ import annotations

import math

import numpy as np

from . import shapes as S
from .spec import JointSpec, ObjectSpec

SEED = 5001
CAP_COLOR = (0.85, 0.15, 0.15)
BOTTLE_COLOR = (0.35, 0.55, 0.85)
# (style, ribs or polygon sides) per split. Unseen caps use surface styles absent from training (20 ribs,
# hexagonal and octagonal prisms) and radii inside and outside the seen 1.5-3.7 cm (1.2 and 4.1 cm).
SEEN_STYLES = [("smooth", 0), ("knurled", 12), ("knurled", 16)] * 3 + [("smooth", 0)]
UNSEEN_STYLES = [("knurled", 20), ("prism", 6), ("prism", 8), ("smooth", 0)]


def cap_parts(style: str, n: int, radius: float, height: float) -> tuple[S.Part, ...]:
    """Cap colliders in the cap frame (origin at the cap's bottom centre on the axis)."""
    zc = 0.5 * height
    if style == "prism":
        return (S.prism(n, radius, 0.5 * height, pos=(0, 0, zc), color=CAP_COLOR),)
    parts = [S.cylinder(radius, 0.5 * height, pos=(0, 0, zc), color=CAP_COLOR)]
    if style == "knurled":
        rib = 0.0012  # half size: ribs stand 1.2 mm proud of the cylinder
        for k in range(n):
            a = 2 * math.pi * k / n
            pos = (radius * math.cos(a), radius * math.sin(a), zc)
            parts.append(S.box(rib, rib, 0.45 * height, pos=pos, quat=S.quat_z(a), color=CAP_COLOR))
    return tuple(parts)


def bottle_parts(r_body: float, h_body: float, r_neck: float, h_shoulder: float, h_neck: float):
    """Bottle colliders in the object frame (bottom on the table at z = 0); returns (parts, neck top z)."""
    z_sh = h_body + h_shoulder
    parts = (
        S.cylinder(r_body, 0.5 * h_body, pos=(0, 0, 0.5 * h_body), color=BOTTLE_COLOR),
        S.frustum(r_body, r_neck, h_shoulder, z0=h_body, color=BOTTLE_COLOR),
        S.cylinder(r_neck, 0.5 * h_neck, pos=(0, 0, z_sh + 0.5 * h_neck), color=BOTTLE_COLOR),
    )
    return parts, z_sh + h_neck


def make_cap(
    name: str, split: str, style: str, n: int, radius: float, rng: np.random.Generator
) -> ObjectSpec:
    """One bottle + cap with size, mass and joint parameters drawn from ``rng``."""
    height = float(rng.uniform(0.015, 0.025))
    r_body = max(radius + 0.006, float(rng.uniform(0.03, 0.045)))
    h_body = float(rng.uniform(0.07, 0.10))
    h_shoulder = float(rng.uniform(0.015, 0.03))
    h_neck = float(rng.uniform(0.008, 0.015))
    parts, z_neck = bottle_parts(r_body, h_body, 0.85 * radius, h_shoulder, h_neck)
    # cap mass 10-30 g, growing with the cap's volume over the 1.5-3.7 cm radius range
    t = (radius**2 * height - 0.015**2 * 0.015) / (0.037**2 * 0.025 - 0.015**2 * 0.015)
    mass = 0.010 + 0.020 * float(np.clip(t, 0.0, 1.0))
    joint = JointSpec(
        axis=(0.0, 0.0, 1.0),
        damping=round(float(rng.uniform(0.05, 0.1)), 4),
        friction=round(float(rng.uniform(0.001, 0.005)), 4),
        armature=1e-5,
        limit_deg=None,
    )
    ref = (0.0, 0.0, height - 0.02)  # 2 cm below the cap top, on the axis
    return ObjectSpec(
        task="cap",
        split=split,
        name=name,
        category=f"bottle_{style}",
        body_parts=S.hulls(cap_parts(style, n, radius, height)),
        body_pos=(0.0, 0.0, round(z_neck + 0.0005, 7)),
        body_mass=round(mass, 4),
        ref_point=ref,
        fingertip_targets=(ref,) * 5,
        mu=1.0 if style != "smooth" else 0.8,
        base_parts=parts,
        base_mass=0.3,
        joint=joint,
        params=dict(
            style=style,
            ribs_or_sides=n,
            cap_radius=radius,
            cap_height=height,
            bottle_radius=r_body,
            bottle_height=z_neck,
        ),
    )


def generate() -> list[ObjectSpec]:
    """10 seen + 4 unseen bottles, deterministic."""
    rng = np.random.default_rng(SEED)
    seen_r = np.linspace(0.015, 0.037, len(SEEN_STYLES))
    unseen_r = [0.012, 0.0255, 0.0305, 0.041]
    out = []
    for i, ((style, n), r) in enumerate(zip(SEEN_STYLES, seen_r)):
        out.append(make_cap(f"cap_{i:02d}", "seen", style, n, float(r), rng))
    for i, ((style, n), r) in enumerate(zip(UNSEEN_STYLES, unseen_r)):
        out.append(make_cap(f"cap_u{i:02d}", "unseen", style, n, float(r), rng))
    return out
