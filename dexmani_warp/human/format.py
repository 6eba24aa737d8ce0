"""Human rotation recording format (HDF5), version ``FORMAT_VERSION``: write, lazy open, validate.

One recording = one ``.h5`` file. Layout (spec and rationale: docs/human_data.md)::

    attrs        format="dexmani_human", format_version, fps, task, object_id, object_name,
                 subject_id, axis (3,) task axis d (wrist frame), hand="right", [object_shape, generator]
    keypoints    [T,21,3] float32  m, world frame, Manus/MediaPipe order (wrist, thumb CMC..tip,
                                   index MCP..tip, middle, ring, little)
    wrist_pose   [T,7]    float32  px,py,pz,qx,qy,qz,qw of the wrist frame in the world (m, unit quat)
    taxels       [T,256]  uint8    Juqiao right-glove slots (0-based slot = 1-based spec id - 1)
    rgb/cam0..   [T,H,W,3] uint8   optional, one dataset per camera, chunked along T, lzf
    object_pose  [T,7]    float32  optional, object frame in the world (synthetic data has it)
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from dexmani_warp.atomic import atomic_path

FORMAT_NAME = "dexmani_human"
FORMAT_VERSION = 1
TASKS = ("unscrew_cap", "rotate_object")
NUM_KEYPOINTS = 21
NUM_TAXELS = 256


class RecordingFormatError(ValueError):
    """A recording file breaks the format; the message names the file and the field."""


@dataclass
class Recording:
    """One human rotation demonstration held in memory (T frames)."""

    keypoints: np.ndarray  # [T,21,3] float32 m, world frame
    wrist_pose: np.ndarray  # [T,7] float32 px,py,pz,qx,qy,qz,qw
    taxels: np.ndarray  # [T,256] uint8
    fps: float
    task: str
    object_id: int
    subject_id: int
    axis: np.ndarray  # [3] unit, wrist frame
    object_name: str = ""
    rgb: dict[str, np.ndarray] = field(default_factory=dict)  # camera -> [T,H,W,3] uint8
    object_pose: np.ndarray | None = None  # [T,7] float32
    object_shape: dict | None = None  # generator's object description (synthetic data)
    generator: dict | None = None  # generator config and seed (synthetic data)

    @property
    def num_frames(self) -> int:
        return int(self.keypoints.shape[0])


def _err(path, field_name: str, msg: str) -> RecordingFormatError:
    return RecordingFormatError(f"{path}: field '{field_name}': {msg}")


def validate_arrays(rec: Recording, path="<memory>") -> None:
    """Check shapes, dtypes, finiteness and metadata; raise RecordingFormatError naming the field."""
    kp = np.asarray(rec.keypoints)
    if kp.ndim != 3 or kp.shape[1:] != (NUM_KEYPOINTS, 3):
        raise _err(path, "keypoints", f"expected shape [T,21,3], got {list(kp.shape)}")
    T = kp.shape[0]
    if T < 1:
        raise _err(path, "keypoints", "recording has no frames")
    if not np.issubdtype(kp.dtype, np.floating) or not np.isfinite(kp).all():
        raise _err(path, "keypoints", "must be finite floats (metres)")
    wp_ = np.asarray(rec.wrist_pose)
    if wp_.shape != (T, 7):
        raise _err(path, "wrist_pose", f"expected shape [{T},7], got {list(wp_.shape)}")
    if not np.isfinite(wp_).all():
        raise _err(path, "wrist_pose", "contains NaN or Inf")
    qn = np.linalg.norm(wp_[:, 3:], axis=1)
    if np.abs(qn - 1.0).max() > 1e-3:
        raise _err(path, "wrist_pose", f"quaternion norm off by {np.abs(qn - 1).max():.3g} (must be unit)")
    tx = np.asarray(rec.taxels)
    if tx.shape != (T, NUM_TAXELS):
        raise _err(path, "taxels", f"expected shape [{T},256], got {list(tx.shape)}")
    if tx.dtype != np.uint8:
        raise _err(path, "taxels", f"expected dtype uint8, got {tx.dtype}")
    for cam, im in rec.rgb.items():
        if im.ndim != 4 or im.shape[0] != T or im.shape[3] != 3 or im.dtype != np.uint8:
            raise _err(path, f"rgb/{cam}", f"expected uint8 [{T},H,W,3], got {im.dtype} {list(im.shape)}")
    if rec.object_pose is not None and np.asarray(rec.object_pose).shape != (T, 7):
        raise _err(path, "object_pose", f"expected shape [{T},7], got {list(np.shape(rec.object_pose))}")
    if not (np.isfinite(rec.fps) and rec.fps > 0):
        raise _err(path, "fps", f"must be > 0, got {rec.fps}")
    if rec.task not in TASKS:
        raise _err(path, "task", f"must be one of {TASKS}, got {rec.task!r}")
    ax = np.asarray(rec.axis, dtype=np.float64)
    if ax.shape != (3,) or abs(np.linalg.norm(ax) - 1.0) > 1e-3:
        raise _err(path, "axis", f"must be a unit 3-vector, got {ax.tolist()}")
    for name in ("object_id", "subject_id"):
        v = getattr(rec, name)
        if int(v) != v or v < 0:
            raise _err(path, name, f"must be a non-negative integer, got {v!r}")


def write_recording(path, rec: Recording, *, rgb_compression: str = "lzf", rgb_chunk: int = 8) -> Path:
    """Validate ``rec`` and write it atomically (temp file + os.replace) to ``path``; returns the path."""
    path = Path(path)
    validate_arrays(rec, path)
    with atomic_path(path, suffix=".h5.tmp") as tmp, h5py.File(tmp, "w") as f:
        f.attrs.update(
            format=FORMAT_NAME,
            format_version=FORMAT_VERSION,
            fps=float(rec.fps),
            task=rec.task,
            object_id=int(rec.object_id),
            object_name=rec.object_name,
            subject_id=int(rec.subject_id),
            axis=np.asarray(rec.axis, np.float64),
            hand="right",
        )
        if rec.object_shape is not None:
            f.attrs["object_shape"] = json.dumps(rec.object_shape)
        if rec.generator is not None:
            f.attrs["generator"] = json.dumps(rec.generator)
        f.create_dataset("keypoints", data=np.asarray(rec.keypoints, np.float32), compression="gzip")
        f.create_dataset("wrist_pose", data=np.asarray(rec.wrist_pose, np.float32), compression="gzip")
        f.create_dataset("taxels", data=rec.taxels, compression="gzip")
        if rec.object_pose is not None:
            f.create_dataset("object_pose", data=np.asarray(rec.object_pose, np.float32), compression="gzip")
        for cam, im in rec.rgb.items():
            chunk = (min(rgb_chunk, im.shape[0]),) + im.shape[1:]
            f.create_dataset(f"rgb/{cam}", data=im, chunks=chunk, compression=rgb_compression)
    return path


class RecordingFile:
    """Lazy read access to one recording: metadata on open, arrays only when asked (``with`` closes it).

    ``rf.keypoints``/``rf.taxels``/... are h5py datasets (slice them: ``rf.taxels[10:20]``).
    """

    _REQUIRED = ("keypoints", "wrist_pose", "taxels")

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: recording file not found")
        try:
            self._f = h5py.File(self.path, "r")
        except OSError as e:
            raise RecordingFormatError(f"{self.path}: not a readable HDF5 file ({e})") from e
        a = self._f.attrs
        if a.get("format") != FORMAT_NAME:
            raise _err(self.path, "format", f"expected {FORMAT_NAME!r}, got {a.get('format')!r}")
        ver = int(a.get("format_version", -1))
        if ver != FORMAT_VERSION:
            raise _err(self.path, "format_version", f"file has {ver}, this reader supports {FORMAT_VERSION}")
        for name in self._REQUIRED:
            if name not in self._f:
                raise _err(self.path, name, "missing dataset")
        for name in ("fps", "task", "object_id", "subject_id", "axis"):
            if name not in a:
                raise _err(self.path, name, "missing attribute")
        self.fps = float(a["fps"])
        self.task = str(a["task"])
        self.object_id = int(a["object_id"])
        self.object_name = str(a.get("object_name", ""))
        self.subject_id = int(a["subject_id"])
        self.axis = np.asarray(a["axis"], np.float64)
        self.object_shape = json.loads(a["object_shape"]) if "object_shape" in a else None
        self.generator = json.loads(a["generator"]) if "generator" in a else None
        self.num_frames = int(self._f["keypoints"].shape[0])

    keypoints = property(lambda self: self._f["keypoints"])
    wrist_pose = property(lambda self: self._f["wrist_pose"])
    taxels = property(lambda self: self._f["taxels"])
    object_pose = property(lambda self: self._f["object_pose"] if "object_pose" in self._f else None)

    @property
    def cameras(self) -> list[str]:
        return sorted(self._f["rgb"].keys()) if "rgb" in self._f else []

    def rgb(self, camera: str = "cam0"):
        """h5py dataset [T,H,W,3] uint8 of ``camera``."""
        if camera not in self.cameras:
            raise _err(self.path, f"rgb/{camera}", f"no such camera (have {self.cameras})")
        return self._f[f"rgb/{camera}"]

    def load(self, *, rgb: bool = True) -> Recording:
        """Read everything into a validated :class:`Recording` (RGB only when ``rgb``)."""
        op = self.object_pose
        rec = Recording(
            keypoints=self.keypoints[()],
            wrist_pose=self.wrist_pose[()],
            taxels=self.taxels[()],
            fps=self.fps,
            task=self.task,
            object_id=self.object_id,
            subject_id=self.subject_id,
            axis=self.axis,
            object_name=self.object_name,
            rgb={c: self.rgb(c)[()] for c in self.cameras} if rgb else {},
            object_pose=None if op is None else op[()],
            object_shape=self.object_shape,
            generator=self.generator,
        )
        validate_arrays(rec, self.path)
        return rec

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_recording(path, *, rgb: bool = True) -> Recording:
    """Load and validate one recording file."""
    with RecordingFile(path) as rf:
        return rf.load(rgb=rgb)


def list_recordings(root) -> list[Path]:
    """Sorted ``*.h5`` recordings under ``root`` (recursively); raises if there are none."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: recordings folder not found")
    files = sorted(p for p in root.rglob("*.h5") if not p.name.endswith(".labels.h5"))
    if not files:
        raise FileNotFoundError(f"{root}: no *.h5 recordings found")
    return files
