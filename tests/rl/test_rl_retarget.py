"""Fingertip-position retargeting recovers human joint angles from the human model's own fingertips."""

import numpy as np
import torch

from dexmani_warp.human.kinematics import TIP_INDEX, HandModel
from dexmani_warp.rl.retarget import FingertipRetarget


def test_round_trip_on_the_human_model():
    rng = np.random.default_rng(0)
    q = np.zeros((64, 5, 4))
    q[..., 0] = rng.uniform(0.05, 0.6, (64, 5))  # flex (thumb CMC flex <= 35 deg)
    q[..., 1] = rng.uniform(-0.1, 0.2, (64, 5))  # abduction
    q[..., 2] = rng.uniform(0.1, 1.2, (64, 5))
    q[..., 3] = (2.0 / 3.0) * q[..., 2]  # the coupling the retargeting assumes
    q = q.reshape(64, 20)
    tips = HandModel.from_size().forward(q)[:, TIP_INDEX]  # [64,5,3] wrist frame
    rt = FingertipRetarget(scale=1.0)
    got = rt(torch.tensor(tips, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(got, q, atol=2e-3)


def test_four_finger_hand_copies_ring_into_little_and_respects_limits():
    rt = FingertipRetarget(scale=1.0, active=(True, True, True, True, False))
    tips = torch.tensor(HandModel.from_size().forward(np.full(20, 0.4))[TIP_INDEX], dtype=torch.float32)
    tips[4] = 0.0  # empty slot
    q = rt(tips[None] * torch.tensor([1.0, 1.0, 1.0, 1.0, 0.0])[:, None])[0].view(5, 4)
    assert torch.equal(q[4], q[3])
    far = rt(10.0 * tips[None])  # unreachable targets: angles stay within the human joint limits
    from dexmani_warp.human.kinematics import JOINT_LOWER, JOINT_UPPER

    assert (far[0].numpy() >= JOINT_LOWER - 1e-6).all() and (far[0].numpy() <= JOINT_UPPER + 1e-6).all()
