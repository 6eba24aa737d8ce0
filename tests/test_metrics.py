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


def _min_jerk_rotation(duration: float, fs: float, angle: float = 2 * np.pi):
    """Minimum-jerk turn by ``angle`` rad: theta = angle (10 s^3 - 15 s^4 + 6 s^5), s = t / duration.
    -> (t [T] s, omega [T] rad/s)."""
    t = np.arange(0.0, duration, 1.0 / fs)
    s = t / duration
    return t, angle / duration * (30 * s**2 - 60 * s**3 + 30 * s**4)


def test_rotation_smoothness_minimum_jerk_and_tremor():
    # analytic LDLJ of a minimum-jerk profile: -ln(720 / 1.875^2) (int f'''^2 = 720, peak f' = 1.875)
    _, w = _min_jerk_rotation(5.0, 1000.0)
    assert metrics.rotation_smoothness(w, 1000.0)[0] == pytest.approx(-np.log(720 / 1.875**2), abs=5e-3)
    t, w = _min_jerk_rotation(5.0, 20.0)  # the control rate of the tasks
    smooth = metrics.rotation_smoothness(w, 20.0)
    assert np.trapezoid(w, t) == pytest.approx(2 * np.pi, rel=1e-3)  # the same turn ...
    prev = smooth
    for amp in (0.2, 0.5, 0.8):  # ... with a growing 3 Hz tremor: both metrics strictly worse
        cur = metrics.rotation_smoothness(w * (1 + amp * np.sin(2 * np.pi * 3 * t)), 20.0)
        assert cur[0] < prev[0] and cur[1] < prev[1], (amp, cur, prev)
        prev = cur
    rng = np.random.default_rng(0)
    noisy = metrics.rotation_smoothness(w + 0.3 * rng.standard_normal(w.size), 20.0)
    assert noisy[0] < smooth[0] - 5  # LDLJ sees white noise; SPARC's 5 % amplitude threshold mostly does not
    # a turn in stick-slip bursts: far lower SPARC than one smooth turn
    bursts = np.clip(np.sin(2 * np.pi * 0.8 * t), 0, None) ** 2 * 2.5
    assert metrics.rotation_smoothness(bursts, 20.0)[1] < smooth[1] - 3
    # undefined: no motion, too short
    assert np.isnan(metrics.rotation_smoothness(np.zeros(30), 20.0)).all()
    assert np.isnan(metrics.rotation_smoothness(w[:3], 20.0)).all()
    with pytest.raises(ValueError, match="1-D"):
        metrics.rotation_smoothness(np.ones((4, 2)), 20.0)


def _tri_grasp(axis: np.ndarray):
    """Three fingertips on a 3 cm circle about the wrist z axis, joint i moving fingertip i as a rigid
    rotation about ``axis`` would (J_i = axis x r_i). -> (p [1,5,3], J [1,5,3,3], active [1,5])."""
    ang = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    r = np.stack([0.03 * np.cos(ang), 0.03 * np.sin(ang), np.zeros(3)], 1)
    p, J = np.zeros((1, 5, 3)), np.zeros((1, 5, 3, 3))
    p[0, :3] = r + [0.0, 0.0, 0.1]
    for i in range(3):
        J[0, i, :, i] = np.cross(axis, r[i])
    active = np.zeros((1, 5), bool)
    active[0, :3] = True
    return (torch.tensor(x, dtype=torch.float32) for x in (p, J)), torch.tensor(active)


def test_tci_of_a_grasp_rotating_about_the_task_axis_or_tilted():
    from dexmani_warp.manipulability import contact_manipulability

    d = np.array([0.0, 0.0, 1.0])
    values = []
    for tilt in (0.0, 0.3, 0.6, 0.9, 1.2):
        (p, J), active = _tri_grasp(np.array([np.sin(tilt), 0.0, np.cos(tilt)]))
        M, _ = contact_manipulability(p, J, active)
        t = metrics.tci(M, torch.tensor(d))  # torch path (what the evaluation uses per step)
        assert isinstance(t, torch.Tensor) and t.shape == (1,)
        assert float(t[0]) == pytest.approx(float(metrics.tci(M.numpy(), d)[0]), rel=1e-5)  # = numpy path
        values.append(float(t[0]))
    assert values[0] == pytest.approx(1.0, abs=1e-4)  # pure rotation about the task axis
    assert all(a > b for a, b in zip(values, values[1:])), values  # the more tilted, the lower
    assert values[-1] < 0.1
    # batched torch input with per-row axes
    A = torch.tensor(np.diag([4.0, 1.0, 0.25]))[None].repeat(2, 1, 1)
    axes = torch.tensor([[0.0, 0.0, 1.0], [2.0, 0.0, 0.0]])
    np.testing.assert_allclose(metrics.tci(A, axes).numpy(), [0.25 / 4.0, 1.0], rtol=1e-6)
