"""Finger-gaiting trajectories of one synthetic demonstration, vectorised over frames (numpy).

The object turns about the wrist z axis by theta(t) (right-hand rule: theta > 0 about +z, theta < 0 about -z;
the gait is symmetric in time, so a decreasing theta is the mirrored gait). Each participating digit holds
a material point of the grip surface while in contact (so the contact moves with the object), and once per
gait cycle releases: it lifts off along the surface normal, travels back along a C1 cubic Hermite path and
re-contacts. Releases are staggered so only one digit is off at a time; at least two digits are always in
contact. Digit tips are placed by a coupled planar IK (DIP = 2/3 PIP, thumb IP = 0.8 MCP) on the
:class:`HandModel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import JOINT_LOWER, JOINT_UPPER, HandModel, base_frames, hand_capsules
from .shapes import ObjectSpec, object_sdf, surface_point

COUPLING = np.array([0.8, 2 / 3, 2 / 3, 2 / 3, 2 / 3])  # last joint / third joint


def ik_digits(model: HandModel, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coupled IK of all digits: tip targets [T,5,3] m (wrist frame) -> q [T,20] rad, reachable [T,5]."""
    T = targets.shape[0]
    R = base_frames(np.broadcast_to(model.forward(np.zeros(20)), (1, 21, 3)))[0]  # [5,3,3]
    t = targets - model.bases  # [T,5,3]
    tb = np.einsum("fji,tfj->tfi", R, t)  # base-frame coordinates
    abd = np.arctan2(-tb[..., 1], tb[..., 0])
    s = tb[..., 0] * np.cos(abd) - tb[..., 1] * np.sin(abd)  # along u
    h = tb[..., 2]
    dist = np.hypot(s, h)
    L = model.bones  # [5,3]
    c = COUPLING

    def chain(th2):
        a2, a3 = th2, (1 + c) * th2
        vs = L[:, 0] + L[:, 1] * np.cos(a2) + L[:, 2] * np.cos(a3)
        vh = L[:, 1] * np.sin(a2) + L[:, 2] * np.sin(a3)
        return vs, vh

    hi_lim = JOINT_UPPER.reshape(5, 4)[:, 2]
    lo, hi = np.zeros((T, 5)), np.broadcast_to(hi_lim, (T, 5)).copy()
    for _ in range(40):  # reach |v(th2)| decreases with th2 on [0, hi]
        mid = 0.5 * (lo + hi)
        vs, vh = chain(mid)
        far = np.hypot(vs, vh) > dist
        lo, hi = np.where(far, mid, lo), np.where(far, hi, mid)
    th2 = 0.5 * (lo + hi)
    vs, vh = chain(th2)
    th1 = np.arctan2(h, s) - np.arctan2(vh, vs)
    q = np.stack([th1, abd, th2, c * th2], -1).reshape(T, 20)
    err = np.abs(np.hypot(vs, vh) - dist)
    inside = (q >= JOINT_LOWER - 1e-9) & (q <= JOINT_UPPER + 1e-9)
    return q, (err < 1e-4) & inside.reshape(T, 5, 4).all(-1)


def _hermite(p0, p1, m0, m1, tau):
    t2, t3 = tau * tau, tau * tau * tau
    return (2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + tau) * m0 + (-2 * t3 + 3 * t2) * p1 + (t3 - t2) * m1


def smooth_noise(rng: np.random.Generator, T: int, n: int, *, knots: int = 8) -> np.ndarray:
    """Smooth zero-mean noise [T,n] in about [-1,1] (cubic interpolation of random knots)."""
    from scipy.interpolate import CubicSpline

    x = np.linspace(0, 1, knots)
    y = rng.uniform(-1, 1, size=(knots, n))
    return CubicSpline(x, y, axis=0, bc_type="natural")(np.linspace(0, 1, T))


@dataclass
class GaitPlan:
    """Per-recording gait parameters (angles rad, lengths m)."""

    center: np.ndarray  # [2] object axis position in the wrist xy plane
    z_near: float  # palm-to-object distance along +z
    home: np.ndarray  # [5] wrist-frame polar angle of each digit's contact arc centre
    height: np.ndarray  # [5] contact height in the object frame
    active: np.ndarray  # [5] bool participating digits
    order: np.ndarray  # release order of the participating digits
    cycle: float  # object rotation per gait cycle
    release: float  # fraction of a cycle a digit is off the surface
    lift: float  # lift-off clearance
    press: float  # mean pad compression in contact
    rest_q: np.ndarray  # [20] posture of the digits that do not participate


def digit_targets(plan: GaitPlan, spec: ObjectSpec, model: HandModel, theta: np.ndarray, rng) -> dict:
    """Tip targets of the participating digits over the recording.

    theta [T] object angle -> dict with targets [T,5,3] m (wrist frame), gap [T,5] m (pad-surface distance,
    negative = compression), in_contact [T,5] bool.
    """
    T = theta.shape[0]
    shape = spec.grip_shape
    n = int(plan.active.sum())
    sweep = (1 - plan.release) * plan.cycle
    phase = theta / plan.cycle
    angle = np.zeros((T, 5))
    gap = np.zeros((T, 5))
    lift_z = np.zeros((T, 5))
    contact = np.zeros((T, 5), bool)
    press_noise = smooth_noise(rng, T, 5, knots=max(4, T // 30))
    for j, d in enumerate(plan.order):
        lam = np.mod(phase - j / n, 1.0)
        rel = lam < plan.release
        tau = np.where(rel, lam / plan.release, 0.0)
        kappa = np.where(rel, 0.0, (lam - plan.release) / (1 - plan.release))
        a_contact = plan.home[d] - sweep / 2 + kappa * sweep
        # release: back from +sweep/2 to -sweep/2 with the object's angular speed at both ends (C1)
        m = plan.release * plan.cycle
        a_rel = _hermite(plan.home[d] + sweep / 2, plan.home[d] - sweep / 2, m, m, tau)
        angle[:, d] = np.where(rel, a_rel, a_contact)
        depth = plan.press * (1 + 0.4 * press_noise[:, d])
        bump = np.sin(np.pi * tau) ** 2
        gap[:, d] = np.where(rel, -depth + (plan.lift + depth) * bump, -depth)
        lift_z[:, d] = np.where(rel, 0.4 * plan.lift * bump, 0.0)
        contact[:, d] = ~rel
    psi = angle - theta[:, None]  # object-frame direction of the touched material point
    p2, n2 = surface_point(shape, psi)
    r = model.radii[None, :, None]
    local = p2 + n2 * (r + gap[..., None])
    cth, sth = np.cos(theta)[:, None], np.sin(theta)[:, None]
    xy = np.stack([cth * local[..., 0] - sth * local[..., 1], sth * local[..., 0] + cth * local[..., 1]], -1)
    z = plan.z_near + plan.height[None, :] - lift_z
    targets = np.concatenate([xy + plan.center, z[..., None]], -1)
    return {"targets": targets, "gap": np.where(plan.active, gap, 1.0), "in_contact": contact & plan.active}


def _reachable_angles(model: HandModel, spec: ObjectSpec, c, z, phis, sweep, lift) -> np.ndarray:
    """[5, len(phis)] bool: digit d reaches the whole contact arc phi +- sweep/2 (and the lift-off path) at
    every radius the grip section can present there."""
    pts = surface_point(spec.grip_shape, np.linspace(0, 2 * np.pi, 48, endpoint=False))[0]
    rho = np.linalg.norm(pts, axis=1)
    offs = np.array([-0.5, 0.0, 0.5]) * sweep
    rads = np.array([rho.min(), rho.max(), rho.max() + lift])
    a = phis[:, None, None] + offs[None, :, None] + 0 * rads[None, None, :]
    rr = rads[None, None, :] + 0 * a
    n = a.size
    tg = np.zeros((n, 5, 3))
    for d in range(5):
        r = rr.ravel() + model.radii[d]
        tg[:, d, 0] = c[0] + r * np.cos(a.ravel())
        tg[:, d, 1] = c[1] + r * np.sin(a.ravel())
        tg[:, d, 2] = z[d]
    _, ok = ik_digits(model, tg)
    return ok.reshape(len(phis), -1, 5).all(1).T


# Object rotation per gait cycle [rad]. Each digit holds its contact for (1 - release) of a cycle, so a digit
# re-grasps once per cycle: at 0.5-1.0 rad/s and 0.8-1.6 rad per cycle a 4-digit grip switches its contact set
# about 2-10 times per second (each release is one switch off and one back on), and a fingertip slides 1.5-3
# cm over a 2 cm cap per stroke, the travel of a human fingertip before it must re-grasp. The planner shrinks
# the cycle (down to CYCLE_SHRINK of the drawn value) when an object is too large for such strokes.
CYCLE_RANGE = (0.8, 1.6)
CYCLE_SHRINK = 0.25


def plan_gait(
    spec: ObjectSpec,
    model: HandModel,
    rng: np.random.Generator,
    *,
    tries: int = 200,
    cycle_range: tuple[float, float] = CYCLE_RANGE,
) -> GaitPlan:
    """Sample a feasible gait plan: reachable arcs, joint limits kept, digits apart, the hand outside the
    object. The gait cycle is drawn from ``cycle_range`` [rad] and shrinks linearly over the first half of the
    tries (to ``CYCLE_SHRINK`` of the draw, where it stays) so large objects still find shorter strokes.

    Raises RuntimeError naming the object when nothing feasible is found in ``tries`` placements.
    """
    shape = spec.grip_shape
    mid_abd = 0.5 * (JOINT_LOWER[1::4] + JOINT_UPPER[1::4])
    s = model.hand_length / 0.19
    phis = np.linspace(-np.pi, np.pi, 90, endpoint=False)
    rad = float(np.mean(np.linalg.norm(surface_point(shape, np.linspace(0, 2 * np.pi, 16))[0], axis=1)))
    for attempt in range(tries):
        shrink = max(CYCLE_SHRINK, 1.0 - (1.0 - CYCLE_SHRINK) * attempt / max(1, tries // 2))
        c = np.array(
            [model.bases[2, 0] + rng.uniform(-0.02, 0.04) * s - 0.5 * rad, rng.uniform(-0.025, 0.01) * s]
        )
        height = rng.uniform(*spec.grip_z, 5)
        z_near = float(rng.uniform(0.01, 0.07) * s)
        cycle = float(rng.uniform(*cycle_range)) * shrink
        lift = float(rng.uniform(0.006, 0.012))
        ok = _reachable_angles(model, spec, c, z_near + height, phis, cycle, lift)
        if not ok[:3].any(1).all():
            continue
        home = np.full(5, np.nan)
        th = rng.choice(np.flatnonzero(ok[0]))
        home[0] = phis[th]
        sep = (2 * model.radii.max() + 0.004) / (rad + model.radii.max())
        prev = home[0] + sep  # fingers follow the thumb counter-clockwise: index, middle, ring, little
        for d in range(1, 5):
            rel = np.mod(phis - prev, 2 * np.pi)
            lim = np.mod(home[0] - sep - prev, 2 * np.pi)
            cand = np.flatnonzero(ok[d] & (rel <= lim))
            if cand.size == 0:
                break
            k = cand[np.argsort(rel[cand])[: max(1, cand.size // 2)]]
            home[d] = phis[rng.choice(k)]
            prev = home[d] + sep
        active = ~np.isnan(home)
        if not active[:3].all():
            continue
        active[3:] &= rng.random(2) < np.array([0.8, 0.6])
        active[4] &= active[3]
        idx = np.flatnonzero(active)
        home = np.where(active, home, 0.0)
        q0 = np.zeros(20)
        q0[0::4], q0[1::4], q0[2::4] = rng.uniform(0.0, 0.3, 5), mid_abd, rng.uniform(0.1, 0.4, 5)
        q0[3::4] = q0[2::4] * COUPLING
        plan = GaitPlan(
            center=c, z_near=z_near, home=home, height=height, active=active, order=rng.permutation(idx),
            cycle=cycle, release=float(rng.uniform(0.6, 0.85) / len(idx)), lift=lift,
            press=float(rng.uniform(0.001, 0.002)), rest_q=q0,
        )  # fmt: skip
        if plan_is_feasible(plan, spec, model, rng):
            return plan
    raise RuntimeError(
        f"object {spec.name}: no feasible gait found in {tries} tries (hand {model.hand_length} m)"
    )


def rollout(plan: GaitPlan, spec: ObjectSpec, model: HandModel, theta: np.ndarray, rng) -> dict:
    """Joint angles and keypoints for object angles theta [T]: dict(q [T,20], keypoints [T,21,3] wrist frame,
    gap [T,5] m, in_contact [T,5], reachable [T] bool)."""
    tg = digit_targets(plan, spec, model, theta, rng)
    q, ok = ik_digits(model, tg["targets"])
    q = np.where(np.repeat(plan.active, 4)[None], q, plan.rest_q[None])
    kp = model.forward(q)
    return dict(
        q=q, keypoints=kp, gap=tg["gap"], in_contact=tg["in_contact"], reachable=ok[:, plan.active].all(1)
    )


def hand_object_clearance(spec: ObjectSpec, model: HandModel, kp_wrist, theta, plan: GaitPlan):
    """Signed clearance [T,C,S] m of capsule sample points to the object (negative = inside), and a [C,S] mask
    that is False at the fingertip spheres (their compression is the intended contact)."""
    seg, rad, tipmask = hand_capsules(kp_wrist, model.radii, model.palm_radius)
    s = np.linspace(0.0, 1.0, 6)
    pts = seg[..., 0, None, :] + s[None, None, :, None] * (seg[..., 1, None, :] - seg[..., 0, None, :])
    rel = pts - np.array([plan.center[0], plan.center[1], plan.z_near])
    c, sn = np.cos(theta)[:, None, None], np.sin(theta)[:, None, None]
    obj = np.stack([c * rel[..., 0] + sn * rel[..., 1], -sn * rel[..., 0] + c * rel[..., 1], rel[..., 2]], -1)
    d = object_sdf(spec, obj, static_p=rel) - rad[None, :, None]
    mask = np.ones(d.shape[1:], bool)
    mask[tipmask, -1] = False
    mask[tipmask, -2] = False
    return d, mask


def plan_is_feasible(plan: GaitPlan, spec: ObjectSpec, model: HandModel, rng, *, tol: float = 1e-3) -> bool:
    """Check a plan over one full turn (97 object angles): reach, joint limits, no hand penetration."""
    theta = np.linspace(0.0, 2 * np.pi, 97)
    out = rollout(plan, spec, model, theta, rng)
    if not out["reachable"].all():
        return False
    d, mask = hand_object_clearance(spec, model, out["keypoints"], theta, plan)
    if d[:, mask].min() < -tol:
        return False
    return bool((out["in_contact"].sum(1) >= 2).all())
