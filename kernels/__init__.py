"""Custom Warp kernels (installed as ``dexmani_warp.kernels``).

Each module holds the ``@wp.kernel`` / ``@wp.func`` definitions of one concept; the torch-facing
wrappers live in ``dexmani_warp`` (e.g. ``dexmani_warp.manipulability``).
"""
