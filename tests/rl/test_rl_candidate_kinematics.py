"""Candidate FK / fingertip Jacobians equal Newton's eval_fk + eval_jacobian at the same configurations."""

import numpy as np
import pytest
import torch
from rl_assets import ALLEGRO_TIPS
from scipy.spatial.transform import Rotation

from dexmani_warp.rl.candidate_kinematics import CandidateKinematics, _find_body, find_body_per_world

ROOT_TO_WRIST = (0.01, -0.02, 0.05, *Rotation.from_euler("xyz", [0.3, -0.2, 0.5]).as_quat())
TIP_OFFSET = (0.004, -0.002, 0.01)


def _newton_tips(model, q_all, tips, root_world):
    """Newton reference: fingertip points and point Jacobians in the root-link frame of each world."""
    import newton

    state = model.state()
    state.joint_q.assign(q_all.astype(np.float32))
    newton.eval_fk(model, state.joint_q, state.joint_qd, state)
    Jall = newton.eval_jacobian(model, state).numpy()
    body_q, com = state.body_q.numpy(), model.body_com.numpy()
    art_start, child = model.articulation_start.numpy(), model.joint_child.numpy()
    qd_start = model.joint_qd_start.numpy()
    P, JJ = [], []
    for w, (tip_ids, root) in enumerate(zip(tips, root_world)):
        Rr = Rotation.from_quat(body_q[root, 3:])
        a = w  # one articulation per world
        js = list(range(art_start[a], art_start[a + 1]))
        d0 = qd_start[js[0]]
        pw, jw = [], []
        for b in tip_ids:
            R = Rotation.from_quat(body_q[b, 3:])
            p = body_q[b, :3] + R.apply(TIP_OFFSET)
            c = body_q[b, :3] + R.apply(com[b])
            li = [child[j] for j in js].index(b)
            Jl = Jall[a, li * 6 : li * 6 + 6, :16]
            Jp = Jl[:3] + np.cross(Jl[3:].T, p - c).T  # v_p = v_com + w x (p - c)
            pw.append(Rr.inv().apply(p - body_q[root, :3]))
            jw.append(Rr.inv().apply(Jp.T).T)
        P.append(pw)
        JJ.append(jw)
        assert qd_start[js[0]] == d0
    return np.array(P), np.array(JJ)


def test_candidate_kinematics_matches_newton(allegro_model):
    model = allegro_model
    B, K, D = 3, 4, 16
    root_world = [_find_body(model, "base_link", w) for w in range(B)]
    tips_world = [[_find_body(model, n, w) for n in ALLEGRO_TIPS if n] for w in range(B)]
    kin = CandidateKinematics(
        model,
        root_body=root_world[0],
        fingertip_bodies=[*tips_world[0], -1],
        fingertip_offsets=[TIP_OFFSET] * 4 + [None],
        dof_start=0,
        num_dofs=D,
        root_to_wrist=ROOT_TO_WRIST,
    )
    assert kin.active_slots.tolist() == [True, True, True, True, False]
    lo, hi = model.joint_limit_lower.numpy(), model.joint_limit_upper.numpy()
    rng = np.random.default_rng(0)
    q = rng.uniform(lo, hi, size=(K, lo.size)).astype(np.float32)  # [K, B*D]
    q_cand = torch.from_numpy(q.reshape(K, B, D).transpose(1, 0, 2).copy())  # [B, K, D]
    p, J = kin(q_cand)
    assert p.shape == (B, K, 5, 3) and J.shape == (B, K, 5, 3, D)

    r2w = Rotation.from_quat(ROOT_TO_WRIST[3:])
    for k in range(K):
        P_ref, J_ref = _newton_tips(model, q[k], tips_world, root_world)  # root-link frame
        P_ref = r2w.inv().apply((P_ref - np.array(ROOT_TO_WRIST[:3])).reshape(-1, 3)).reshape(B, 4, 3)
        J_ref = np.einsum("ij,bsjd->bsid", r2w.inv().as_matrix(), J_ref)
        np.testing.assert_allclose(p[:, k, :4].numpy(), P_ref, atol=2e-6)
        np.testing.assert_allclose(J[:, k, :4].numpy(), J_ref, atol=2e-5)
    assert float(p[:, :, 4].abs().max()) == 0.0 and float(J[:, :, 4].abs().max()) == 0.0
    # each finger's Jacobian only involves its own chain's DOFs (Allegro: 4 per finger)
    assert ((J[0, 0, :4].abs().sum(1) > 0).sum(-1) == 4).all()
    # [B, D] input is K = 1
    p1, J1 = kin(q_cand[:, 2].clone())
    torch.testing.assert_close(p1, p[:, 2])
    torch.testing.assert_close(J1, J[:, 2])


def test_prismatic_and_fixed_chain_against_finite_differences():
    """Revolute -> fixed -> prismatic -> revolute chain: J equals a finite difference of p."""
    import newton
    import warp as wp

    bld = newton.ModelBuilder()
    links = [bld.add_link(xform=wp.transform_identity(), label=f"l{i}") for i in range(4)]
    bld.add_joint_fixed(-1, links[0], label="base")
    bld.add_joint_revolute(
        links[0],
        links[1],
        parent_xform=wp.transform((0, 0, 0.1), wp.quat_identity()),
        axis=(0, 1, 0),
        label="r1",
    )
    bld.add_joint_prismatic(
        links[1],
        links[2],
        parent_xform=wp.transform((0.05, 0, 0), wp.quat_identity()),
        axis=(1, 0, 0),
        label="p1",
    )
    bld.add_joint_revolute(
        links[2],
        links[3],
        parent_xform=wp.transform((0, 0.02, 0.03), wp.quat_identity()),
        child_xform=wp.transform((0.01, 0, 0), wp.quat_identity()),
        axis=(0, 0, 1),
        label="r2",
    )
    bld.add_articulation([0, 1, 2, 3])
    model = bld.finalize(device="cpu")
    kin = CandidateKinematics(
        model,
        root_body=links[0],
        fingertip_bodies=[-1, links[3], -1, -1, -1],
        fingertip_offsets=[None, (0.02, 0.0, 0.0), None, None, None],
        dof_start=0,
        num_dofs=3,
    )
    q = torch.tensor([[[0.3, 0.04, -0.7]]])
    p, J = kin(q)
    eps = 1e-3
    qs = q.repeat(1, 3, 1) + eps * torch.eye(3)[None]
    p_eps, _ = kin(qs)
    fd = (p_eps[0, :, 1] - p[0, 0, 1]).T / eps  # [3, D]
    np.testing.assert_allclose(J[0, 0, 1].numpy(), fd.numpy(), atol=2e-3)
    assert J[0, 0, 1, :, 1].tolist() == pytest.approx([np.cos(0.3), 0.0, -np.sin(0.3)], abs=1e-6)


def test_bad_input_names_the_argument(allegro_model):
    kin = CandidateKinematics(
        allegro_model, root_body=0, fingertip_bodies=[7, -1, -1, -1, -1], dof_start=0, num_dofs=16
    )
    with pytest.raises(ValueError, match="q: expected shape"):
        kin(torch.zeros(2, 3, 15))
    with pytest.raises(ValueError, match="fingertip_bodies"):
        CandidateKinematics(allegro_model, root_body=0, fingertip_bodies=[7, -1], dof_start=0, num_dofs=16)


def test_find_body_per_world_equals_the_per_world_lookup(allegro_model):
    """The one-pass lookup (RobotCamera's root bodies of many worlds) equals ``_find_body`` per world."""
    name = allegro_model.body_label[5].rsplit("/", 1)[-1]
    per_world = [_find_body(allegro_model, name, w) for w in range(3)]
    assert find_body_per_world(allegro_model, name).tolist() == per_world
    assert len(set(per_world)) == 3  # one body in each world
    with pytest.raises(ValueError, match="no_such_link"):
        find_body_per_world(allegro_model, "no_such_link")
