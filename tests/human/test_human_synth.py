"""Synthetic generator: determinism by seed and the finger-gaiting invariants."""

from __future__ import annotations

import numpy as np
import pytest

from dexmani_warp.human import gait
from dexmani_warp.human import kinematics as K
from dexmani_warp.human.glove import fingertip_contacts
from dexmani_warp.human.shapes import OBJECTS, get_object
from dexmani_warp.human.synth import SynthConfig, generate_recording, main

CFG = SynthConfig(recordings=3, seed=11, frames_min=150, frames_max=160, image_size=0)


def test_catalog():
    assert len(OBJECTS) == 27 and len({o.name for o in OBJECTS}) == 27
    assert {o.task for o in OBJECTS} == {"unscrew_cap", "rotate_object"}
    kinds = {o.name.split("_")[0] for o in OBJECTS}
    assert {"cap", "cylinder", "box", "prism", "ellipsoid", "bottle", "mug"} <= kinds


def test_deterministic_by_seed():
    a, b = generate_recording(CFG, 1), generate_recording(CFG, 1)
    np.testing.assert_array_equal(a.keypoints, b.keypoints)
    np.testing.assert_array_equal(a.taxels, b.taxels)
    c = generate_recording(SynthConfig(**{**CFG.__dict__, "seed": 12}), 1)
    assert c.keypoints.shape != a.keypoints.shape or not np.allclose(c.keypoints, a.keypoints)


@pytest.mark.parametrize("index", [0, 1])
def test_recording_invariants(index):
    """Even recordings turn about the wrist's +z axis, odd ones about -z (the mirrored gait); d says which."""
    rec = generate_recording(CFG, index)
    sense = 1.0 if index % 2 == 0 else -1.0
    np.testing.assert_array_equal(rec.axis, [0.0, 0.0, sense])
    kw = K.to_wrist(rec.keypoints)
    bl = K.bone_lengths(rec.keypoints)
    assert bl.std(0).max() < 1e-6  # a rigid skeleton
    assert K.joint_limit_violation(K.joint_angles(kw)).max() < 1e-3
    contact, _, _ = fingertip_contacts(rec.taxels)
    assert contact.sum(1).min() >= 2  # at least two fingers hold the object in every frame
    from scipy.spatial.transform import Rotation

    rel = Rotation.from_quat(rec.wrist_pose[:, 3:]).inv() * Rotation.from_quat(rec.object_pose[:, 3:])
    m = rel.as_matrix()
    theta = np.unwrap(np.arctan2(m[:, 1, 0], m[:, 0, 0]))
    assert sense * (theta[-1] - theta[0]) >= 2 * np.pi  # >= one turn about d
    assert np.all(sense * np.diff(theta) > 0)


def test_gait_pace_leaves_windows_with_a_fixed_contact_set():
    """The default pace re-grasps a few times per second, not 13-26 times: most 4-frame windows keep their
    contact set (the only kind of change a robot candidate action can make)."""
    from dexmani_warp.human.synth import contact_switch_rate, fixed_contact_share

    rates, shares = [], []
    full = SynthConfig(recordings=2, seed=0, image_size=0)  # full-length recordings (500-600 frames)
    for index in range(2):
        rec = generate_recording(full, index)
        contact, _, _ = fingertip_contacts(rec.taxels)
        rates.append(contact_switch_rate(contact, rec.fps))
        shares.append(fixed_contact_share(contact, 4))
        assert rec.generator["contact_switches_per_s"] == pytest.approx(rates[-1], abs=2.0)
    assert max(rates) < 6.0, rates
    assert min(shares) > 0.4, shares
    c = np.zeros((9, 5), bool)
    c[4:, 0] = True  # one switch between frames 3 and 4
    assert contact_switch_rate(c, 8.0) == 1.0 and fixed_contact_share(c, 2) == pytest.approx(5 / 7)


def test_contacts_move_with_object_and_one_finger_releases_at_a_time():
    spec = get_object("cap_r30")
    rng = np.random.default_rng(5)
    model = K.HandModel.from_size(0.19, 0.085)
    plan = gait.plan_gait(spec, model, rng)
    theta = np.linspace(0, 3 * np.pi, 600)
    tg = gait.digit_targets(plan, spec, model, theta, np.random.default_rng(9))
    off = (~tg["in_contact"][:, plan.active]).sum(1)
    assert off.max() == 1 and off.min() == 0
    rel = tg["targets"][..., :2] - plan.center
    ang = np.arctan2(rel[..., 1], rel[..., 0]) - theta[:, None]  # polar angle in the object frame
    for d in np.flatnonzero(plan.active):
        both = tg["in_contact"][1:, d] & tg["in_contact"][:-1, d]
        step = np.angle(np.exp(1j * np.diff(ang[:, d])))
        assert both.sum() > 100 and np.abs(step[both]).max() < 1e-9  # no slip while in contact
        assert np.abs(step[~both]).max() > 1e-3  # and it does travel back while released
    out = gait.rollout(plan, spec, model, theta, np.random.default_rng(9))
    assert out["reachable"].all()
    tips = out["keypoints"][:, K.TIP_INDEX]
    np.testing.assert_allclose(tips[:, plan.active], tg["targets"][:, plan.active], atol=1e-5)


def test_config_errors_and_cli(tmp_path):
    with pytest.raises(ValueError, match="frames_min"):
        SynthConfig(frames_min=10, frames_max=5)
    with pytest.raises(ValueError, match="senses"):
        SynthConfig(senses="cw")
    with pytest.raises(KeyError, match="unknown"):
        SynthConfig(objects=("teapot",))
    main(["--out", str(tmp_path), "--recordings", "1", "--frames-min", "40", "--frames-max", "40",
          "--image-size", "0", "--workers", "1", "--objects", "mug_small"])  # fmt: skip
    assert len(list(tmp_path.glob("rec_*.h5"))) == 1


def test_hand_that_finds_no_gait_is_redrawn(monkeypatch):
    """The planner failing for the first hand drawn makes the recording use another hand, not fail."""
    import dexmani_warp.human.synth as synth

    first = generate_recording(CFG, 0).generator["hand_length"]
    real, calls = synth.plan_gait, []

    def fail_first(spec, model, rng, **kw):
        calls.append(model.hand_length)
        if len(calls) == 1:
            raise RuntimeError("no feasible gait")
        return real(spec, model, rng, **kw)

    monkeypatch.setattr(synth, "plan_gait", fail_first)
    rec = generate_recording(CFG, 0)
    assert calls[0] == pytest.approx(first) and rec.generator["hand_length"] == calls[1] != calls[0]
    monkeypatch.setattr(synth, "plan_gait", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("never")))
    with pytest.raises(RuntimeError, match="never"):
        generate_recording(CFG, 0)
