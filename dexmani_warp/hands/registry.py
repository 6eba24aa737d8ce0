"""Built-in hands: which authored URDF, finger slots, pad points, wrist frame, default pose and drive gains.

The URDFs live in ``dexmani_warp/hands/urdf/``; `dexmani_warp.hands.build_assets` turns them into
``assets_usd/hands/<name>.usda`` with this metadata. Gains: position-controlled hands as in MuJoCo Menagerie
(kp [N·m/rad], kd [N·m·s/rad]); see docs/hands.md for the figures and the reasons.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

HANDS_DIR = os.path.dirname(os.path.abspath(__file__))
URDF_DIR = os.path.join(HANDS_DIR, "urdf")


def wrist_axes(
    x: tuple[float, float, float], z: tuple[float, float, float]
) -> tuple[float, float, float, float]:
    """Quaternion (xyzw) of the wrist frame whose +x and +z axes are ``x`` and ``z`` in the link frame."""
    from scipy.spatial.transform import Rotation

    R = np.empty((3, 3))
    R[:, 0], R[:, 2] = x, z
    R[:, 1] = np.cross(R[:, 2], R[:, 0])
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
        raise ValueError(f"wrist_axes: x={x} and z={z} must be orthonormal")
    q = Rotation.from_matrix(R).as_quat()
    return tuple(float(v) for v in (q if q[3] >= 0 else -q))


@dataclass(frozen=True)
class HandMeta:
    """Metadata the converter cannot read from a URDF. Slots are thumb, index, middle, ring, little.

    ``fingertips``/``pad_offsets``/``tactile`` map slot name -> link / pad point [m, fingertip frame] /
    tactile links; ``wrist_link`` + ``wrist_pose`` (px, py, pz, qx, qy, qz, qw) place the wrist frame in that
    link's frame; ``default_q`` maps joint -> rad (others: 0 clipped to the limits); gains per joint or one
    float for all (a dict may hold a ``"*"`` default); ``limit_ke``/``limit_kd`` are the joint-limit gains
    of every joint; ``effort`` overrides the URDF effort limits [N·m].
    """

    name: str
    urdf: str
    fingertips: dict[str, str]
    pad_offsets: dict[str, tuple[float, float, float]]
    wrist_link: str
    wrist_pose: tuple[float, ...]
    kp: float | dict[str, float]
    kd: float | dict[str, float]
    armature: float = 1e-3
    # joint-limit stiffness [N·m/rad] and damping [N·m·s/rad] (Newton's defaults); a light link at dt 1/240
    # bounces off a limit this stiff (docs/tasks.md "Why the Shadow hand has its own joint-limit gains ...")
    limit_ke: float = 1e4
    limit_kd: float = 10.0
    effort: float | None = None
    tactile: dict[str, tuple[str, ...]] = field(default_factory=dict)
    default_q: dict[str, float] = field(default_factory=dict)
    description: str = ""
    # the hand's name in reports and tables ("Shadow Hand"); "" = its registry name
    label: str = ""

    @property
    def urdf_path(self) -> str:
        return os.path.join(URDF_DIR, self.urdf)


LEAP = HandMeta(
    name="leap",
    urdf="leap_right.urdf",
    fingertips={"thumb": "th_ds", "index": "if_ds", "middle": "mf_ds", "ring": "rf_ds"},
    # pad centre on the palmar (-x) face of the fingertip capsule, 2/3 of the way to the tip
    pad_offsets={
        "thumb": (-0.0113, -0.0500, -0.0145),
        "index": (-0.0113, -0.0380, 0.0145),
        "middle": (-0.0113, -0.0380, 0.0145),
        "ring": (-0.0113, -0.0380, 0.0145),
    },
    # palm frame: +x toward the fingers, index at +y, palm normal -z; wrist at the proximal palm edge on
    # the middle finger's line
    wrist_link="palm",
    wrist_pose=(-0.098, -0.0224, -0.0187, *wrist_axes(x=(1, 0, 0), z=(0, 0, -1))),
    kp=3.0,
    kd=0.1,
    armature=1e-3,
    description="LEAP Hand v1 (right), 16 DoF, menagerie gains kp 3 N·m/rad",
    label="LEAP",
)

ALLEGRO = HandMeta(
    name="allegro",
    urdf="allegro_right.urdf",
    fingertips={"thumb": "th_tip", "index": "ff_tip", "middle": "mf_tip", "ring": "rf_tip"},
    # palmar (+x) side of the 12 mm tip capsule, at the centre of its hemisphere
    pad_offsets={s: (0.012, 0.0, -0.012) for s in ("thumb", "index", "middle", "ring")},
    # palm frame: fingers +z, index +y, fingers flex toward +x (palm normal); wrist at the palm's base
    wrist_link="palm",
    wrist_pose=(0.0, 0.0, -0.095, *wrist_axes(x=(0, 0, 1), z=(1, 0, 0))),
    kp=3.0,
    kd=0.1,
    armature=1e-3,
    effort=0.7,
    description="Allegro Hand v4 (right), 16 DoF; kp 3 N·m/rad, effort 0.7 N·m (motor stall torque)",
    label="Allegro Hand",
)

SHADOW = HandMeta(
    name="shadow",
    urdf="shadow_right.urdf",
    fingertips={
        "thumb": "thdistal",
        "index": "ffdistal",
        "middle": "mfdistal",
        "ring": "rfdistal",
        "little": "lfdistal",
    },
    # palmar side of the distal capsule, 6 mm below the tip frame (tip frames at z = 0.026 / 0.0275)
    pad_offsets={
        "thumb": (0.0, -0.0095, 0.020),
        "index": (0.0, -0.008, 0.020),
        "middle": (0.0, -0.008, 0.020),
        "ring": (0.0, -0.008, 0.020),
        "little": (0.0, -0.008, 0.020),
    },
    # forearm frame: fingers +z, index +x, fingers flex toward -y; wrist at WRJ1 on the middle finger's line
    wrist_link="forearm",
    wrist_pose=(0.011, -0.010, 0.247, *wrist_axes(x=(0, 0, 1), z=(0, -1, 0))),
    kp={"*": 5.0, "WRJ2": 30.0, "WRJ1": 30.0},
    kd={"*": 0.1, "WRJ2": 1.0, "WRJ1": 1.0},
    armature=1e-3,
    limit_ke=1e3,  # with Newton's 1e4 / 10 the open hand's joints bounce on their limits (0.1-0.3 rad/s)
    limit_kd=3.0,
    # 0.05 rad inside the joints whose zero is a limit: a drive target on a limit makes these light links
    # bounce off it (LFJ5 and THJ4 at ±0.5 rad/s at rest, the pad force chatters; docs/tasks.md static load)
    default_q={
        j: 0.05 for j in ("FFJ2", "FFJ1", "MFJ2", "MFJ1", "RFJ2", "RFJ1", "LFJ5", "LFJ2", "LFJ1", "THJ4")
    },
    description="Shadow Dexterous Hand E3M5 (right), 24 joints (J1 not coupled), wrist kp 30, fingers kp 5",
    label="Shadow Hand",
)

XHAND = HandMeta(
    name="xhand",
    urdf="xhand_right.urdf",
    fingertips={
        "thumb": "thumb_link2",
        "index": "index_link2",
        "middle": "mid_link2",
        "ring": "ring_link2",
        "little": "pinky_link2",
    },
    # palmar side of the distal capsules, 12 mm below the tip frames
    pad_offsets={
        "thumb": (0.0, 0.038, 0.011),
        "index": (0.010, 0.0, 0.030),
        "middle": (0.010, 0.0, 0.030),
        "ring": (0.010, 0.0, 0.030),
        "little": (0.010, 0.0, 0.030),
    },
    # palm frame: fingers +z, index +y, fingers flex toward +x; wrist at the palm base under the middle finger
    wrist_link="palm",
    wrist_pose=(0.0065, 0.004, 0.0, *wrist_axes(x=(0, 0, 1), z=(1, 0, 0))),
    kp=3.0,
    kd=0.1,
    armature=1e-3,
    description="XHand1 (right, Robotera), 12 DoF; kp 3 N·m/rad, URDF effort limits (1.1 / 0.4 N·m)",
    label="XHand",
)

BUILTIN: dict[str, HandMeta] = {h.name: h for h in (LEAP, ALLEGRO, SHADOW, XHAND)}
#: the hands of the paper's cross-hand transfer (Table 2), in its column order
TRANSFER_HANDS = (SHADOW.name, ALLEGRO.name, XHAND.name)


def builtin(name: str) -> HandMeta:
    """The `HandMeta` of a built-in hand; the error lists the known names."""
    if name not in BUILTIN:
        raise KeyError(f"unknown built-in hand {name!r}; known: {', '.join(sorted(BUILTIN))}")
    return BUILTIN[name]


def per_joint(value: float | dict[str, float], joints: list[str], what: str) -> list[float]:
    """Expand a scalar or a ``{joint: value, "*": default}`` dict to a list in ``joints`` order."""
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(joints) - {"*"})
        if unknown:
            raise ValueError(f"{what}: unknown joints {unknown}")
        missing = sorted(set(joints) - set(value))
        if missing and "*" not in value:
            raise ValueError(f"{what}: missing joints {missing} (or give a '*' default)")
        return [float(value.get(j, value.get("*", 0.0))) for j in joints]
    return [float(value)] * len(joints)
