"""Contact-conditioned rotational manipulability (paper §3.2, supplement §2.1-2.2) as Warp kernels.

For the active contacts i with positions p_i (m, wrist frame) and position Jacobians J_i (3 x D, m/rad):

    r_i = p_i - mean_active(p),  G = [[I ... I], [[r_1]x ... [r_N]x]],  G+ = G^T (G G^T + lambda I)^-1
    M = P_w (G+)^T J H J^T G+ P_w^T + eps_m I   (3 x 3),   m = vech_Mandel(log M)   (6,)

Because the r_i are centred, sum_i r_i = 0 and G G^T is block diagonal: diag(N I, S) with
S = sum_i (|r_i|^2 I - r_i r_i^T). The rotational rows of (G G^T + lambda I)^-1 G are then
(S + lambda I)^-1 [[r_1]x ... [r_N]x], hence

    M = T^-1 Q T^-1 + eps_m I,   T = S + lambda I,   Q = sum_d h_d w_d w_d^T,   w_d = sum_i r_i x J_i[:, d].

Each thread needs O(1) memory whatever D is (one pass over J, no per-thread arrays). For float32 accuracy,
Q is accumulated in the eigenbasis of S and the symmetric 3x3 eigenproblems are solved with cyclic Jacobi
rotations (robust to repeated eigenvalues), so even the eps_m eigenvalue of a two-contact grasp stays
accurate (tested to 1e-4 in log M). See docs/kernels.md for the derivation and numerics.

The ``@wp.func`` building blocks (``sym3_eigh``, ``mandel_vech``, ``log_spd_vech``,
``contact_offsets``, ``rotational_manipulability``) can be fused into other kernels.
"""

from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward only: no adjoint code to compile

vec5f = wp.types.vector(length=5, dtype=wp.float32)
vec6f = wp.types.vector(length=6, dtype=wp.float32)
mat53f = wp.types.matrix(shape=(5, 3), dtype=wp.float32)

NUM_SLOTS = 5
JACOBI_SWEEPS = 6  # cyclic sweeps; 3x3 Jacobi converges quadratically, 3-4 reach float32 round-off
SQRT2 = wp.constant(1.4142135623730951)


@wp.func
def _jacobi_rotate(A: wp.mat33, V: wp.mat33, p: int, q: int):
    """One Jacobi rotation zeroing A[p, q] (A symmetric); returns (P^T A P, V P)."""
    apq = A[p, q]
    if apq == 0.0:
        return A, V
    theta = (A[q, q] - A[p, p]) / (2.0 * apq)
    sgn = wp.float32(1.0)
    if theta < 0.0:
        sgn = -1.0
    t = sgn / (wp.abs(theta) + wp.sqrt(theta * theta + 1.0))  # |t| <= 1; theta -> inf gives t = 0
    c = 1.0 / wp.sqrt(t * t + 1.0)
    s = t * c
    P = wp.identity(n=3, dtype=wp.float32)
    P[p, p] = c
    P[q, q] = c
    P[p, q] = s
    P[q, p] = -s
    A = wp.transpose(P) @ A @ P
    A[p, q] = 0.0
    A[q, p] = 0.0
    return A, V @ P


@wp.func
def sym3_eigh(A: wp.mat33):
    """Eigendecomposition of a symmetric 3x3 matrix: returns (V, d) with A = V diag(d) V^T.

    Columns of V are orthonormal eigenvectors; d is unsorted. Cyclic Jacobi with a fixed number of sweeps:
    no branches on eigenvalue gaps, so repeated eigenvalues (A = c I) are handled exactly.
    """
    A = 0.5 * (A + wp.transpose(A))
    V = wp.identity(n=3, dtype=wp.float32)
    for _sweep in range(JACOBI_SWEEPS):
        A, V = _jacobi_rotate(A, V, 0, 1)
        A, V = _jacobi_rotate(A, V, 0, 2)
        A, V = _jacobi_rotate(A, V, 1, 2)
    return V, wp.vec3(A[0, 0], A[1, 1], A[2, 2])


@wp.func
def mandel_vech(L: wp.mat33) -> vec6f:
    """Mandel half-vectorisation [L00, L11, L22, sqrt2 L01, sqrt2 L02, sqrt2 L12] (|vech L| = |L|_F)."""
    return vec6f(L[0, 0], L[1, 1], L[2, 2], SQRT2 * L[0, 1], SQRT2 * L[0, 2], SQRT2 * L[1, 2])


@wp.func
def log_spd_vech(V: wp.mat33, lam: wp.vec3) -> vec6f:
    """vech(log M) for M = V diag(lam) V^T (lam > 0, V orthonormal)."""
    Vt = wp.transpose(V)  # rows of Vt are the eigenvectors
    L = wp.log(lam[0]) * wp.outer(Vt[0], Vt[0])
    L += wp.log(lam[1]) * wp.outer(Vt[1], Vt[1])
    L += wp.log(lam[2]) * wp.outer(Vt[2], Vt[2])
    return mandel_vech(L)


@wp.func
def contact_offsets(P: mat53f, act: vec5f):
    """Offsets r_i = p_i - centre of the active contacts (rows of P, m); inactive rows become 0.

    ``act`` holds 1.0 for active slots and 0.0 otherwise. Returns (r [5 x 3], number of active contacts).
    """
    n = wp.float32(0.0)
    c = wp.vec3(0.0)
    for i in range(NUM_SLOTS):
        n += act[i]
        c += act[i] * P[i]
    c = c / wp.max(n, 1.0)
    r = mat53f()
    for i in range(NUM_SLOTS):
        r[i] = act[i] * (P[i] - c)
    return r, n


@wp.func
def rotational_manipulability(
    r: mat53f,
    act: vec5f,
    J: wp.array4d(dtype=wp.float32),
    row: int,
    h: wp.array2d(dtype=wp.float32),
    hrow: int,
    eps_m: float,
    lambda_g: float,
):
    """M [3 x 3] and m = vech(log M) [6] from centred offsets ``r`` and Jacobians ``J[row]`` [5, 3, D].

    ``h[hrow]`` [D] is the joint scaling diag(H). Inactive slots (act = 0) are never read.
    """
    I3 = wp.identity(n=3, dtype=wp.float32)
    S = wp.mat33(0.0)
    for i in range(NUM_SLOTS):
        ri = r[i]
        S += wp.dot(ri, ri) * I3 - wp.outer(ri, ri)
    U, sig = sym3_eigh(S)
    Ut = wp.transpose(U)
    # Q in the eigenbasis of S: small components stay small (componentwise rounding).
    Q = wp.mat33(0.0)
    for d in range(J.shape[3]):
        w = wp.vec3(0.0)
        for i in range(NUM_SLOTS):
            if act[i] > 0.0:
                Jd = wp.vec3(J[row, i, 0, d], J[row, i, 1, d], J[row, i, 2, d])
                w += wp.cross(r[i], Jd)
        wl = Ut @ w
        Q += h[hrow, d] * wp.outer(wl, wl)
    inv = wp.vec3(
        1.0 / (wp.max(sig[0], 0.0) + lambda_g),
        1.0 / (wp.max(sig[1], 0.0) + lambda_g),
        1.0 / (wp.max(sig[2], 0.0) + lambda_g),
    )
    Nl = wp.mat33(0.0)
    for a in range(3):
        for b in range(3):
            Nl[a, b] = Q[a, b] * inv[a] * inv[b]
    Vl, mu = sym3_eigh(Nl)
    lam = wp.vec3(eps_m + wp.max(mu[0], 0.0), eps_m + wp.max(mu[1], 0.0), eps_m + wp.max(mu[2], 0.0))
    M = U @ Nl @ Ut + eps_m * I3
    return M, log_spd_vech(U @ Vl, lam)


@wp.func
def _load_active(active: wp.array2d(dtype=wp.bool), b: int) -> vec5f:
    act = vec5f()
    for i in range(NUM_SLOTS):
        if active[b, i]:
            act[i] = 1.0
    return act


@wp.kernel
def contact_manipulability_kernel(
    p: wp.array2d(dtype=wp.vec3),
    J: wp.array4d(dtype=wp.float32),
    active: wp.array2d(dtype=wp.bool),
    h: wp.array2d(dtype=wp.float32),
    eps_m: float,
    lambda_g: float,
    M_out: wp.array(dtype=wp.mat33),
    m_out: wp.array(dtype=vec6f),
):
    """One thread per env b: p [B, 5] vec3, J [B, 5, 3, D], active [B, 5], h [1 or B, D] -> M [B], m [B]."""
    b = wp.tid()
    act = _load_active(active, b)
    P = mat53f()
    for i in range(NUM_SLOTS):
        if act[i] > 0.0:
            P[i] = p[b, i]
    r, _n = contact_offsets(P, act)
    M, m = rotational_manipulability(r, act, J, b, h, wp.min(b, h.shape[0] - 1), eps_m, lambda_g)
    M_out[b] = M
    m_out[b] = m


@wp.kernel
def candidate_manipulability_kernel(
    p: wp.array2d(dtype=wp.vec3),
    J: wp.array4d(dtype=wp.float32),
    J_cand: wp.array4d(dtype=wp.float32),
    u: wp.array3d(dtype=wp.float32),
    active: wp.array2d(dtype=wp.bool),
    h: wp.array2d(dtype=wp.float32),
    m_t: wp.array(dtype=vec6f),
    eps_m: float,
    lambda_g: float,
    stationary: float,
    eps_dir: float,
    m_out: wp.array2d(dtype=vec6f),
    v_out: wp.array2d(dtype=vec6f),
    valid_out: wp.array2d(dtype=wp.bool),
):
    """One thread per (env b, candidate k); all B x K in one launch.

    p [B, 5] vec3, J [B, 5, 3, D] (current), J_cand [B*K, 5, 3, D] (at the candidates), u [B, K, D] rad,
    m_t [B] -> m(a) [B, K], v_hat [B, K], valid [B, K].
    """
    b, k = wp.tid()
    K = u.shape[1]
    act = _load_active(active, b)
    P = mat53f()
    for i in range(NUM_SLOTS):
        if act[i] > 0.0:
            dp = wp.vec3(0.0)
            for d in range(u.shape[2]):
                ud = u[b, k, d]
                dp += ud * wp.vec3(J[b, i, 0, d], J[b, i, 1, d], J[b, i, 2, d])
            P[i] = p[b, i] + dp
    r, n = contact_offsets(P, act)
    _M, m = rotational_manipulability(
        r, act, J_cand, b * K + k, h, wp.min(b, h.shape[0] - 1), eps_m, lambda_g
    )
    dm = m - m_t[b]
    norm = wp.length(dm)
    m_out[b, k] = m
    v_out[b, k] = dm / (norm + eps_dir)
    valid_out[b, k] = norm >= stationary and n >= 2.0
