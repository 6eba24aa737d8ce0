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
    main([*args, "--sim", "iterations=10", "njmax=64"])
    out = capsys.readouterr().out
    assert "settle=0.3 s" in out and "iterations=10" in out and "armature=0.002" in out
    row = out.strip().splitlines()[-1].split()
    assert float(row[0]) == 0.05 and abs(float(row[2]) - 0.05 * 9.81) < 0.02  # measured ≈ m·g [N]


def test_shadow_pad_chatter_drops_with_a_larger_armature():
    """docs/tasks.md: the Shadow index pad chatters under 0.1 kg at dt 1/240; armature 1e-2 steadies it."""
    plain = fingertip_static_load("shadow", slot=1, mass=0.1)
    heavy = fingertip_static_load("shadow", slot=1, mass=0.1, armature=0.01)
    assert plain.spread > 0.1 * plain.expected and heavy.spread < plain.spread / 3, (plain, heavy)
