"""Glove layout and the per-recording threshold rule tau_r = 0.15 * P95."""

from __future__ import annotations

import numpy as np
import pytest

from dexmani_warp.human.glove import (
    ACTIVE_TAXELS,
    BEND_TAXELS,
    FINGER_GRID,
    FINGERTIP_TAXELS,
    PALM_TAXELS,
    fingertip_contacts,
)


def test_layout():
    assert FINGER_GRID.shape == (5, 4, 3) and len(PALM_TAXELS) == 72 and len(BEND_TAXELS) == 5
    assert len(set(ACTIVE_TAXELS.tolist())) == len(ACTIVE_TAXELS) == 137  # the named slots of the 162 active
    assert ACTIVE_TAXELS.min() >= 0 and ACTIVE_TAXELS.max() <= 255
    assert [len(s) for s in FINGERTIP_TAXELS] == [6] * 5
    assert FINGERTIP_TAXELS[0][:3] == (239, 238, 237)  # right thumb row 0 = spec ids 240, 239, 238


def test_threshold_rule_matches_numpy(rng):
    T = 300
    tx = rng.integers(0, 4, size=(T, 256)).astype(np.uint8)
    on = rng.random((T, 5)) < 0.4
    for f, slots in enumerate(FINGERTIP_TAXELS):
        tx[np.ix_(on[:, f], list(slots))] = rng.integers(30, 90, size=(on[:, f].sum(), 6))
    contact, force, tau = fingertip_contacts(tx)
    f_ref = np.stack([tx[:, list(s)].astype(np.float64).sum(1) for s in FINGERTIP_TAXELS], 1)
    np.testing.assert_allclose(force, f_ref)
    assert tau == pytest.approx(0.15 * np.percentile(f_ref, 95))
    np.testing.assert_array_equal(contact, f_ref > tau)
    np.testing.assert_array_equal(contact, on)  # pressed pads are found, noise is not


def test_threshold_is_per_recording(rng):
    tx = np.zeros((100, 256), np.uint8)
    tx[:50, list(FINGERTIP_TAXELS[1])] = 20
    weak = fingertip_contacts(tx)
    tx2 = tx.copy()
    tx2[50:, list(FINGERTIP_TAXELS[2])] = 200  # a strong press elsewhere raises tau_r of this recording
    strong = fingertip_contacts(tx2)
    assert weak[0][:50, 1].all() and not strong[0][:50, 1].any()
    assert strong[2] > weak[2]


def test_bad_taxels():
    with pytest.raises(ValueError, match="taxels"):
        fingertip_contacts(np.zeros((4, 255), np.uint8))
