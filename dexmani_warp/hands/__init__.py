"""Dexterous hands: `HandSpec`, the built-in registry, `load_hand` and `add_hand` (Newton ModelBuilder).

Built-in hands (``leap``, ``allegro``, ``shadow``, ``xhand``) are URDFs authored in ``hands/urdf/``, converted
to ``assets_usd/hands/*.usda`` by `dexmani_warp.convert_urdf`; see docs/hands.md.
"""

from .loader import add_hand, assets_dir, load_hand, wrist_transform
from .registry import BUILTIN, HandMeta, builtin
from .spec import FINGER_SLOTS, HandInstance, HandSpec

__all__ = [
    "BUILTIN",
    "FINGER_SLOTS",
    "HandInstance",
    "HandMeta",
    "HandSpec",
    "add_hand",
    "assets_dir",
    "builtin",
    "load_hand",
    "wrist_transform",
]
