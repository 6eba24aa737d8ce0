"""Every manifest entry in Newton: joint parameters as authored, axis sense, mass, and stepping without NaN.

One model per task holds all seen + unseen objects, one world each (SolverMuJoCo needs the same bodies and
joints in every world; only mesh colliders may differ), each world with its own object pose.
"""

import functools
import math

import numpy as np
import pytest
import torch
import warp as wp

from dexmani_warp.objects.loader import add_object, load_manifest
from dexmani_warp.objects.shapes import mass_properties
from dexmani_warp.objects.usd import COM_OFFSET, authored_com

torch.set_num_threads(1)
wp.config.quiet = True
DT = 1.0 / 240.0
YAW = 0.3


def world_xform(i: int):
    return wp.transform((0.4 + 0.01 * i, -0.2, 0.0), wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), YAW))


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def axis_angle(axis, angle):
    s = math.sin(0.5 * angle)
    return np.array([axis[0] * s, axis[1] * s, axis[2] * s, math.cos(0.5 * angle)])


@pytest.fixture(scope="module", params=["cap", "rotate", "faucet"])
def task_model(request):
    """(task, model, [ObjectInstance]) with every object of the task on a ground plane at z = 0."""
    import newton

    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    b.default_shape_cfg.gap = 0.01
    insts = []
    for i, e in enumerate(load_manifest(request.param, "seen") + load_manifest(request.param, "unseen")):
        b.begin_world()
        insts.append(add_object(b, e, world_xform(i)))
        b.end_world()
    b.add_ground_plane()
    return request.param, b.finalize(device="cpu"), insts


# both friction models the task envs offer: the elliptic default and the pyramidal option (impratio 1)
CONES = {"elliptic": ("elliptic", 10.0), "pyramidal": ("pyramidal", 1.0)}


def _run(model, steps, torque=None, insts=(), cone="elliptic"):
    """Step SolverMuJoCo (Newton contacts); returns (body_q at start [B, 7], final state)."""
    import newton

    kind, impratio = CONES[cone]
    solver = newton.solvers.SolverMuJoCo(
        model, use_mujoco_contacts=False, njmax=300, nconmax=150, cone=kind, impratio=impratio
    )
    invweight = solver.mjw_model.body_invweight0.numpy()[0]  # [bodies of one world, (translation, rotation)]
    for inst in insts:  # hinged bodies must not hit MuJoCo's on-axis fallback (very soft contacts)
        if not inst.is_free:
            b = inst.body % (model.body_count // model.world_count) + 1  # MuJoCo body 0 is the world
            assert invweight[b, 0] < 0.1 * invweight[b, 1], f"{inst.entry.name}: invweight0 {invweight[b]}"
    pipe = newton.CollisionPipeline(model)
    contacts = pipe.contacts()
    s0, s1, ctrl = model.state(), model.state(), model.control()
    newton.eval_fk(model, model.joint_q, model.joint_qd, s0)
    start = s0.body_q.numpy().copy()
    if torque is not None:
        ctrl.joint_f.assign(torque)
    for _ in range(steps):
        pipe.collide(s0, contacts)
        solver.step(s0, s1, ctrl, contacts, DT)
        s0, s1 = s1, s0
    return start, s0


def test_joint_parameters_as_authored(task_model):
    task, model, insts = task_model
    damping, friction = model.joint_damping.numpy(), model.joint_friction.numpy()
    armature = model.joint_armature.numpy()
    lo, hi = model.joint_limit_lower.numpy(), model.joint_limit_upper.numpy()
    import newton

    mass, gap, flags = model.body_mass.numpy(), model.shape_gap.numpy(), model.shape_flags.numpy()
    for inst in insts:
        e, d = inst.entry, inst.joint_dof
        colliders = [s for s in inst.shapes if flags[s] & int(newton.ShapeFlags.COLLIDE_SHAPES)]
        assert len(colliders) >= 1 and np.allclose(gap[colliders], 0.01), "the builder's contact gap is used"
        assert inst.body_shapes and all(s in inst.shapes for s in inst.body_shapes)
        assert mass[inst.body] == pytest.approx(e.body_mass, rel=1e-5), e.name
        if task == "rotate":
            assert inst.is_free and inst.base_body == -1
            continue
        assert not inst.is_free and inst.base_body >= 0
        assert damping[d] == pytest.approx(e.joint["damping"], rel=1e-5), e.name  # N m s/rad, not per degree
        assert friction[d] == pytest.approx(e.joint["friction"], rel=1e-5)
        assert armature[d] == pytest.approx(e.joint["armature"], rel=1e-5)
        if e.joint["limit_deg"] is None:
            assert lo[d] < -1e6 and hi[d] > 1e6, e.name
        else:
            assert (lo[d], hi[d]) == pytest.approx(
                tuple(math.radians(v) for v in e.joint["limit_deg"]), rel=1e-5
            )


def test_axis_sense_and_placement(task_model):
    """A positive joint angle turns the body about ``axis_world``; the body sits at xform * body_pos."""
    import newton

    task, model, insts = task_model
    q = model.joint_q.numpy()
    angle = 0.7
    for inst in insts:
        if not inst.is_free:
            q[inst.joint_coord] = angle
    state = model.state()
    newton.eval_fk(model, wp.array(q, dtype=float, device="cpu"), model.joint_qd, state)
    body_q = state.body_q.numpy()
    for i, inst in enumerate(insts):
        xf = world_xform(i)
        assert np.allclose(inst.axis_world, [0, 0, inst.axis[2]], atol=1e-6)  # yaw keeps a vertical axis
        turn = 0.0 if inst.is_free else angle
        want_q = quat_mul(np.asarray(xf.q), axis_angle(inst.axis, turn))
        got_q = body_q[inst.body, 3:]
        assert min(np.abs(got_q - want_q).max(), np.abs(got_q + want_q).max()) < 1e-5, inst.entry.name
        want_p = np.asarray(wp.transform_point(xf, wp.vec3(*inst.entry.body_pos)))
        assert np.allclose(body_q[inst.body, :3], want_p, atol=1e-5), inst.entry.name


def test_inertia_round_trip(task_model):
    """Authored MassAPI inertia (principal axes) reaches Newton as the tensor of the collider union."""
    task, model, insts = task_model
    inertia, com = model.body_inertia.numpy(), model.body_com.numpy()
    specs = _specs(task)
    for inst in insts:
        spec = specs[inst.entry.name]
        mp = mass_properties(spec.body_parts, spec.body_mass)
        want_com = authored_com(spec, spec.body_parts, spec.body_mass, hinged=not inst.is_free)
        assert np.linalg.norm(want_com - mp.com) <= COM_OFFSET + 1e-6, spec.name
        assert np.allclose(com[inst.body], want_com, atol=1e-6), spec.name
        assert np.allclose(inertia[inst.body], mp.inertia, rtol=1e-3, atol=1e-9), spec.name


@functools.cache
def _specs(task):
    """The generators' specs (reference geometry) of ``task`` by name."""
    from dexmani_warp.objects import caps, faucets, rotate
    from dexmani_warp.objects.build import CACHE

    gen = {"cap": caps.generate, "faucet": faucets.generate, "rotate": lambda: rotate.generate(CACHE)}[task]
    return {s.name: s for s in gen()}


def test_steps_without_nan_and_joint_dynamics(task_model):
    """60 steps (0.25 s): finite, bases fixed, free objects rest upright, a torqued joint turns as damped."""
    task, model, insts = task_model
    tau = np.zeros(model.joint_dof_count, dtype=np.float32)
    for k, inst in enumerate(insts):
        if not inst.is_free:
            # N m, positive = task turn sense; above the dry friction, whose MuJoCo model (a soft
            # constraint) acts viscous below its limit, so the steady speed is (tau - f) / c only there
            tau[inst.joint_dof] = (0.05 if task == "cap" else 0.1) + 0.002 * k
    start, state = _run(model, 60, torque=tau, insts=insts)
    body_q = state.body_q.numpy()
    assert np.isfinite(body_q).all() and np.isfinite(state.joint_qd.numpy()).all()
    qd, q = state.joint_qd.numpy(), state.joint_q.numpy()
    for inst in insts:
        e = inst.entry
        if inst.is_free:
            drift = np.linalg.norm(body_q[inst.body, :3] - start[inst.body, :3])
            assert drift < 2e-3, f"{e.name} moved {drift:.4f} m while resting"
            up = _rotate(body_q[inst.body, 3:], np.array([0.0, 0.0, 1.0]))
            assert up[2] > math.cos(math.radians(2.0)), f"{e.name} tilted"
            continue
        assert np.allclose(body_q[inst.base_body], start[inst.base_body], atol=1e-6), f"{e.name} base moved"
        t = tau[inst.joint_dof]
        ideal = t / e.joint["damping"]  # steady speed without dry friction, rad/s
        assert 0.0 < qd[inst.joint_dof] <= ideal * 1.001, e.name
        assert q[inst.joint_coord] > 0.0, e.name  # turned in the task sense
        want = (t - e.joint["friction"]) / e.joint["damping"]  # steady speed, rad/s
        assert qd[inst.joint_dof] == pytest.approx(want, rel=0.03), e.name


def _rotate(q, v):
    u, w = q[:3], q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


@pytest.mark.parametrize("cone", list(CONES))
def test_finger_at_target_turns_faucet_handle(cone):
    """A sphere 'fingertip' at the index target, swept about the handle axis, pushes the handle round.

    Checks that the targets sit on the trailing side (pushing in the task sense) and that contact with the
    hull colliders transmits the push. Knobs need a grasp, so only armed handles are swept.
    """
    import newton

    entries = [e for e in load_manifest("faucet", "seen") + load_manifest("faucet", "unseen")]
    entries = [e for e in entries if e.category not in ("round_knob", "hex_knob")]
    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    b.default_shape_cfg.gap = 0.01
    insts, fingers = [], []
    for i, e in enumerate(entries):
        b.begin_world()
        inst = add_object(b, e, world_xform(i))
        pivot = wp.transform(wp.transform_point(world_xform(i), wp.vec3(*e.body_pos)), world_xform(i).q)
        finger = b.add_link(xform=pivot)
        b.add_shape_sphere(
            finger, xform=wp.transform(e.fingertip_targets[1], wp.quat_identity()), radius=0.009
        )
        j = b.add_joint_revolute(
            -1,
            finger,
            parent_xform=pivot,
            axis=e.axis,
            armature=1e-3,
            target_q=1.0,
            target_ke=5.0,
            target_kd=0.5,
            actuator_mode=newton.JointTargetMode.POSITION,
        )
        b.add_articulation([j])
        insts.append(inst)
        fingers.append(j)
        b.end_world()
    b.add_ground_plane()
    model = b.finalize(device="cpu")
    _, state = _run(model, 240, cone=cone)
    q = state.joint_q.numpy()
    for inst, j in zip(insts, fingers):
        finger_q = q[model.joint_q_start.numpy()[j]]
        assert finger_q > 0.8, f"{inst.entry.name}: finger stalled at {finger_q:.2f} rad"
        assert q[inst.joint_coord] > 0.6, f"{inst.entry.name}: handle at {q[inst.joint_coord]:.2f} rad"


def test_pressing_finger_twists_every_cap():
    """A sphere pressed on the cap's side (PD slider, ~2 N) and swept about the axis turns each cap forward
    (``objects.grip``, the task envs' default contact model).

    Friction (smooth caps) or ribs (knurled, prism caps) must transmit the sweep: this fails if the cap's
    contacts are too soft (MuJoCo's on-axis invweight fallback) or the axis sense is wrong.
    """
    from dexmani_warp.tasks import SimCfg
    from dexmani_warp.tasks.base import make_solver

    from dexmani_warp.objects.grip import cap_twist_angles

    entries = load_manifest("cap", "seen") + load_manifest("cap", "unseen")
    angles = cap_twist_angles(entries, SimCfg(), make_solver)
    assert np.isfinite(list(angles.values())).all()
    for name, q in angles.items():
        assert q > 0.1, f"{name}: cap turned only {q:.3f} rad"
