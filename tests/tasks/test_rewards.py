"""Each reward term against a hand-computed value on a constructed state."""

import math

import torch
from dexmani_warp.tasks.cfg import CapRewardCfg, RotateRewardCfg
from dexmani_warp.tasks.rewards import revolute_reward, rotate_reward


def _tips(offsets):
    """[1,5,3] fingertips at the given x offsets from the origin."""
    p = torch.zeros(1, 5, 3)
    p[0, :, 0] = torch.tensor(offsets)
    return p


def test_cap_terms_hand_computed():
    cfg = CapRewardCfg()
    tips = _tips([0.01, 0.02, 0.03, 0.04, 0.5])
    target = torch.zeros(1, 5, 3)
    active = torch.tensor([True, True, True, True, False])  # little finger absent: ignored
    r, t = revolute_reward(
        torch.tensor([8.0]),
        torch.tensor([12.0]),
        tips,
        target,
        active,
        torch.tensor([True]),
        torch.tensor([True]),
        cfg,
    )
    assert math.isclose(t["rot_pos"].item(), 0.5 * 7.0)  # min(θ, 7)
    assert math.isclose(t["rot_vel"].item(), 10.0)  # clamp(12, ±10)
    assert math.isclose(t["tip_dist"].item(), 0.5 * math.exp(-10 * 0.10), rel_tol=1e-6)  # d = 0.1 m
    assert math.isclose(t["success"].item(), 5.0)
    assert math.isclose(r.item(), 3.5 + 10.0 + 0.5 * math.exp(-1.0) + 5.0, rel_tol=1e-6)


def test_cap_velocity_gated_without_contact():
    cfg = CapRewardCfg(touch_gate=True)
    z = torch.zeros(2, 5, 3)
    act = torch.ones(5, dtype=torch.bool)
    theta_dot = torch.tensor([2.0, -3.0])
    _, t = revolute_reward(
        torch.zeros(2), theta_dot, z, z, act, torch.tensor([False, False]), torch.tensor([False, False]), cfg
    )
    assert t["rot_vel"].tolist() == [
        0.0,
        -3.0,
    ]  # forward turning without touch earns nothing; backward is kept
    _, t = revolute_reward(
        torch.zeros(2), theta_dot, z, z, act, torch.tensor([True, True]), torch.tensor([False, False]), cfg
    )
    assert t["rot_vel"].tolist() == [2.0, -3.0]
    _, t = revolute_reward(
        torch.zeros(2),
        theta_dot,
        z,
        z,
        act,
        torch.tensor([False, False]),
        torch.tensor([False, False]),
        CapRewardCfg(touch_gate=False),
    )  # faucet
    assert t["rot_vel"].tolist() == [2.0, -3.0]


def test_rotate_terms_hand_computed():
    cfg = RotateRewardCfg()
    tip_z = torch.tensor([[0.05, 0.06, 0.04, 0.05, 9.0]])
    active = torch.tensor([True, True, True, True, False])
    a = torch.tensor([[3.0, 4.0]])  # ||a|| = 5
    r, t = rotate_reward(
        torch.tensor([math.pi]),
        torch.tensor([-20.0]),
        tip_z,
        torch.tensor([0.05]),
        active,
        torch.tensor([0.02]),
        torch.tensor([0.1]),
        a,
        torch.tensor([False]),
        2 * math.pi,
        cfg,
    )
    assert math.isclose(t["tip_height"].item(), 0.25 * math.exp(-10 * 0.02), rel_tol=1e-6)  # d1 = 0.02 m
    assert math.isclose(t["drift"].item(), -10 * 0.02, rel_tol=1e-6)
    assert math.isclose(t["pose"].item(), 1.0 / (math.pi + 0.1 + 0.1), rel_tol=1e-6)
    assert math.isclose(t["action"].item(), -2e-4 * 5.0, rel_tol=1e-6)
    assert math.isclose(t["rot_vel"].item(), -10.0)
    assert t["success"].item() == 0.0
    assert math.isclose(r.item(), sum(v.item() for v in t.values()), rel_tol=1e-6)
    _, t = rotate_reward(
        torch.tensor([2 * math.pi]),
        torch.zeros(1),
        tip_z,
        torch.tensor([0.05]),
        active,
        torch.zeros(1),
        torch.zeros(1),
        a,
        torch.tensor([True]),
        2 * math.pi,
        cfg,
    )
    assert t["success"].item() == 250.0
