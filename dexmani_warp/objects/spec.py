"""What a generator produces for one task object: geometry, mass, joint and the reward reference points.

Frames. The *object frame* has its origin on the table top under the object, +z up; ``add_object``'s
``xform`` places it in the world. The *body frame* is that of the moving part (cap, handle, free object);
at rest (joint angle 0) it sits at ``body_pos`` in the object frame with the same orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from dexmani_warp.registry import object_keys

from .shapes import Part

# ObjectSpec.task is an object catalogue key: the `objects` of a registered task (dexmani_warp.registry)
SPLITS = ("seen", "unseen")


@dataclass(frozen=True)
class JointSpec:
    """Revolute joint between the fixed base and the moving body.

    ``axis`` unit [3] in the object (= body) frame, oriented so that a positive joint angle is the task's
    turn sense (cap: counter-clockwise seen from above -> +z; faucet: clockwise -> -z). The joint origin is
    the body-frame origin. ``damping`` N m s/rad, ``friction`` N m (dry, SolverMuJoCo), ``armature``
    kg m^2, ``limit_deg`` (lower, upper) degrees or None for unlimited.
    """

    axis: tuple[float, float, float]
    damping: float
    friction: float
    armature: float
    limit_deg: tuple[float, float] | None = None

    def __post_init__(self):
        n = math.sqrt(sum(a * a for a in self.axis))
        if abs(n - 1.0) > 1e-6:
            raise ValueError(f"JointSpec.axis: must be a unit vector, got {self.axis} (norm {n:.4f})")
        for name in ("damping", "friction", "armature"):
            if getattr(self, name) < 0:
                raise ValueError(f"JointSpec.{name}: must be >= 0, got {getattr(self, name)}")
        if self.limit_deg is not None and not self.limit_deg[0] < self.limit_deg[1]:
            raise ValueError(f"JointSpec.limit_deg: need lower < upper, got {self.limit_deg}")


@dataclass(frozen=True)
class ObjectSpec:
    """One generated object.

    ``base_parts`` (object frame) form the fixed base (empty for a free rotate object); ``body_parts`` (body
    frame) the moving part of ``body_mass`` kg. ``ref_point`` [3] body frame, m: the point the reward's
    distance terms refer to (cap: on the axis 2 cm below the cap top; faucet: hub top; rotate: centre).
    ``fingertip_targets`` 5 x [3] body frame, m, slots thumb..little (cap/rotate: all ``ref_point``).
    ``mu`` contact friction coefficient of every collider. ``params`` are generator knobs for the docs.
    """

    task: str
    split: str
    name: str
    category: str
    body_parts: tuple[Part, ...]
    body_pos: tuple[float, float, float]
    body_mass: float
    ref_point: tuple[float, float, float]
    fingertip_targets: tuple[tuple[float, float, float], ...]
    mu: float
    base_parts: tuple[Part, ...] = ()
    base_mass: float = 0.5
    joint: JointSpec | None = None
    params: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.task not in object_keys():
            raise ValueError(f"ObjectSpec.task: expected one of {object_keys()}, got {self.task!r}")
        if self.split not in SPLITS:
            raise ValueError(f"ObjectSpec.split: expected one of {SPLITS}, got {self.split!r}")
        if not self.body_parts:
            raise ValueError(f"ObjectSpec {self.name}: body_parts is empty")
        if (self.joint is None) != (not self.base_parts):
            raise ValueError(f"ObjectSpec {self.name}: a joint needs a base and a base needs a joint")
        if len(self.fingertip_targets) != 5:
            raise ValueError(
                f"ObjectSpec {self.name}: fingertip_targets needs 5 points (slots thumb..little)"
            )
        if self.body_mass <= 0 or self.base_mass <= 0 or self.mu <= 0:
            raise ValueError(f"ObjectSpec {self.name}: body_mass, base_mass and mu must be > 0")
