"""Labels: shared kernel vs a float64 reference, rigid-motion invariance, time reversal, cache behaviour."""

from __future__ import annotations

import os

import numpy as np
import pytest
from scipy.linalg import logm
from scipy.spatial.transform import Rotation

from dexmani_warp.human import labels as L
from dexmani_warp.human.format import list_recordings, read_recording


def _skew(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def _m_reference(tips, J, active, eps_m=1e-3, lam=1e-4):
    """Paper supplement §2.1 in float64: drop inactive contacts, G about the centroid, damped G+, vech(log
    M)."""
    idx = np.flatnonzero(active)
    p = tips[idx]
    r = p - p.mean(0)
    G = np.hstack([np.vstack([np.eye(3), _skew(ri)]) for ri in r])
    Gp = G.T @ np.linalg.inv(G @ G.T + lam * np.eye(6))
    Jc = np.vstack([J[i] for i in idx])
    M = (Gp.T @ Jc @ Jc.T @ Gp)[3:, 3:] + eps_m * np.eye(3)
    Lg = logm(M).real
    s = np.sqrt(2)
    return np.array([Lg[0, 0], Lg[1, 1], Lg[2, 2], s * Lg[0, 1], s * Lg[0, 2], s * Lg[1, 2]])


@pytest.fixture(scope="module")
def rec(tiny_root):
    return read_recording(list_recordings(tiny_root)[0], rgb=False)


def test_m_matches_float64_reference(rec):
    lab = L.frame_labels(rec.keypoints, rec.taxels)
    from dexmani_warp.human import kinematics as K

    kw = K.to_wrist(rec.keypoints)
    tips, J = K.fingertip_jacobians(kw)
    for t in range(0, rec.num_frames, 37):
        ref = _m_reference(tips[t], J[t], lab["contact"][t])
        np.testing.assert_allclose(lab["m"][t], ref, rtol=1e-3, atol=2e-3)
    assert lab["degenerate"].dtype == bool
    np.testing.assert_array_equal(lab["degenerate"], lab["contact"].sum(1) < 2)


def test_rigid_motion_leaves_m_unchanged(rec):
    a = L.frame_labels(rec.keypoints, rec.taxels)
    R = Rotation.from_euler("xyz", [40, -70, 130], degrees=True).as_matrix()
    moved = rec.keypoints.astype(np.float64) @ R.T + np.array([0.4, -1.2, 0.7])
    b = L.frame_labels(moved, rec.taxels)
    np.testing.assert_allclose(b["m"], a["m"], atol=2e-3)
    np.testing.assert_allclose(b["q"], a["q"], atol=1e-4)
    np.testing.assert_allclose(b["tips"], a["tips"], atol=1e-5)


def test_time_reversal_flips_v_pos(rec):
    d = 4
    a = L.frame_labels(rec.keypoints, rec.taxels)
    b = L.frame_labels(rec.keypoints[::-1], rec.taxels[::-1])
    np.testing.assert_array_equal(b["contact"], a["contact"][::-1])
    va, aa, sa = L.direction(a["m"][:-d], a["m"][d:])
    vb, ab, sb = L.direction(b["m"][:-d], b["m"][d:])
    ok = ~sa
    np.testing.assert_allclose(vb[::-1][ok], -va[ok], atol=1e-4)
    np.testing.assert_allclose(ab[::-1], aa, atol=1e-5)
    assert np.allclose(np.linalg.norm(va[ok], axis=1), 1.0, atol=1e-5)


def test_cache_next_to_recording_is_reused_and_invalidated(tiny_root, monkeypatch):
    path = list_recordings(tiny_root)[1]
    first = L.load_labels(path)
    assert L.cache_path(path).parent == path.parent and L.cache_path(path).exists()

    def boom(*a, **k):
        raise AssertionError("recomputed although the cache is valid")

    monkeypatch.setattr(L, "frame_labels", boom)
    again = L.load_labels(path)
    np.testing.assert_array_equal(again["m"], first["m"])
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # the recording changed -> recompute
    with pytest.raises(AssertionError, match="recomputed"):
        L.load_labels(path)
    with pytest.raises(AssertionError, match="recomputed"):
        L.load_labels(path, L.LabelConfig(eps_m=1e-2))  # other settings -> other labels
