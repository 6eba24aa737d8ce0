"""Procedural task objects (caps, rotate objects, faucets) as UsdPhysics USD plus split manifests.

``load_manifest(task, split)`` lists a split; ``add_object(builder, entry, xform)`` adds one object to a
Newton ``ModelBuilder`` and returns an :class:`ObjectInstance`. ``python -m dexmani_warp.objects.build``
regenerates ``assets_usd/objects``; ``python -m dexmani_warp.objects.add MESH ...`` makes objects from
meshes and ``python -m dexmani_warp.objects.reach`` tells which sizes each hand reaches. See docs/objects.md.
"""

from .loader import ObjectInstance, add_object, load_manifest
from .manifest import ManifestEntry

__all__ = ["ManifestEntry", "ObjectInstance", "add_object", "load_manifest"]
