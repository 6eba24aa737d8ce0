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

Every read is validated and every error names the file, the field and, for array data, the first bad frame
(:class:`RecordingFormatError`): ``RecordingFile`` checks the attributes and the datasets' shapes and dtypes
on open (metadata only, nothing read), and each slice read through ``rf.keypoints`` / ``rf.wrist_pose`` /
``rf.object_pose`` is checked for NaN / Inf and ranges (positions within ``MAX_POSITION`` of the origin,
unit quaternions) as it is read; ``rf.check()`` reads and checks all of them at once.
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
MAX_POSITION = 10.0  # m: a world-frame coordinate beyond this means another unit (mm) or garbage
QUAT_TOL = 1e-3  # largest | |q| - 1 | of a stored unit quaternion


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


def _first_bad(bad_rows: np.ndarray) -> int:
    return int(np.flatnonzero(bad_rows)[0])


def check_values(path, name: str, x: np.ndarray, frames: np.ndarray | None = None) -> None:
    """NaN / Inf and range checks of frames of array field ``name`` ([t, ...]); ``frames`` their indices.

    keypoints: finite metres within MAX_POSITION; wrist_pose / object_pose: finite, position within
    MAX_POSITION, unit quaternion (QUAT_TOL); taxels / rgb: any uint8 value is valid.
    """
    if name not in ("keypoints", "wrist_pose", "object_pose") or x.size == 0:
        return
    fr = np.arange(x.shape[0]) if frames is None else frames
    flat = np.asarray(x, np.float64).reshape(x.shape[0], -1)
    bad = ~np.isfinite(flat).all(1)
    if bad.any():
        i = _first_bad(bad)
        raise _err(path, name, f"frame {fr[i]}: NaN or Inf ({int(bad.sum())} such frames)")
    pos = flat if name == "keypoints" else flat[:, :3]
    far = np.abs(pos).max(1) > MAX_POSITION
    if far.any():
        i = _first_bad(far)
        raise _err(
            path, name, f"frame {fr[i]}: coordinate {np.abs(pos[i]).max():.4g} beyond {MAX_POSITION:g} m "
            "(positions are metres)"
        )  # fmt: skip
    if name != "keypoints":
        off = np.abs(np.linalg.norm(flat[:, 3:7], axis=1) - 1.0)
        if (off > QUAT_TOL).any():
            i = _first_bad(off > QUAT_TOL)
            raise _err(path, name, f"frame {fr[i]}: quaternion norm off by {off[i]:.3g} (must be unit)")


def _check_meta(path, rec) -> None:
    """Attributes: fps, task, axis, object / subject ids."""
    fps = rec.fps
    if not (np.isfinite(fps) and fps > 0):
        raise _err(path, "fps", f"must be > 0, got {fps}")
    if rec.task not in TASKS:
        raise _err(path, "task", f"must be one of {TASKS}, got {rec.task!r}")
    ax = np.asarray(rec.axis, dtype=np.float64)
    if ax.shape != (3,) or not np.isfinite(ax).all() or abs(np.linalg.norm(ax) - 1.0) > 1e-3:
        raise _err(path, "axis", f"must be a unit 3-vector, got {ax.tolist()}")
    for name in ("object_id", "subject_id"):
        v = getattr(rec, name)
        if int(v) != v or v < 0:
            raise _err(path, name, f"must be a non-negative integer, got {v!r}")


def _check_layout(path, shapes: dict[str, tuple], dtypes: dict[str, np.dtype]) -> int:
    """Shapes and dtypes of the array fields (names -> shape / dtype); -> T. rgb fields are ``rgb/<cam>``."""
    kp = shapes["keypoints"]
    if len(kp) != 3 or kp[1:] != (NUM_KEYPOINTS, 3):
        raise _err(path, "keypoints", f"expected shape [T,21,3], got {list(kp)}")
    T = kp[0]
    if T < 1:
        raise _err(path, "keypoints", "recording has no frames")
    want = {"wrist_pose": (T, 7), "taxels": (T, NUM_TAXELS), "object_pose": (T, 7)}
    for name, shape in want.items():
        if name in shapes and tuple(shapes[name]) != shape:
            raise _err(path, name, f"expected shape [{', '.join(map(str, shape))}], got {list(shapes[name])}")
    for name in ("keypoints", "wrist_pose", "object_pose"):
        if name in dtypes and not np.issubdtype(dtypes[name], np.floating):
            raise _err(path, name, f"expected floats (metres / quaternions), got dtype {dtypes[name]}")
    if dtypes["taxels"] != np.uint8:
        raise _err(path, "taxels", f"expected dtype uint8, got {dtypes['taxels']}")
    for name, shape in shapes.items():
        if name.startswith("rgb/") and (
            len(shape) != 4 or shape[0] != T or shape[3] != 3 or dtypes[name] != np.uint8
        ):
            raise _err(path, name, f"expected uint8 [{T},H,W,3], got {dtypes[name]} {list(shape)}")
    return T


def validate_arrays(rec: Recording, path="<memory>") -> None:
    """Check shapes, dtypes, finiteness, ranges and metadata; raise RecordingFormatError naming the field."""
    arrays = {"keypoints": rec.keypoints, "wrist_pose": rec.wrist_pose, "taxels": rec.taxels}
    if rec.object_pose is not None:
        arrays["object_pose"] = rec.object_pose
    arrays.update({f"rgb/{cam}": im for cam, im in rec.rgb.items()})
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    _check_layout(path, {k: v.shape for k, v in arrays.items()}, {k: v.dtype for k, v in arrays.items()})
    for name in ("keypoints", "wrist_pose", "object_pose"):
        if name in arrays:
            check_values(path, name, arrays[name])
    _check_meta(path, rec)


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


class CheckedDataset:
    """An h5py dataset of a recording whose reads are checked (``check_values``) as they happen.

    Lazy like the dataset it wraps: ``shape`` / ``dtype`` / ``len`` without reading; ``ds[a:b]`` reads frames
    a..b-1 and raises RecordingFormatError naming the file, the field and the bad frame.
    """

    def __init__(self, path: Path, name: str, ds: h5py.Dataset):
        self.path, self.name, self.dataset = path, name, ds

    shape = property(lambda self: self.dataset.shape)
    dtype = property(lambda self: self.dataset.dtype)
    ndim = property(lambda self: self.dataset.ndim)
    chunks = property(lambda self: self.dataset.chunks)

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, key) -> np.ndarray:
        try:
            x = self.dataset[key]
        except OSError as e:  # a damaged chunk inside an otherwise readable file
            raise _err(self.path, self.name, f"unreadable data ({e})") from e
        first = key[0] if isinstance(key, tuple) and key else (slice(None) if key == () else key)
        frames = np.arange(self.shape[0])[first]
        x_t = np.asarray(x)
        if np.ndim(frames) == 0:  # one frame: its own axis is gone
            x_t, frames = x_t[None], np.array([frames])
        if x_t.ndim == len(self.shape):
            check_values(self.path, self.name, x_t, frames)
        return x

    def __array__(self, dtype=None, copy=None):
        x = self[()]
        return x if dtype is None else x.astype(dtype)


class RecordingFile:
    """Lazy, checked read access to one recording: metadata on open, arrays only when asked (``with`` closes).

    ``rf.keypoints``/``rf.taxels``/... are :class:`CheckedDataset` views (slice them: ``rf.taxels[10:20]``);
    on open the attributes and the datasets' shapes and dtypes are checked, each read checks its values.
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
        try:
            self._open_checks()
        except BaseException:
            self._f.close()
            raise

    def _open_checks(self) -> None:
        a = self._f.attrs
        if a.get("format") != FORMAT_NAME:
            raise _err(self.path, "format", f"expected {FORMAT_NAME!r}, got {a.get('format')!r}")
        ver = int(a.get("format_version", -1))
        if ver != FORMAT_VERSION:
            raise _err(self.path, "format_version", f"file has {ver}, this reader supports {FORMAT_VERSION}")
        for name in self._REQUIRED:
            if name not in self._f or not isinstance(self._f[name], h5py.Dataset):
                raise _err(self.path, name, "missing dataset")
        for name in ("fps", "task", "object_id", "subject_id", "axis"):
            if name not in a:
                raise _err(self.path, name, "missing attribute")
        try:
            self.fps = float(a["fps"])
            self.task = str(a["task"])
            self.object_id = int(a["object_id"])
            self.object_name = str(a.get("object_name", ""))
            self.subject_id = int(a["subject_id"])
            self.axis = np.asarray(a["axis"], np.float64)
        except (TypeError, ValueError) as e:
            raise RecordingFormatError(f"{self.path}: attributes: {e}") from e
        for name in ("object_shape", "generator"):
            try:
                setattr(self, name, json.loads(a[name]) if name in a else None)
            except (TypeError, ValueError) as e:
                raise _err(self.path, name, f"not valid JSON ({e})") from e
        _check_meta(self.path, self)
        names = [*self._REQUIRED, *(["object_pose"] if "object_pose" in self._f else [])]
        names += [f"rgb/{c}" for c in self.cameras]
        _check_layout(self.path, {n: self._f[n].shape for n in names}, {n: self._f[n].dtype for n in names})
        self.num_frames = int(self._f["keypoints"].shape[0])

    def _checked(self, name: str) -> CheckedDataset:
        return CheckedDataset(self.path, name, self._f[name])

    keypoints = property(lambda self: self._checked("keypoints"))
    wrist_pose = property(lambda self: self._checked("wrist_pose"))
    taxels = property(lambda self: self._checked("taxels"))
    object_pose = property(lambda self: self._checked("object_pose") if "object_pose" in self._f else None)

    @property
    def cameras(self) -> list[str]:
        return sorted(self._f["rgb"].keys()) if "rgb" in self._f else []

    def rgb(self, camera: str = "cam0") -> CheckedDataset:
        """Lazy dataset [T,H,W,3] uint8 of ``camera``."""
        if camera not in self.cameras:
            raise _err(self.path, f"rgb/{camera}", f"no such camera (have {self.cameras})")
        return self._checked(f"rgb/{camera}")

    def check(self) -> None:
        """Read and check every non-image array (keypoints, wrist_pose, taxels, object_pose)."""
        for name in ("keypoints", "wrist_pose", "taxels", "object_pose"):
            if name in self._f:
                self._checked(name)[()]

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
