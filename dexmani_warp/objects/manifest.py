"""Split manifests: ``assets_usd/objects/<task>/<split>/manifest.json``, one entry per object.

The manifest is what the task environments read; the USD file holds the geometry. Frames as in
:mod:`dexmani_warp.objects.spec` (object frame on the table, body frame on the moving part).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from dexmani_warp.atomic import atomic_write_text
from dexmani_warp.registry import object_keys

from .shapes import extents
from .spec import SPLITS, ObjectSpec

FORMAT_VERSION = 1
# $DEXMANI_ASSETS (an assets_usd folder) overrides the repository copy, as for hands (non-editable installs).
ASSETS_ROOT = (
    Path(os.environ.get("DEXMANI_ASSETS", Path(__file__).resolve().parents[2] / "assets_usd")) / "objects"
)


@dataclass(frozen=True)
class ManifestEntry:
    """One object of a split.

    ``usd`` path relative to the objects root. ``body_pos`` [3] m: body-frame origin (= joint origin) in the
    object frame. ``axis`` [3]: rotation axis, object frame, positive = task turn sense. ``joint``: None (free
    body) or dict(damping N m s/rad, friction N m, armature kg m^2, limit_deg [lo, hi] or None).
    ``ref_point`` [3], ``fingertip_targets`` [5][3]: body frame, m. ``radius`` m: moving part's reach from
    the axis; ``height`` m: its z extent; ``top_z`` m: its top in the object frame at rest.
    """

    task: str
    split: str
    name: str
    category: str
    usd: str
    body_mass: float
    mu: float
    body_pos: tuple[float, float, float]
    axis: tuple[float, float, float]
    joint: dict | None
    ref_point: tuple[float, float, float]
    fingertip_targets: tuple[tuple[float, float, float], ...]
    radius: float
    height: float
    top_z: float
    params: dict
    root: str = ""  # objects root the manifest was read from (not written); "" = the package's

    @property
    def usd_path(self) -> Path:
        return Path(self.root or ASSETS_ROOT) / self.usd


def entry_from_spec(spec: ObjectSpec, usd_rel: str) -> ManifestEntry:
    """Manifest entry of ``spec`` whose USD lives at ``usd_rel`` (relative to the objects root)."""
    radius, zmin, zmax = extents(spec.body_parts)
    axis = spec.joint.axis if spec.joint is not None else (0.0, 0.0, 1.0)
    joint = None
    if spec.joint is not None:
        j = spec.joint
        joint = dict(
            damping=j.damping,
            friction=j.friction,
            armature=j.armature,
            limit_deg=list(j.limit_deg) if j.limit_deg else None,
        )
    r = lambda v: round(float(v), 6)  # noqa: E731
    return ManifestEntry(
        task=spec.task,
        split=spec.split,
        name=spec.name,
        category=spec.category,
        usd=usd_rel,
        body_mass=r(spec.body_mass),
        mu=r(spec.mu),
        body_pos=tuple(r(v) for v in spec.body_pos),
        axis=tuple(r(v) for v in axis),
        joint=joint,
        ref_point=tuple(r(v) for v in spec.ref_point),
        fingertip_targets=tuple(tuple(r(v) for v in p) for p in spec.fingertip_targets),
        radius=r(radius),
        height=r(zmax - zmin),
        top_z=r(spec.body_pos[2] + zmax),
        params={k: (r(v) if isinstance(v, float) else v) for k, v in spec.params.items()},
    )


def manifest_path(task: str, split: str, root: Path | None = None) -> Path:
    _check_task_split(task, split)
    return Path(root or ASSETS_ROOT) / task / split / "manifest.json"


def write_manifest(path: Path, entries: list[ManifestEntry]) -> None:
    """Write ``entries`` as JSON to ``path`` atomically (temp file + os.replace)."""
    objs = [{k: v for k, v in asdict(e).items() if k != "root"} for e in entries]
    doc = {"format_version": FORMAT_VERSION, "objects": objs}
    atomic_write_text(path, json.dumps(doc, indent=1, sort_keys=True) + "\n")


_TUPLE_FIELDS = {"body_pos": 3, "axis": 3, "ref_point": 3}


def read_manifest(path: Path) -> list[ManifestEntry]:
    """Parse and validate a manifest; errors name the file, the entry and the field."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no manifest (run `python -m dexmani_warp.objects.build`)")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from e
    if doc.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: format_version {doc.get('format_version')!r}, expected {FORMAT_VERSION}")
    names = [n for n in ManifestEntry.__dataclass_fields__ if n != "root"]
    out = []
    for i, obj in enumerate(doc.get("objects", [])):
        where = f"{path}: objects[{i}] ({obj.get('name', '?')})"
        missing = [n for n in names if n not in obj]
        if missing:
            raise ValueError(f"{where}: missing field(s) {missing}")
        for f, n in _TUPLE_FIELDS.items():
            if len(obj[f]) != n:
                raise ValueError(f"{where}: field {f} needs {n} values, got {obj[f]}")
        if len(obj["fingertip_targets"]) != 5 or any(len(p) != 3 for p in obj["fingertip_targets"]):
            raise ValueError(
                f"{where}: field fingertip_targets must be 5 x 3, got {obj['fingertip_targets']}"
            )
        for f in ("body_mass", "mu", "radius", "height"):
            if not obj[f] > 0:
                raise ValueError(f"{where}: field {f} must be > 0, got {obj[f]}")
        kw = {n: obj[n] for n in names} | {"root": str(path.parents[2])}
        for f in _TUPLE_FIELDS:
            kw[f] = tuple(float(v) for v in obj[f])
        kw["fingertip_targets"] = tuple(tuple(float(v) for v in p) for p in obj["fingertip_targets"])
        out.append(ManifestEntry(**kw))
    return out


def _check_task_split(task: str, split: str) -> None:
    if task not in object_keys():
        raise ValueError(f"task: expected one of {object_keys()}, got {task!r}")
    if split not in SPLITS:
        raise ValueError(f"split: expected one of {SPLITS}, got {split!r}")
