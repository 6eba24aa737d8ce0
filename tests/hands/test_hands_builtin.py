"""Built-in hands: the committed USD loads in Newton and matches its source URDF; wrist frame; PD hold."""

import newton
import numpy as np
import pytest
import warp as wp
from hand_helpers import HANDS, body_poses, dof_names, finalize, point_in_body, tail

from dexmani_warp.hands import BUILTIN, add_hand, load_hand, wrist_transform

# Finger joints that curl each finger toward the palm (positive = flexion), for the wrist-frame test.
FLEXION = {
    "leap": {
        "index": ("if_mcp", "if_pip", "if_dip"),
        "middle": ("mf_mcp", "mf_pip", "mf_dip"),
        "ring": ("rf_mcp", "rf_pip", "rf_dip"),
    },
    "allegro": {
        "index": ("ffj1", "ffj2", "ffj3"),
        "middle": ("mfj1", "mfj2", "mfj3"),
        "ring": ("rfj1", "rfj2", "rfj3"),
    },
    "shadow": {
        "index": ("FFJ3", "FFJ2", "FFJ1"),
        "middle": ("MFJ3", "MFJ2", "MFJ1"),
        "ring": ("RFJ3", "RFJ2", "RFJ1"),
        "little": ("LFJ3", "LFJ2", "LFJ1"),
    },
    "xhand": {
        "index": ("index_joint1", "index_joint2"),
        "middle": ("mid_joint1", "mid_joint2"),
        "ring": ("ring_joint1", "ring_joint2"),
        "little": ("pinky_joint1", "pinky_joint2"),
    },
}
SLOT = {"thumb": 0, "index": 1, "middle": 2, "ring": 3, "little": 4}


def _usd_model(spec):
    b = newton.ModelBuilder()
    inst = add_hand(b, spec)
    return finalize(b), inst


def _urdf_model(name):
    b = newton.ModelBuilder()
    b.add_urdf(BUILTIN[name].urdf_path, floating=False)
    return finalize(b)


def _pads(spec, poses):
    return np.array(
        [
            point_in_body(poses[b], o) if b is not None else np.full(3, np.nan)
            for b, o in zip(spec.fingertip_bodies, spec.fingertip_offsets)
        ]
    )


@pytest.mark.parametrize("name", HANDS)
def test_usd_matches_source_urdf(name):
    """Same DOF order, limits and masses; pad points equal at 20 random configurations (<= 1e-5 m)."""
    spec = load_hand(name)
    m_usd, inst = _usd_model(spec)
    m_urdf = _urdf_model(name)
    assert dof_names(m_usd) == list(spec.joint_names) == dof_names(m_urdf)
    assert spec.num_dofs == m_usd.joint_dof_count == m_urdf.joint_dof_count
    np.testing.assert_allclose(m_usd.joint_limit_lower.numpy(), m_urdf.joint_limit_lower.numpy(), atol=1e-5)
    np.testing.assert_allclose(m_usd.joint_limit_upper.numpy(), m_urdf.joint_limit_upper.numpy(), atol=1e-5)
    np.testing.assert_allclose(spec.joint_lower, m_urdf.joint_limit_lower.numpy(), atol=1e-5)
    mass_usd = dict(zip(map(tail, m_usd.body_label), m_usd.body_mass.numpy()))
    mass_urdf = dict(zip(map(tail, m_urdf.body_label), m_urdf.body_mass.numpy()))
    assert mass_usd.keys() == mass_urdf.keys()
    for k in mass_urdf:
        assert mass_usd[k] == pytest.approx(mass_urdf[k], rel=1e-6, abs=1e-9), k
    inertia_usd = dict(zip(map(tail, m_usd.body_label), m_usd.body_inertia.numpy()))
    inertia_urdf = dict(zip(map(tail, m_urdf.body_label), m_urdf.body_inertia.numpy()))
    for k in inertia_urdf:
        np.testing.assert_allclose(inertia_usd[k], inertia_urdf[k], rtol=1e-5, atol=1e-9, err_msg=k)

    rng = np.random.default_rng(0)
    lo, hi = np.array(spec.joint_lower), np.array(spec.joint_upper)
    worst = 0.0
    for _ in range(20):
        q = dict(zip(spec.joint_names, rng.uniform(lo, hi)))
        pa, pb = _pads(spec, body_poses(m_usd, q)), _pads(spec, body_poses(m_urdf, q))
        active = spec.active_slots
        worst = max(worst, float(np.abs(pa[active] - pb[active]).max()))
    assert worst <= 1e-5
    assert [t if t >= 0 else None for t in inst.fingertip_body] == [
        next(i for i, n in enumerate(m_usd.body_label) if tail(n) == b) if b else None
        for b in spec.fingertip_bodies
    ]


@pytest.mark.parametrize("name", HANDS)
def test_wrist_frame_convention(name):
    """Canonical pose: +x toward the middle-finger base, fingers curl toward +z, index -y of little."""
    spec = load_hand(name)
    m, inst = _usd_model(spec)
    T_w = wrist_transform(spec)  # root -> wrist, root body sits at the world origin here

    def in_wrist(p_world):
        return (np.linalg.inv(T_w) @ np.append(p_world, 1.0))[:3]

    open_q = dict(zip(spec.joint_names, spec.default_q))
    poses = body_poses(m, open_q)
    root = poses[spec.root_body]
    assert np.allclose(root[:3], 0, atol=1e-9) and np.allclose(np.abs(root[6]), 1, atol=1e-9)
    pads_open = np.array([in_wrist(p) for p in _pads(spec, poses)])
    middle = pads_open[SLOT["middle"]]
    assert middle[0] > 0.08 and abs(middle[1]) < 0.02 and abs(middle[2]) < 0.03, middle
    ring_or_little = pads_open[SLOT["little"]] if spec.active_slots[4] else pads_open[SLOT["ring"]]
    assert pads_open[SLOT["index"]][1] < ring_or_little[1]  # right hand: index at -y, little side at +y

    lo, hi = np.array(spec.joint_lower), np.array(spec.joint_upper)
    closed = dict(open_q)
    for joints in FLEXION[name].values():
        for j in joints:
            k = spec.joint_names.index(j)
            closed[j] = float(np.clip(0.8, lo[k], hi[k]))
    pads_closed = np.array([in_wrist(p) for p in _pads(spec, body_poses(m, closed))])
    for finger in FLEXION[name]:
        s = SLOT[finger]
        assert pads_closed[s][2] - pads_open[s][2] > 0.02, (finger, pads_open[s], pads_closed[s])
        assert pads_closed[s][0] < pads_open[s][0]


@pytest.mark.parametrize("name", HANDS)
def test_holds_default_pose_under_gravity(name):
    """2 s of SolverMuJoCo (MuJoCo C backend, dt 1/240) with the metadata PD drives: no drift, no blow-up."""
    spec = load_hand(name)
    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    b.default_shape_cfg.gap = 0.01
    inst = add_hand(b, spec, xform=wp.transform((0.0, 0.0, 0.5), wp.quat_identity()))
    m = finalize(b)
    assert m.joint_target_ke.numpy()[inst.dof_offset : inst.dof_offset + spec.num_dofs] == pytest.approx(
        spec.stiffness
    )
    solver = newton.solvers.SolverMuJoCo(m, use_mujoco_cpu=True)
    s0, s1, ctrl = m.state(), m.state(), m.control()
    q0 = np.array(spec.default_q)
    assert np.allclose(s0.joint_q.numpy(), q0)
    traj = []
    for step in range(480):
        solver.step(s0, s1, ctrl, None, 1.0 / 240.0)
        s0, s1 = s1, s0
        if step in (239, 479):
            traj.append(s0.joint_q.numpy().copy())
    q1, q2 = traj
    assert np.isfinite(q2).all() and np.isfinite(s0.body_q.numpy()).all()
    assert np.abs(q2 - q0).max() < 0.1  # gravity sag of a PD hand stays small
    assert np.abs(q2 - q1).max() < 2e-3  # settled: no creeping in the second second
    assert np.abs(s0.joint_qd.numpy()).max() < 0.05


@pytest.mark.parametrize("name", HANDS)
def test_pad_points_lie_on_the_fingertip_colliders(name):
    """Each pad contact point is on the surface of its fingertip body's collision geometry (within 0.5 mm)."""
    from dexmani_warp.hands.urdf_model import read_urdf

    meta = BUILTIN[name]
    robot = read_urdf(meta.urdf_path)

    def signed_distance(c, p):
        q = (np.linalg.inv(c.origin) @ np.append(p, 1.0))[:3]
        if c.kind == "box":
            d = np.abs(q) - np.asarray(c.size) / 2
            return np.linalg.norm(np.maximum(d, 0)) + min(d.max(), 0.0)
        if c.kind == "capsule":
            r, h = c.size
            return np.linalg.norm(q - [0.0, 0.0, np.clip(q[2], -h / 2, h / 2)]) - r
        return np.linalg.norm(q) - c.size[0]

    for slot, body in meta.fingertips.items():
        cols = robot.links[body].colliders
        assert cols, body
        d = min(signed_distance(c, np.asarray(meta.pad_offsets[slot])) for c in cols)
        assert abs(d) < 5e-4, (slot, body, d)


def test_leap_steps_in_mujoco_warp_with_newton_contacts():
    """The GPU solver path (mujoco_warp + Newton's collision pipeline) on the Warp CPU device, a few steps."""
    spec = load_hand("leap")
    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    b.default_shape_cfg.gap = 0.01
    add_hand(b, spec, xform=wp.transform((0.0, 0.0, 0.3), wp.quat_identity()))
    b.add_ground_plane()
    m = finalize(b)
    solver = newton.solvers.SolverMuJoCo(m, use_mujoco_contacts=False, njmax=200, nconmax=100)
    pipe = newton.CollisionPipeline(m)
    contacts = pipe.contacts()
    s0, s1, ctrl = m.state(), m.state(), m.control()
    target = wp.to_torch(ctrl.joint_target_q)
    target[:] = wp.to_torch(m.joint_q)  # the default pose
    for _ in range(20):
        pipe.collide(s0, contacts)
        solver.step(s0, s1, ctrl, contacts, 1.0 / 240.0)
        s0, s1 = s1, s0
    q = s0.joint_q.numpy()
    assert np.isfinite(q).all() and np.abs(q - np.array(spec.default_q)).max() < 0.05
