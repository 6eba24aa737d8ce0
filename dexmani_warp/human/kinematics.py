"""Human hand kinematics from 21 keypoints: wrist frame, joint angles, fingertip Jacobians, and the FK model.

Wrist frame (docs/architecture.md): origin = wrist keypoint, +x toward the middle-finger MCP, +z palm normal
out of the palm, +y = z × x (right hand: thumb on -y). Each digit is a serial chain in its base frame (x_b
rest direction, z_b the side it flexes toward, y_b = z_b × x_b): joint 1 abducts about -z_b at the base
(positive = toward the thumb), joints 2-4 flex about k = u × z_b (positive = curl toward z_b), u the abducted
rest direction. Fingers: base = MCP keypoint, x_b = MCP direction projected on the palm plane, z_b = +z.
Thumb: base = CMC keypoint, constant base frame ``THUMB_BASE`` (its axial roll is not observable from points,
so the model fixes it). Angles follow the human action order of docs/architecture.md: thumb (CMC flex, CMC
abd, MCP, IP), then index, middle, ring, little (MCP flex, MCP abd, PIP, DIP) -> 20 values, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FINGERS = ("thumb", "index", "middle", "ring", "little")
NUM_JOINTS = 20
#: keypoint index of each digit's base, second, third joint and tip: [5,4]
CHAIN = np.arange(1, 21).reshape(5, 4)
TIP_INDEX = CHAIN[:, 3]
JOINT_NAMES = tuple(
    f"{f}_{j}"
    for f, js in zip(
        FINGERS, [("cmc_flex", "cmc_abd", "mcp", "ip")] + [("mcp_flex", "mcp_abd", "pip", "dip")] * 4
    )
    for j in js
)
_LIM_DEG = np.array(
    # per digit: (flex lo, hi), (abd lo, hi), (j3 lo, hi), (j4 lo, hi); Sancho-Bru et al.'s hand model
    [
        [(-25, 35), (-30, 60), (-10, 80), (-15, 80)],
        [(0, 90), (-15, 42), (0, 100), (-10, 90)],
        [(0, 90), (-8, 35), (0, 100), (-10, 90)],
        [(0, 90), (-14, 20), (0, 100), (-10, 90)],
        [(0, 90), (-40, 30), (0, 100), (-30, 90)],
    ],
    dtype=np.float64,
)
JOINT_LOWER = np.radians(_LIM_DEG[..., 0]).reshape(20)  # [20] rad
JOINT_UPPER = np.radians(_LIM_DEG[..., 1]).reshape(20)  # [20] rad


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _thumb_base(
    rest_yaw_deg: float = 50.0, rest_pitch_deg: float = 25.0, roll_deg: float = 50.0
) -> np.ndarray:
    """Thumb base frame [3,3] (columns x_b, y_b, z_b) in the wrist frame."""
    yaw, pitch, roll = np.radians([rest_yaw_deg, rest_pitch_deg, roll_deg])
    xb = np.array([np.cos(pitch) * np.cos(yaw), -np.cos(pitch) * np.sin(yaw), np.sin(pitch)])
    zt = np.array([0.0, np.sin(roll), np.cos(roll)])  # pad faces palm-side and toward the fingers
    zb = _unit(zt - zt.dot(xb) * xb)
    return np.stack([xb, np.cross(zb, xb), zb], axis=1)


THUMB_BASE = _thumb_base()


def wrist_frame(keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wrist frame of world keypoints [...,21,3] m -> R [...,3,3] (columns x, y, z), origin [...,3]."""
    kp = np.asarray(keypoints, np.float64)
    o = kp[..., 0, :]
    x = _unit(kp[..., 9, :] - o)
    za = np.cross(kp[..., 5, :] - o, kp[..., 17, :] - o)
    z = _unit(za - np.sum(za * x, -1, keepdims=True) * x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1), o


def to_wrist(keypoints: np.ndarray) -> np.ndarray:
    """World keypoints [...,21,3] -> wrist-frame keypoints [...,21,3] (float64)."""
    R, o = wrist_frame(keypoints)
    return np.einsum("...ji,...kj->...ki", R, np.asarray(keypoints, np.float64) - o[..., None, :])


def base_frames(kp_wrist: np.ndarray) -> np.ndarray:
    """Per-digit base frames [...,5,3,3] (columns x_b, y_b, z_b) from wrist-frame keypoints [...,21,3]."""
    mcp = kp_wrist[..., CHAIN[1:, 0], :].copy()
    mcp[..., 2] = 0.0
    xb = _unit(mcp)
    zb = np.zeros_like(xb)
    zb[..., 2] = 1.0
    fing = np.stack([xb, np.cross(zb, xb), zb], axis=-1)  # [...,4,3,3]
    thumb = np.broadcast_to(THUMB_BASE, fing.shape[:-3] + (1, 3, 3))
    return np.concatenate([thumb, fing], axis=-3)


def _axes(R: np.ndarray, abd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Abducted rest direction u and flexion axis k [...,3] of base frames R [...,3,3], abduction [...]."""
    xb, yb, zb = R[..., 0], R[..., 1], R[..., 2]
    u = np.cos(abd)[..., None] * xb - np.sin(abd)[..., None] * yb
    return u, np.cross(u, zb)


def joint_angles(kp_wrist: np.ndarray) -> np.ndarray:
    """Joint angles [...,20] rad (action order) from wrist-frame keypoints [...,21,3]."""
    kp = np.asarray(kp_wrist, np.float64)
    R = base_frames(kp)
    pts = kp[..., CHAIN, :]  # [...,5,4,3]
    b = np.diff(pts, axis=-2)  # [...,5,3,3] bone vectors
    bx = np.sum(b[..., 0, :] * R[..., 0], -1)
    by = np.sum(b[..., 0, :] * R[..., 1], -1)
    bz = np.sum(b[..., 0, :] * R[..., 2], -1)
    abd = np.arctan2(-by, bx)
    flex1 = np.arctan2(bz, np.hypot(bx, by))
    _, k = _axes(R, abd)

    def signed(u, v):
        return np.arctan2(np.sum(np.cross(u, v) * k, -1), np.sum(u * v, -1))

    q = np.stack([flex1, abd, signed(b[..., 0, :], b[..., 1, :]), signed(b[..., 1, :], b[..., 2, :])], -1)
    return q.reshape(q.shape[:-2] + (20,))


def fingertip_jacobians(kp_wrist: np.ndarray, q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Fingertip positions [...,5,3] m and Jacobians [...,5,3,20] m/rad in the wrist frame.

    Column j of digit f: axis_j × (tip - origin_j); origins are the keypoints, axes come from the base frame
    and
    the abduction angle, so no FK model is needed (works on measured keypoints).
    """
    kp = np.asarray(kp_wrist, np.float64)
    if q is None:
        q = joint_angles(kp)
    R = base_frames(kp)
    qd = q.reshape(q.shape[:-1] + (5, 4))
    _, k = _axes(R, qd[..., 1])
    pts = kp[..., CHAIN, :]
    tip = pts[..., 3, :]
    J = np.zeros(kp.shape[:-2] + (5, 3, 5, 4))
    cols = np.stack(
        [
            np.cross(k, tip - pts[..., 0, :]),  # flex at base
            np.cross(-R[..., 2], tip - pts[..., 0, :]),  # abduction about -z_b
            np.cross(k, tip - pts[..., 1, :]),
            np.cross(k, tip - pts[..., 2, :]),
        ],
        axis=-1,
    )  # [...,5,3,4]
    for f in range(5):
        J[..., f, :, f, :] = cols[..., f, :, :]
    return tip, J.reshape(kp.shape[:-2] + (5, 3, 20))


@dataclass(frozen=True)
class HandModel:
    """A right human hand (Buchholz 1992 segment ratios) for forward kinematics; lengths in metres.

    ``bones`` [5,3]: thumb metacarpal/proximal/distal, finger proximal/middle/distal. ``bases`` [5,3]: thumb
    CMC
    and finger MCP positions in the wrist frame. ``radii`` [5]: digit capsule radii.
    """

    hand_length: float
    hand_breadth: float
    bones: np.ndarray
    bases: np.ndarray
    radii: np.ndarray
    palm_radius: float

    @staticmethod
    def from_size(hand_length: float = 0.19, hand_breadth: float = 0.085) -> HandModel:
        """Build the model for hand length HL and breadth HB (m)."""
        HL, HB = float(hand_length), float(hand_breadth)
        if not (0.12 <= HL <= 0.26 and 0.05 <= HB <= 0.12):
            raise ValueError(
                f"hand_length={HL}, hand_breadth={HB}: outside human range (0.12-0.26, 0.05-0.12 m)"
            )
        mid = np.array([0.143, 0.170, 0.165, 0.117]) * HL
        prox = mid * np.array([2.39 / 1.29, 1.99 / 1.22, 1.90 / 1.21, 2.27 / 1.29])
        dist = np.array([0.097, 0.108, 0.107, 0.093]) * HL
        bones = np.concatenate([[[0.251 * HL, 0.196 * HL, 0.158 * HL]], np.stack([prox, mid, dist], 1)])
        bases = np.array(
            [
                [0.12 * HL, -0.22 * HB, 0.01 * HL],
                [0.374 * HL, -0.126 * HB, 0.0],
                [0.373 * HL, 0.0, 0.0],
                [0.336 * HL, 0.077 * HB, 0.0],
                [0.295 * HL, 0.179 * HB, 0.0],
            ]
        )
        radii = np.array([0.105, 0.095, 0.095, 0.09, 0.08]) * HB
        return HandModel(HL, HB, bones, bases, radii, palm_radius=0.14 * HB)

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Keypoints [...,21,3] m in the wrist frame for joint angles q [...,20] rad (action order)."""
        q = np.asarray(q, np.float64)
        qd = q.reshape(q.shape[:-1] + (5, 4))
        R = base_frames(np.broadcast_to(self._rest_keypoints(), q.shape[:-1] + (21, 3)))
        u, _ = _axes(R, qd[..., 1])
        zb = R[..., 2]
        kp = np.zeros(q.shape[:-1] + (21, 3))
        kp[..., CHAIN[:, 0], :] = self.bases
        p = np.broadcast_to(self.bases, q.shape[:-1] + (5, 3))
        phi = np.zeros(q.shape[:-1] + (5,))
        for j, qi in enumerate((0, 2, 3)):
            phi = phi + qd[..., qi]
            d = np.cos(phi)[..., None] * u + np.sin(phi)[..., None] * zb
            p = p + self.bones[:, j, None] * d
            kp[..., CHAIN[:, j + 1], :] = p
        return kp

    def _rest_keypoints(self) -> np.ndarray:
        kp = np.zeros((21, 3))
        kp[CHAIN[:, 0]] = self.bases
        return kp

    def bone_lengths(self) -> np.ndarray:
        """Model bone lengths [5,3] m (base->j2, j2->j3, j3->tip)."""
        return self.bones.copy()


def bone_lengths(keypoints: np.ndarray) -> np.ndarray:
    """Measured bone lengths [...,5,3] m of each digit's chain (frame-independent)."""
    pts = np.asarray(keypoints, np.float64)[..., CHAIN, :]
    return np.linalg.norm(np.diff(pts, axis=-2), axis=-1)


def joint_limit_violation(q: np.ndarray) -> np.ndarray:
    """Amount [...,20] rad by which q leaves [JOINT_LOWER, JOINT_UPPER] (0 inside)."""
    return np.maximum(JOINT_LOWER - q, 0.0) + np.maximum(q - JOINT_UPPER, 0.0)


#: capsule segments of the hand as keypoint index pairs: 15 phalanges then 5 palm links
CAPSULE_PAIRS = np.array(
    [(CHAIN[f, j], CHAIN[f, j + 1]) for f in range(5) for j in range(3)]
    + [(0, 5), (0, 17), (5, 17), (0, 1), (1, 5)]
)


def hand_capsules(kp: np.ndarray, radii: np.ndarray, palm_radius: float):
    """Hand as capsules: segments [...,20,2,3] (same frame as kp [...,21,3]), radii [20] m, and the indices of
    the 5 distal capsules (their end sphere is the fingertip pad)."""
    seg = np.asarray(kp)[..., CAPSULE_PAIRS, :]
    rad = np.concatenate([np.repeat(np.asarray(radii, np.float64), 3), np.full(5, palm_radius)])
    return seg, rad, np.arange(2, 15, 3)
