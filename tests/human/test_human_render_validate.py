"""RGB renderer and the validation command."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dexmani_warp.human.format import list_recordings, read_recording
from dexmani_warp.human.kinematics import HandModel
from dexmani_warp.human.render import render_recording
from dexmani_warp.human.shapes import get_object
from dexmani_warp.human.validate import main, validate_recording


def test_render_shows_hand_and_object(tiny_root):
    rec = read_recording(list_recordings(tiny_root)[0])
    assert rec.rgb["cam0"].shape == (rec.num_frames, 16, 16, 3)
    sl = slice(0, 3)
    a = render_recording(rec.keypoints[sl], HandModel.from_size(0.19, 0.085), get_object(rec.object_name),
                         rec.object_pose[sl], rec.wrist_pose[sl], 32, cameras=2)  # fmt: skip
    assert set(a) == {"cam0", "cam1"} and a["cam0"].shape == (3, 32, 32, 3)
    img = a["cam0"].astype(float) + 1e-6
    chroma = img / img.sum(-1, keepdims=True)

    def near(color):
        c = np.asarray(color) / np.sum(color)
        return np.linalg.norm(chroma - c, axis=-1) < 0.03

    skin, obj = near((0.86, 0.67, 0.55)), near(get_object(rec.object_name).color)
    assert skin.mean() > 0.02 and obj.mean() > 0.005
    b = render_recording(rec.keypoints[sl], HandModel.from_size(0.19, 0.085), get_object(rec.object_name),
                         rec.object_pose[sl], rec.wrist_pose[sl], 32)  # fmt: skip
    np.testing.assert_array_equal(a["cam0"], b["cam0"])


def test_validate_passes_and_catches_defects(tiny_root, tmp_path):
    p = list_recordings(tiny_root)[0]
    rep = validate_recording(p)
    assert rep["failures"] == [] and rep["rotation_rad"] >= 2 * np.pi and rep["contacts_min"] >= 2
    assert (
        rep["bone_std_max_m"] < 1e-6
        and rep["penetration_max_m"] < 1.5e-3
        and rep["pad_compression_max_m"] > 0
    )
    assert np.isfinite(rep["ldlj"]) and rep["sparc"] < 0
    bad = tmp_path / "bad.h5"
    bad.write_bytes(p.read_bytes())
    with h5py.File(bad, "a") as f:
        kp = f["keypoints"][()]
        kp[::2, 8] += 0.01  # index tip jumps by 1 cm every other frame
        obj = f["object_pose"][()]
        inside = obj[:, :3] + Rotation.from_quat(obj[:, 3:]).apply([0.0, 0.0, 0.01])
        kp[:, 11] = inside  # middle DIP joint moved 1 cm into the object, on its axis
        f["keypoints"][...] = kp
    rep = validate_recording(bad)
    assert any("bone" in s for s in rep["failures"]) and any("penetration" in s for s in rep["failures"])
    out = tmp_path / "report.json"
    assert main([str(tiny_root), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["summary"]["recordings"] == 2


def test_validate_reports_each_unreadable_recording_and_fails(tiny_root, tmp_path, capsys):
    """NaN keypoints and a [T,20,3] keypoints dataset: both reported by name, field and frame; exit 1."""
    import shutil

    good, other = list_recordings(tiny_root)
    root = tmp_path / "data"
    root.mkdir()
    shutil.copy(good, root / "a_good.h5")
    for name, fn in (("b_nan.h5", lambda kp: np.where(np.arange(len(kp))[:, None, None] == 7, np.nan, kp)),
                     ("c_20kp.h5", lambda kp: kp[:, :20])):  # fmt: skip
        shutil.copy(other, root / name)
        with h5py.File(root / name, "a") as f:
            kp = fn(f["keypoints"][()])
            del f["keypoints"]
            f.create_dataset("keypoints", data=kp)
    assert main([str(root), "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "3 recordings" in out and "2 failed" in out
    assert f"FAIL {root / 'b_nan.h5'}: field 'keypoints': frame 7: NaN or Inf" in out
    assert f"FAIL {root / 'c_20kp.h5'}: field 'keypoints': expected shape [T,21,3], got [" in out
    assert "a_good" not in out  # the good one passed
    assert validate_recording(root / "a_good.h5")["failures"] == []
    with pytest.raises(SystemExit, match="no \\*.h5 recordings"):
        (tmp_path / "empty").mkdir()
        main([str(tmp_path / "empty")])
