"""HandSpec validation and action scaling; load_hand errors; add_hand indices, labels and drives."""

import dataclasses

import newton
import numpy as np
import pytest
import torch
import warp as wp
from hand_helpers import HANDS, finalize, tail

from dexmani_warp.hands import FINGER_SLOTS, HandSpec, add_hand, load_hand


@pytest.fixture(scope="module")
def leap() -> HandSpec:
    return load_hand("leap")


def test_builtin_specs_have_the_documented_shape():
    dofs = {"leap": 16, "allegro": 16, "shadow": 24, "xhand": 12}
    for name in HANDS:
        s = load_hand(name)
        assert s.name == name and s.num_dofs == dofs[name]
        assert len(s.fingertip_bodies) == 5 and s.active_slots.dtype == bool
        assert s.active_slots.tolist() == [True] * 4 + [name in ("shadow", "xhand")]
        assert all(len(t) >= 1 for t, a in zip(s.tactile_bodies, s.active_slots) if a)
        assert np.linalg.norm(s.root_to_wrist[3:]) == pytest.approx(1.0)
        assert all(lo < hi for lo, hi in zip(s.joint_lower, s.joint_upper))
        assert all(k > 0 for k in s.stiffness) and all(a > 0 for a in s.armature)


def test_action_to_target_maps_the_unit_box_to_the_limits(leap):
    lo, hi = np.array(leap.joint_lower), np.array(leap.joint_upper)
    a = np.stack([-np.ones(16), np.zeros(16), np.ones(16), 3 * np.ones(16)])
    q = leap.action_to_target(a)
    np.testing.assert_allclose(q[0], lo)
    np.testing.assert_allclose(q[1], 0.5 * (lo + hi))
    np.testing.assert_allclose(q[2], hi)
    np.testing.assert_allclose(q[3], hi)  # clipped
    np.testing.assert_allclose(leap.target_to_action(q[:3]), a[:3], atol=1e-12)
    t = leap.action_to_target(torch.zeros(4, 16, dtype=torch.float32))
    assert t.dtype == torch.float32 and t.shape == (4, 16)
    np.testing.assert_allclose(t[0].numpy(), 0.5 * (lo + hi), rtol=1e-6)
    with pytest.raises(ValueError, match="last dim"):
        leap.action_to_target(np.zeros(15))


def test_handspec_rejects_inconsistent_fields(leap):
    with pytest.raises(ValueError, match="stiffness has 15 entries"):
        dataclasses.replace(leap, stiffness=leap.stiffness[:-1])
    with pytest.raises(ValueError, match="outside limits"):
        dataclasses.replace(leap, default_q=(5.0,) * 16)
    with pytest.raises(ValueError, match="5 finger slots"):
        dataclasses.replace(leap, fingertip_bodies=leap.fingertip_bodies[:4])


def test_load_hand_errors_name_the_file_and_field(tmp_path):
    with pytest.raises(FileNotFoundError, match="built-in hands: allegro, leap, shadow, xhand"):
        load_hand("no_such_hand")
    plain = tmp_path / "plain.usda"
    plain.write_text('#usda 1.0\n(\n    defaultPrim = "x"\n)\ndef Xform "x" {}\n')
    with pytest.raises(ValueError, match="no 'dexmani' customData"):
        load_hand(str(plain))
    text = open(load_hand("leap").usd_path).read()
    broken = tmp_path / "broken.usda"
    broken.write_text(text.replace("double[] root_to_wrist", "double[] root_to_wrist_old"))
    with pytest.raises(ValueError, match=f"{broken}: dexmani metadata has no field 'root_to_wrist'"):
        load_hand(str(broken))
    broken.write_text(text.replace('"if_ds", "mf_ds"', '"if_dsx", "mf_ds"'))
    with pytest.raises(ValueError, match="names body 'if_dsx'"):
        load_hand(str(broken))
    old = tmp_path / "old.usda"  # written before the limit gains: Newton's defaults stay
    old.write_text(text.replace("double[] limit_ke", "double[] unused_ke"))
    assert load_hand(str(old)).limit_ke is None and load_hand(str(old)).limit_kd == load_hand("leap").limit_kd


def test_add_hand_indices_labels_and_drives_with_two_hands(leap):
    b = newton.ModelBuilder()
    first = add_hand(b, load_hand("allegro"), label="left_robot")
    inst = add_hand(b, leap, xform=wp.transform((0.5, 0.0, 0.2), wp.quat_identity()), label="robot")
    m = finalize(b)
    assert inst.body_offset == first.body_count and inst.dof_offset == first.spec.num_dofs
    assert inst.coord_offset == first.spec.num_dofs and inst.articulation == 1
    labels = list(m.body_label)
    for slot, body in enumerate(inst.fingertip_body):
        name = leap.fingertip_bodies[slot]
        assert (body == -1) == (name is None)
        if name is not None:
            assert labels[body] == f"robot/{name}"
    assert labels[inst.root_body] == "robot/palm" and all(lb.startswith("left_robot/") for lb in labels[:21])
    assert tail(labels[inst.tactile_body[1][0]]) == "if_ds"
    d = slice(inst.dof_offset, inst.dof_offset + leap.num_dofs)
    np.testing.assert_allclose(m.joint_target_ke.numpy()[d], leap.stiffness, rtol=1e-6)
    np.testing.assert_allclose(m.joint_target_kd.numpy()[d], leap.damping, rtol=1e-6)
    np.testing.assert_allclose(m.joint_armature.numpy()[d], leap.armature, rtol=1e-6)
    np.testing.assert_allclose(m.joint_effort_limit.numpy()[d], leap.effort_limit, rtol=1e-6)
    np.testing.assert_allclose(m.joint_limit_ke.numpy()[d], leap.limit_ke, rtol=1e-6)
    np.testing.assert_allclose(m.joint_limit_kd.numpy()[d], leap.limit_kd, rtol=1e-6)
    assert set(m.joint_target_mode.numpy()[d].tolist()) == {int(newton.JointTargetMode.POSITION)}
    s = m.state()
    newton.eval_fk(m, m.joint_q, m.joint_qd, s)
    assert s.body_q.numpy()[inst.root_body][:3] == pytest.approx((0.5, 0.0, 0.2))
    assert len(FINGER_SLOTS) == 5


def test_add_hand_floating_base_shifts_dofs_by_the_free_joint():
    b = newton.ModelBuilder()
    inst = add_hand(b, load_hand("xhand"), floating=True)
    assert (inst.dof_offset, inst.coord_offset) == (6, 7)
    assert b.joint_dof_count == 6 + inst.spec.num_dofs
    assert b.joint_target_ke[inst.dof_offset] == pytest.approx(inst.spec.stiffness[0])
