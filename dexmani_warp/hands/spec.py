"""Typed hand description (`HandSpec`) and the indices of a hand inside a Newton builder (`HandInstance`).

A `HandSpec` is what `load_hand` reads from the ``dexmani`` customData of a hand USD plus the joint limits
authored on its UsdPhysics joints. Conventions (docs/architecture.md): finger slots 0 thumb, 1 index, 2
middle, 3 ring, 4 little (``None`` = empty slot); the wrist frame has +x toward the middle-finger base and +z
the palm normal out of the palm; angles in rad, gains in N·m/rad and N·m·s/rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FINGER_SLOTS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
"""Finger slot names in slot order."""


@dataclass(frozen=True)
class HandSpec:
    """A dexterous hand: kinematic names, limits, drive gains and finger metadata (SI units, rad).

    Per-joint tuples have length ``D = num_dofs`` and follow ``joint_names`` (Newton DOF order).
    ``fingertip_offsets[s]`` is the pad contact point in the fingertip body frame [m];
    ``root_to_wrist`` is the pose of the wrist frame in the root-link frame ``(px, py, pz, qx, qy, qz, qw)``.
    """

    name: str
    usd_path: str
    root_body: str
    joint_names: tuple[str, ...]
    joint_lower: tuple[float, ...]
    joint_upper: tuple[float, ...]
    default_q: tuple[float, ...]
    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    effort_limit: tuple[float, ...]
    armature: tuple[float, ...]
    fingertip_bodies: tuple[str | None, ...]
    fingertip_offsets: tuple[tuple[float, float, float] | None, ...]
    tactile_bodies: tuple[tuple[str, ...], ...]
    root_to_wrist: tuple[float, ...]
    mimic: dict[str, tuple[str, float, float]] = field(default_factory=dict, compare=False, hash=False)
    """Follower joint -> (leader joint, offset rad, multiplier): coupled joints, not driven by actions."""
    limit_ke: tuple[float, ...] | None = None
    """Joint-limit stiffness [N·m/rad] per joint; None (a USD without limit gains): Newton's default."""
    limit_kd: tuple[float, ...] | None = None
    """Joint-limit damping [N·m·s/rad] per joint; None: Newton's default."""

    def __post_init__(self) -> None:
        d = len(self.joint_names)
        for f in (
            "joint_lower",
            "joint_upper",
            "default_q",
            "stiffness",
            "damping",
            "effort_limit",
            "armature",
            "limit_ke",
            "limit_kd",
        ):
            v = getattr(self, f)
            if v is not None and len(v) != d:  # limit gains may be None (Newton's defaults)
                raise ValueError(f"HandSpec {self.name!r}: {f} has {len(v)} entries, expected {d}")
        for f in ("fingertip_bodies", "fingertip_offsets", "tactile_bodies"):
            if len(getattr(self, f)) != 5:
                raise ValueError(
                    f"HandSpec {self.name!r}: {f} needs 5 finger slots, got {len(getattr(self, f))}"
                )
        if len(self.root_to_wrist) != 7:
            raise ValueError(
                f"HandSpec {self.name!r}: root_to_wrist needs 7 values, got {len(self.root_to_wrist)}"
            )
        lo, hi = np.asarray(self.joint_lower), np.asarray(self.joint_upper)
        if np.any(lo > hi):
            j = int(np.argmax(lo > hi))
            raise ValueError(
                f"HandSpec {self.name!r}: joint {self.joint_names[j]!r} lower {lo[j]} > upper {hi[j]}"
            )
        q0 = np.asarray(self.default_q)
        if np.any(q0 < lo - 1e-5) or np.any(q0 > hi + 1e-5):  # limits are float32 degrees in USD
            j = int(np.argmax((q0 < lo - 1e-5) | (q0 > hi + 1e-5)))
            raise ValueError(
                f"HandSpec {self.name!r}: default_q[{self.joint_names[j]!r}] = {q0[j]} outside limits"
            )

    @property
    def num_dofs(self) -> int:
        """Number of joint DOFs D."""
        return len(self.joint_names)

    @property
    def active_slots(self) -> np.ndarray:
        """bool[5]: which finger slots have a fingertip body."""
        return np.array([b is not None for b in self.fingertip_bodies], dtype=bool)

    def action_to_target(self, a):
        """Map actions ``a`` in [-1, 1]^D (clipped) to joint targets in [lower, upper] [rad], ``[..., D]``.

        Accepts a torch tensor (result on its device and dtype) or anything numpy converts.
        """
        try:
            import torch
        except ImportError:  # pragma: no cover - torch is a dependency
            torch = None
        if torch is not None and isinstance(a, torch.Tensor):
            if a.shape[-1] != self.num_dofs:
                raise ValueError(
                    f"action_to_target: last dim of a is {a.shape[-1]}, hand has {self.num_dofs}"
                )
            lo = torch.as_tensor(self.joint_lower, dtype=a.dtype, device=a.device)
            hi = torch.as_tensor(self.joint_upper, dtype=a.dtype, device=a.device)
            return lo + 0.5 * (a.clamp(-1.0, 1.0) + 1.0) * (hi - lo)
        a = np.asarray(a, dtype=np.float64)
        if a.shape[-1] != self.num_dofs:
            raise ValueError(f"action_to_target: last dim of a is {a.shape[-1]}, hand has {self.num_dofs}")
        lo, hi = np.asarray(self.joint_lower), np.asarray(self.joint_upper)
        return lo + 0.5 * (np.clip(a, -1.0, 1.0) + 1.0) * (hi - lo)

    def target_to_action(self, q):
        """Inverse of `action_to_target` for numpy input: joint targets [rad] -> actions in [-1, 1]."""
        q = np.asarray(q, dtype=np.float64)
        lo, hi = np.asarray(self.joint_lower), np.asarray(self.joint_upper)
        return np.clip(2.0 * (q - lo) / np.maximum(hi - lo, 1e-12) - 1.0, -1.0, 1.0)


@dataclass(frozen=True)
class HandInstance:
    """Where `add_hand` put a hand inside a `newton.ModelBuilder` (indices are builder-global).

    ``fingertip_body[s]`` is -1 for an empty slot; ``tactile_body[s]`` lists body indices per slot.
    DOFs of the hand are ``dof_offset .. dof_offset + spec.num_dofs`` in `HandSpec.joint_names` order.
    """

    spec: HandSpec
    body_offset: int
    body_count: int
    joint_offset: int
    joint_count: int
    dof_offset: int
    coord_offset: int
    root_body: int
    fingertip_body: tuple[int, ...]
    tactile_body: tuple[tuple[int, ...], ...]
    articulation: int

    @property
    def fingertip_offsets(self) -> np.ndarray:
        """[5, 3] float32 pad offsets in the fingertip body frames [m] (zeros for empty slots)."""
        return np.array(
            [o if o is not None else (0.0, 0.0, 0.0) for o in self.spec.fingertip_offsets], np.float32
        )
