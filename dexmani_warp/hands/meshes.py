"""Collision meshes for the converter: load with trimesh, keep convex parts, decompose the rest with coacd.

Decompositions are cached on disk (``$DEXMANI_CACHE`` or ``~/.cache/dexmani_warp/coacd``) keyed by the mesh
file's bytes, its scale and the coacd settings, so a second conversion is fast and gives identical output.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

from dexmani_warp.atomic import atomic_path

from .urdf_model import ConversionError


def cache_dir() -> str:
    """Folder of cached convex decompositions."""
    root = os.environ.get("DEXMANI_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "dexmani_warp"))
    return os.path.join(root, "coacd")


def load_mesh(path: str, scale: tuple[float, float, float]):
    """One `trimesh.Trimesh` from an STL/OBJ/DAE/... file (scenes are concatenated), scaled per axis."""
    import trimesh

    try:
        m = trimesh.load(path, force="mesh", process=True)
    except Exception as e:
        raise ConversionError(f"{path}: cannot read mesh ({type(e).__name__}: {e})") from e
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise ConversionError(f"{path}: mesh has no triangles")
    m.apply_scale(np.asarray(scale, dtype=float))
    return m


def convex_parts(
    path: str,
    scale: tuple[float, float, float],
    mode: str = "coacd",
    threshold: float = 0.05,
    max_hulls: int = 16,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Convex pieces ``[(vertices [V, 3] m, faces [F, 3] int32), ...]`` covering the mesh.

    ``mode``: ``"coacd"`` (convex mesh kept as its hull, non-convex one decomposed) or ``"convex_hull"``
    (always one hull: fast, coarse).
    """
    if mode not in ("coacd", "convex_hull"):
        raise ValueError(f"convex_parts: mode must be 'coacd' or 'convex_hull', got {mode!r}")
    m = load_mesh(path, scale)
    hull = m.convex_hull
    if mode == "convex_hull" or m.is_convex or abs(hull.volume - m.volume) <= 1e-3 * max(hull.volume, 1e-12):
        return [(np.asarray(hull.vertices, np.float64), np.asarray(hull.faces, np.int32))]
    with open(path, "rb") as f:
        key = hashlib.sha256(f.read() + repr((tuple(scale), threshold, max_hulls, 1)).encode()).hexdigest()[
            :24
        ]
    cfile = os.path.join(cache_dir(), key + ".npz")
    if os.path.isfile(cfile):
        data = np.load(cfile)
        n = int(data["count"])
        return [(data[f"v{i}"], data[f"f{i}"]) for i in range(n)]
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int32)),
        threshold=threshold,
        max_convex_hull=max_hulls,
        seed=0,
    )
    parts = [(np.asarray(v, np.float64), np.asarray(f, np.int32)) for v, f in parts]
    os.makedirs(cache_dir(), exist_ok=True)
    arrays = {"count": np.array(len(parts))}
    for i, (v, f) in enumerate(parts):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, f
    with atomic_path(cfile) as tmp:
        np.savez(tmp, **arrays)
    return parts
