"""The sensed fingertip normal force equals a known static load m·g (validates the 0.01 N threshold path)."""

import pytest
from dexmani_warp.tasks.static_load import fingertip_static_load


@pytest.mark.parametrize("mass", [0.002, 0.05])
def test_static_load_on_leap_index_pad(mass):
    r = fingertip_static_load("leap", slot=1, mass=mass)
    assert r.rel_error < 0.03, r
    assert r.spread < 0.05 * r.expected, r
