"""VTDexManip's hand drive carried over to another hand: the Shadow's gains scaled by finger length.

VTDexManip (LQTS/VTDexManip) drives its Shadow hand with the MJCF actuators of
``asset/shadow_hand/mjcf/open_ai_assets/hand/shared.xml``: finger joints kp 1 N·m/rad, effort limits
0.7245-0.9 N·m (0.81-2.37 on the thumb), wrist kp 5; joint damping 0.1 N·m·s/rad and armature 0.001
(its joint default class). A joint torque tau moves a fingertip at distance L with a force tau / L, so a
hand whose fingers are s = L / L_shadow as long gets the same fingertip force per radian of joint error
and at the effort limit from kp, damping and effort times s: the drive is as weak relative to the hand as
VTDexManip's is relative to the Shadow. The thumb and the distal joints take the finger joints' 0.9 N·m.
"""

from __future__ import annotations

import functools

import numpy as np

from .spec import HandSpec

SHADOW_FINGER_KP = 1.0  # [N·m/rad] shared.xml: <position kp="1"> on every finger joint
SHADOW_WRIST_KP = 5.0  # [N·m/rad] shared.xml: A_WRJ1 / A_WRJ0 kp="5"
SHADOW_DAMPING = 0.1  # [N·m·s/rad] shared.xml joint default class damping="0.1"
SHADOW_ARMATURE = 0.001  # [kg·m²] shared.xml joint default class armature="0.001"
SHADOW_EFFORT = 0.9  # [N·m] shared.xml forcerange of FFJ3 / FFJ2 (J1: 0.7245)
SHADOW_WRIST_EFFORT = 2.175  # [N·m] shared.xml A_WRJ0 forcerange (A_WRJ1: 4.785)


def finger_length(spec: HandSpec) -> float:
    """Mean straight distance [m] from each non-thumb finger's first joint to its fingertip pad point with
    every joint at 0 (clipped to its limits): the flat hand; FK of the hand's USD."""
    import warp as wp

    from .loader import posed_hand

    m, inst, bq = posed_hand(spec, np.clip(0.0, spec.joint_lower, spec.joint_upper))
    parent, child = m.joint_parent.numpy(), m.joint_child.numpy()
    x_c = m.joint_X_c.numpy()
    moving = m.joint_dof_dim.numpy().sum(-1) > 0  # joints with a DOF
    joint_of_child = {int(c): j for j, c in enumerate(child)}

    def point(body: int, local) -> np.ndarray:
        t = wp.transform(wp.vec3(*bq[body, :3]), wp.quat(*bq[body, 3:]))
        return np.array(wp.transform_point(t, wp.vec3(*local)))

    chains = {}  # slot -> (pad point, moving joints from the tip up to the root)
    for slot in range(1, 5):  # index .. little; the thumb's base sits elsewhere on every hand
        tip = inst.fingertip_body[slot]
        if tip < 0:
            continue
        pad = point(tip, spec.fingertip_offsets[slot] or (0.0, 0.0, 0.0))
        body, joints = tip, []
        while body in joint_of_child and body != inst.root_body:
            j = joint_of_child[body]
            if moving[j]:
                joints.append(j)
            body = int(parent[j])
        chains[slot] = (pad, joints)
    # joints every finger shares (a wrist) are not the finger's: its first joint is the topmost other one
    shared = set.intersection(*(set(j) for _, j in chains.values())) if len(chains) > 1 else set()
    lengths = []
    for pad, joints in chains.values():
        own = [j for j in joints if j not in shared]
        if own:
            first = own[-1]
            anchor = point(int(child[first]), x_c[first, :3])
            lengths.append(float(np.linalg.norm(pad - anchor)))
    if not lengths:
        raise ValueError(f"hand {spec.name!r}: no finger besides the thumb to measure a finger length on")
    return float(np.mean(lengths))


@functools.cache
def _length_of(name_or_path: str) -> float:
    from .loader import load_hand

    return finger_length(load_hand(name_or_path))


def drive_scale(spec: HandSpec) -> float:
    """s = this hand's finger length / the Shadow's (both measured by ``finger_length``; LEAP 12.9 cm /
    10.7 cm = 1.20, Allegro 1.27, XHand 0.85)."""
    return _length_of(spec.usd_path) / _length_of("shadow")


def vtdexmanip_drive(spec: HandSpec) -> dict[str, tuple[float, ...]]:
    """Per joint (``spec.joint_names`` order): stiffness, damping, effort_limit and armature of VTDexManip's
    Shadow drive scaled to ``spec`` (module docstring). Joints named like the Shadow's wrist (``WRJ``) take
    its wrist gains."""
    s = drive_scale(spec)
    wrist = ["wrj" in n.lower() for n in spec.joint_names]
    kp = tuple(s * (SHADOW_WRIST_KP if w else SHADOW_FINGER_KP) for w in wrist)
    effort = tuple(s * (SHADOW_WRIST_EFFORT if w else SHADOW_EFFORT) for w in wrist)
    d = spec.num_dofs
    return {
        "stiffness": kp,
        "damping": (s * SHADOW_DAMPING,) * d,
        "effort_limit": effort,
        "armature": (SHADOW_ARMATURE,) * d,
    }
