"""Motion metrics: SPARC / LDLJ against published values and a literal reference, TCI properties."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from dexmani_warp import metrics


def _gauss():
    t = np.arange(-1, 1, 0.01)
    return np.exp(-5 * t**2)


def _ldlj_reference(v, fs):
    """Hogan & Sternad 2009 written out: -ln((t2-t1)^3 / v_peak^2 * int |d2v/dt2|^2 dt)."""
    v = np.asarray(v, float)[:, None] if np.ndim(v) == 1 else np.asarray(v, float)
    dt = 1 / fs
    jerk = np.linalg.norm(np.diff(v, n=2, axis=0), axis=1) / dt**2
    return -np.log((len(v) * dt) ** 3 * np.sum(jerk**2) * dt / np.max(np.linalg.norm(v, axis=1)) ** 2)


def test_published_values():
    g = _gauss()
    assert metrics.sparc(g, 100.0) == pytest.approx(-1.41403, abs=1e-5)  # Balasubramanian 2015 / monalysa
    assert metrics.ldlj(g, 100.0) == pytest.approx(-5.81636, abs=1e-5)
    assert metrics.ldlj(np.stack([g, g, g], 1) / np.sqrt(3), 100.0) == pytest.approx(-5.81636, abs=1e-5)


def test_ldlj_matches_reference_and_ranks_smoothness():
    rng = np.random.default_rng(0)
    v = _gauss() + 0.05 * rng.standard_normal(200)
    assert metrics.ldlj(v, 100.0) == pytest.approx(_ldlj_reference(v, 100.0), rel=1e-9)
    assert metrics.ldlj(v, 100.0) < metrics.ldlj(_gauss(), 100.0)
    noisy = np.abs(_gauss() + 0.1 * np.sin(np.arange(200) * 1.3))
    assert metrics.sparc(noisy, 100.0) < metrics.sparc(_gauss(), 100.0)
    assert metrics.ldlj(torch.from_numpy(v), 100.0) == pytest.approx(metrics.ldlj(v, 100.0))


def test_speed():
    p = np.stack([np.arange(5) * 0.1, np.zeros(5), np.zeros(5)], 1)
    np.testing.assert_allclose(metrics.speed(p, 30.0), np.full(4, 3.0))


def test_tci_properties():
    M = np.diag([4.0, 1.0, 0.25])
    assert metrics.tci(M, [0, 0, 1]) == pytest.approx(0.25 / 4.0)
    assert metrics.tci(M, [1, 0, 0]) == pytest.approx(1.0)
    alpha, beta = metrics.transmission_ratios(M, [0, 0, 2.0])
    assert alpha == pytest.approx(0.5) and beta == pytest.approx(2.0)
    R = Rotation.random(4, random_state=0).as_matrix()
    A = R @ np.diag([3.0, 0.7, 0.2]) @ np.transpose(R, (0, 2, 1))
    d = np.array([0.3, -0.2, 0.9])
    t = metrics.tci(A, d)
    assert t.shape == (4,) and np.all((t > 0) & (t <= 1))
    np.testing.assert_allclose(metrics.tci(7.0 * A, d), t)  # scale free
    np.testing.assert_allclose(metrics.tci(R[0] @ A[0] @ R[0].T, R[0] @ d), t[0])  # frame independent
    assert metrics.chiu_index(M, velocity_dirs=[([0, 0, 1], +1)]) == pytest.approx(0.25)


def test_bad_inputs():
    with pytest.raises(ValueError, match="fs"):
        metrics.sparc(_gauss(), 0.0)
    with pytest.raises(ValueError, match="all zero"):
        metrics.sparc(np.zeros(50), 30.0)
    with pytest.raises(ValueError, match="NaN"):
        metrics.ldlj(np.full(10, np.nan), 30.0)
    with pytest.raises(ValueError, match="positive definite"):
        metrics.tci(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match=r"\[...,3,3\]"):
        metrics.tci(np.eye(2))
