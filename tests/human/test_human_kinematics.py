"""Human hand kinematics: angle recovery, Jacobians vs finite differences and vs pytorch-kinematics."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from dexmani_warp.human import kinematics as K


@pytest.fixture
def hand_q(rng):
    model = K.HandModel.from_size(0.2, 0.09)
    q = rng.uniform(K.JOINT_LOWER * 0.9, K.JOINT_UPPER * 0.9, size=(6, 20))
    q[:, 0::4] = np.clip(q[:, 0::4], -1.2, 1.2)  # keep base flexion off the +-90 deg branch of atan2
    return model, q


def test_fk_frame_and_angle_recovery(hand_q):
    model, q = hand_q
    kp = model.forward(q)
    np.testing.assert_allclose(K.to_wrist(kp), kp, atol=1e-12)  # the model is built in its own wrist frame
    np.testing.assert_allclose(K.joint_angles(kp), q, atol=1e-10)
    np.testing.assert_allclose(K.bone_lengths(kp), np.broadcast_to(model.bones, (6, 5, 3)), atol=1e-12)
    assert K.joint_limit_violation(q).max() == 0.0


def test_wrist_frame_is_rigid_invariant(hand_q, rng):
    model, q = hand_q
    kp = model.forward(q)
    R = Rotation.random(random_state=3).as_matrix()
    world = kp @ R.T + rng.normal(size=3)
    Rw, o = K.wrist_frame(world)
    np.testing.assert_allclose(Rw, np.broadcast_to(R, Rw.shape), atol=1e-12)
    np.testing.assert_allclose(K.to_wrist(world), kp, atol=1e-12)
    # conventions: +x toward the middle MCP, +z palm normal (fingers curl toward +z), thumb on -y
    assert kp[0, 9, 0] > 0 and abs(kp[0, 9, 1]) < 1e-12 and kp[0, 1, 1] < 0
    curled = model.forward(np.tile([0, 0, 0.5, 0.3], 5)[None] * [[0, 0, 1, 1] * 5])
    assert curled[0, 12, 2] > 0


def test_jacobian_vs_finite_differences(hand_q):
    model, q = hand_q
    tip, J = K.fingertip_jacobians(model.forward(q))
    np.testing.assert_allclose(tip, model.forward(q)[:, K.TIP_INDEX])
    h = 1e-6
    for j in range(20):
        dq = np.zeros(20)
        dq[j] = h
        fd = (model.forward(q + dq)[:, K.TIP_INDEX] - model.forward(q - dq)[:, K.TIP_INDEX]) / (2 * h)
        np.testing.assert_allclose(J[..., j], fd, atol=1e-8)
    digit_of_joint = np.repeat(np.arange(5), 4)
    for f in range(5):  # a fingertip moves only with its own digit's joints
        assert np.abs(J[:, f][..., digit_of_joint != f]).max() == 0.0


def _urdf(model: K.HandModel, f: int) -> str:
    """The same digit chain written as a URDF: abduction about -z_b, then three flexions about -y."""
    R = K.base_frames(model.forward(np.zeros(20)))[f]
    rpy = " ".join(f"{a:.17g}" for a in Rotation.from_matrix(R).as_euler("xyz"))
    xyz = " ".join(f"{a:.17g}" for a in model.bases[f])
    L = model.bones[f]
    links = "".join(f'<link name="l{i}"/>' for i in range(6))
    lim = '<limit lower="-3" upper="3" effort="1" velocity="1"/>'
    j = '<joint name="base" type="fixed"><parent link="l0"/><child link="l1"/>'
    j += f'<origin xyz="{xyz}" rpy="{rpy}"/></joint>'
    j += '<joint name="abd" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 0 -1"/>'
    j += f"{lim}</joint>"
    for i, off in enumerate([0.0, L[0], L[1]]):
        j += f'<joint name="f{i}" type="revolute"><parent link="l{2 + i}"/><child link="l{3 + i}"/>'
        j += f'<origin xyz="{off:.17g} 0 0"/><axis xyz="0 -1 0"/>{lim}</joint>'
    j += '<link name="tip"/><joint name="t" type="fixed"><parent link="l5"/><child link="tip"/>'
    j += f'<origin xyz="{L[2]:.17g} 0 0"/></joint>'
    return f'<robot name="digit">{links}{j}</robot>'


@pytest.mark.parametrize("digit", [0, 1, 4])
def test_against_pytorch_kinematics(hand_q, digit):
    pk = pytest.importorskip("pytorch_kinematics")
    model, q = hand_q
    chain = pk.build_serial_chain_from_urdf(_urdf(model, digit), "tip").to(dtype=torch.float64)
    qd = q[:, 4 * digit : 4 * digit + 4]
    th = torch.from_numpy(qd[:, [1, 0, 2, 3]])  # chain order: abd, flex1, flex2, flex3
    pos = chain.forward_kinematics(th).get_matrix()[:, :3, 3].numpy()
    Jpk = chain.jacobian(th)[:, :3].numpy()[..., [1, 0, 2, 3]]
    tip, J = K.fingertip_jacobians(model.forward(q))
    np.testing.assert_allclose(pos, tip[:, digit], atol=1e-6)  # pk parses origins in float32
    np.testing.assert_allclose(Jpk, J[:, digit, :, 4 * digit : 4 * digit + 4], atol=1e-6)


def test_hand_model_rejects_bad_size():
    with pytest.raises(ValueError, match="hand_length"):
        K.HandModel.from_size(1.9, 0.085)
