"""The sensed fingertip normal force equals a known static load m·g (validates the 0.01 N threshold path)."""

import pytest
from dexmani_warp.tasks.static_load import fingertip_static_load


@pytest.mark.parametrize("mass", [0.002, 0.05])
def test_static_load_on_leap_index_pad(mass):
    r = fingertip_static_load("leap", slot=1, mass=mass)
    assert r.rel_error < 0.03, r
    assert r.spread < 0.05 * r.expected, r


def test_static_load_command_takes_settle_sim_and_armature(capsys):
    from dexmani_warp.tasks.static_load import main

    args = ["--hand", "leap", "--masses", "0.05", "--settle", "0.3", "--armature", "0.002"]
    main([*args, "--env", "sim.iterations=10", "sim.njmax=64"])
    out = capsys.readouterr().out
    assert "settle=0.3 s" in out and "iterations=10" in out and "armature=0.002" in out
    row = out.strip().splitlines()[-1].split()
    assert float(row[0]) == 0.05 and abs(float(row[2]) - 0.05 * 9.81) < 0.02  # measured ≈ m·g [N]


@pytest.mark.parametrize("slot", [0, 1])
def test_shadow_pads_are_steady_once_the_default_pose_leaves_the_joint_limits(slot, monkeypatch):
    """docs/tasks.md static load: with drive targets on the joint limits (LFJ5, THJ4, the J1/J2 zeros) and
    Newton's stiff limits (1e4 N·m/rad, 10 N·m·s/rad) the light Shadow links bounce off them and the pad force
    chatters (std 0.19 N index, 1.0 N thumb, 0.1 kg); the registry's default pose, 0.05 rad inside those
    limits, and its softer limits hold the load steadily."""
    import dataclasses

    import dexmani_warp.hands as hands

    steady = fingertip_static_load("shadow", slot=slot, mass=0.1)
    assert steady.rel_error < 0.015 and steady.spread < 0.01 * steady.expected, steady
    real = hands.load_hand

    def on_limits(name):
        spec = real(name)
        q0 = tuple(min(max(0.0, lo), hi) for lo, hi in zip(spec.joint_lower, spec.joint_upper))
        d = spec.num_dofs
        return dataclasses.replace(spec, default_q=q0, limit_ke=(1e4,) * d, limit_kd=(10.0,) * d)

    monkeypatch.setattr(hands, "load_hand", on_limits)
    chatter = fingertip_static_load("shadow", slot=slot, mass=0.1)
    assert chatter.spread > 0.1 * chatter.expected, chatter
