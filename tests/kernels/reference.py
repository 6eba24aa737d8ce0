"""Float64 numpy reference of the kernels, written literally from the paper (supplement §2.1, §2.2).

No shortcuts: explicit grasp matrix G (6 x 3N), damped pseudoinverse, C = J H J^T (3N x 3N), the 6 x 6
object-space matrix, P_w selection and numpy's eigh for the matrix logarithm.
"""

from __future__ import annotations

import numpy as np

SQRT2 = np.sqrt(2.0)


def skew(r: np.ndarray) -> np.ndarray:
    """[r]x, the 3x3 cross-product matrix."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def vech(L: np.ndarray) -> np.ndarray:
    """Mandel vech [L00, L11, L22, sqrt2 L01, sqrt2 L02, sqrt2 L12]."""
    return np.array([L[0, 0], L[1, 1], L[2, 2], SQRT2 * L[0, 1], SQRT2 * L[0, 2], SQRT2 * L[1, 2]])


def unvech(m: np.ndarray) -> np.ndarray:
    """Inverse of vech: the symmetric 3x3 matrix."""
    m = np.asarray(m, np.float64)
    a, b, c = m[3:] / SQRT2
    return np.array([[m[0], a, b], [a, m[1], c], [b, c, m[2]]])


def logm_spd(M: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(M)
    return (V * np.log(w)) @ V.T


def manipulability_one(p, J, active, eps_m=1e-3, lambda_g=1e-4, h=None):
    """M [3,3], m [6] for one env: p [5,3], J [5,3,D], active [5] bool, h [D] or None."""
    p, J = np.asarray(p, np.float64), np.asarray(J, np.float64)
    idx = np.flatnonzero(np.asarray(active, bool))
    D = J.shape[-1]
    H = np.diag(np.ones(D) if h is None else np.asarray(h, np.float64))
    if idx.size == 0:
        return eps_m * np.eye(3), vech(np.log(eps_m) * np.eye(3))
    r = p[idx] - p[idx].mean(axis=0)
    G = np.concatenate([np.concatenate([np.eye(3), skew(ri)], axis=0) for ri in r], axis=1)  # 6 x 3N
    Jc = J[idx].reshape(-1, D)  # 3N x D
    C = Jc @ H @ Jc.T  # W = I over the active contacts
    G_pinv = G.T @ np.linalg.inv(G @ G.T + lambda_g * np.eye(6))  # 3N x 6
    M6 = G_pinv.T @ C @ G_pinv
    M = M6[3:, 3:] + eps_m * np.eye(3)
    return M, vech(logm_spd(M))


def manipulability(p, J, active, eps_m=1e-3, lambda_g=1e-4, h=None):
    """Batched: p [B,5,3], J [B,5,3,D], active [B,5] -> M [B,3,3], m [B,6] (float64)."""
    out = [manipulability_one(p[b], J[b], active[b], eps_m, lambda_g, h) for b in range(len(p))]
    return np.stack([o[0] for o in out]), np.stack([o[1] for o in out])


def candidates(p, J, J_cand, u, active, m_t=None, eps_m=1e-3, lambda_g=1e-4, stationary=1e-4, eps_dir=1e-8):
    """m_a [B,K,6], v_hat [B,K,6], valid [B,K] following supplement §2.2 (p + J u, J at the candidate)."""
    p, J, J_cand, u = (np.asarray(x, np.float64) for x in (p, J, J_cand, u))
    B, K = u.shape[:2]
    if m_t is None:
        m_t = manipulability(p, J, active, eps_m, lambda_g)[1]
    m_a = np.zeros((B, K, 6))
    for b in range(B):
        for k in range(K):
            p_k = p[b] + np.einsum("icd,d->ic", J[b], u[b, k])
            m_a[b, k] = manipulability_one(p_k, J_cand[b, k], active[b], eps_m, lambda_g)[1]
    dm = m_a - np.asarray(m_t, np.float64)[:, None]
    norm = np.linalg.norm(dm, axis=-1)
    n_active = np.asarray(active, bool).sum(-1)
    valid = (norm >= stationary) & (n_active[:, None] >= 2)
    return m_a, dm / (norm[..., None] + eps_dir), valid


def finger_pressure(taxels, finger_taxels):
    """f [T,5] = sum of |taxel| over each finger's indices (float64)."""
    x = np.abs(np.asarray(taxels, np.float64))
    return np.stack([x[:, list(ix)].sum(axis=1) for ix in finger_taxels], axis=1)


def human_binary(taxels, finger_taxels, ratio=0.15, percentile=95.0):
    """(binary [T,5], f [T,5], tau) with tau = ratio * P_percentile over all fingers and frames."""
    f = finger_pressure(taxels, finger_taxels)
    tau = ratio * np.percentile(f, percentile)
    return f > tau, f, tau


def random_grasp(rng: np.random.Generator, B: int, D: int, K: int | None = None):
    """Sensibly scaled random inputs: fingertips spread ~3 cm around a point ~10 cm from the wrist,
    |J| ~ 0.01-0.1 m/rad, all contacts active. Returns float32 arrays (p, J[, J_cand, u])."""
    centre = np.array([0.09, 0.0, 0.04])
    p = centre + 0.03 * rng.standard_normal((B, 5, 3))
    J = 0.05 * rng.standard_normal((B, 5, 3, D))
    out = [p.astype(np.float32), J.astype(np.float32)]
    if K is not None:
        u = 0.05 * rng.standard_normal((B, K, D))
        J_cand = J[:, None] + 0.01 * rng.standard_normal((B, K, 5, 3, D))
        out += [J_cand.astype(np.float32), u.astype(np.float32)]
    return out
