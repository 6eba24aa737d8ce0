"""Recording format: round trip, lazy access and validation errors that name the file and the field."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from dexmani_warp.human.format import (
    FORMAT_VERSION,
    CheckedDataset,
    Recording,
    RecordingFile,
    RecordingFormatError,
    list_recordings,
    read_recording,
    write_recording,
)


def _rec(rng, T=12, rgb=True) -> Recording:
    q = rng.normal(size=(T, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Recording(
        keypoints=rng.normal(size=(T, 21, 3)).astype(np.float32),
        wrist_pose=np.concatenate([rng.normal(size=(T, 3)), q], 1).astype(np.float32),
        taxels=rng.integers(0, 256, size=(T, 256), dtype=np.uint8),
        fps=30.0, task="unscrew_cap", object_id=3, subject_id=1, axis=np.array([0.0, 0.0, 1.0]),
        object_name="cap", rgb={"cam0": rng.integers(0, 256, (T, 8, 8, 3), dtype=np.uint8)} if rgb else {},
        object_pose=np.concatenate([rng.normal(size=(T, 3)), q], 1).astype(np.float32),
        object_shape={"name": "cap"}, generator={"seed": 1},
    )  # fmt: skip


def test_round_trip(tmp_path, rng):
    rec = _rec(rng)
    path = write_recording(tmp_path / "a.h5", rec)
    back = read_recording(path)
    for k in ("keypoints", "wrist_pose", "taxels", "object_pose"):
        np.testing.assert_array_equal(getattr(back, k), getattr(rec, k))
    np.testing.assert_array_equal(back.rgb["cam0"], rec.rgb["cam0"])
    assert (back.fps, back.task, back.object_id, back.subject_id, back.object_name) == (
        30.0,
        "unscrew_cap",
        3,
        1,
        "cap",
    )
    assert back.object_shape == {"name": "cap"} and back.generator == {"seed": 1}
    np.testing.assert_allclose(back.axis, [0, 0, 1])
    assert list_recordings(tmp_path) == [path]
    assert not list(tmp_path.glob("*.tmp"))  # atomic write leaves no temp file


def test_lazy_access(tmp_path, rng):
    rec = _rec(rng, T=20)
    path = write_recording(tmp_path / "a.h5", rec)
    with RecordingFile(path) as rf:
        assert rf.num_frames == 20 and rf.cameras == ["cam0"]
        assert isinstance(rf.taxels, CheckedDataset) and rf.taxels.shape == (20, 256)  # nothing read yet
        np.testing.assert_array_equal(rf.taxels[5:7], rec.taxels[5:7])
        assert rf.rgb("cam0").chunks[0] <= 8
        with pytest.raises(RecordingFormatError, match="rgb/cam1"):
            rf.rgb("cam1")
    assert read_recording(path, rgb=False).rgb == {}


@pytest.mark.parametrize(
    "field, change",
    [
        ("keypoints", lambda r: setattr(r, "keypoints", r.keypoints[:, :20])),
        ("taxels", lambda r: setattr(r, "taxels", r.taxels.astype(np.int16))),
        ("wrist_pose", lambda r: setattr(r, "wrist_pose", r.wrist_pose * 2)),
        ("task", lambda r: setattr(r, "task", "turn_faucet")),
        ("axis", lambda r: setattr(r, "axis", np.array([0.0, 0.0, 2.0]))),
        ("rgb/cam0", lambda r: r.rgb.__setitem__("cam0", r.rgb["cam0"][:3])),
    ],
)
def test_write_rejects_bad_fields(tmp_path, rng, field, change):
    rec = _rec(rng)
    change(rec)
    with pytest.raises(RecordingFormatError, match=f"bad.h5: field '{field}'"):
        write_recording(tmp_path / "bad.h5", rec)
    assert not (tmp_path / "bad.h5").exists()


def test_read_errors_name_file_and_field(tmp_path, rng):
    path = write_recording(tmp_path / "a.h5", _rec(rng))
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(RecordingFormatError, match="a.h5: field 'format_version'"):
        read_recording(path)
    path = write_recording(tmp_path / "b.h5", _rec(rng))
    with h5py.File(path, "a") as f:
        del f["taxels"]
    with pytest.raises(RecordingFormatError, match="b.h5: field 'taxels': missing"):
        read_recording(path)
    (tmp_path / "c.h5").write_bytes(b"not hdf5")
    with pytest.raises(RecordingFormatError, match="c.h5"):
        read_recording(tmp_path / "c.h5")
    with pytest.raises(FileNotFoundError):
        list_recordings(tmp_path / "nothing")


def _edit(path, name, fn):
    """Replace dataset ``name`` of the file at ``path`` by ``fn(old array)`` (any shape / dtype)."""
    with h5py.File(path, "a") as f:
        x = fn(f[name][()])
        del f[name]
        f.create_dataset(name, data=x)


def test_lazy_reads_check_values_and_name_the_frame(tmp_path, rng):
    path = write_recording(tmp_path / "nan.h5", _rec(rng, T=20))
    _edit(path, "keypoints", lambda kp: np.where(np.arange(20)[:, None, None] == 13, np.nan, kp))
    with RecordingFile(path) as rf:  # opening reads metadata only: fine
        np.testing.assert_array_equal(rf.keypoints[:5].shape, (5, 21, 3))  # frames 0-4 are good
        with pytest.raises(RecordingFormatError, match=r"nan.h5: field 'keypoints': frame 13: NaN"):
            rf.keypoints[10:15]
        with pytest.raises(RecordingFormatError, match="frame 13"):
            rf.keypoints[13]
        with pytest.raises(RecordingFormatError, match="frame 13"):
            rf.check()
    path = write_recording(tmp_path / "mm.h5", _rec(rng))
    _edit(path, "keypoints", lambda kp: kp * 1000.0)  # millimetres
    with pytest.raises(RecordingFormatError, match="mm.h5: field 'keypoints': frame 0: coordinate .* m"):
        read_recording(path)
    path = write_recording(tmp_path / "q.h5", _rec(rng))
    _edit(path, "object_pose", lambda x: np.concatenate([x[:, :3], 2 * x[:, 3:]], 1))
    with pytest.raises(RecordingFormatError, match="q.h5: field 'object_pose': frame 0: quaternion"):
        RecordingFile(path).object_pose[()]


@pytest.mark.parametrize(
    "name, fn, msg",
    [
        ("keypoints", lambda x: x[:, :20], r"'keypoints': expected shape \[T,21,3\], got \[12, 20, 3\]"),
        ("keypoints", lambda x: x.astype(np.int32), "'keypoints': expected floats"),
        ("taxels", lambda x: x[:5], r"'taxels': expected shape \[12, 256\]"),
        ("wrist_pose", lambda x: x[:, :6], r"'wrist_pose': expected shape \[12, 7\]"),
        ("rgb/cam0", lambda x: x[..., :1], r"'rgb/cam0': expected uint8 \[12,H,W,3\]"),
    ],
)
def test_open_checks_shapes_and_dtypes(tmp_path, rng, name, fn, msg):
    path = write_recording(tmp_path / "bad.h5", _rec(rng))
    _edit(path, name, fn)
    with pytest.raises(RecordingFormatError, match=f"bad.h5: field {msg}"):
        RecordingFile(path)


def test_truncated_file_is_one_line_naming_it(tmp_path, rng):
    path = write_recording(tmp_path / "cut.h5", _rec(rng))
    path.write_bytes(path.read_bytes()[:3000])
    with pytest.raises(RecordingFormatError, match="cut.h5") as e:
        RecordingFile(path).check()
    assert "\n" not in str(e.value).split(" (")[0]
