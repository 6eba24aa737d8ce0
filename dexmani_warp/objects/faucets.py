"""Turn Faucet objects: a fixed riser with a spout and a handle on a vertical revolute joint.

Seen handles: lever, cross, round knob, T-bar, 3-spoke wing. Unseen: 2-spoke with ball ends, hex knob,
offset lever (short arm with a vertical peg). Each is scaled by +-15 % and mounted at a random height.
The joint axis is -z in the object frame, so a positive angle is a clockwise turn seen from above (the
paper's goal). Damping 0.1 N m s/rad, dry friction 0.05 N m, range -30..390 deg (one full turn reachable
without pressing on a stop). ``fingertip_targets`` put the fingers on the trailing side of a grip
element, pushing in the turn sense, and the thumb opposite.
"""

from __future__ import annotations

import math

import numpy as np

from . import shapes as S
from .spec import JointSpec, ObjectSpec

SEED = 5003
HANDLE_COLOR = (0.80, 0.80, 0.85)
BASE_COLOR = (0.45, 0.45, 0.50)
SEEN = ("lever", "cross", "round_knob", "t_bar", "three_spoke")
UNSEEN = ("two_spoke_balls", "hex_knob", "offset_lever")
TIP = 0.011  # fingertip-centre standoff from a surface, m
HUB_R, HUB_HH = 0.012, 0.008


def _turn_dir(u: np.ndarray) -> np.ndarray:
    """Velocity direction of a point along unit ``u`` (xy) for a positive turn about -z."""
    return -np.cross([0.0, 0.0, 1.0], u)


def _arm(length, half_w, half_h, angle, z, kind="box") -> S.Part:
    """Radial arm from the hub along ``angle`` rad at height ``z``."""
    c = (0.5 * length * math.cos(angle), 0.5 * length * math.sin(angle), z)
    if kind == "capsule":  # capsule axis z -> x (rotate about y), then about z
        q = S.quat_mul(S.quat_z(angle), S.quat_y(0.5 * math.pi))
        return S.capsule(half_w, 0.5 * length - half_w, pos=c, quat=q, color=HANDLE_COLOR)
    return S.box(0.5 * length, half_w, half_h, pos=c, quat=S.quat_z(angle), color=HANDLE_COLOR)


def _arm_targets(u_ang, length, half_w, z, thumb_ang=None):
    """Fingers 1-4 along the arm at ``u_ang`` (trailing side); thumb on the arm at ``thumb_ang`` or hub."""
    u = np.array([math.cos(u_ang), math.sin(u_ang), 0.0])
    t = _turn_dir(u)
    pts = [None] + [r * length * u - (half_w + TIP) * t for r in (0.85, 0.65, 0.45, 0.30)]
    if thumb_ang is None:
        pts[0] = -(HUB_R + TIP) * u
    else:
        v = np.array([math.cos(thumb_ang), math.sin(thumb_ang), 0.0])
        pts[0] = 0.8 * length * v - (half_w + TIP) * _turn_dir(v)
    return [tuple(float(c) for c in (p[0], p[1], z)) for p in pts]


def _rim_targets(radius, z):
    angs = [math.pi, -0.7, -0.2, 0.3, 0.8]  # thumb opposite, fingers spread over ~90 deg
    return [(float((radius + TIP) * math.cos(a)), float((radius + TIP) * math.sin(a)), z) for a in angs]


def handle(shape: str, s: float):
    """(parts, fingertip targets [5][3], grip height) of one handle in the handle frame, scale ``s``."""
    hub = S.cylinder(HUB_R, HUB_HH, pos=(0, 0, HUB_HH), color=HANDLE_COLOR)
    z = 2 * HUB_HH  # arms sit on top of the hub
    if shape == "lever":
        L, w = 0.10 * s, 0.0075
        return [hub, _arm(L, w, w, 0.0, z)], _arm_targets(0.0, L, w, z), z
    if shape == "cross":
        L, w = 0.05 * s, 0.007
        parts = [hub] + [_arm(L, w, w, k * 0.5 * math.pi, z, "capsule") for k in range(4)]
        return parts, _arm_targets(0.0, L, w, z, thumb_ang=math.pi), z
    if shape == "round_knob":
        R, hh = 0.025 * s, 0.012
        parts = [S.cylinder(R, hh, pos=(0, 0, hh), color=HANDLE_COLOR)]
        for k in range(8):
            a = 2 * math.pi * k / 8
            pos = (R * math.cos(a), R * math.sin(a), hh)
            parts.append(S.box(0.003, 0.003, 0.9 * hh, pos=pos, quat=S.quat_z(a), color=HANDLE_COLOR))
        return parts, _rim_targets(R + 0.003, hh), hh
    if shape == "t_bar":
        stem_hh, w, L = 0.015 * s, 0.008, 0.045 * s
        zb = 2 * stem_hh + w
        parts = [S.cylinder(w, stem_hh, pos=(0, 0, stem_hh), color=HANDLE_COLOR)]
        parts += [_arm(L, w, w, 0.0, zb, "capsule"), _arm(L, w, w, math.pi, zb, "capsule")]
        return parts, _arm_targets(0.0, L, w, zb, thumb_ang=math.pi), zb
    if shape == "three_spoke":
        L, w, hh = 0.045 * s, 0.004, 0.012
        parts = [hub] + [_arm(L, w, hh, k * 2 * math.pi / 3, z, "box") for k in range(3)]
        return parts, _arm_targets(0.0, L, w, z, thumb_ang=4 * math.pi / 3), z
    if shape == "two_spoke_balls":
        L, w, rb = 0.045 * s, 0.006, 0.012
        parts = [hub, _arm(L, w, w, 0.0, z, "capsule"), _arm(L, w, w, math.pi, z, "capsule")]
        parts += [
            S.sphere(rb, pos=(L, 0, z), color=HANDLE_COLOR),
            S.sphere(rb, pos=(-L, 0, z), color=HANDLE_COLOR),
        ]
        return parts, _arm_targets(0.0, L, w, z, thumb_ang=math.pi), z
    if shape == "hex_knob":
        R, hh = 0.028 * s, 0.013
        parts = [S.prism(6, R, hh, pos=(0, 0, hh), color=HANDLE_COLOR)]
        return parts, _rim_targets(R * math.cos(math.pi / 6), hh), hh
    if shape == "offset_lever":
        L, w, peg_hh = 0.055 * s, 0.007, 0.018 * s
        peg = S.cylinder(w, peg_hh, pos=(L, 0, z + w + peg_hh), color=HANDLE_COLOR)
        zp = z + w + peg_hh
        tg = _arm_targets(0.0, L, w, z)
        t = _turn_dir(np.array([1.0, 0.0, 0.0]))
        for i, dz in zip((1, 2), (0.6, 0.0)):  # index and middle on the peg's trailing side
            p = np.array([L, 0.0, zp + dz * peg_hh]) - (w + TIP) * t
            tg[i] = tuple(float(c) for c in p)
        return [hub, _arm(L, w, w, 0.0, z), peg], tg, zp
    raise ValueError(f"faucet handle shape: unknown {shape!r}; expected one of {SEEN + UNSEEN}")


def base_parts(r_riser: float, h_riser: float) -> tuple[S.Part, ...]:
    """Fixed faucet base in the object frame: riser (radius, height m), flange on the table, spout on -x."""
    spout_z = 0.55 * h_riser
    return (
        S.cylinder(r_riser, 0.5 * h_riser, pos=(0, 0, 0.5 * h_riser), color=BASE_COLOR),
        S.cylinder(1.6 * r_riser, 0.004, pos=(0, 0, 0.004), color=BASE_COLOR),  # flange on the table
        S.box(0.03, 0.007, 0.007, pos=(-(r_riser + 0.025), 0, spout_z), color=BASE_COLOR),  # spout (-x)
    )


def make_faucet(name: str, split: str, shape: str, rng: np.random.Generator) -> ObjectSpec:
    s = float(rng.uniform(0.85, 1.15))
    r_riser = float(rng.uniform(0.018, 0.024))
    h_riser = float(rng.uniform(0.06, 0.09))
    base = base_parts(r_riser, h_riser)
    parts, targets, z_grip = handle(shape, s)
    mass = round(0.03 + 0.03 * s, 4)
    joint = JointSpec(
        axis=(0.0, 0.0, -1.0), damping=0.1, friction=0.05, armature=1e-4, limit_deg=(-30.0, 390.0)
    )
    return ObjectSpec(
        task="faucet",
        split=split,
        name=name,
        category=shape,
        body_parts=S.hulls(parts),
        body_pos=(0.0, 0.0, round(h_riser + 0.0005, 7)),
        body_mass=mass,
        ref_point=(0.0, 0.0, round(z_grip, 7)),
        fingertip_targets=tuple(tuple(round(c, 7) for c in p) for p in targets),
        mu=0.9,
        base_parts=base,
        base_mass=1.0,
        joint=joint,
        params=dict(shape=shape, scale=s, riser_radius=r_riser, mount_height=h_riser),
    )


def generate() -> list[ObjectSpec]:
    """5 seen + 3 unseen faucets, deterministic."""
    rng = np.random.default_rng(SEED)
    out = [make_faucet(f"faucet_{sh}", "seen", sh, rng) for sh in SEEN]
    return out + [make_faucet(f"faucet_{sh}", "unseen", sh, rng) for sh in UNSEEN]
