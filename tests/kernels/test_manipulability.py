"""contact_manipulability on the Warp CPU device against the float64 reference and known geometry."""

import numpy as np
import pytest
import torch
import warp as wp
from dexmani_warp.kernels.manipulability import log_spd_vech, sym3_eigh, vec6f
from scipy.spatial.transform import Rotation

from dexmani_warp.manipulability import contact_manipulability

EPS_M = 1e-3


def rel_err(a, b, axis):
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return np.linalg.norm(a - b, axis=axis) / np.linalg.norm(b, axis=axis)


def random_active(rng, B):
    """Random masks that include every contact count 0..5."""
    act = rng.random((B, 5)) < 0.7
    for n in range(6):
        act[n] = np.arange(5) < n
    return act


@pytest.mark.parametrize("D", [12, 16, 24, 30])
def test_matches_float64_reference(ref, rng, D):
    B = 48
    p, J = ref.random_grasp(rng, B, D)
    act = random_active(rng, B)
    h = rng.uniform(0.5, 2.0, D).astype(np.float32)
    M, m = contact_manipulability(p, J, act, joint_scale=h)
    M_ref, m_ref = ref.manipulability(p, J, act, h=h)
    assert M.dtype == torch.float32 and M.shape == (B, 3, 3) and m.shape == (B, 6)
    assert rel_err(M, M_ref, (1, 2)).max() <= 1e-4
    assert rel_err(m, m_ref, 1).max() <= 1e-4


def test_rotating_inputs_rotates_M(ref, rng):
    B, D = 16, 16
    p, J = ref.random_grasp(rng, B, D)
    act = random_active(rng, B)
    R = Rotation.random(random_state=7).as_matrix()
    shift = np.array([0.05, -0.02, 0.1])  # also translate: only offsets from the contact centre matter
    p_rot = (p @ R.T + shift).astype(np.float32)
    J_rot = np.einsum("ab,nibd->niad", R, J).astype(np.float32)
    M, m = contact_manipulability(p, J, act)
    M_rot, m_rot = contact_manipulability(p_rot, J_rot, act)
    want = R @ M.numpy().astype(np.float64) @ R.T
    assert rel_err(M_rot, want, (1, 2)).max() <= 1e-4
    L = np.stack([ref.logm_spd(Mi) for Mi in M.numpy().astype(np.float64)])
    m_want = np.stack([ref.vech(R @ Li @ R.T) for Li in L])
    assert rel_err(m_rot, m_want, 1).max() <= 1e-4


def test_inactive_fingers_do_not_matter(ref, rng):
    B, D = 32, 16
    p, J = ref.random_grasp(rng, B, D)
    act = random_active(rng, B)
    p2, J2 = p.copy(), J.copy()
    p2[~act] = rng.uniform(-5, 5, p2[~act].shape)
    J2[~act] = rng.uniform(-5, 5, J2[~act].shape)
    M, m = contact_manipulability(p, J, act)
    M2, m2 = contact_manipulability(p2, J2, act)
    assert torch.equal(M, M2) and torch.equal(m, m2)


def test_twist_recovery_for_small_lambda(rng):
    """If every joint moves the contacts rigidly (J_i[:, d] = v_d + w_d x r_i), G+ recovers the twists:
    M -> Omega H Omega^T + eps_m I as lambda_G -> 0."""
    D = 12
    p = (np.array([0.09, 0.0, 0.04]) + 0.03 * rng.standard_normal((1, 5, 3))).astype(np.float64)
    act = np.array([[True, True, True, True, False]])
    r = p[0] - p[0, act[0]].mean(axis=0)
    v, w = 0.05 * rng.standard_normal((3, D)), rng.standard_normal((3, D))
    J = v[None] + np.cross(w.T[None], r[:, None, :]).transpose(0, 2, 1)  # [5, 3, D]
    h = rng.uniform(0.5, 2.0, D)
    M, _ = contact_manipulability(
        p.astype(np.float32), J[None].astype(np.float32), act, lambda_g=1e-9, joint_scale=h
    )
    want = (w * h) @ w.T + EPS_M * np.eye(3)
    assert rel_err(M[0], want, (0, 1)) <= 1e-4


def test_degenerate_contact_counts(ref, rng):
    p, J = ref.random_grasp(rng, 3, 16)
    act = np.array([[False] * 5, [False, True, False, False, False], [True, False, True, False, False]])
    M, m = contact_manipulability(p, J, act)
    for b in (0, 1):  # no or one contact: exactly eps_m I
        torch.testing.assert_close(M[b], EPS_M * torch.eye(3), rtol=0, atol=1e-9)
        want = torch.tensor([np.log(EPS_M)] * 3 + [0.0] * 3, dtype=torch.float32)
        torch.testing.assert_close(m[b], want, rtol=1e-6, atol=1e-6)
    # two contacts: no rotation about the line through them, so eps_m is an eigenvalue along that line
    axis = (p[2, 2] - p[2, 0]) / np.linalg.norm(p[2, 2] - p[2, 0])
    lam = np.linalg.eigvalsh(M[2].numpy().astype(np.float64))
    assert abs(lam[0] - EPS_M) <= 1e-2 * EPS_M and lam[1] > 10 * EPS_M  # M itself is stored in float32
    w, V = np.linalg.eigh(ref.unvech(m[2].numpy()))  # the kernel's log is accurate well below that
    assert abs(w[0] - np.log(EPS_M)) <= 1e-4 and w[1] > np.log(10 * EPS_M)
    assert abs(abs(V[:, 0] @ axis) - 1.0) <= 1e-6


def test_joint_scale_scales_capability(ref, rng):
    p, J = ref.random_grasp(rng, 8, 16)
    act = np.ones((8, 5), bool)
    M1, _ = contact_manipulability(p, J, act)
    M4, _ = contact_manipulability(p, J, act, joint_scale=torch.full((8, 16), 4.0))
    eye = EPS_M * torch.eye(3)
    torch.testing.assert_close(M4 - eye, 4.0 * (M1 - eye), rtol=1e-4, atol=1e-6)


def test_input_types_and_output_device(ref, rng):
    p, J = ref.random_grasp(rng, 4, 12)
    act = np.ones((4, 5), np.int64)
    M_np, m_np = contact_manipulability(p, J, act)  # numpy in -> torch CPU out
    M_t, m_t = contact_manipulability(
        torch.from_numpy(p).double(), torch.from_numpy(J), torch.ones(4, 5, dtype=bool)
    )
    assert isinstance(M_np, torch.Tensor) and M_np.device.type == "cpu" and m_np.dtype == torch.float32
    torch.testing.assert_close(m_np, m_t)
    M0, m0 = contact_manipulability(np.zeros((0, 5, 3)), np.zeros((0, 5, 3, 12)), np.zeros((0, 5), bool))
    assert M0.shape == (0, 3, 3) and m0.shape == (0, 6)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda a: a.update(p=a["p"][:, :4]), "p: expected shape"),
        (lambda a: a.update(J=a["J"][:3]), "J: expected shape"),
        (lambda a: a.update(J=a["J"][..., :0]), "J: needs at least one joint"),
        (lambda a: a.update(active=a["active"][:, :3]), "active: expected shape"),
        (lambda a: a.update(active=a["active"].float()), "active: expected a bool"),
        (lambda a: a["J"].__setitem__((0, 1, 2, 3), float("nan")), "J: contains NaN"),
        (lambda a: a["p"].__setitem__((1, 0, 0), float("inf")), "p: contains NaN"),
        (lambda a: a.update(J=torch.empty(4, 5, 3, 12, device="meta")), "mixed devices"),
        (lambda a: a.update(p=[[0.0]]), "p: expected a torch.Tensor"),
        (lambda a: a.update(eps_m=0.0), "eps_m: must be"),
        (lambda a: a.update(lambda_g=-1.0), "lambda_g: must be"),
        (lambda a: a.update(joint_scale=torch.ones(11)), "joint_scale: expected shape"),
        (lambda a: a.update(joint_scale=-torch.ones(12)), "joint_scale: H"),
    ],
)
def test_bad_input_names_the_argument(ref, rng, change, match):
    p, J = ref.random_grasp(rng, 4, 12)
    args = {"p": torch.from_numpy(p), "J": torch.from_numpy(J), "active": torch.ones(4, 5, dtype=torch.bool)}
    change(args)
    with pytest.raises((ValueError, TypeError), match=match):
        contact_manipulability(args.pop("p"), args.pop("J"), args.pop("active"), **args)


@wp.kernel
def _eigh_kernel(
    A: wp.array(dtype=wp.mat33),
    V: wp.array(dtype=wp.mat33),
    d: wp.array(dtype=wp.vec3),
    logv: wp.array(dtype=vec6f),
):
    i = wp.tid()
    Vi, di = sym3_eigh(A[i])
    V[i] = Vi
    d[i] = di
    logv[i] = log_spd_vech(Vi, di)


def test_sym3_eigh_handles_repeated_eigenvalues(ref, rng):
    """The fusable @wp.func: exact for c I, repeated pairs in a rotated basis, wide spreads."""
    Rs = Rotation.random(6, random_state=3).as_matrix()
    spectra = [
        (2.0, 2.0, 2.0),
        (1.0, 1.0, 3.0),
        (1e-3, 5.0, 5.0),
        (1e-3, 1e-3, 1e-3),
        (1e-3, 0.5, 40.0),
        (1.0, 1.0 + 1e-6, 2.0),
    ]
    A = np.stack([R @ np.diag(s) @ R.T for R, s in zip(Rs, spectra)] + [np.diag((3.0, 3.0, 3.0))])
    a = wp.array(A.astype(np.float32), dtype=wp.mat33, device="cpu")
    V = wp.zeros(len(A), dtype=wp.mat33, device="cpu")
    d = wp.zeros(len(A), dtype=wp.vec3, device="cpu")
    logv = wp.zeros(len(A), dtype=vec6f, device="cpu")
    wp.launch(_eigh_kernel, dim=len(A), inputs=[a, V, d, logv], device="cpu")
    V, d, logv = V.numpy().astype(np.float64), d.numpy().astype(np.float64), logv.numpy()
    for i in range(len(A)):
        assert np.abs(V[i].T @ V[i] - np.eye(3)).max() <= 1e-6
        scale = np.abs(A[i]).max()
        assert np.abs(V[i] @ np.diag(d[i]) @ V[i].T - A[i]).max() <= 1e-6 * scale
        assert np.allclose(np.sort(d[i]), np.sort(np.linalg.eigvalsh(A[i])), rtol=1e-5, atol=1e-6 * scale)
        # float32 input rounding moves an eigenvalue by ~eps32 * scale: the log error is relative to it
        tol = 1e-6 + 2e-6 * scale / np.abs(d[i]).min()
        assert np.abs(logv[i] - ref.vech(ref.logm_spd(A[i]))).max() <= tol
    assert np.array_equal(V[-1], np.eye(3))  # already diagonal: no rotation at all
