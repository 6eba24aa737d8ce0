"""candidate_manipulability_change: reference equality, per-candidate consistency and the valid mask."""

import numpy as np
import pytest
import torch

from dexmani_warp.manipulability import candidate_manipulability_change, contact_manipulability


def active_mask(rng, B):
    act = rng.random((B, 5)) < 0.75
    act[0], act[1], act[2] = False, np.arange(5) < 1, np.arange(5) < 2  # 0, 1 and 2 contacts
    return act


@pytest.mark.parametrize("D", [12, 16, 24])
def test_matches_float64_reference(ref, rng, D):
    B, K = 12, 5
    p, J, J_cand, u = ref.random_grasp(rng, B, D, K=K)
    act = active_mask(rng, B)
    m_a, v_hat, valid = candidate_manipulability_change(p, J, J_cand, u, act)
    m_ref, v_ref, valid_ref = ref.candidates(p, J, J_cand, u, act)
    assert m_a.shape == v_hat.shape == (B, K, 6) and valid.shape == (B, K) and valid.dtype == torch.bool
    rel = np.linalg.norm(m_a.numpy() - m_ref, axis=-1) / np.linalg.norm(m_ref, axis=-1)
    assert rel.max() <= 1e-4
    dm = np.linalg.norm(m_ref - ref.manipulability(p, J, act)[1][:, None], axis=-1)
    sure = np.abs(dm - 1e-4) > 1e-5  # away from the stationary threshold
    assert np.array_equal(valid.numpy()[sure], valid_ref[sure])
    big = dm > 1e-2  # direction of a well-resolved change
    assert np.abs(v_hat.numpy() - v_ref)[big].max() <= 1e-3
    assert not valid[:2].any() and valid[2:].any()  # fewer than two contacts are never valid


def test_equals_single_configuration_kernel_per_candidate(ref, rng):
    B, K, D = 8, 9, 16
    p, J, J_cand, u = (torch.from_numpy(x) for x in ref.random_grasp(rng, B, D, K=K))
    act = torch.from_numpy(active_mask(rng, B))
    h = torch.from_numpy(rng.uniform(0.5, 2.0, D).astype(np.float32))
    m_t = contact_manipulability(p, J, act, joint_scale=h)[1]
    m_a, v_hat, _ = candidate_manipulability_change(p, J, J_cand, u, act, joint_scale=h)
    for k in range(K):
        p_k = p + torch.einsum("bicd,bd->bic", J, u[:, k])
        _, m_k = contact_manipulability(p_k, J_cand[:, k], act, joint_scale=h)
        torch.testing.assert_close(m_a[:, k], m_k, rtol=1e-5, atol=1e-5)
        dm = m_k - m_t
        torch.testing.assert_close(
            v_hat[:, k], dm / (dm.norm(dim=-1, keepdim=True) + 1e-8), rtol=1e-3, atol=1e-4
        )


def test_default_m_t_is_the_current_descriptor(ref, rng):
    p, J, J_cand, u = ref.random_grasp(rng, 6, 12, K=3)
    act = np.ones((6, 5), bool)
    m_t = contact_manipulability(p, J, act)[1]
    a = candidate_manipulability_change(p, J, J_cand, u, act)
    b = candidate_manipulability_change(p, J, J_cand, u, act, m_t=m_t)
    for x, y in zip(a, b):
        assert torch.equal(x, y)
    shifted = candidate_manipulability_change(p, J, J_cand, u, act, m_t=m_t + 1.0)[0]
    assert torch.equal(shifted, a[0])  # m(a) does not depend on m_t


def test_valid_mask_and_unit_directions(ref, rng):
    B, K, D = 10, 4, 16
    p, J, J_cand, u = ref.random_grasp(rng, B, D, K=K)
    act = active_mask(rng, B)
    u[:, 0] = 0.0
    J_cand[:, 0] = J  # candidate 0 repeats the current configuration: no change at all
    m_a, v_hat, valid = candidate_manipulability_change(p, J, J_cand, u, act)
    assert not valid[:, 0].any()
    assert torch.equal(v_hat[:, 0], torch.zeros(B, 6))
    n = v_hat.norm(dim=-1)
    torch.testing.assert_close(n[valid], torch.ones(int(valid.sum())), rtol=1e-5, atol=1e-5)
    everything = candidate_manipulability_change(p, J, J_cand, u, act, stationary=0.0)[2]
    n_active = torch.from_numpy(act.sum(-1))
    assert torch.equal(everything, (n_active >= 2)[:, None].expand(B, K))
    strict = candidate_manipulability_change(p, J, J_cand, u, act, stationary=1e9)[2]
    assert not strict.any()


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda a: a.update(J_cand=a["J_cand"][:, :, :4]), "J_cand: expected shape"),
        (lambda a: a.update(J_cand=a["J_cand"][:, :2]), "J_cand: expected shape"),
        (lambda a: a.update(u=a["u"][..., :5]), "u: expected shape"),
        (lambda a: a.update(m_t=torch.zeros(3, 5)), "m_t: expected shape"),
        (lambda a: a["u"].__setitem__((0, 0, 0), float("nan")), "u: contains NaN"),
        (lambda a: a.update(u=torch.empty(3, 4, 12, device="meta")), "mixed devices"),
        (lambda a: a.update(stationary=-1.0), "stationary: must be"),
    ],
)
def test_bad_input_names_the_argument(ref, rng, change, match):
    p, J, J_cand, u = (torch.from_numpy(x) for x in ref.random_grasp(rng, 3, 12, K=4))
    args = {"p": p, "J": J, "J_cand": J_cand, "u": u, "active": torch.ones(3, 5, dtype=torch.bool)}
    change(args)
    with pytest.raises((ValueError, TypeError), match=match):
        positional = [args.pop(k) for k in ("p", "J", "J_cand", "u", "active")]
        candidate_manipulability_change(*positional, **args)
