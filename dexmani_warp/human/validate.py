"""Validate human recordings: ``python -m dexmani_warp.human.validate data/human [--json report.json]``.

Per recording: total object rotation about d (needs object_pose), tactile contacts per frame, bone-length
constancy, joint-limit violations, hand-object penetration (needs object_pose + object_shape; fingertip pad
compression is reported apart, it is the intended contact), and smoothness (LDLJ, SPARC) of fingertip speed in
the wrist frame. A recording that cannot be read as the format says (wrong shapes or dtypes, NaN / Inf,
positions not in metres, a damaged file) is reported as failed with the file, field and frame, and the
others are still validated. Exits with status 1 when a recording fails a check.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from dexmani_warp import metrics
from dexmani_warp.atomic import atomic_write_json
from dexmani_warp.cli import add_debug_flag, run_main

from . import kinematics as K
from .format import RecordingFile, RecordingFormatError, list_recordings
from .glove import fingertip_contacts
from .shapes import ObjectSpec, object_sdf


@dataclass(frozen=True)
class Thresholds:
    """Pass/fail limits."""

    min_rotation: float = 2 * np.pi  # rad per recording
    min_contacts: int = 2  # fingers in contact, every frame
    min_contact_fraction: float = 0.98  # frames with >= min_contacts
    bone_std: float = 1e-4  # m, std of each bone length over time
    joint_limit: float = np.radians(1.0)  # rad, largest allowed violation
    penetration: float = 1.5e-3  # m, deepest hand point inside the object (pads excluded)


def _hand_model(rf: RecordingFile, kw: np.ndarray) -> K.HandModel:
    g = rf.generator or {}
    if "hand_length" in g:
        return K.HandModel.from_size(g["hand_length"], g["hand_breadth"])
    hb = float(np.clip(np.median(np.linalg.norm(kw[:, 5] - kw[:, 17], axis=-1)) / 0.305, 0.06, 0.11))
    return K.HandModel.from_size(0.19, hb)


def penetration(
    kp_world, wrist_pose, object_pose, spec: ObjectSpec, model: K.HandModel
) -> tuple[float, float]:
    """(deepest non-pad hand point inside the object, deepest fingertip pad compression), metres."""
    seg, rad, tips = K.hand_capsules(kp_world, model.radii, model.palm_radius)
    s = np.linspace(0, 1, 6)
    pts = seg[..., 0, None, :] + s[None, None, :, None] * (seg[..., 1, None, :] - seg[..., 0, None, :])
    Rw = Rotation.from_quat(wrist_pose[:, 3:])
    Ro = Rotation.from_quat(object_pose[:, 3:])
    theta = np.unwrap((Rw.inv() * Ro).as_rotvec()[:, 2])
    Rs = Ro * Rotation.from_euler("z", -theta[:, None])
    rel = pts - object_pose[:, None, None, :3]
    T, C, S = pts.shape[:3]
    flat = rel.reshape(T, -1, 3)
    p_obj = np.einsum("tji,tkj->tki", Ro.as_matrix(), flat).reshape(T, C, S, 3)
    p_st = np.einsum("tji,tkj->tki", Rs.as_matrix(), flat).reshape(T, C, S, 3)
    d = object_sdf(spec, p_obj, static_p=p_st) - rad[None, :, None]
    pad = np.zeros((C, S), bool)
    pad[tips, -2:] = True
    return float(max(0.0, -d[:, ~pad].min())), float(max(0.0, -d[:, pad].min()))


#: report figures that must be finite (a NaN here fails the recording)
_CHECKED = ("rotation_rad", "contacts_mean", "contact_fraction_ok", "bone_std_max_m")
_CHECKED += ("joint_violation_max_rad", "penetration_max_m", "ldlj", "sparc")


def validate_recording(path, th: Thresholds = Thresholds()) -> dict:
    """Report dict of one recording; ``report["failures"]`` lists the failed checks (empty = valid)."""
    with RecordingFile(path) as rf:  # every read below is checked (format.CheckedDataset)
        kp = rf.keypoints[()].astype(np.float64)
        wrist = rf.wrist_pose[()].astype(np.float64)
        obj = None if rf.object_pose is None else rf.object_pose[()].astype(np.float64)
        taxels = rf.taxels[()]
        fps, shape, name = rf.fps, rf.object_shape, rf.object_name
        axis = np.asarray(rf.axis, np.float64)
        kw = K.to_wrist(kp)
        model = _hand_model(rf, kw)
    rep: dict = {"recording": str(path), "object": name, "frames": int(kp.shape[0]), "fps": fps}
    contact, _, tau = fingertip_contacts(taxels)
    n_c = contact.sum(1)
    rep.update(tau=tau, contacts_mean=float(n_c.mean()), contacts_min=int(n_c.min()),
               contact_fraction_ok=float((n_c >= th.min_contacts).mean()))  # fmt: skip
    bl = K.bone_lengths(kp)
    rep["bone_std_max_m"] = float(bl.std(0).max())
    viol = K.joint_limit_violation(K.joint_angles(kw))
    rep["joint_violation_max_rad"] = float(viol.max())
    rep["joint_violation_frames"] = float((viol > 1e-6).any(1).mean())
    if obj is not None:
        rel = Rotation.from_quat(wrist[:, 3:]).inv() * Rotation.from_quat(obj[:, 3:])
        rv = rel.as_rotvec()
        theta = np.unwrap(np.arctan2(rel.as_matrix()[:, 1, 0], rel.as_matrix()[:, 0, 0]))
        # turned about the recording's axis d (its sense: +z or -z of the wrist)
        rep["rotation_rad"] = float((theta[-1] - theta[0]) * np.sign(axis[2] or 1.0))
        rep["off_axis_rotation_max_rad"] = float(np.linalg.norm(rv[:, :2], axis=1).max())
    else:
        rep["rotation_rad"] = None
    if obj is not None and shape is not None:
        pen, pad = penetration(kp, wrist, obj, ObjectSpec.from_json(shape), model)
        rep.update(penetration_max_m=pen, pad_compression_max_m=pad)
    tips = kw[:, K.TIP_INDEX]
    sp = [metrics.speed(tips[:, f], fps) for f in range(5)]
    moving = [f for f in range(5) if sp[f].max() > 1e-6]
    rep["ldlj"] = float(np.mean([metrics.ldlj(np.diff(tips[:, f], axis=0) * fps, fps) for f in moving]))
    rep["sparc"] = float(np.mean([metrics.sparc(sp[f], fps) for f in moving]))
    fails = [f"{k} is NaN" for k in _CHECKED if isinstance(rep.get(k), float) and not np.isfinite(rep[k])]
    # written as "not (value within the limit)", so that a NaN that got this far fails as well
    if rep["rotation_rad"] is not None and not rep["rotation_rad"] >= th.min_rotation:
        fails.append(f"rotation {rep['rotation_rad']:.2f} rad < {th.min_rotation:.2f}")
    if not rep["contact_fraction_ok"] >= th.min_contact_fraction:
        fails.append(f"only {rep['contact_fraction_ok']:.1%} of frames have >= {th.min_contacts} contacts")
    if not rep["bone_std_max_m"] <= th.bone_std:
        fails.append(f"bone length std {rep['bone_std_max_m'] * 1e3:.3f} mm")
    if not rep["joint_violation_max_rad"] <= th.joint_limit:
        fails.append(f"joint limit violated by {np.degrees(rep['joint_violation_max_rad']):.2f} deg")
    if not rep.get("penetration_max_m", 0.0) <= th.penetration:
        fails.append(f"penetration {rep['penetration_max_m'] * 1e3:.2f} mm")
    rep["failures"] = fails
    return rep


def unreadable_report(path, err: Exception) -> dict:
    """The report of a recording that failed its format checks: ``error`` and one failure, no figures."""
    msg = str(err).removeprefix(f"{path}: ")
    return {"recording": str(path), "object": "?", "frames": 0, "error": msg, "failures": [msg]}


def check_recording(path, th: Thresholds = Thresholds()) -> dict:
    """``validate_recording``, or the report of a recording that cannot be read (``unreadable_report``)."""
    try:
        return validate_recording(path, th)
    except (RecordingFormatError, OSError) as e:
        return unreadable_report(path, e)


def validate_dataset(root, th: Thresholds = Thresholds(), *, progress: bool = True) -> dict:
    """Validate every recording under ``root``; returns {"recordings": [...], "summary": {...}}."""
    reps = [
        check_recording(p, th) for p in tqdm(list_recordings(root), desc="validate", disable=not progress)
    ]

    def col(k):
        return np.array([r[k] for r in reps if r.get(k) is not None], np.float64)

    summary = {
        "recordings": len(reps),
        "frames": int(col("frames").sum()),
        "failed": sum(bool(r["failures"]) for r in reps),
        "unreadable": sum("error" in r for r in reps),
        "objects": len({r["object"] for r in reps if "error" not in r}),
        "thresholds": asdict(th),
    }
    keys = ("rotation_rad", "contacts_mean", "contacts_min", "contact_fraction_ok", "bone_std_max_m")
    keys += ("joint_violation_max_rad", "penetration_max_m", "pad_compression_max_m", "ldlj", "sparc")
    for k in keys:
        v = col(k)
        if v.size:
            summary[k] = {"min": float(v.min()), "mean": float(v.mean()), "max": float(v.max())}
    return {"summary": summary, "recordings": reps}


def _write_json(path, obj) -> None:
    atomic_write_json(path, obj, indent=1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", nargs="?", default="data/human", help="recordings folder (default: data/human)")
    ap.add_argument("--json", default=None, help="also write the full report here")
    ap.add_argument("--quiet", action="store_true", help="print the summary only, not one line per recording")
    add_debug_flag(ap)
    a = ap.parse_args(argv)
    try:
        res = validate_dataset(a.root)
    except FileNotFoundError as e:  # no folder, or no recordings in it
        raise SystemExit(str(e)) from None
    s = res["summary"]
    print(f"{s['recordings']} recordings, {s['frames']} frames, {s['objects']} objects, {s['failed']} failed")
    for k, v in s.items():
        if isinstance(v, dict) and "mean" in v:
            print(f"  {k:26s} min {v['min']:10.4g}  mean {v['mean']:10.4g}  max {v['max']:10.4g}")
    if not a.quiet:
        print(f"{'recording':16s} {'object':16s} {'T':>5s} {'turns':>6s} {'c_mean':>6s} {'c_min':>5s} "
              f"{'bone_um':>7s} {'lim_deg':>7s} {'pen_mm':>6s} {'ldlj':>6s} {'sparc':>6s}")  # fmt: skip
        for r in res["recordings"]:
            if "error" in r:
                print(f"{Path(r['recording']).stem:16s} unreadable: {r['error']}")
                continue
            rot = np.nan if r["rotation_rad"] is None else r["rotation_rad"] / (2 * np.pi)
            pen = r.get("penetration_max_m", np.nan) * 1e3
            lim = np.degrees(r["joint_violation_max_rad"])
            print(
                f"{Path(r['recording']).stem:16s} {r['object'][:16]:16s} {r['frames']:5d} {rot:6.2f} "
                f"{r['contacts_mean']:6.2f} {r['contacts_min']:5d} {r['bone_std_max_m'] * 1e6:7.3f} "
                f"{lim:7.2f} {pen:6.2f} {r['ldlj']:6.1f} {r['sparc']:6.2f}"
            )
    for r in res["recordings"]:
        if r["failures"]:
            print(f"FAIL {r['recording']}: {'; '.join(r['failures'])}")
    if a.json:
        _write_json(a.json, res)
    return 1 if s["failed"] else 0


if __name__ == "__main__":
    sys.exit(run_main(main))
