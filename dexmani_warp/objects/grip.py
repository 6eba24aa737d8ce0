"""Cap grip probe: how far a pressed, swept fingertip turns each cap under a given contact model.

One world per cap: the bottle and cap as authored, plus a 9 mm sphere on a two-joint arm — a revolute joint
about the cap axis driven to +1 rad (PD 5 N m/rad, 0.5 N m s/rad) and a radial slider that presses the sphere
7 mm into the cap's side (PD 400 N/m, about 2 N of normal force). Friction (smooth caps) or ribs (knurled,
prism caps) must carry the sweep into the cap. Used by the object tests and ``bench/cap_grip.py``.

The solver comes from the caller (``make_solver``, e.g. ``dexmani_warp.tasks.base.make_solver``): the probe
measures the task envs' contact model, but objects sit below the tasks and do not import them.
"""

from __future__ import annotations

from collections.abc import Callable

import warp as wp

from .loader import add_object
from .manifest import ManifestEntry

SPHERE_RADIUS = 0.009  # m
PRESS_DEPTH = 0.007  # m, slider target inside the cap surface


def _world_xform(i: int) -> wp.transform:
    return wp.transform((0.4 + 0.01 * i, -0.2, 0.0), wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), 0.3))


def cap_twist_angles(
    entries: list[ManifestEntry], sim, make_solver: Callable, seconds: float = 1.0, device: str = "cpu"
) -> dict:
    """{cap name: cap angle [rad] after ``seconds`` of the sweep} with the solver settings of ``sim``.

    ``sim`` is a ``tasks.SimCfg`` (cone, impratio, dt, iterations ...; read: ``contact_gap``, ``dt``);
    ``make_solver(model, sim)`` builds the Newton solver (``tasks.base.make_solver``). A collision pass runs
    every substep.
    """
    import newton

    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    b.default_shape_cfg.gap = sim.contact_gap
    eye = wp.mat33(1e-6, 0.0, 0.0, 0.0, 1e-6, 0.0, 0.0, 0.0, 1e-6)
    pos = newton.JointTargetMode.POSITION
    insts = []
    for i, e in enumerate(entries):
        b.begin_world()
        xf = _world_xform(i)
        inst = add_object(b, e, xf)
        pivot = wp.transform(wp.transform_point(xf, wp.vec3(*e.body_pos)), xf.q)
        arm = b.add_link(xform=pivot, mass=0.01, inertia=eye)
        start = e.radius + SPHERE_RADIUS + 0.002  # sphere surface 2 mm off the cap
        grip = wp.transform((start, 0.0, 0.5 * e.height), wp.quat_identity())
        finger = b.add_link(xform=wp.transform_multiply(pivot, grip), mass=0.01, inertia=eye)
        b.add_shape_sphere(finger, radius=SPHERE_RADIUS)
        j0 = b.add_joint_revolute(-1, arm, parent_xform=pivot, axis=e.axis, armature=1e-3, target_q=1.0,
                                  target_ke=5.0, target_kd=0.5, actuator_mode=pos)  # fmt: skip
        j1 = b.add_joint_prismatic(arm, finger, parent_xform=grip, axis=(1.0, 0.0, 0.0), armature=1e-3,
                                   target_q=-PRESS_DEPTH, target_ke=400.0, target_kd=5.0,
                                   actuator_mode=pos)  # fmt: skip
        b.add_articulation([j0, j1])
        insts.append(inst)
        b.end_world()
    b.add_ground_plane()
    model = b.finalize(device=device)
    solver = make_solver(model, sim)
    pipe = newton.CollisionPipeline(model, soft_contact_max=0)
    contacts = pipe.contacts()
    s0, s1, ctrl = model.state(), model.state(), model.control()
    newton.eval_fk(model, model.joint_q, model.joint_qd, s0)
    for _ in range(round(seconds / sim.dt)):
        pipe.collide(s0, contacts)
        solver.step(s0, s1, ctrl, contacts, sim.dt)
        s0, s1 = s1, s0
    q = s0.joint_q.numpy()
    return {inst.entry.name: float(q[inst.joint_coord]) for inst in insts}
